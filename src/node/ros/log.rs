//! Logging as rcl does it: to stdout in the console format, and to `/rosout`.

use std::time::{Duration, Instant};

use ros2_client::Node;
use ros2_client::log::LogLevel as RosLevel;
use ros2_client::rosout::RosoutRaw;

use crate::node::args::LogLevel;

pub(super) struct Logger {
    pub level: LogLevel,
    pub stdout: bool,
    pub name: String,
    /// Last time each throttled warning was shown.
    throttle: Vec<(String, Instant)>,
}

impl Logger {
    pub fn new(level: LogLevel, stdout: bool, name: &str) -> Self {
        Logger {
            level,
            stdout,
            name: name.to_string(),
            throttle: Vec::new(),
        }
    }

    pub fn log(&mut self, node: Option<&Node>, level: LogLevel, msg: &str) {
        if level < self.level {
            return;
        }
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        if self.stdout {
            let tag = match level {
                LogLevel::Debug => "DEBUG",
                LogLevel::Info => "INFO",
                LogLevel::Warn => "WARN",
                LogLevel::Error => "ERROR",
                LogLevel::Fatal => "FATAL",
            };
            println!(
                "[{tag}] [{}.{:09}] [{}]: {msg}",
                now.as_secs(),
                now.subsec_nanos(),
                self.name
            );
        }
        if let Some(node) = node {
            let l = match level {
                LogLevel::Debug => RosLevel::Debug,
                LogLevel::Info => RosLevel::Info,
                LogLevel::Warn => RosLevel::Warn,
                LogLevel::Error => RosLevel::Error,
                LogLevel::Fatal => RosLevel::Fatal,
            };
            let stamp = ros2_client::builtin_interfaces::Time::from_nanos(now.as_nanos() as i64);
            node.rosout_raw(stamp, l, &self.name, msg, file!(), "loopdyn_node", line!());
        }
    }

    /// A warning shown at most once a second per `key`.
    pub fn warn_throttled(&mut self, node: Option<&Node>, key: &str, msg: &str) {
        let now = Instant::now();
        match self.throttle.iter_mut().find(|(k, _)| k == key) {
            Some((_, t)) if now.duration_since(*t) < Duration::from_secs(1) => return,
            Some((_, t)) => *t = now,
            None => self.throttle.push((key.to_string(), now)),
        }
        self.log(node, LogLevel::Warn, msg);
    }
}
