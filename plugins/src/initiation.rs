//! Damage-initiation criteria on the nominal tractions (n, s, t) of an interface.
//!
//! Both criteria are homogeneous along a proportional path (degree 1 for the maximum,
//! degree 2 for the quadratic form), so the onset fraction is exact in closed form: a
//! cohesive law can start softening exactly at the strength even when a time step
//! overshoots it.

use fdem_core::error::{require_positive, ParamError};
use fdem_core::laws::{shear_ratio, BuiltinLaw, InitiationCriterion, Onset, ParamDoc};
use serde::{Deserialize, Serialize};

/// Reference quartz tensile strength N_max \[Pa\].
pub const QUARTZ_N_MAX: f64 = 25.3e6;
/// Reference quartz shear strength S_max = T_max \[Pa\].
pub const QUARTZ_S_MAX: f64 = 12.6e6;

const PARAMS: &[ParamDoc] = &[
    ParamDoc {
        name: "n_max",
        unit: "Pa",
        doc: "normal (tensile) strength N_max",
    },
    ParamDoc {
        name: "s_max",
        unit: "Pa",
        doc: "shear strength S_max in the first in-plane direction",
    },
    ParamDoc {
        name: "t_max",
        unit: "Pa",
        doc: "shear strength T_max in the second in-plane direction",
    },
];

/// Strengths shared by the nominal-stress criteria.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Strengths {
    /// Tensile strength \[Pa\].
    pub n_max: f64,
    /// Shear strength, s direction \[Pa\].
    pub s_max: f64,
    /// Shear strength, t direction \[Pa\].
    pub t_max: f64,
}

impl Default for Strengths {
    fn default() -> Self {
        Strengths {
            n_max: QUARTZ_N_MAX,
            s_max: QUARTZ_S_MAX,
            t_max: QUARTZ_S_MAX,
        }
    }
}

impl Strengths {
    fn validate(&self) -> Result<(), ParamError> {
        require_positive("n_max", self.n_max)?;
        require_positive("s_max", self.s_max)?;
        require_positive("t_max", self.t_max)
    }
    /// The smallest strength \[Pa\]: both criteria stay below 1 while |t| is below it
    /// (each ratio is at most |t| / min strength).
    fn floor(&self) -> f64 {
        self.n_max.min(self.s_max).min(self.t_max)
    }
    /// 1 / N_max, 1 / S_max, 1 / T_max [1/Pa].
    #[inline]
    fn inverses(&self) -> [f64; 3] {
        [1.0 / self.n_max, 1.0 / self.s_max, 1.0 / self.t_max]
    }
    /// The three stress ratios, as products with the inverse strengths (`inv` from
    /// [`Strengths::inverses`]): a batch computes the inverses once and multiplies, and
    /// the point formula gives the same bits.
    #[inline(always)]
    fn ratios_with(t: &[f64; 3], inv: &[f64; 3]) -> [f64; 3] {
        [
            t[0].max(0.0) * inv[0],
            t[1].abs() * inv[1],
            t[2].abs() * inv[2],
        ]
    }
    #[inline]
    fn ratios(&self, t: &[f64; 3]) -> [f64; 3] {
        Self::ratios_with(t, &self.inverses())
    }
    /// `combine(ratios)` of every traction into `out`, the inverses computed once: the
    /// batch form of a criterion whose index is a function of the three ratios.
    #[inline]
    fn index_batch(&self, t: &[[f64; 3]], out: &mut [f64], combine: impl Fn([f64; 3]) -> f64) {
        let inv = self.inverses();
        for (ti, o) in t.iter().zip(out.iter_mut()) {
            *o = combine(Self::ratios_with(ti, &inv));
        }
    }
    /// The same over tractions given as lanes (`t[c][i]`, component c of point i).
    #[inline]
    fn index_lanes(&self, t: [&[f64]; 3], out: &mut [f64], quadratic: bool) {
        let inv = self.inverses();
        if fdem_core::isa::baseline_only() {
            ratio_lanes(&inv, t, out, quadratic)
        } else {
            ratio_lanes_simd(&inv, t, out, quadratic)
        }
    }
}

/// [`ratio_lanes`] compiled for the baseline instruction set, with AVX and with AVX-512,
/// picked at run time (`multiversion`); all give the same bits (no FMA contraction; see
/// `fdem_core::isa`).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn ratio_lanes_simd(inv: &[f64; 3], t: [&[f64]; 3], out: &mut [f64], quadratic: bool) {
    ratio_lanes(inv, t, out, quadratic)
}

/// [`max_ratio`] (or, `quadratic`, [`sum_of_squares`]) of the ratios over lanes of
/// tractions, the inverse strengths `inv` given.
#[inline(always)]
fn ratio_lanes(inv: &[f64; 3], t: [&[f64]; 3], out: &mut [f64], quadratic: bool) {
    let n = out.len();
    let (t0, t1, t2) = (&t[0][..n], &t[1][..n], &t[2][..n]);
    let ratios = |i: usize| Strengths::ratios_with(&[t0[i], t1[i], t2[i]], inv);
    if quadratic {
        for (i, o) in out.iter_mut().enumerate() {
            *o = sum_of_squares(ratios(i));
        }
    } else {
        for (i, o) in out.iter_mut().enumerate() {
            *o = max_ratio(ratios(i));
        }
    }
}

/// max of the three ratios (the maximum nominal stress index).
#[inline(always)]
fn max_ratio(r: [f64; 3]) -> f64 {
    r[0].max(r[1]).max(r[2])
}

/// Sum of the squared ratios (the quadratic nominal stress index).
#[inline(always)]
fn sum_of_squares(r: [f64; 3]) -> f64 {
    r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
}

/// Maximum nominal stress: f = max(<t_n>/N_max, |t_s|/S_max, |t_t|/T_max).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct MaxNominalStress(pub Strengths);

impl BuiltinLaw for MaxNominalStress {
    const NAME: &'static str = "max_nominal_stress";
    const SUMMARY: &'static str =
        "initiates when max(<t_n>/N_max, |t_s|/S_max, |t_t|/T_max) reaches 1";
    const PARAMS: &'static [ParamDoc] = PARAMS;
}

#[typetag::serde(name = "max_nominal_stress")]
impl InitiationCriterion for MaxNominalStress {
    fn validate(&self) -> Result<(), ParamError> {
        self.0.validate()
    }
    fn strength_floor(&self) -> f64 {
        self.0.floor()
    }
    #[inline]
    fn index(&self, t: &[f64; 3], _state: &[f64]) -> f64 {
        max_ratio(self.0.ratios(t))
    }
    /// The point formula in one loop (the criterion has no per-point history).
    fn index_batch(&self, t: &[[f64; 3]], _: &[f64], _: usize, _: usize, out: &mut [f64]) {
        self.0.index_batch(t, out, max_ratio)
    }
    /// The point formula over contiguous lanes.
    fn index_lanes(&self, t: [&[f64]; 3], _: &[f64], _: usize, _: usize, out: &mut [f64]) {
        self.0.index_lanes(t, out, false)
    }
    #[inline]
    fn check(&self, t: &[f64; 3], delta: &[f64; 3], state: &[f64]) -> Onset {
        let index = self.index(t, state);
        Onset {
            index,
            fraction: if index >= 1.0 { 1.0 / index } else { 1.0 },
            shear_ratio: shear_ratio(t, delta),
        }
    }
}

/// Quadratic nominal stress: f = (<t_n>/N_max)^2 + (t_s/S_max)^2 + (t_t/T_max)^2.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct QuadraticNominalStress(pub Strengths);

impl BuiltinLaw for QuadraticNominalStress {
    const NAME: &'static str = "quadratic_nominal_stress";
    const SUMMARY: &'static str =
        "initiates when (<t_n>/N_max)^2 + (t_s/S_max)^2 + (t_t/T_max)^2 reaches 1";
    const PARAMS: &'static [ParamDoc] = PARAMS;
}

#[typetag::serde(name = "quadratic_nominal_stress")]
impl InitiationCriterion for QuadraticNominalStress {
    fn validate(&self) -> Result<(), ParamError> {
        self.0.validate()
    }
    fn strength_floor(&self) -> f64 {
        self.0.floor()
    }
    #[inline]
    fn index(&self, t: &[f64; 3], _state: &[f64]) -> f64 {
        sum_of_squares(self.0.ratios(t))
    }
    /// The point formula in one loop (the criterion has no per-point history).
    fn index_batch(&self, t: &[[f64; 3]], _: &[f64], _: usize, _: usize, out: &mut [f64]) {
        self.0.index_batch(t, out, sum_of_squares)
    }
    /// The point formula over contiguous lanes.
    fn index_lanes(&self, t: [&[f64]; 3], _: &[f64], _: usize, _: usize, out: &mut [f64]) {
        self.0.index_lanes(t, out, true)
    }
    #[inline]
    fn check(&self, t: &[f64; 3], delta: &[f64; 3], state: &[f64]) -> Onset {
        let index = self.index(t, state);
        Onset {
            index,
            fraction: if index >= 1.0 {
                1.0 / index.sqrt()
            } else {
                1.0
            },
            shear_ratio: shear_ratio(t, delta),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form onset fractions agree with the trait's generic bisection (60
    /// halvings: 1e-18 resolution, so 1e-12 relative is a safe bound).
    #[test]
    fn closed_form_fraction_matches_bisection() {
        struct Generic<'a>(&'a dyn InitiationCriterion);
        let t = [30e6, 9e6, -4e6];
        let d = [1e-7, 2e-7, -1e-7];
        for c in [
            &MaxNominalStress::default() as &dyn InitiationCriterion,
            &QuadraticNominalStress::default(),
        ] {
            let exact = c.check(&t, &d, &[]).fraction;
            // Bisection of the trait default, re-run by hand.
            let g = Generic(c);
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..60 {
                let m = 0.5 * (lo + hi);
                if g.0.index(&[t[0] * m, t[1] * m, t[2] * m], &[]) >= 1.0 {
                    hi = m
                } else {
                    lo = m
                }
            }
            assert!((exact - hi).abs() < 1e-12, "{exact} vs {hi}");
            let ts = [t[0] * exact, t[1] * exact, t[2] * exact];
            assert!((c.index(&ts, &[]) - 1.0).abs() < 1e-12);
        }
    }

    /// The strength floor is a bound: over tractions of every direction and magnitudes
    /// up to the floor, both indices stay below 1; along the weakest axis the floor is
    /// reached exactly (index 1 at |t| = floor, round-off 1e-12).
    #[test]
    fn strength_floor_bounds_the_index() {
        let s = Strengths {
            n_max: 25e6,
            s_max: 12e6,
            t_max: 14e6,
        };
        for c in [
            &MaxNominalStress(s) as &dyn InitiationCriterion,
            &QuadraticNominalStress(s),
        ] {
            let floor = c.strength_floor();
            assert_eq!(floor, 12e6);
            for i in 0..200 {
                let a = i as f64 * 0.37;
                let b = i as f64 * 0.11;
                let dir = [a.cos() * b.cos(), a.sin() * b.cos(), b.sin()];
                let t = dir.map(|d| d * floor * (1.0 - 1e-9) * ((i % 7) as f64 + 1.0) / 7.0);
                assert!(c.index(&t, &[]) < 1.0, "{t:?}");
            }
            assert!((c.index(&[0.0, floor, 0.0], &[]) - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn compression_never_initiates() {
        let c = MaxNominalStress::default();
        assert_eq!(c.index(&[-1e12, 0.0, 0.0], &[]), 0.0);
        let q = QuadraticNominalStress::default();
        assert_eq!(q.index(&[-1e12, 0.0, 0.0], &[]), 0.0);
    }

    /// Where the criteria differ: t_n/N = t_s/S = 0.8 is intact for the maximum (0.8)
    /// and initiated for the quadratic form (1.28).
    #[test]
    fn criteria_differ_in_mixed_mode() {
        let t = [0.8 * QUARTZ_N_MAX, 0.8 * QUARTZ_S_MAX, 0.0];
        assert!((MaxNominalStress::default().index(&t, &[]) - 0.8).abs() < 1e-12);
        assert!((QuadraticNominalStress::default().index(&t, &[]) - 1.28).abs() < 1e-12);
    }
}
