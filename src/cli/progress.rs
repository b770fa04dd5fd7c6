//! Progress of long work on stderr (indicatif), only when stderr is a terminal.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// A bar over `len` steps labelled `what`; hidden when stderr is not a terminal (a pipe, a
/// test) or the work is short.
pub(crate) fn bar(what: &str, len: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() || len < 1000 {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len);
    bar.set_style(
        ProgressStyle::with_template("{msg} {wide_bar} {pos}/{len} ({eta} left)")
            .expect("a valid template"),
    );
    bar.set_message(what.to_string());
    bar
}
