//! The rigid-linear-softening law of extrinsic cohesive elements (Camacho-Ortiz type,
//! Ortiz-Pandolfi effective separation with beta = 1), see docs/physics.md "Extrinsic
//! insertion".
//!
//! * insertion: when the facet traction t (from the neighbouring tets' stresses) reaches
//!   the pluggable [`InitiationCriterion`] (index >= 1), the point starts at
//!   t0 = s t, s the criterion's onset fraction (t0 lies on the initiation surface even
//!   when a check overshoots it; a compressive t_n is kept whole, the criterion ignores
//!   it); sigma_0 = |(<t0_n>, t0_s, t0_t)|;
//! * G_C from the pluggable [`MixedModeRule`] with the shear share of the insertion
//!   traction, G_shear / G_T = (t_s^2 + t_t^2) / (<t_n>^2 + t_s^2 + t_t^2) (the energy
//!   split of an isotropic interface); delta_c = 2 G_C / sigma_0;
//! * effective separation delta_m = sqrt(<d_n>^2 + d_s^2 + d_t^2), largest so far
//!   delta_max; envelope T(delta) = sigma_0 (1 - delta / delta_c);
//! * traction, with e0 = (<t0_n>, t0_s, t0_t) / sigma_0 the insertion direction,
//!   delta_+ = (<d_n>, d_s, d_t) and the regularisation length eps = sigma_0 / k_p:
//!
//!   ```text
//!   t = T(delta_max) / max(delta_max, eps) (delta_+ + max(eps - delta_max, 0) e0)
//!   ```
//!
//!   At zero separation this is t0 (rigid start). Once delta_max >= eps (0.27 um with
//!   the reference values, a few percent of delta_c) it is the Ortiz-Pandolfi secant law:
//!   on the envelope when loading, straight back to the origin when unloading. Below
//!   eps the traction direction blends from e0 to that of the separation, and no
//!   stiffness exceeds k_p: a pure secant T / delta_max is unbounded as delta_max -> 0
//!   and, in explicit dynamics, makes every small unloading unstable (the notched-bar
//!   test lost 1.5 % of its energy balance within 10 steps of the first insertion
//!   before this). Along any monotonic proportional opening of direction e0 the
//!   traction is exactly T(delta) e0, so the work to failure is G_C;
//! * damage D = delta_max / delta_c, 1 = failed;
//! * compression: a penalty pre-loaded with the insertion's normal compression
//!   t0c = min(t0_n, 0), t_n = min(0, t0c + k_p d_n) (never damaged), so a facet inserted
//!   under compression (shear insertion near a contact) keeps carrying its compression
//!   at zero separation instead of interpenetrating by |t0c| / k_p (7 um for 700 MPa:
//!   the coarse crush was 96 % softer than the continuum before this), and closed faces
//!   do not interpenetrate. k_p is the largest stiffness of the law and bounds the step.
//!
//! Recoverable energy per area: the work the traction law gives back on a straight
//! path to zero separation at the current delta_max,
//! k (|delta_+|^2 / 2 + max(eps - delta_max, 0) e0 . delta_+) (clipped at 0; the secant
//! triangle once delta_max >= eps), plus the compression penalty's potential since
//! insertion t0c y + k_p y^2 / 2, y = min(d_n, -t0c / k_p) (negative when a pre-loaded
//! facet decompresses: it has given energy back to the bulk); zero at insertion. Along a
//! monotonic opening the work reaches G_C at delta_c with nothing left recoverable.

use crate::bilinear::{default_initiation, default_mixed_mode, gnc, gsc, validate_nested};
use fdem_core::error::{require_positive, ParamError};
use fdem_core::laws::{
    deserialize_law, BuiltinLaw, CohesiveResponse, ExtrinsicLaw, InitiationCriterion,
    MixedModeRule, ParamDoc,
};
use serde::{Deserialize, Serialize};

/// Reference compression penalty k_p [Pa/m]: the bilinear law's k_n (E / 1 mm of quartz).
pub const QUARTZ_KP: f64 = crate::bilinear::QUARTZ_KN;

/// Slots of the per-point history.
pub mod slot {
    /// 1 once inserted, else 0.
    pub const INSERTED: usize = 0;
    /// Insertion traction t0 (n, s, t) \[Pa\]: slots 1, 2, 3.
    pub const T0: usize = 1;
    /// Effective traction at insertion sigma_0 \[Pa\].
    pub const SIGMA_0: usize = 4;
    /// Effective separation at full failure delta_c \[m\].
    pub const DELTA_C: usize = 5;
    /// Largest effective separation so far delta_max \[m\].
    pub const DELTA_MAX: usize = 6;
    /// Damage D.
    pub const DAMAGE: usize = 7;
    /// Mode mix chi = G_shear / G_T at insertion.
    pub const CHI: usize = 8;
    /// Critical energy G_C [J/m^2].
    pub const G_C: usize = 9;
    /// Number of slots of the law itself (the criterion's follow).
    pub const COUNT: usize = 10;
}

/// Rigid-linear-softening extrinsic law.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinearSoftening {
    /// Mode I fracture energy G_nC [J/m^2].
    #[serde(default = "gnc")]
    pub g_nc: f64,
    /// Mode II/III fracture energy G_sC [J/m^2].
    #[serde(default = "gsc")]
    pub g_sc: f64,
    /// Normal penalty in compression k_p [Pa/m].
    #[serde(default = "kp")]
    pub k_penalty: f64,
    /// Initiation criterion on the facet traction (a nested law table).
    #[serde(default = "default_initiation", deserialize_with = "deserialize_law")]
    pub initiation: Box<dyn InitiationCriterion>,
    /// Mixed-mode rule (a nested law table).
    #[serde(default = "default_mixed_mode", deserialize_with = "deserialize_law")]
    pub mixed_mode: Box<dyn MixedModeRule>,
}

fn kp() -> f64 {
    QUARTZ_KP
}

impl Default for LinearSoftening {
    fn default() -> Self {
        LinearSoftening {
            g_nc: gnc(),
            g_sc: gsc(),
            k_penalty: kp(),
            initiation: default_initiation(),
            mixed_mode: default_mixed_mode(),
        }
    }
}

impl BuiltinLaw for LinearSoftening {
    const NAME: &'static str = "linear_softening";
    const SUMMARY: &'static str =
        "extrinsic: rigid until inserted at the facet strength, then linear softening to zero at 2 G_C / sigma_0";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "g_nc",
            unit: "J/m^2",
            doc: "mode I fracture energy",
        },
        ParamDoc {
            name: "g_sc",
            unit: "J/m^2",
            doc: "mode II/III fracture energy",
        },
        ParamDoc {
            name: "k_penalty",
            unit: "Pa/m",
            doc: "normal penalty stiffness in compression (bounds the stable step)",
        },
        ParamDoc {
            name: "initiation",
            unit: "table",
            doc: "insertion criterion on the facet traction, e.g. { type = \"max_nominal_stress\", n_max = 25.3e6, s_max = 12.6e6 }",
        },
        ParamDoc {
            name: "mixed_mode",
            unit: "table",
            doc: "mixed-mode rule, e.g. { type = \"bk\", eta = 2.0 }",
        },
    ];
}

#[inline]
fn sq(x: f64) -> f64 {
    x * x
}

#[typetag::serde(name = "linear_softening")]
impl ExtrinsicLaw for LinearSoftening {
    fn validate(&self) -> Result<(), ParamError> {
        require_positive("g_nc", self.g_nc)?;
        require_positive("g_sc", self.g_sc)?;
        require_positive("k_penalty", self.k_penalty)?;
        validate_nested(self.initiation.as_ref(), self.mixed_mode.as_ref())
    }

    fn n_state(&self) -> usize {
        slot::COUNT + self.initiation.n_state()
    }

    fn init_state(&self, point: usize, state: &mut [f64]) {
        state[..slot::COUNT].fill(0.0);
        state[slot::CHI] = -1.0;
        self.initiation.init_state(point, &mut state[slot::COUNT..]);
    }

    #[inline]
    fn index(&self, t: &[f64; 3], state: &[f64]) -> f64 {
        self.initiation.index(t, &state[slot::COUNT..])
    }

    fn insert(&self, t: &[f64; 3], state: &mut [f64]) -> CohesiveResponse {
        let (own, crit) = state.split_at_mut(slot::COUNT);
        // The traction split of an isotropic interface: delta proportional to t.
        let onset = self.initiation.check(t, t, crit);
        let s = if onset.index >= 1.0 {
            onset.fraction
        } else {
            1.0
        };
        // The criterion ignores compression: only tension and shear are brought back to
        // the initiation surface; a compressive normal traction is kept whole.
        let t0 = [if t[0] < 0.0 { t[0] } else { s * t[0] }, s * t[1], s * t[2]];
        let sigma0 = (sq(t0[0].max(0.0)) + sq(t0[1]) + sq(t0[2])).sqrt();
        let g_c = self
            .mixed_mode
            .critical_energy(self.g_nc, self.g_sc, onset.shear_ratio);
        own[slot::INSERTED] = 1.0;
        own[slot::T0..slot::T0 + 3].copy_from_slice(&t0);
        own[slot::SIGMA_0] = sigma0;
        own[slot::DELTA_C] = if sigma0 > 0.0 {
            2.0 * g_c / sigma0
        } else {
            0.0
        };
        own[slot::DELTA_MAX] = 0.0;
        // sigma_0 = 0 (a pure compression "insertion") carries nothing: failed at once.
        own[slot::DAMAGE] = if sigma0 > 0.0 { 0.0 } else { 1.0 };
        own[slot::CHI] = onset.shear_ratio;
        own[slot::G_C] = g_c;
        CohesiveResponse {
            traction: t0,
            damage: own[slot::DAMAGE],
            recoverable: 0.0,
            mode_mix: onset.shear_ratio,
        }
    }

    fn update(&self, d: &[f64; 3], state: &mut [f64]) -> CohesiveResponse {
        let own = &mut state[..slot::COUNT];
        let dp = [d[0].max(0.0), d[1], d[2]];
        let dm = (sq(dp[0]) + sq(dp[1]) + sq(dp[2])).sqrt();
        let dc = own[slot::DELTA_C];
        let sigma0 = own[slot::SIGMA_0];
        let dmax = own[slot::DELTA_MAX].max(dm);
        own[slot::DELTA_MAX] = dmax;
        let damage = if dc > 0.0 {
            own[slot::DAMAGE].max((dmax / dc).min(1.0))
        } else {
            1.0
        };
        own[slot::DAMAGE] = damage;
        // Compression penalty (never damaged), pre-loaded with the insertion's normal
        // compression t0c: t = min(0, t0c + k_p d_n), its potential since insertion e_c.
        let t0c = own[slot::T0].min(0.0);
        let tn_c = (t0c + self.k_penalty * d[0]).min(0.0);
        let y = d[0].min(-t0c / self.k_penalty);
        let e_c = t0c * y + 0.5 * self.k_penalty * sq(y);
        let chi = own[slot::CHI];
        if damage >= 1.0 {
            return CohesiveResponse {
                traction: [tn_c, 0.0, 0.0],
                damage,
                recoverable: e_c,
                mode_mix: chi,
            };
        }
        // Envelope at delta_max; the secant k = T / max(delta_max, eps) with the
        // regularisation length eps = sigma_0 / k_p, and the offset c e0 along the
        // insertion direction while delta_max < eps (see the module doc).
        let eps = sigma0 / self.k_penalty;
        let big_t = sigma0 * (1.0 - dmax / dc);
        let k = big_t / dmax.max(eps);
        let c = (eps - dmax).max(0.0);
        let e0 = [
            own[slot::T0].max(0.0) / sigma0,
            own[slot::T0 + 1] / sigma0,
            own[slot::T0 + 2] / sigma0,
        ];
        let t = [
            k * (dp[0] + c * e0[0]),
            k * (dp[1] + c * e0[1]),
            k * (dp[2] + c * e0[2]),
        ];
        let back = k * (0.5 * sq(dm) + c * (e0[0] * dp[0] + e0[1] * dp[1] + e0[2] * dp[2]));
        CohesiveResponse {
            traction: [t[0] + tn_c, t[1], t[2]],
            damage,
            recoverable: back.max(0.0) + e_c,
            mode_mix: chi,
        }
    }

    fn max_stiffness(&self) -> f64 {
        self.k_penalty
    }

    fn strength_floor(&self) -> f64 {
        self.initiation.strength_floor()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::initiation::QUARTZ_N_MAX;

    fn inserted(law: &LinearSoftening, t: [f64; 3]) -> Vec<f64> {
        let mut st = vec![0.0; law.n_state()];
        law.init_state(0, &mut st);
        law.insert(&t, &mut st);
        st
    }

    /// Pure mode I, monotonic opening to delta_c in 1,000 equal increments: the
    /// trapezoidal work equals G_nC (the envelope is linear, so the trapezoid rule is
    /// exact on it; round-off only: 1e-9 relative), nothing is left recoverable, D = 1;
    /// an overshooting insertion traction (1.2 N_max) is brought back to N_max.
    #[test]
    fn mode_one_opening_dissipates_g_nc() {
        let law = LinearSoftening::default();
        let mut st = inserted(&law, [1.2 * QUARTZ_N_MAX, 0.0, 0.0]);
        assert!((st[slot::T0] - QUARTZ_N_MAX).abs() < 1e-6);
        let dc = st[slot::DELTA_C];
        assert!((dc - 2.0 * 100.0 / QUARTZ_N_MAX).abs() < 1e-18);
        let (mut t_old, mut d_old, mut work) = (QUARTZ_N_MAX, 0.0, 0.0);
        let mut r = CohesiveResponse::default();
        for i in 1..=1000 {
            let d = dc * i as f64 / 1000.0;
            r = law.update(&[d, 0.0, 0.0], &mut st);
            work += 0.5 * (t_old + r.traction[0]) * (d - d_old);
            t_old = r.traction[0];
            d_old = d;
        }
        assert!((work - 100.0).abs() < 1e-9 * 100.0, "work {work}");
        assert_eq!(r.damage, 1.0);
        assert_eq!(r.recoverable, 0.0);
    }

    /// Unloading after half the softening goes back along the secant to the origin and
    /// reloading retraces it (recoverable energy = the secant triangle, work unchanged by
    /// the round trip to 1e-9 relative), without further damage.
    #[test]
    fn unloading_is_secant_and_reversible() {
        let law = LinearSoftening::default();
        let mut st = inserted(&law, [QUARTZ_N_MAX, 0.0, 0.0]);
        let dc = st[slot::DELTA_C];
        let half = 0.5 * dc;
        let r = law.update(&[half, 0.0, 0.0], &mut st);
        assert!((r.traction[0] - 0.5 * QUARTZ_N_MAX).abs() < 1e-6);
        assert!((r.damage - 0.5).abs() < 1e-12);
        let e_half = r.recoverable;
        assert!((e_half - 0.5 * 0.5 * QUARTZ_N_MAX * half).abs() < 1e-9 * e_half);
        let r = law.update(&[0.25 * dc, 0.0, 0.0], &mut st);
        assert!((r.traction[0] - 0.25 * QUARTZ_N_MAX).abs() < 1e-6, "secant");
        assert!((r.damage - 0.5).abs() < 1e-12, "no damage on unloading");
        let r = law.update(&[half, 0.0, 0.0], &mut st);
        assert!((r.recoverable - e_half).abs() < 1e-9 * e_half);
    }

    /// Compression: the penalty k_p d_n, and no damage from it.
    #[test]
    fn compression_is_a_penalty() {
        let law = LinearSoftening::default();
        let mut st = inserted(&law, [0.0, 13e6, 0.0]);
        let r = law.update(&[-1e-9, 0.0, 0.0], &mut st);
        assert_eq!(r.traction[0], -QUARTZ_KP * 1e-9);
        assert_eq!(r.damage, 0.0);
        assert!((r.recoverable - 0.5 * QUARTZ_KP * 1e-18).abs() < 1e-30);
    }

    /// No tangent stiffness of the law exceeds k_p (what the stable step counts): finite
    /// differences of the traction around small and large openings in several
    /// directions, |t(d + h) - t(d)| <= k_p |h| (1 + 1e-6: round-off of the differences).
    #[test]
    fn tangent_stiffness_is_bounded_by_the_penalty() {
        let law = LinearSoftening::default();
        let dirs = [
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.6, 0.8, 0.0],
            [-0.3, 0.5, 0.8],
        ];
        for scale in [1e-12, 1e-9, 1e-7, 1e-6] {
            for dir in dirs {
                for pert in dirs {
                    let st0 = inserted(&law, [20e6, 5e6, -3e6]);
                    let d: [f64; 3] = std::array::from_fn(|k| scale * dir[k]);
                    let h: [f64; 3] = std::array::from_fn(|k| 1e-3 * scale * pert[k]);
                    let dh: [f64; 3] = std::array::from_fn(|k| d[k] + h[k]);
                    // Load to the larger of the two, so both evaluations see one history.
                    let mut st = st0.clone();
                    law.update(&dh, &mut st);
                    law.update(&d, &mut st);
                    let (mut s1, mut s2) = (st.clone(), st.clone());
                    let t1 = law.update(&d, &mut s1).traction;
                    let t2 = law.update(&dh, &mut s2).traction;
                    let dt = ((t2[0] - t1[0]).powi(2)
                        + (t2[1] - t1[1]).powi(2)
                        + (t2[2] - t1[2]).powi(2))
                    .sqrt();
                    let hn = (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt();
                    assert!(
                        dt <= QUARTZ_KP * hn * (1.0 + 1e-6),
                        "scale {scale}, {dir:?} + {pert:?}: {} > k_p",
                        dt / hn
                    );
                }
            }
        }
    }

    /// A facet inserted under compression starts at its full insertion traction (the
    /// normal compression included: continuity with the continuum it replaces), and the
    /// penalty adds k_p d_n on top; the work of a closing path equals the reported
    /// potential (trapezoid on a linear spring is exact; round-off 1e-9 relative).
    #[test]
    fn compression_at_insertion_is_kept() {
        let law = LinearSoftening::default();
        // 15 MPa of shear overshoots S_max = 12.6 MPa: the shear is scaled back to it.
        let mut st = inserted(&law, [-50e6, 15e6, 0.0]);
        let t = [-50e6, 12.6e6, 0.0];
        let r0 = law.update(&[0.0; 3], &mut st);
        assert_eq!(r0.traction, t);
        let (mut w, mut tn_old, mut d_old) = (0.0, t[0], 0.0);
        let mut r = r0;
        for i in 1..=100 {
            let dn = -1e-9 * i as f64 / 100.0;
            r = law.update(&[dn, 0.0, 0.0], &mut st);
            w += 0.5 * (tn_old + r.traction[0]) * (dn - d_old);
            tn_old = r.traction[0];
            d_old = dn;
        }
        assert!((r.traction[0] - (-50e6 - QUARTZ_KP * 1e-9)).abs() < 1e-6);
        // The shear part's recoverable energy is zero at zero shear and opening.
        assert!(
            (r.recoverable - w).abs() < 1e-9 * w,
            "{} vs {w}",
            r.recoverable
        );
    }

    /// Pure shear insertion takes G_sC (BK at shear share 1), and a mixed one the BK
    /// value at its traction split: t = (N, N) gives G_shear/G_T = 1/2, so with eta = 2
    /// G_C = 100 + 100 / 4 = 125 J/m^2 (closed form; round-off only).
    #[test]
    fn mode_mix_from_the_traction_split() {
        let law = LinearSoftening::default();
        let st = inserted(&law, [0.0, 20e6, 0.0]);
        assert!((st[slot::G_C] - 200.0).abs() < 1e-9);
        let st = inserted(&law, [8e6, 8e6, 0.0]);
        assert!((st[slot::G_C] - 125.0).abs() < 1e-9, "{}", st[slot::G_C]);
    }
}
