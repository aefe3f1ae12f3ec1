//! Penalty normal contact with Coulomb friction.

use fdem_core::error::{require_non_negative, require_positive, ParamError};
use fdem_core::laws::{BuiltinLaw, ContactKinematics, ContactLaw, ContactResponse, ParamDoc};
use serde::{Deserialize, Serialize};

/// Penalty contact with Coulomb friction.
///
/// Normal force F_n = k_n A <-gap>; the tangential force is an elastic stick spring
/// (k_t A per unit slip) returned onto the Coulomb cone |F_t| <= mu F_n. The energy
/// dissipated by an increment is mu F_n times its plastic slip, exact for the return
/// mapping; the stored energy is F_n^2 / (2 k_n A) + |F_t|^2 / (2 k_t A).
///
/// History (3 values): the elastic tangential force \[N\] in global coordinates.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PenaltyCoulomb {
    /// Coulomb friction coefficient mu [-].
    pub friction: f64,
    /// Normal penalty per unit area [Pa/m]; omitted: the solver's default from the
    /// element stiffness, times `penalty_scale`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub penalty: Option<f64>,
    /// Multiplier on the solver's default penalty [-].
    pub penalty_scale: f64,
    /// Tangential to normal penalty ratio k_t / k_n [-].
    pub tangential_ratio: f64,
}

impl Default for PenaltyCoulomb {
    fn default() -> Self {
        PenaltyCoulomb {
            friction: 0.5,
            penalty: None,
            penalty_scale: 1.0,
            tangential_ratio: 1.0,
        }
    }
}

impl BuiltinLaw for PenaltyCoulomb {
    const NAME: &'static str = "penalty_coulomb";
    const SUMMARY: &'static str =
        "penalty normal contact with Coulomb friction (elastic stick, slip at mu N)";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "friction",
            unit: "-",
            doc: "Coulomb friction coefficient mu (>= 0)",
        },
        ParamDoc {
            name: "penalty",
            unit: "Pa/m",
            doc: "normal penalty per unit area; default: from the element stiffness",
        },
        ParamDoc {
            name: "penalty_scale",
            unit: "-",
            doc: "multiplier on the default penalty",
        },
        ParamDoc {
            name: "tangential_ratio",
            unit: "-",
            doc: "k_t / k_n",
        },
    ];
}

#[typetag::serde(name = "penalty_coulomb")]
impl ContactLaw for PenaltyCoulomb {
    fn validate(&self) -> Result<(), ParamError> {
        require_non_negative("friction", self.friction)?;
        if let Some(p) = self.penalty {
            require_positive("penalty", p)?;
        }
        require_positive("penalty_scale", self.penalty_scale)?;
        require_positive("tangential_ratio", self.tangential_ratio)
    }

    fn n_state(&self) -> usize {
        3
    }

    fn stiffness(&self, default_penalty: f64) -> (f64, f64) {
        let kn = self.penalty.unwrap_or(default_penalty * self.penalty_scale);
        (kn, kn * self.tangential_ratio)
    }

    #[inline]
    fn evaluate(&self, k: &ContactKinematics, state: &mut [f64]) -> ContactResponse {
        let (kn, kt) = self.stiffness(k.default_penalty);
        let kn = kn * k.area;
        let kt = kt * k.area;
        let n = k.normal;
        let fnorm = kn * (-k.gap).max(0.0);
        // Old stick force, rotated onto the current tangent plane with its magnitude kept.
        let old = [state[0], state[1], state[2]];
        let on = old[0] * n[0] + old[1] * n[1] + old[2] * n[2];
        let mut proj = [old[0] - on * n[0], old[1] - on * n[1], old[2] - on * n[2]];
        let pm = norm(&proj);
        let om = norm(&old);
        if pm > 0.0 {
            let s = om / pm;
            proj.iter_mut().for_each(|c| *c *= s);
        }
        let mut ft = [
            proj[0] - kt * k.slip[0],
            proj[1] - kt * k.slip[1],
            proj[2] - kt * k.slip[2],
        ];
        let trial = norm(&ft);
        let limit = self.friction * fnorm;
        let mut dissipated = 0.0;
        if trial > limit {
            let plastic = (trial - limit) / kt;
            dissipated = limit * plastic;
            let s = if trial > 0.0 { limit / trial } else { 0.0 };
            ft.iter_mut().for_each(|c| *c *= s);
        }
        state[..3].copy_from_slice(&ft);
        let ftm2 = ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2];
        ContactResponse {
            force: [
                fnorm * n[0] + ft[0],
                fnorm * n[1] + ft[1],
                fnorm * n[2] + ft[2],
            ],
            normal_force: fnorm,
            dissipated,
            stored: 0.5 * fnorm * fnorm / kn + 0.5 * ftm2 / kt,
        }
    }
}

#[inline]
fn norm(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dragging at constant penetration: once sliding, each increment dissipates exactly
    /// mu F_n times the increment beyond the elastic stick length mu F_n / k_t.
    #[test]
    fn sliding_dissipation_is_mu_n_times_slip() {
        let law = PenaltyCoulomb::default();
        let mut st = [0.0; 3];
        let k = |slip: f64| ContactKinematics {
            gap: -1e-8,
            normal: [0.0, 0.0, 1.0],
            slip: [slip, 0.0, 0.0],
            area: 1e-8,
            default_penalty: 1e14,
        };
        let mut total = 0.0;
        let n_steps = 1000;
        let ds = 1e-8;
        let mut fnorm = 0.0;
        for _ in 0..n_steps {
            let r = law.evaluate(&k(ds), &mut st);
            total += r.dissipated;
            fnorm = r.normal_force;
        }
        let kt = 1e14 * 1e-8;
        let stick = 0.5 * fnorm / kt;
        let expected = 0.5 * fnorm * (n_steps as f64 * ds - stick);
        // Exact up to round-off (the return mapping is exact for a straight path).
        assert!(
            (total - expected).abs() < 1e-9 * expected,
            "{total} vs {expected}"
        );
        // The tangential force sits on the cone.
        assert!((st[0].abs() - 0.5 * fnorm).abs() < 1e-9 * fnorm);
    }
}
