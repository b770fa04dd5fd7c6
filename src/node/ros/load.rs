//! Robots are loaded and checked off the event loop, on a thread of their own, within a time
//! limit: a slow or huge robot never stops the node from answering, publishing `/diagnostics`
//! or ending on a signal, and the running robot stays until the new one is ready.

use std::time::{Duration, Instant};

use crate::model::Description;
use crate::node::Processor;
use crate::node::robot::{RobotError, description, processor};
use crate::node::settings::Settings;

/// Longest a robot may take to load and check.
pub(super) const LOAD_LIMIT: Duration = Duration::from_secs(10);

/// Where the robot comes from.
pub(super) enum Source {
    /// What the settings name (`robot_description`, else `urdf_path`, else none).
    Settings,
    /// A description already read.
    Given(Box<Description>),
    /// Text from the `robot_description` topic, and the name errors give it.
    Text(String, String),
}

/// The processor for `source` under `settings`, built on its own thread; `None` when the
/// settings name no robot. Waits at most `limit` (the thread is then left to finish alone and
/// its result is dropped).
pub(super) fn within(
    source: Source,
    settings: Settings,
    limit: Duration,
) -> Result<Option<Processor>, RobotError> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(build(source, &settings));
    });
    rx.recv_timeout(limit)
        .unwrap_or(Err(RobotError::TooSlow(limit)))
}

/// A robot built off the event loop, with the configuration it was asked for in.
pub(super) type Loaded = (u64, Result<Option<Processor>, RobotError>);

/// The same without waiting: `done` gets the result (or `TooSlow` if it came after `limit`),
/// tagged with `configuration`.
pub(super) fn in_background(
    source: Source,
    settings: Settings,
    limit: Duration,
    done: smol::channel::Sender<Loaded>,
    configuration: u64,
) {
    std::thread::spawn(move || {
        let started = Instant::now();
        let result = build(source, &settings);
        let result = if started.elapsed() > limit {
            Err(RobotError::TooSlow(limit))
        } else {
            result
        };
        let _ = done.try_send((configuration, result));
    });
}

fn build(source: Source, settings: &Settings) -> Result<Option<Processor>, RobotError> {
    let d = match source {
        Source::Settings => description(settings)?,
        Source::Given(d) => Some(*d),
        Source::Text(text, name) => Some(Description::from_str_with(
            &text,
            &name,
            &settings.read_options(),
        )?),
    };
    d.map(|d| processor(&d, settings)).transpose()
}
