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
    /// Build an error for `field` holding `value`. A number is written as [`Num`] writes
    /// it (`1e308`, not its 309 digits).
    pub fn new(field: &str, value: impl std::fmt::Display, expected: &str) -> Self {
        ParamError {
            field: field.to_string(),
            value: short_number(value.to_string()),
            expected: expected.to_string(),
        }
    }
}

/// A number for a message: the shortest text that reads back as the same `f64`, in plain
/// decimals for magnitudes from 1e-4 to below 1e16 (`0.5`, `-5`, `94400000000`) and in
/// exponent form outside (`1e308`, `-2.5e-5`), as `{:?}` chooses but without its `.0`.
/// `{}` alone spells 1e308 out in 309 digits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-4..1e16).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// `text` as [`Num`] writes it when it is an `f64` written by `{}` (`"1000...0"`); any
/// other text (an integer `{}` would not write so, a name) is returned as it is.
fn short_number(text: String) -> String {
    match text.parse::<f64>() {
        Ok(x) if x.to_string() == text => Num(x).to_string(),
        _ => text,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_are_short() {
        for (v, text) in [
            (1e308, "1e308"),
            (-1e308, "-1e308"),
            (-1e-6, "-1e-6"),
            (2.5e-5, "2.5e-5"),
            (f64::MIN_POSITIVE / 4.0, "5.562684646268003e-309"),
            (1e16, "1e16"),
            (9.9e15, "9900000000000000"),
            (94.4e9, "94400000000"),
            (1e-4, "0.0001"),
            (0.118, "0.118"),
            (-5.0, "-5"),
            (0.0, "0"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            assert_eq!(Num(v).to_string(), text);
            if !v.is_nan() {
                assert_eq!(text.parse::<f64>(), Ok(v), "{text} reads back");
            }
        }
        // ParamError takes any Display: a spelled-out f64 is shortened, other text kept.
        assert_eq!(ParamError::new("k", 1e308, "x").value, "1e308");
        assert_eq!(ParamError::new("k", -1e-6, "x").value, "-1e-6");
        assert_eq!(
            ParamError::new("k", 12345678901234567890u64, "x").value,
            "12345678901234567890"
        );
        assert_eq!(ParamError::new("k", 3, "x").value, "3");
        assert_eq!(ParamError::new("k", "\"ab\"", "x").value, "\"ab\"");
        assert_eq!(
            require_positive("g_nc", -1e308).unwrap_err().to_string(),
            "`g_nc` = -1e308: must be a finite number > 0"
        );
    }
}
