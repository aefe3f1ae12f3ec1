//! Error values with context. User input never panics: every failure is one of these.

use std::path::PathBuf;

/// Where in a text or binary file a problem sits.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    /// 1-based line number.
    Line(usize),
    /// 0-based byte offset.
    Byte(usize),
}

impl std::fmt::Display for Location {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Location::Line(l) => write!(f, "line {l}"),
            Location::Byte(b) => write!(f, "byte {b}"),
        }
    }
}

/// A law rejected one of its parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{field}` = {value}: {expected}")]
pub struct ParamError {
    /// Parameter name as written in the config.
    pub field: String,
    /// The offending value, formatted.
    pub value: String,
    /// What was expected instead.
    pub expected: String,
}

impl ParamError {
    /// Build an error for `field` holding `value`.
    pub fn new(field: &str, value: impl std::fmt::Display, expected: &str) -> Self {
        ParamError {
            field: field.to_string(),
            value: value.to_string(),
            expected: expected.to_string(),
        }
    }
}

/// Check `value > 0` and finite, else a [`ParamError`] naming `field`.
pub fn require_positive(field: &str, value: f64) -> std::result::Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, value, "must be a finite number > 0"))
    }
}

/// Check `value >= 0` and finite.
pub fn require_non_negative(field: &str, value: f64) -> std::result::Result<(), ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            value,
            "must be a finite number >= 0",
        ))
    }
}

/// Every error fdem reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration file is malformed or physically impossible.
    #[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Config {
        /// The config file.
        file: PathBuf,
        /// 1-based line, where the parser knows it.
        line: Option<usize>,
        /// What is wrong, naming the field and value.
        message: String,
    },
    /// A mesh or data file could not be read.
    #[error("{}{}: {message}", path.display(), location.as_ref().map(|l| format!(" ({l})")).unwrap_or_default())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// Line or byte offset, where known.
        location: Option<Location>,
        /// What was expected.
        message: String,
    },
    /// The model built from a valid config is unusable (inverted elements, empty regions...).
    #[error("model: {0}")]
    Model(String),
    /// The solver stopped a run (instability, energy balance, non-finite values).
    #[error("solver stopped at step {step} (t = {time:.6e} s): {message}")]
    Solver {
        /// Step at which the run was stopped.
        step: u64,
        /// Simulated time \[s\].
        time: f64,
        /// The cause and the limit it crossed.
        message: String,
    },
    /// A run-time plugin failed to load or to evaluate.
    #[error("plugin {library}: {message}")]
    Plugin {
        /// The shared library.
        library: String,
        /// What went wrong, naming the law.
        message: String,
    },
    /// File system error with the path involved.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Anything else, already phrased for the user.
    #[error("{0}")]
    Other(String),
}

impl Error {
    /// Wrap an OS error with its path.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// A mesh-file error.
    pub fn mesh(
        path: impl Into<PathBuf>,
        location: Option<Location>,
        message: impl Into<String>,
    ) -> Self {
        Error::Mesh {
            path: path.into(),
            location,
            message: message.into(),
        }
    }
}

/// Result with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
