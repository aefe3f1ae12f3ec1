//! The built-in `bilinear` cohesive law (fdem-plugins, `bilinear.rs`) re-implemented as a
//! plugin, with the same parameters, the same history slots and the same floating-point
//! operations in the same order, so that the plugin path can be shown to be exact.
//!
//! * elastic t = K delta, K = diag(k_n, k_s, k_t);
//! * initiation by maximum or quadratic nominal stress, exact on the increment's ray;
//! * linear softening on delta_m = sqrt(<d_n>^2 + d_s^2 + d_t^2):
//!   D = d_sep (d_max - d_0) / (d_max (d_sep - d_0)), d_sep = 2 G_C / sigma_eff0;
//! * G_C from BK or the power law with the energy split at initiation;
//! * compression: the normal penalty stays undamaged.
//!
//! History slots: 0 initiated, 1 d_0 [m], 2 d_sep [m], 3 d_max [m], 4 D, 5 chi, 6 G_C [J/m^2].

use fdem_plugin_sdk::{
    require_positive, shear_ratio, CohesiveLaw, CohesiveResponse, Law, ParamDoc, ParamError,
};
use serde::{Deserialize, Serialize};

const INITIATED: usize = 0;
const DELTA_0: usize = 1;
const DELTA_SEP: usize = 2;
const DELTA_MAX: usize = 3;
const DAMAGE: usize = 4;
const CHI: usize = 5;
const G_C: usize = 6;
const COUNT: usize = 7;

/// Nominal strengths [Pa].
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Strengths {
    /// Tensile strength N_max [Pa].
    pub n_max: f64,
    /// Shear strength S_max [Pa].
    pub s_max: f64,
    /// Shear strength T_max [Pa].
    pub t_max: f64,
}

impl Default for Strengths {
    fn default() -> Self {
        Strengths {
            n_max: 25.3e6,
            s_max: 12.6e6,
            t_max: 12.6e6,
        }
    }
}

/// Initiation criterion, `{ type = "max_nominal_stress" | "quadratic_nominal_stress", ... }`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Initiation {
    /// f = max(<t_n>/N_max, |t_s|/S_max, |t_t|/T_max).
    MaxNominalStress(Strengths),
    /// f = (<t_n>/N_max)^2 + (t_s/S_max)^2 + (t_t/T_max)^2.
    QuadraticNominalStress(Strengths),
}

/// Mixed-mode rule, `{ type = "bk", eta = 2.0 }` or `{ type = "power_law", alpha = 1.0 }`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum MixedMode {
    /// G_C = G_nC + (G_sC - G_nC) b^eta.
    Bk {
        /// BK exponent [-].
        #[serde(default = "two")]
        eta: f64,
    },
    /// G_C = [((1-b)/G_nC)^alpha + (b/G_sC)^alpha]^(-1/alpha).
    PowerLaw {
        /// Interaction exponent [-].
        #[serde(default = "one")]
        alpha: f64,
    },
}

fn two() -> f64 {
    2.0
}
fn one() -> f64 {
    1.0
}

/// Bilinear cohesive law (plugin copy of the built-in).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Bilinear {
    /// Normal penalty stiffness [Pa/m].
    pub k_n: f64,
    /// Shear penalty stiffness, s [Pa/m].
    pub k_s: f64,
    /// Shear penalty stiffness, t [Pa/m].
    pub k_t: f64,
    /// Mode I fracture energy [J/m^2].
    pub g_nc: f64,
    /// Mode II/III fracture energy [J/m^2].
    pub g_sc: f64,
    /// Initiation criterion.
    pub initiation: Initiation,
    /// Mixed-mode rule.
    pub mixed_mode: MixedMode,
}

impl Default for Bilinear {
    fn default() -> Self {
        Bilinear {
            k_n: 9.44e13,
            k_s: 4.22e13,
            k_t: 4.22e13,
            g_nc: 100.0,
            g_sc: 200.0,
            initiation: Initiation::MaxNominalStress(Strengths::default()),
            mixed_mode: MixedMode::Bk { eta: 2.0 },
        }
    }
}

impl Law for Bilinear {
    const NAME: &'static str = "bilinear";
    const SUMMARY: &'static str =
        "plugin copy of the built-in bilinear law (linear softening on the effective separation)";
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
            doc: "{ type = \"max_nominal_stress\" | \"quadratic_nominal_stress\", n_max, s_max, t_max }",
        },
        ParamDoc {
            name: "mixed_mode",
            unit: "table",
            doc: "{ type = \"bk\", eta } or { type = \"power_law\", alpha }",
        },
    ];

    fn validate(&self) -> Result<(), ParamError> {
        require_positive("k_n", self.k_n)?;
        require_positive("k_s", self.k_s)?;
        require_positive("k_t", self.k_t)?;
        require_positive("g_nc", self.g_nc)?;
        require_positive("g_sc", self.g_sc)?;
        let s = match &self.initiation {
            Initiation::MaxNominalStress(s) | Initiation::QuadraticNominalStress(s) => s,
        };
        require_positive("initiation.n_max", s.n_max)?;
        require_positive("initiation.s_max", s.s_max)?;
        require_positive("initiation.t_max", s.t_max)?;
        match self.mixed_mode {
            MixedMode::Bk { eta } => require_positive("mixed_mode.eta", eta),
            MixedMode::PowerLaw { alpha } => require_positive("mixed_mode.alpha", alpha),
        }
    }
}

/// The stress ratios <t_n>/N_max, |t_s|/S_max, |t_t|/T_max as products with the inverse
/// strengths: the built-ins' expressions, so the results are the same bits.
#[inline]
fn ratios(s: &Strengths, t: &[f64; 3]) -> [f64; 3] {
    let inv = [1.0 / s.n_max, 1.0 / s.s_max, 1.0 / s.t_max];
    [
        t[0].max(0.0) * inv[0],
        t[1].abs() * inv[1],
        t[2].abs() * inv[2],
    ]
}

/// (index, onset fraction) of the criterion; the same expressions as the built-ins.
#[inline]
fn onset(c: &Initiation, t: &[f64; 3]) -> (f64, f64) {
    match c {
        Initiation::MaxNominalStress(s) => {
            let r = ratios(s, t);
            let index = r[0].max(r[1]).max(r[2]);
            (index, if index >= 1.0 { 1.0 / index } else { 1.0 })
        }
        Initiation::QuadraticNominalStress(s) => {
            let r = ratios(s, t);
            let index = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
            (
                index,
                if index >= 1.0 {
                    1.0 / index.sqrt()
                } else {
                    1.0
                },
            )
        }
    }
}

#[inline]
fn critical_energy(m: &MixedMode, g_nc: f64, g_sc: f64, shear_ratio: f64) -> f64 {
    match *m {
        MixedMode::Bk { eta } => g_nc + (g_sc - g_nc) * shear_ratio.clamp(0.0, 1.0).powf(eta),
        MixedMode::PowerLaw { alpha } => {
            let b = shear_ratio.clamp(0.0, 1.0);
            (((1.0 - b) / g_nc).powf(alpha) + (b / g_sc).powf(alpha)).powf(-1.0 / alpha)
        }
    }
}

#[inline]
fn sq(x: f64) -> f64 {
    x * x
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

impl CohesiveLaw for Bilinear {
    fn n_state(&self) -> usize {
        COUNT
    }

    fn init_state(&self, _point: usize, state: &mut [f64]) {
        state[..COUNT].fill(0.0);
        state[CHI] = -1.0;
    }

    fn max_stiffness(&self) -> [f64; 3] {
        [self.k_n, self.k_s, self.k_t]
    }

    /// Before initiation `update` returns t = K delta, damage 0, the elastic energy and
    /// mode mix -1, and writes no history, while the criterion's index of t is below 1:
    /// the intact branch, so fdem evaluates intact points without calling the plugin.
    fn intact_stiffness(&self) -> Option<[f64; 3]> {
        Some([self.k_n, self.k_s, self.k_t])
    }

    fn is_intact(&self, state: &[f64]) -> bool {
        state[INITIATED] == 0.0
    }

    /// The index `update` compares with 1 (the criterion has no per-point history).
    fn intact_index(
        &self,
        trial: [&[f64]; 3],
        _state: &[f64],
        _stride: usize,
        _first: usize,
        out: &mut [f64],
    ) {
        for (i, o) in out.iter_mut().enumerate() {
            *o = onset(&self.initiation, &[trial[0][i], trial[1][i], trial[2][i]]).0;
        }
    }

    #[inline]
    fn update(&self, d: &[f64; 3], own: &mut [f64]) -> Result<CohesiveResponse, String> {
        if own[INITIATED] == 0.0 {
            let t = [self.k_n * d[0], self.k_s * d[1], self.k_t * d[2]];
            let (index, s) = onset(&self.initiation, &t);
            if index < 1.0 {
                return Ok(CohesiveResponse {
                    traction: t,
                    damage: 0.0,
                    recoverable: self.elastic_energy(d, 0.0),
                    mode_mix: -1.0,
                });
            }
            let chi = shear_ratio(&t, d);
            let d0 = (sq(d[0].max(0.0)) + sq(d[1]) + sq(d[2])).sqrt() * s;
            let sigma0 = (sq(t[0].max(0.0)) + sq(t[1]) + sq(t[2])).sqrt() * s;
            let g_c = critical_energy(&self.mixed_mode, self.g_nc, self.g_sc, chi);
            own[INITIATED] = 1.0;
            own[DELTA_0] = d0;
            own[DELTA_SEP] = 2.0 * g_c / sigma0;
            own[DELTA_MAX] = d0;
            own[CHI] = chi;
            own[G_C] = g_c;
        }
        let dm = (sq(d[0].max(0.0)) + sq(d[1]) + sq(d[2])).sqrt();
        let d0 = own[DELTA_0];
        let dsep = own[DELTA_SEP];
        let dmax = own[DELTA_MAX].max(dm);
        own[DELTA_MAX] = dmax;
        let damage_now = if dsep <= d0 {
            1.0
        } else if dmax > 0.0 {
            (dsep * (dmax - d0) / (dmax * (dsep - d0))).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let damage = own[DAMAGE].max(damage_now);
        own[DAMAGE] = damage;
        let keep = 1.0 - damage;
        let tn = if d[0] >= 0.0 {
            keep * self.k_n * d[0]
        } else {
            self.k_n * d[0]
        };
        Ok(CohesiveResponse {
            traction: [tn, keep * self.k_s * d[1], keep * self.k_t * d[2]],
            damage,
            recoverable: self.elastic_energy(d, damage),
            mode_mix: own[CHI],
        })
    }
}
