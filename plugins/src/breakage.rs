//! Breakage criteria: when did the grain break, and at what critical value.

use fdem_core::error::ParamError;
use fdem_core::laws::{Breakage, BreakageCriterion, BuiltinLaw, HistoryView, ParamDoc};
use serde::{Deserialize, Serialize};

fn check_fraction(field: &str, v: f64) -> Result<(), ParamError> {
    if v.is_finite() && v > 0.0 && v < 1.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, v, "must lie in (0, 1)"))
    }
}

/// First row after the running maximum of `x` at which `x` falls below `fraction`
/// times that maximum, with the row of the maximum; `min_value` ignores noise before
/// the signal has built up.
fn drop_after_peak(x: &[f64], fraction: f64, min_value: f64) -> (Option<usize>, Option<usize>) {
    let mut peak = f64::NEG_INFINITY;
    let mut peak_row = None;
    for (i, &v) in x.iter().enumerate() {
        if v > peak {
            peak = v;
            peak_row = Some(i);
        } else if peak > min_value && v < fraction * peak {
            return (peak_row, Some(i));
        }
    }
    (peak_row, None)
}

/// Stress criterion: the grain breaks when the loading force falls below
/// `residual_fraction` of its peak after the peak; the critical value is
/// sigma_f = F_max / d^2 \[Pa\].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StressCriterion {
    /// Fraction of the peak force below which the load is lost [-].
    pub residual_fraction: f64,
    /// Peaks below this force are noise, not breakage \[N\].
    pub min_force: f64,
}

impl Default for StressCriterion {
    fn default() -> Self {
        StressCriterion {
            residual_fraction: 0.5,
            min_force: 1e-3,
        }
    }
}

impl BuiltinLaw for StressCriterion {
    const NAME: &'static str = "stress";
    const SUMMARY: &'static str =
        "load drop below a fraction of the peak force; critical value sigma_f = F_max / d^2";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "residual_fraction",
            unit: "-",
            doc: "broken once the force falls below this fraction of its peak, in (0, 1)",
        },
        ParamDoc {
            name: "min_force",
            unit: "N",
            doc: "peaks below this force are ignored",
        },
    ];
}

#[typetag::serde(name = "stress")]
impl BreakageCriterion for StressCriterion {
    fn validate(&self) -> Result<(), ParamError> {
        check_fraction("residual_fraction", self.residual_fraction)?;
        fdem_core::error::require_non_negative("min_force", self.min_force)
    }
    fn evaluate(&self, h: &HistoryView) -> Breakage {
        let (peak, detected) = drop_after_peak(h.force, self.residual_fraction, self.min_force);
        let f_max = peak.map(|i| h.force[i]).unwrap_or(0.0);
        Breakage {
            broken: detected.is_some(),
            row: peak,
            detected_row: detected,
            critical_value: f_max / (h.loading_distance * h.loading_distance),
            quantity: "sigma_f [Pa]".into(),
        }
    }
}

/// Maximum-stored-elastic-energy criterion: the grain breaks when the stored elastic
/// energy E_S + E_E falls below `residual_fraction` of its maximum; the critical value is
/// that maximum \[J\].
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaxElasticEnergy {
    /// Fraction of the maximum stored energy below which the grain has broken [-].
    pub residual_fraction: f64,
    /// Maxima below this energy are ignored \[J\].
    pub min_energy: f64,
}

impl Default for MaxElasticEnergy {
    fn default() -> Self {
        MaxElasticEnergy {
            residual_fraction: 0.5,
            min_energy: 1e-12,
        }
    }
}

impl BuiltinLaw for MaxElasticEnergy {
    const NAME: &'static str = "max_elastic_energy";
    const SUMMARY: &'static str =
        "stored elastic energy drops below a fraction of its maximum; critical value max(E_S + E_E)";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "residual_fraction",
            unit: "-",
            doc: "broken once E_S + E_E falls below this fraction of its maximum, in (0, 1)",
        },
        ParamDoc {
            name: "min_energy",
            unit: "J",
            doc: "maxima below this energy are ignored",
        },
    ];
}

#[typetag::serde(name = "max_elastic_energy")]
impl BreakageCriterion for MaxElasticEnergy {
    fn validate(&self) -> Result<(), ParamError> {
        check_fraction("residual_fraction", self.residual_fraction)?;
        fdem_core::error::require_non_negative("min_energy", self.min_energy)
    }
    fn evaluate(&self, h: &HistoryView) -> Breakage {
        let (peak, detected) =
            drop_after_peak(h.stored_elastic, self.residual_fraction, self.min_energy);
        Breakage {
            broken: detected.is_some(),
            row: peak,
            detected_row: detected,
            critical_value: peak.map(|i| h.stored_elastic[i]).unwrap_or(0.0),
            quantity: "max stored elastic energy [J]".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A triangular load history rising to 10 N at row 5 and dropping: broken at the first
    /// row below 5 N, sigma_f = 10 / d^2 exactly.
    #[test]
    fn stress_criterion_on_a_triangle() {
        let force: Vec<f64> = (0..12)
            .map(|i| {
                if i <= 5 {
                    2.0 * i as f64
                } else {
                    10.0 - 3.0 * (i - 5) as f64
                }
            })
            .collect();
        let z = vec![0.0; force.len()];
        let h = HistoryView {
            time: &z,
            travel: &z,
            force: &force,
            stored_elastic: &force,
            loading_distance: 1e-3,
        };
        let b = StressCriterion::default().evaluate(&h);
        assert!(b.broken);
        assert_eq!(b.row, Some(5));
        assert_eq!(b.detected_row, Some(7)); // 10 - 6 = 4 < 5
        assert!((b.critical_value - 10.0 / 1e-6).abs() < 1e-6);
        let e = MaxElasticEnergy::default().evaluate(&h);
        assert_eq!(e.critical_value, 10.0);
        // Still rising: not broken.
        let h2 = HistoryView {
            force: &force[..6],
            stored_elastic: &force[..6],
            time: &z[..6],
            travel: &z[..6],
            ..h
        };
        assert!(!StressCriterion::default().evaluate(&h2).broken);
    }
}
