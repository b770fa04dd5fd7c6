//! Why a command failed. Every variant says where: the file, its line (and column or joint),
//! the time of the row.

use std::fmt;

use crate::closed_chain::IntegrationError;
use crate::closure::ClosureError;
use crate::io::bag::BagError;
use crate::io::csv::CsvError;
use crate::model::{ModelError, ParameterError};
use crate::node::robot::RobotError;
use crate::pipeline::SetupError;

#[derive(Debug)]
pub(crate) enum Error {
    /// The robot: its file, line and element.
    Setup(SetupError),
    /// The node's settings for `bag` (a parameter file).
    Robot(RobotError),
    Csv(CsvError),
    Bag(BagError),
    /// A row that could not be solved.
    Row {
        source: String,
        line: usize,
        t: f64,
        error: ClosureError,
    },
    /// An integration (σ, a simulation) that stopped; `line` is the row's, if it is known.
    Integration {
        source: String,
        line: Option<usize>,
        what: &'static str,
        error: IntegrationError,
    },
    /// A result that is not finite although every input was (inputs finite but too large).
    NonFinite {
        source: String,
        line: usize,
        column: String,
    },
    /// A trajectory (message `index` of `source`, counted from 0) that got no efforts.
    Trajectory {
        source: String,
        index: usize,
        error: crate::node::feedforward::TrajectoryError,
    },
    /// A YAML file that is not what it should be: where and why.
    Yaml {
        source: String,
        message: String,
    },
    /// A file that cannot be read or written.
    Io {
        path: String,
        error: std::io::Error,
    },
    /// A command-line argument that cannot be used, and why.
    Argument(String),
    /// An identification from the data in `source` that found no estimate.
    Estimate {
        source: String,
        error: crate::identification::estimate::EstimateError,
    },
    /// No excitation trajectory for the robot in `source`.
    Excite {
        source: String,
        error: crate::identification::excitation::ExciteError,
    },
    /// The base parameters of the robot in `source` could not be found.
    Base {
        source: String,
        error: crate::identification::BaseError,
    },
}

pub(crate) type Result<T> = std::result::Result<T, Error>;

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Setup(e) => write!(f, "{e}"),
            Error::Robot(e) => write!(f, "{e}"),
            Error::Csv(e) => write!(f, "{e}"),
            Error::Bag(e) => write!(f, "{e}"),
            Error::Trajectory {
                source,
                index,
                error,
            } => write!(f, "{source}: trajectory {index}: {error}"),
            Error::Yaml { source, message } => write!(f, "{source}: {message}"),
            Error::Row {
                source,
                line,
                t,
                error,
            } => write!(f, "{source}:{line}: t = {t}: {error}"),
            Error::Integration {
                source,
                line,
                what,
                error,
            } => match line {
                Some(line) => write!(f, "{source}:{line}: {what} stopped {error}"),
                None => write!(f, "{source}: {what} stopped {error}"),
            },
            Error::NonFinite {
                source,
                line,
                column,
            } => write!(
                f,
                "{source}:{line}: column '{column}': the result is not finite (the inputs are finite, but too large for it)"
            ),
            Error::Io { path, error } => write!(f, "{path}: {error}"),
            Error::Argument(why) => write!(f, "{why}"),
            Error::Base { source, error } => write!(f, "{source}: {error}"),
            Error::Estimate { source, error } => write!(f, "{source}: {error}"),
            Error::Excite { source, error } => write!(f, "{source}: {error}"),
        }
    }
}

impl std::error::Error for Error {}

impl From<SetupError> for Error {
    fn from(e: SetupError) -> Self {
        Error::Setup(e)
    }
}
impl From<ModelError> for Error {
    fn from(e: ModelError) -> Self {
        Error::Setup(e.into())
    }
}
impl From<ParameterError> for Error {
    fn from(e: ParameterError) -> Self {
        Error::Setup(e.into())
    }
}
impl From<RobotError> for Error {
    fn from(e: RobotError) -> Self {
        Error::Robot(e)
    }
}
impl From<CsvError> for Error {
    fn from(e: CsvError) -> Self {
        Error::Csv(e)
    }
}
impl From<BagError> for Error {
    fn from(e: BagError) -> Self {
        Error::Bag(e)
    }
}

/// Reads a whole text file.
pub(crate) fn read(path: &std::path::Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|error| Error::Io {
        path: path.display().to_string(),
        error,
    })
}
