//! Pure functions over results: statistics, breakage measures, fragment analysis, charts.
//!
//! Nothing here knows the solver: every function takes plain numbers (values per case,
//! fragment volumes, data series) and returns plain numbers or files, so the same
//! functions serve a run, a study over many runs, and a user's own post-processing.
//!
//! * [`stats`]: mean, standard deviation, coefficient of variation, least-squares line and
//!   power-law fits, Weibull rank regression, empirical CDF (PHYSICS.md section 8);
//! * [`pattern`]: fracture-pattern classes from fragment volumes (section 7);
//! * [`fractal`]: fragment size distribution N(>d) and fractal dimension D_f (section 7);
//! * [`criteria`]: comparison of breakage criteria across loading directions (section 10.3);
//! * [`hertz`]: closed-form Hertz estimate of a grain between two rigid tools;
//! * [`surrogate`]: breakage forces predicted by cheaper models from a calibrated criterion;
//! * [`chart`]: SVG + PNG charts for study reports.
//!
//! Bad input (empty sets, too few values, non-finite or non-positive values where a
//! logarithm is taken) is an [`crate::Error`], never a panic and never a NaN result.

pub mod chart;
pub mod criteria;
pub mod fractal;
pub mod hertz;
pub mod pattern;
pub mod stats;
pub mod surrogate;

use crate::error::Error;

/// An analysis error: `what` is the function or quantity, `msg` the problem with its value.
pub(crate) fn err(what: &str, msg: impl std::fmt::Display) -> Error {
    Error::Other(format!("{what}: {msg}"))
}

/// Check every value is finite; else an error naming `what`, the index and the value.
pub(crate) fn require_finite(what: &str, field: &str, xs: &[f64]) -> crate::Result<()> {
    match xs.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(err(
            what,
            format!("{field}[{i}] = {} is not a finite number", xs[i]),
        )),
        None => Ok(()),
    }
}

/// Check every value is finite and > 0 (needed before a logarithm).
pub(crate) fn require_positive(what: &str, field: &str, xs: &[f64]) -> crate::Result<()> {
    match xs.iter().position(|x| !(x.is_finite() && *x > 0.0)) {
        Some(i) => Err(err(
            what,
            format!(
                "{field}[{i}] = {} must be a finite number > 0 (a logarithm is taken)",
                xs[i]
            ),
        )),
        None => Ok(()),
    }
}
