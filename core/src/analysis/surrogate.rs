//! Predicting breakage forces from a calibrated criterion with a cheaper model, and
//! scoring the predictions against the full model (PHYSICS.md section 10.3).
//!
//! A criterion calibrated on some cases (its critical value, e.g. the stored elastic
//! energy E_c \[J\]) predicts the breakage force of another case from any model of that
//! case that gives the criterion's quantity as a function of the force: a sampled
//! load history ([`force_at_level`]), or a closed form (`analysis::hertz`). The split
//! into calibration and held-out cases is the one of `analysis::criteria`
//! ([`split_half`]: even positions calibrate, odd ones are predicted).

use super::err;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// The force at which the sampled `level` first reaches `critical`, by linear
/// interpolation between the two samples around the crossing (both `level` and `force`
/// are taken linear in between, as a history sampled in time or travel is); `None` when
/// `level` never reaches `critical`. A history that starts at or above `critical`
/// gives its first force. Units: `level` and `critical` alike (e.g. J), force as given
/// (e.g. N).
///
/// Errors: `level` and `force` of different lengths, a non-finite `critical`.
pub fn force_at_level(level: &[f64], force: &[f64], critical: f64) -> Result<Option<f64>> {
    const WHAT: &str = "force at the critical level";
    if level.len() != force.len() {
        return Err(err(
            WHAT,
            format!(
                "{} level samples but {} force samples",
                level.len(),
                force.len()
            ),
        ));
    }
    if !critical.is_finite() {
        return Err(err(
            WHAT,
            format!("critical value {critical} is not finite"),
        ));
    }
    for i in 0..level.len() {
        let (l, f) = (level[i], force[i]);
        if !(l.is_finite() && f.is_finite()) || l < critical {
            continue;
        }
        if i == 0 {
            return Ok(Some(f));
        }
        let (l0, f0) = (level[i - 1], force[i - 1]);
        if !(l0.is_finite() && f0.is_finite()) {
            return Ok(Some(f));
        }
        // l0 < critical <= l, so l - l0 > 0.
        let t = (critical - l0) / (l - l0);
        return Ok(Some(f0 + t * (f - f0)));
    }
    Ok(None)
}

/// Positions `0, 2, 4, ...` (calibration) and `1, 3, 5, ...` (held out) of `n` cases,
/// the split of `analysis::criteria::split_half_score`.
pub fn split_half(n: usize) -> (Vec<usize>, Vec<usize>) {
    ((0..n).step_by(2).collect(), (1..n).step_by(2).collect())
}

/// Pearson's correlation coefficient of paired values (dimensionless, in [-1, 1]).
///
/// Errors: fewer than 2 pairs, different lengths, a non-finite value, either side constant.
pub fn pearson(xs: &[f64], ys: &[f64]) -> Result<f64> {
    const WHAT: &str = "correlation";
    if xs.len() != ys.len() {
        return Err(err(
            WHAT,
            format!("{} x values but {} y values", xs.len(), ys.len()),
        ));
    }
    if xs.len() < 2 {
        return Err(err(WHAT, format!("needs 2 pairs, got {}", xs.len())));
    }
    super::require_finite(WHAT, "x", xs)?;
    super::require_finite(WHAT, "y", ys)?;
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in xs.iter().zip(ys) {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    if sxx <= 0.0 || syy <= 0.0 {
        return Err(err(WHAT, "one side is constant"));
    }
    Ok((sxy / (sxx * syy).sqrt()).clamp(-1.0, 1.0))
}

/// How well predictions match the reference values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionScore {
    /// Cases scored (a prediction and a reference value > 0).
    pub n: usize,
    /// Cases without a prediction (the model never reached the critical value, or its
    /// run is missing or failed).
    pub missing: usize,
    /// Mean of |predicted - reference| / reference over the scored cases [-].
    pub mean_abs_rel_error: Option<f64>,
    /// Largest |predicted - reference| / reference [-].
    pub max_abs_rel_error: Option<f64>,
    /// Pearson correlation of predicted and reference values (needs 2 scored cases that
    /// are not all equal).
    pub correlation: Option<f64>,
}

/// Score `predicted` (one per case, `None` where the model gave none) against
/// `reference` (one per case, > 0) [same unit]. Errors: different lengths.
pub fn prediction_score(predicted: &[Option<f64>], reference: &[f64]) -> Result<PredictionScore> {
    if predicted.len() != reference.len() {
        return Err(err(
            "prediction score",
            format!(
                "{} predictions for {} reference values",
                predicted.len(),
                reference.len()
            ),
        ));
    }
    let (mut ps, mut rs) = (Vec::new(), Vec::new());
    for (p, r) in predicted.iter().zip(reference) {
        match p {
            Some(p) if p.is_finite() && r.is_finite() && *r > 0.0 => {
                ps.push(*p);
                rs.push(*r);
            }
            _ => {}
        }
    }
    let errs: Vec<f64> = ps.iter().zip(&rs).map(|(p, r)| (p - r).abs() / r).collect();
    let n = errs.len();
    Ok(PredictionScore {
        n,
        missing: predicted.len() - n,
        mean_abs_rel_error: (n > 0).then(|| errs.iter().sum::<f64>() / n as f64),
        max_abs_rel_error: errs.iter().copied().reduce(f64::max),
        correlation: pearson(&ps, &rs).ok(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mismatched_inputs_are_errors() {
        assert!(force_at_level(&[0.0, 1.0], &[0.0], 0.5).is_err());
        assert!(force_at_level(&[0.0, 1.0], &[0.0, 1.0], f64::NAN).is_err());
        assert!(pearson(&[1.0, 1.0], &[1.0, 2.0]).is_err());
        assert!(prediction_score(&[Some(1.0)], &[]).is_err());
    }

    /// Perfectly linear data: r = 1 and -1 (to 1e-15, a few roundings); a prediction
    /// off by 10 % and 20 % has mean error 0.15 and max 0.2 exactly up to round-off.
    #[test]
    fn correlation_and_errors_of_known_data() {
        let x = [1.0, 2.0, 3.0, 5.0];
        let y: Vec<f64> = x.iter().map(|v| 3.0 * v + 1.0).collect();
        let z: Vec<f64> = x.iter().map(|v| -2.0 * v).collect();
        assert!((pearson(&x, &y).unwrap() - 1.0).abs() < 1e-15);
        assert!((pearson(&x, &z).unwrap() + 1.0).abs() < 1e-15);
        let s = prediction_score(&[Some(1.1), Some(1.6), None], &[1.0, 2.0, 3.0]).unwrap();
        assert_eq!((s.n, s.missing), (2, 1));
        assert!((s.mean_abs_rel_error.unwrap() - 0.15).abs() < 1e-15);
        assert!((s.max_abs_rel_error.unwrap() - 0.2).abs() < 1e-15);
        assert_eq!(split_half(5), (vec![0, 2, 4], vec![1, 3]));
    }
}
