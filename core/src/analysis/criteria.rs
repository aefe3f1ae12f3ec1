//! Comparison of breakage criteria across loading directions (PHYSICS.md sections 7, 10.3).
//!
//! A breakage criterion is a scalar that a grain reaches when it breaks: the breakage
//! stress sigma_f = F_max / d^2 (Pa), the maximum stored elastic energy max(E_S + E_E) (J),
//! ... Loading one grain along many directions gives one critical value per direction.
//! A criterion that is a material property, independent of the direction, shows
//! little scatter and is predictable from a subset of the directions. Per criterion this
//! module reports:
//!
//! * the coefficient of variation CV = s / mean (dimensionless; smaller = less scatter);
//! * the Weibull modulus m and scale x0 of all values (larger m = less scatter);
//! * a **split-half prediction score**: a Weibull distribution fitted (rank regression)
//!   on the even-indexed cases 0, 2, 4, ... predicts the odd-indexed cases 1, 3, 5, ...:
//!   - `ks_distance`: the Kolmogorov-Smirnov distance sup |F_n(x) - P(x)| between the
//!     empirical CDF F_n of the held-out values and the fitted CDF P, in [0, 1];
//!     0 = perfect. For k held-out values, 1.36 / sqrt(k) is the classical 5 % critical
//!     value for a fully specified distribution; the fit's own uncertainty (it comes
//!     from the other half, not from these values) makes larger distances somewhat more
//!     likely, so read it as a guide, not as a formal test;
//!   - `mean_log_likelihood`: the mean over held-out cases of ln f(u), f the fitted
//!     density of the normalised value u = x / mean(training values). Normalising makes
//!     the score unit-free, so criteria in Pa and in J compare directly; higher = the
//!     fitted distribution is both sharp and right about the unseen cases; a criterion
//!     with a narrow fit that misses the held-out values is penalised heavily.
//!
//! The split is deterministic (even/odd case index) so reports are reproducible; cases
//! are usually numbered by direction, so both halves sample all of the sphere.

use super::stats::{coefficient_of_variation, mean, std_dev, weibull_fit, WeibullFit};
use super::{err, require_positive};
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// One criterion's critical values, one per case (loading direction), in case order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CriterionValues {
    /// Name, e.g. "sigma_f".
    pub name: String,
    /// Unit of the values, e.g. "Pa" or "J".
    pub unit: String,
    /// Critical values, all > 0 [unit].
    pub values: Vec<f64>,
}

/// The split-half prediction score (see the module doc).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SplitHalfScore {
    /// Weibull fitted on the even-indexed cases [scale in the criterion's unit].
    pub fit: WeibullFit,
    /// Number of training (even-indexed) cases.
    pub n_train: usize,
    /// Number of held-out (odd-indexed) cases.
    pub n_test: usize,
    /// Kolmogorov-Smirnov distance of the held-out values to the fitted CDF, in [0, 1].
    pub ks_distance: f64,
    /// 1.36 / sqrt(n_test): KS distances above it are suspicious at about the 5 % level.
    pub ks_critical_95: f64,
    /// Mean log-likelihood per held-out case of u = x / mean(train) (dimensionless).
    pub mean_log_likelihood: f64,
}

/// One criterion's scatter and predictability.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CriterionReport {
    /// The criterion's name.
    pub name: String,
    /// The values' unit.
    pub unit: String,
    /// Number of cases.
    pub n: usize,
    /// Mean [unit].
    pub mean: f64,
    /// Sample standard deviation [unit].
    pub std_dev: f64,
    /// Coefficient of variation (dimensionless).
    pub cv: f64,
    /// Weibull fit of all values.
    pub weibull: WeibullFit,
    /// Split-half prediction score.
    pub split_half: SplitHalfScore,
}

/// Kolmogorov-Smirnov distance `sup_x |F_n(x) - cdf(x)|` between the empirical CDF of
/// `xs` and a continuous CDF, computed exactly at the jumps of F_n (dimensionless).
///
/// Errors: empty input, a non-finite value.
pub fn ks_distance(xs: &[f64], cdf: impl Fn(f64) -> f64) -> Result<f64> {
    if xs.is_empty() {
        return Err(err("Kolmogorov-Smirnov distance", "no values"));
    }
    super::require_finite("Kolmogorov-Smirnov distance", "x", xs)?;
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    let k = s.len() as f64;
    let mut d: f64 = 0.0;
    for (i, x) in s.iter().enumerate() {
        let p = cdf(*x);
        d = d.max((i + 1) as f64 / k - p).max(p - i as f64 / k);
    }
    Ok(d)
}

/// Split-half score of one set of values (see the module doc).
///
/// Errors: fewer than 4 values (each half needs 2), a value that is not > 0, a training
/// half whose values are all equal (no Weibull fit).
pub fn split_half_score(values: &[f64]) -> Result<SplitHalfScore> {
    const WHAT: &str = "split-half score";
    if values.len() < 4 {
        return Err(err(
            WHAT,
            format!("needs at least 4 cases (2 per half), got {}", values.len()),
        ));
    }
    require_positive(WHAT, "value", values)?;
    let train: Vec<f64> = values.iter().step_by(2).copied().collect();
    let test: Vec<f64> = values.iter().skip(1).step_by(2).copied().collect();
    let fit = weibull_fit(&train).map_err(|e| err(WHAT, e))?;
    let ks = ks_distance(&test, |x| fit.cdf(x))?;
    // Density of u = x / s with s = mean(train): f_u(u) = s f_x(s u), i.e. a Weibull of
    // the same modulus and scale x0 / s.
    let s = mean(&train)?;
    let fit_u = WeibullFit {
        scale: fit.scale / s,
        ..fit
    };
    let mut ll = 0.0;
    for x in &test {
        ll += fit_u
            .ln_pdf(x / s)
            .ok_or_else(|| err(WHAT, format!("density undefined at {x}")))?;
    }
    let mean_log_likelihood = ll / test.len() as f64;
    if !mean_log_likelihood.is_finite() {
        return Err(err(
            WHAT,
            "the log-likelihood overflowed (a held-out value is far outside the fit)",
        ));
    }
    Ok(SplitHalfScore {
        fit,
        n_train: train.len(),
        n_test: test.len(),
        ks_distance: ks,
        ks_critical_95: 1.36 / (test.len() as f64).sqrt(),
        mean_log_likelihood,
    })
}

/// Report one criterion.
///
/// Errors: as [`split_half_score`], naming the criterion; all values equal.
pub fn criterion_report(c: &CriterionValues) -> Result<CriterionReport> {
    let what = format!("criterion `{}`", c.name);
    let wrap = |e| err(&what, e);
    require_positive(&what, "value", &c.values)?;
    Ok(CriterionReport {
        name: c.name.clone(),
        unit: c.unit.clone(),
        n: c.values.len(),
        mean: mean(&c.values).map_err(wrap)?,
        std_dev: std_dev(&c.values).map_err(wrap)?,
        cv: coefficient_of_variation(&c.values).map_err(wrap)?,
        weibull: weibull_fit(&c.values).map_err(wrap)?,
        split_half: split_half_score(&c.values).map_err(wrap)?,
    })
}

/// Report every criterion; all must have one value per case, the same number of cases.
///
/// Errors: no criterion, different case counts, or any [`criterion_report`] error.
pub fn compare_criteria(criteria: &[CriterionValues]) -> Result<Vec<CriterionReport>> {
    let Some(first) = criteria.first() else {
        return Err(err("criteria comparison", "no criterion given"));
    };
    if let Some(c) = criteria
        .iter()
        .find(|c| c.values.len() != first.values.len())
    {
        return Err(err(
            "criteria comparison",
            format!(
                "criterion `{}` has {} cases but `{}` has {}",
                c.name,
                c.values.len(),
                first.name,
                first.values.len()
            ),
        ));
    }
    criteria.iter().map(criterion_report).collect()
}
