//! Whether RustDDS's own threads still run. They end at the first error of their poll, and a
//! stop and continue of the process (SIGSTOP/SIGCONT, a debugger attaching, `strace -p`) makes
//! epoll return EINTR: the node is then cut off from DDS for good while it looks healthy. This
//! notices it from outside RustDDS, by the threads' names (Linux); elsewhere nothing is checked.

/// The threads' names as Linux keeps them (15 bytes).
const THREADS: [&str; 2] = ["RustDDS Partici", "RustDDS discove"];

pub(super) struct Liveness {
    /// Whether the threads were found at start-up (else there is nothing to watch).
    watched: bool,
}

/// The names of this process's threads, if the system lists them.
fn thread_names() -> Option<Vec<String>> {
    let tasks = std::fs::read_dir("/proc/self/task").ok()?;
    Some(
        tasks
            .filter_map(|t| t.ok())
            .filter_map(|t| std::fs::read_to_string(t.path().join("comm")).ok())
            .map(|n| n.trim_end().to_string())
            .collect(),
    )
}

impl Liveness {
    pub fn new() -> Self {
        let watched = thread_names().is_some_and(|names| {
            THREADS
                .iter()
                .all(|t| names.iter().any(|n| n.starts_with(t)))
        });
        Liveness { watched }
    }

    /// The name of a RustDDS thread that has ended, if one has.
    pub fn lost(&self) -> Option<&'static str> {
        if !self.watched {
            return None;
        }
        let names = thread_names()?;
        THREADS
            .into_iter()
            .find(|t| !names.iter().any(|n| n.starts_with(t)))
    }
}
