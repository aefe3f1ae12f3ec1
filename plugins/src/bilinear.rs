//! The bilinear traction-separation law with linear softening (PHYSICS.md section 4).
//!
//! * elastic: t = K delta, K = diag(k_n, k_s, k_t);
//! * initiation by a pluggable [`InitiationCriterion`] (default: maximum nominal stress),
//!   found exactly on the proportional path of the current increment, so the peak
//!   traction equals the strength even when an increment overshoots it;
//! * linear softening on the effective separation delta_m = sqrt(<d_n>^2 + d_s^2 + d_t^2):
//!   D = d_sep (d_max - d_0) / (d_max (d_sep - d_0)), d_sep = 2 G_C / sigma_eff0,
//!   irreversible, secant unloading;
//! * G_C from a pluggable [`MixedModeRule`] (default BK, eta = 2) with the mode mix of
//!   the energy split at initiation; chi = G_shear / G_T recorded per point;
//! * compression: the normal penalty stays undamaged, so closed cracks do not
//!   interpenetrate.

use crate::initiation::MaxNominalStress;
use crate::mixed_mode::Bk;
use fdem_core::error::{require_positive, ParamError};
use fdem_core::laws::{
    deserialize_law, BuiltinLaw, CohesiveLaw, CohesiveResponse, InitiationCriterion, MixedModeRule,
    ParamDoc,
};
use serde::{Deserialize, Serialize};

/// Reference normal stiffness k_n [Pa/m] (E / 1 mm).
pub const QUARTZ_KN: f64 = 9.44e13;
/// Reference shear stiffness k_s = k_t [Pa/m].
pub const QUARTZ_KS: f64 = 4.22e13;

/// Slots of the per-point history.
pub mod slot {
    /// 1 once initiated, else 0.
    pub const INITIATED: usize = 0;
    /// Effective separation at initiation d_0 \[m\].
    pub const DELTA_0: usize = 1;
    /// Effective separation at full failure d_sep \[m\].
    pub const DELTA_SEP: usize = 2;
    /// Largest effective separation so far d_max \[m\].
    pub const DELTA_MAX: usize = 3;
    /// Damage D.
    pub const DAMAGE: usize = 4;
    /// Mode mix chi (-1 before initiation).
    pub const CHI: usize = 5;
    /// Critical energy G_C from the mixed-mode rule [J/m^2].
    pub const G_C: usize = 6;
    /// Number of slots of the law itself (the criterion's follow).
    pub const COUNT: usize = 7;
}

pub(crate) fn default_initiation() -> Box<dyn InitiationCriterion> {
    Box::new(MaxNominalStress::default())
}

pub(crate) fn default_mixed_mode() -> Box<dyn MixedModeRule> {
    Box::new(Bk::default())
}

/// Validate the nested initiation criterion and mixed-mode rule of a cohesive law,
/// naming their fields `initiation.x` and `mixed_mode.x`.
pub(crate) fn validate_nested(
    initiation: &dyn InitiationCriterion,
    mixed_mode: &dyn MixedModeRule,
) -> Result<(), ParamError> {
    initiation
        .validate()
        .map_err(|e| ParamError::new(&format!("initiation.{}", e.field), e.value, &e.expected))?;
    mixed_mode
        .validate()
        .map_err(|e| ParamError::new(&format!("mixed_mode.{}", e.field), e.value, &e.expected))
}

/// Bilinear cohesive law.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bilinear {
    /// Normal penalty stiffness k_n [Pa/m].
    #[serde(default = "kn")]
    pub k_n: f64,
    /// Shear penalty stiffness k_s [Pa/m].
    #[serde(default = "ks")]
    pub k_s: f64,
    /// Shear penalty stiffness k_t [Pa/m].
    #[serde(default = "ks")]
    pub k_t: f64,
    /// Mode I fracture energy G_nC [J/m^2].
    #[serde(default = "gnc")]
    pub g_nc: f64,
    /// Mode II/III fracture energy G_sC = G_tC [J/m^2].
    #[serde(default = "gsc")]
    pub g_sc: f64,
    /// Initiation criterion (a nested law table).
    #[serde(default = "default_initiation", deserialize_with = "deserialize_law")]
    pub initiation: Box<dyn InitiationCriterion>,
    /// Mixed-mode rule (a nested law table).
    #[serde(default = "default_mixed_mode", deserialize_with = "deserialize_law")]
    pub mixed_mode: Box<dyn MixedModeRule>,
}

fn kn() -> f64 {
    QUARTZ_KN
}
fn ks() -> f64 {
    QUARTZ_KS
}
pub(crate) fn gnc() -> f64 {
    100.0
}
pub(crate) fn gsc() -> f64 {
    200.0
}

impl Default for Bilinear {
    fn default() -> Self {
        Bilinear {
            k_n: kn(),
            k_s: ks(),
            k_t: ks(),
            g_nc: gnc(),
            g_sc: gsc(),
            initiation: default_initiation(),
            mixed_mode: default_mixed_mode(),
        }
    }
}

impl BuiltinLaw for Bilinear {
    const NAME: &'static str = "bilinear";
    const SUMMARY: &'static str =
        "bilinear traction-separation, linear softening on the effective separation";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "k_n",
            unit: "Pa/m",
            doc: "normal penalty stiffness",
        },
        ParamDoc {
            name: "k_s",
            unit: "Pa/m",
            doc: "shear penalty stiffness, s direction",
        },
        ParamDoc {
            name: "k_t",
            unit: "Pa/m",
            doc: "shear penalty stiffness, t direction",
        },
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
            name: "initiation",
            unit: "table",
            doc: "initiation criterion, e.g. { type = \"max_nominal_stress\", n_max = 25.3e6, s_max = 12.6e6 }",
        },
        ParamDoc {
            name: "mixed_mode",
            unit: "table",
            doc: "mixed-mode rule, e.g. { type = \"bk\", eta = 2.0 }",
        },
    ];
}

impl Bilinear {
    #[inline]
    fn elastic_energy(&self, d: &[f64; 3], damage: f64) -> f64 {
        let normal = if d[0] >= 0.0 {
            (1.0 - damage) * self.k_n * d[0] * d[0]
        } else {
            self.k_n * d[0] * d[0]
        };
        0.5 * (normal + (1.0 - damage) * (self.k_s * d[1] * d[1] + self.k_t * d[2] * d[2]))
    }
}

#[typetag::serde(name = "bilinear")]
impl CohesiveLaw for Bilinear {
    fn validate(&self) -> Result<(), ParamError> {
        require_positive("k_n", self.k_n)?;
        require_positive("k_s", self.k_s)?;
        require_positive("k_t", self.k_t)?;
        require_positive("g_nc", self.g_nc)?;
        require_positive("g_sc", self.g_sc)?;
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

    fn max_stiffness(&self) -> [f64; 3] {
        [self.k_n, self.k_s, self.k_t]
    }

    fn update(&self, d: &[f64; 3], state: &mut [f64]) -> CohesiveResponse {
        self.update_point(d, state)
    }

    /// Until initiation the law is t = K delta in tension and compression alike, with
    /// the criterion's index of it deciding onset: the solver may evaluate that itself.
    fn intact_stiffness(&self) -> Option<[f64; 3]> {
        Some([self.k_n, self.k_s, self.k_t])
    }

    fn is_intact(&self, state: &[f64]) -> bool {
        state[slot::INITIATED] == 0.0
    }

    fn intact_index_lanes(
        &self,
        trial: [&[f64]; 3],
        state: &[f64],
        stride: usize,
        first: usize,
        out: &mut [f64],
    ) {
        self.initiation
            .index_lanes(trial, state, stride, first + slot::COUNT, out);
    }

    /// The whole slice in sub-batches of `SUB_BATCH` points: trial tractions K delta,
    /// one [`InitiationCriterion::index_batch`] call for all of them, then a tight loop
    /// that answers the points that stay intact (index below 1) in place and hands the
    /// others to the point update. No dynamic call per point.
    fn update_batch(&self, delta: &[[f64; 3]], state: &mut [f64], out: &mut [CohesiveResponse]) {
        let n = self.n_state();
        let mut trial = [[0.0; 3]; SUB_BATCH];
        let mut index = [0.0; SUB_BATCH];
        for ((dc, sc), oc) in delta
            .chunks(SUB_BATCH)
            .zip(state.chunks_mut(SUB_BATCH * n))
            .zip(out.chunks_mut(SUB_BATCH))
        {
            let m = dc.len();
            // Initiated points get a trial traction too (branch-free loop): their index
            // is not used.
            for (d, t) in dc.iter().zip(trial.iter_mut()) {
                *t = self.trial(d);
            }
            self.initiation
                .index_batch(&trial[..m], sc, n, slot::COUNT, &mut index[..m]);
            for (((d, st), o), (t, &f)) in dc
                .iter()
                .zip(sc.chunks_exact_mut(n))
                .zip(oc.iter_mut())
                .zip(trial.iter().zip(&index))
            {
                // A NaN index is not below 1: it goes to the point update.
                *o = if st[slot::INITIATED] == 0.0 && f < 1.0 {
                    elastic_response(d, t)
                } else {
                    self.update_indexed(d, st, t, f)
                };
            }
        }
    }
}

/// Response of an intact point that stays intact: the trial traction `t` = K `d`, and the
/// elastic energy 1/2 t . d, which is [`Bilinear::elastic_energy`] at zero damage
/// operation for operation (k_n d_n d_n = t_n d_n, and the factors 1 - 0 are exact).
#[inline(always)]
fn elastic_response(d: &[f64; 3], t: &[f64; 3]) -> CohesiveResponse {
    CohesiveResponse {
        traction: *t,
        damage: 0.0,
        recoverable: 0.5 * (t[0] * d[0] + (t[1] * d[1] + t[2] * d[2])),
        mode_mix: -1.0,
    }
}

/// Points per criterion batch in [`Bilinear`]'s `update_batch` (stack scratch of 2 KB).
const SUB_BATCH: usize = 64;

impl Bilinear {
    /// Elastic trial traction K delta \[Pa\].
    #[inline(always)]
    fn trial(&self, d: &[f64; 3]) -> [f64; 3] {
        [self.k_n * d[0], self.k_s * d[1], self.k_t * d[2]]
    }

    /// One point (see [`CohesiveLaw::update`]); `state` holds this point's history.
    #[inline(always)]
    fn update_point(&self, d: &[f64; 3], state: &mut [f64]) -> CohesiveResponse {
        let t = self.trial(d);
        let index = if state[slot::INITIATED] == 0.0 {
            self.initiation.index(&t, &state[slot::COUNT..])
        } else {
            0.0
        };
        self.update_indexed(d, state, &t, index)
    }

    /// One point given its trial traction `t` and the criterion's failure index of `t`
    /// (used only while the point is intact).
    ///
    /// While a point is intact only the failure index is evaluated: the criterion's full
    /// `check` (onset fraction, mode mix) is called once, on the step the index reaches
    /// one. By the trait's contract `check(t).index == index(t)`, so this is the same
    /// response as calling `check` every step.
    #[inline(always)]
    fn update_indexed(
        &self,
        d: &[f64; 3],
        state: &mut [f64],
        t: &[f64; 3],
        index: f64,
    ) -> CohesiveResponse {
        let (own, crit) = state.split_at_mut(slot::COUNT);
        if own[slot::INITIATED] == 0.0 {
            // A NaN index is not below 1: it goes to the full check, as before.
            if index < 1.0 || !self.initiate(t, d, own, crit) {
                return CohesiveResponse {
                    traction: *t,
                    damage: 0.0,
                    recoverable: self.elastic_energy(d, 0.0),
                    mode_mix: -1.0,
                };
            }
        }
        self.soften(d, own)
    }

    /// The full initiation check of an intact point whose index reached 1; on onset the
    /// point's history is initialised and `true` returned.
    #[cold]
    #[inline(never)]
    fn initiate(&self, t: &[f64; 3], d: &[f64; 3], own: &mut [f64], crit: &mut [f64]) -> bool {
        let onset = self.initiation.check(t, d, crit);
        if onset.index < 1.0 {
            return false;
        }
        // Initiate exactly where the criterion reached 1 on this increment's ray.
        let s = onset.fraction;
        let d0 = (sq(d[0].max(0.0)) + sq(d[1]) + sq(d[2])).sqrt() * s;
        let sigma0 = (sq(t[0].max(0.0)) + sq(t[1]) + sq(t[2])).sqrt() * s;
        let g_c = self
            .mixed_mode
            .critical_energy(self.g_nc, self.g_sc, onset.shear_ratio);
        own[slot::INITIATED] = 1.0;
        own[slot::DELTA_0] = d0;
        own[slot::DELTA_SEP] = 2.0 * g_c / sigma0;
        own[slot::DELTA_MAX] = d0;
        own[slot::CHI] = onset.shear_ratio;
        own[slot::G_C] = g_c;
        true
    }

    /// Softening of an initiated point.
    #[inline]
    fn soften(&self, d: &[f64; 3], own: &mut [f64]) -> CohesiveResponse {
        let dm = (sq(d[0].max(0.0)) + sq(d[1]) + sq(d[2])).sqrt();
        let d0 = own[slot::DELTA_0];
        let dsep = own[slot::DELTA_SEP];
        let dmax = own[slot::DELTA_MAX].max(dm);
        own[slot::DELTA_MAX] = dmax;
        let damage_now = if dsep <= d0 {
            // G_C too small to soften at all: brittle snap.
            1.0
        } else if dmax > 0.0 {
            (dsep * (dmax - d0) / (dmax * (dsep - d0))).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let damage = own[slot::DAMAGE].max(damage_now);
        own[slot::DAMAGE] = damage;
        let keep = 1.0 - damage;
        let tn = if d[0] >= 0.0 {
            keep * self.k_n * d[0]
        } else {
            self.k_n * d[0]
        };
        CohesiveResponse {
            traction: [tn, keep * self.k_s * d[1], keep * self.k_t * d[2]],
            damage,
            recoverable: self.elastic_energy(d, damage),
            mode_mix: own[slot::CHI],
        }
    }
}

#[inline]
fn sq(x: f64) -> f64 {
    x * x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::initiation::{QuadraticNominalStress, QUARTZ_N_MAX};
    use fdem_core::laws::Onset;

    /// A criterion with per-point history and no `index_batch` of its own, so the trait's
    /// default (stride/offset layout) is exercised: max nominal stress with the strength
    /// scaled per point by `state[0]`.
    #[derive(Debug, Serialize, Deserialize)]
    struct ScaledStrength;

    #[typetag::serde(name = "test_scaled_strength")]
    impl InitiationCriterion for ScaledStrength {
        fn validate(&self) -> Result<(), ParamError> {
            Ok(())
        }
        fn n_state(&self) -> usize {
            1
        }
        fn init_state(&self, point: usize, state: &mut [f64]) {
            state[0] = 1.0 + 0.1 * (point % 7) as f64;
        }
        fn index(&self, t: &[f64; 3], state: &[f64]) -> f64 {
            let n = QUARTZ_N_MAX * state[0];
            (t[0].max(0.0) / n)
                .max(t[1].abs() / (0.5 * n))
                .max(t[2].abs() / (0.5 * n))
        }
        fn check(&self, t: &[f64; 3], delta: &[f64; 3], state: &[f64]) -> Onset {
            let index = self.index(t, state);
            Onset {
                index,
                fraction: if index >= 1.0 { 1.0 / index } else { 1.0 },
                shear_ratio: fdem_core::laws::shear_ratio(t, delta),
            }
        }
    }

    /// Separation of point `p` at increment `i`: directions spread over tension, shear,
    /// mixed and compression, amplitudes from well below the onset to several times the
    /// separation at failure.
    fn separation(p: usize, i: usize) -> [f64; 3] {
        let a = p as f64 * 0.7;
        // Every fourth point stays below the strength (onset near 2.7e-7 m).
        let amplitude = if p % 4 == 0 {
            0.002
        } else {
            0.5 + (p % 5) as f64 * 0.3
        };
        let s = 4e-5 * i as f64 / 300.0 * amplitude;
        [s * a.cos(), s * a.sin() * 0.8, s * (1.3 * a).sin() * 0.6]
    }

    /// `update_batch` over a slice (150 points: two full sub-batches and a partial one)
    /// must give bit for bit what `update` gives point by point: responses and histories,
    /// through onset, softening and full failure. Tolerance zero: both paths run the same
    /// arithmetic, only the order of the calls differs.
    fn batch_equals_points(law: &Bilinear) {
        let (np, ns) = (150, law.n_state());
        let mut s_point = vec![0.0; np * ns];
        for (p, st) in s_point.chunks_exact_mut(ns).enumerate() {
            law.init_state(p, st);
        }
        let mut s_batch = s_point.clone();
        let mut out = vec![CohesiveResponse::default(); np];
        let (mut initiated, mut failed, mut compressed) = (0, 0, 0);
        for i in 0..=300 {
            let d: Vec<[f64; 3]> = (0..np).map(|p| separation(p, i)).collect();
            law.update_batch(&d, &mut s_batch, &mut out);
            for (p, (dp, st)) in d.iter().zip(s_point.chunks_exact_mut(ns)).enumerate() {
                let r = law.update(dp, st);
                assert_eq!(r, out[p], "point {p}, increment {i}");
            }
            assert_eq!(
                s_point.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                s_batch.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                "histories differ at increment {i}"
            );
            if i == 300 {
                initiated = s_batch
                    .chunks_exact(ns)
                    .filter(|s| s[slot::INITIATED] == 1.0)
                    .count();
                failed = out.iter().filter(|r| r.damage >= 1.0).count();
                compressed = d.iter().filter(|d| d[0] < 0.0).count();
            }
        }
        // The comparison must have covered every branch of the law.
        assert!(initiated > 0 && initiated < np, "{initiated} initiated");
        assert!(failed > 0, "no point failed");
        assert!(compressed > 0, "no point in compression");
    }

    #[test]
    fn batch_equals_point_updates_builtin_criteria() {
        batch_equals_points(&Bilinear::default());
        batch_equals_points(&Bilinear {
            initiation: Box::new(QuadraticNominalStress::default()),
            ..Bilinear::default()
        });
    }

    #[test]
    fn batch_equals_point_updates_criterion_with_history() {
        batch_equals_points(&Bilinear {
            initiation: Box::new(ScaledStrength),
            ..Bilinear::default()
        });
    }

    /// The intact-branch contract the solver relies on (`CohesiveLaw::intact_stiffness`):
    /// for intact points, `intact_index_lanes` (lanes laid out as the solver lays out
    /// one pair of a CIE batch: stride 3 n_state, first k n_state) is the criterion's
    /// index of K delta, and wherever it is below 1 `update` answers exactly t = K delta,
    /// D = 0, 1/2 t . delta, chi = -1 and leaves the history as it was. Tolerance zero:
    /// the solver books these values instead of calling the law. The separations of
    /// [`separation`] put a quarter of the points below the strength and the rest beyond
    /// it, in tension, shear and compression.
    fn intact_branch_holds(law: &Bilinear) {
        let ns = law.n_state();
        let k = law
            .intact_stiffness()
            .expect("bilinear has an intact branch");
        let (cies, pair) = (40, 2);
        let mut state = vec![0.0; 3 * cies * ns];
        for (p, st) in state.chunks_exact_mut(ns).enumerate() {
            law.init_state(p, st);
        }
        let (mut below, mut beyond) = (0, 0);
        for inc in [3, 30, 150, 300] {
            // Point `pair` of every CIE: global point 3 i + pair.
            let d: Vec<[f64; 3]> = (0..cies).map(|i| separation(3 * i + pair, inc)).collect();
            let t: Vec<[f64; 3]> = d.iter().map(|d| [0, 1, 2].map(|c| k[c] * d[c])).collect();
            let lanes: [Vec<f64>; 3] = [0, 1, 2].map(|c| t.iter().map(|t| t[c]).collect());
            let mut index = vec![0.0; cies];
            law.intact_index_lanes(
                [&lanes[0], &lanes[1], &lanes[2]],
                &state,
                3 * ns,
                pair * ns,
                &mut index,
            );
            for i in 0..cies {
                let q = 3 * i + pair;
                let st = &mut state[q * ns..(q + 1) * ns];
                assert!(law.is_intact(st));
                let want = law.initiation.index(&t[i], &st[slot::COUNT..]);
                assert_eq!(index[i].to_bits(), want.to_bits(), "point {q}");
                if index[i] >= 1.0 {
                    beyond += 1;
                    continue;
                }
                below += 1;
                let before = st.to_vec();
                let r = law.update(&d[i], st);
                let e = 0.5 * (t[i][0] * d[i][0] + (t[i][1] * d[i][1] + t[i][2] * d[i][2]));
                let expected = CohesiveResponse {
                    traction: t[i],
                    damage: 0.0,
                    recoverable: e,
                    mode_mix: -1.0,
                };
                assert_eq!(r, expected, "point {q}, increment {inc}");
                assert_eq!(before, st.to_vec(), "history changed at point {q}");
            }
        }
        assert!(below > 0 && beyond > 0, "{below} below, {beyond} beyond");
    }

    #[test]
    fn intact_branch_contract_builtin_criteria() {
        intact_branch_holds(&Bilinear::default());
        intact_branch_holds(&Bilinear {
            initiation: Box::new(QuadraticNominalStress::default()),
            ..Bilinear::default()
        });
    }

    /// The same with per-point strengths, through the trait's default `index_lanes`.
    #[test]
    fn intact_branch_contract_criterion_with_history() {
        intact_branch_holds(&Bilinear {
            initiation: Box::new(ScaledStrength),
            ..Bilinear::default()
        });
    }
}
