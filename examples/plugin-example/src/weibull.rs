//! Maximum nominal stress with Weibull-distributed strengths (an initiation criterion).
//!
//! Each CIE draws a strength factor w from a Weibull distribution of shape m and scale 1,
//! P(w <= x) = 1 - exp(-x^m), and its strengths are w N_max, w S_max, w S_max:
//! f = max(<t_n> / (w N_max), |t_s| / (w S_max), |t_t| / (w S_max)).
//!
//! The factor is drawn in `init_state` from (seed, CIE) by a counter-based generator
//! (SplitMix64 of the seed mixed with the CIE index), so it does not depend on the order
//! in which points are initialised or evaluated. The CIE of point p is p / `group`: the
//! default `group = 3` assumes points are numbered CIE by CIE, three per triangle; use
//! `group = 1` for independent points.
//!
//! History: slot 0 holds w.

use fdem_plugin_sdk::{
    require_positive, shear_ratio, InitiationCriterion, Law, Onset, ParamDoc, ParamError,
};
use serde::{Deserialize, Serialize};

/// Weibull-distributed maximum nominal stress.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WeibullStrength {
    /// Scale of the tensile strength N_max [Pa].
    pub n_max: f64,
    /// Scale of the shear strengths S_max = T_max [Pa].
    pub s_max: f64,
    /// Weibull modulus m [-].
    pub modulus: f64,
    /// Seed of the strength field.
    pub seed: u64,
    /// Integration points per CIE sharing one strength.
    pub group: usize,
}

impl Default for WeibullStrength {
    fn default() -> Self {
        WeibullStrength {
            n_max: 25.3e6,
            s_max: 12.6e6,
            modulus: 10.0,
            seed: 1,
            group: 3,
        }
    }
}

/// SplitMix64 finaliser: a bijective 64-bit mix with full avalanche.
#[inline]
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

impl WeibullStrength {
    /// Uniform variate in [0, 1) of CIE `cie` (53 random bits).
    pub fn uniform(&self, cie: u64) -> f64 {
        let x =
            splitmix64(splitmix64(self.seed) ^ splitmix64(cie.wrapping_add(0x632b_e59b_d9b4_e019)));
        (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Strength factor w = (-ln(1 - U))^(1/m) of CIE `cie`.
    pub fn factor(&self, cie: u64) -> f64 {
        (-(1.0 - self.uniform(cie)).ln()).powf(1.0 / self.modulus)
    }
}

impl Law for WeibullStrength {
    const NAME: &'static str = "weibull_strength";
    const SUMMARY: &'static str =
        "max nominal stress with strengths w N_max, w S_max; w ~ Weibull(m) per CIE from a seed";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "n_max",
            unit: "Pa",
            doc: "scale of the tensile strength",
        },
        ParamDoc {
            name: "s_max",
            unit: "Pa",
            doc: "scale of the shear strengths",
        },
        ParamDoc {
            name: "modulus",
            unit: "-",
            doc: "Weibull modulus m (> 0); larger is less scattered",
        },
        ParamDoc {
            name: "seed",
            unit: "-",
            doc: "seed of the strength field (integer)",
        },
        ParamDoc {
            name: "group",
            unit: "-",
            doc: "integration points per CIE sharing a strength (>= 1)",
        },
    ];

    fn validate(&self) -> Result<(), ParamError> {
        require_positive("n_max", self.n_max)?;
        require_positive("s_max", self.s_max)?;
        require_positive("modulus", self.modulus)?;
        if self.group == 0 {
            return Err(ParamError::new("group", 0, "must be an integer >= 1"));
        }
        Ok(())
    }
}

impl InitiationCriterion for WeibullStrength {
    fn n_state(&self) -> usize {
        1
    }

    fn init_state(&self, point: usize, state: &mut [f64]) {
        state[0] = self.factor((point / self.group) as u64);
    }

    #[inline]
    fn index(&self, t: &[f64; 3], state: &[f64]) -> f64 {
        let w = state[0];
        let r = [
            t[0].max(0.0) / (w * self.n_max),
            t[1].abs() / (w * self.s_max),
            t[2].abs() / (w * self.s_max),
        ];
        r[0].max(r[1]).max(r[2])
    }

    /// Homogeneous of degree 1: the onset fraction is 1 / f in closed form.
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
