use std::fmt;

/// A robot description that cannot be used: which file, which line, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelError {
    /// The file the text came from (`robot_description (topic)` for text from a topic).
    pub source: String,
    /// The line (1-based) of the element at fault; `None` only when the text could not be read.
    pub line: Option<u32>,
    /// What is wrong, naming the element (`joint 'j'`, `loop joint 'cut35'`, ...).
    pub message: String,
}

impl ModelError {
    pub(crate) fn at(source: &str, line: u32, message: impl Into<String>) -> Self {
        ModelError {
            source: source.to_string(),
            line: Some(line.max(1)),
            message: message.into(),
        }
    }

    pub(crate) fn unreadable(path: &std::path::Path, e: &std::io::Error) -> Self {
        ModelError {
            source: path.display().to_string(),
            line: None,
            message: format!("cannot read the file: {e}"),
        }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(line) => write!(f, "{}:{line}: {}", self.source, self.message),
            None => write!(f, "{}: {}", self.source, self.message),
        }
    }
}

impl std::error::Error for ModelError {}

/// Something in a robot description that loads but is physically suspect: which file, which
/// line, and what (a link whose principal moments no rigid body has, say).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelWarning {
    pub source: String,
    pub line: u32,
    pub message: String,
}

impl fmt::Display for ModelWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.source, self.line, self.message)
    }
}
