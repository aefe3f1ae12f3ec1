//! Small-strain isotropic linear elasticity (a solid law): the built-in `linear_elastic`
//! re-implemented on plain arrays with the same floating-point operations in the same
//! order as its nalgebra expressions, so the plugin solid path can be shown to be exact.
//!
//! P = sigma = lambda tr(eps) I + 2 mu eps, eps = sym(F - I), W = sigma : eps / 2, with
//! mu = E / (2 (1 + nu)) and lambda = E nu / ((1 + nu)(1 - 2 nu)). Matrices are
//! column-major: entry (i, j) at index i + 3 j.

use fdem_plugin_sdk::{require_positive, Law, ParamDoc, ParamError, SolidLaw};
use serde::{Deserialize, Serialize};

/// Linear elastic solid.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LinearElastic {
    /// Young's modulus E [Pa].
    pub youngs_modulus: f64,
    /// Poisson's ratio nu [-].
    pub poisson_ratio: f64,
}

impl Default for LinearElastic {
    fn default() -> Self {
        LinearElastic {
            youngs_modulus: 94.4e9,
            poisson_ratio: 0.118,
        }
    }
}

impl LinearElastic {
    fn lame(&self) -> (f64, f64) {
        let (e, nu) = (self.youngs_modulus, self.poisson_ratio);
        let mu = e / (2.0 * (1.0 + nu));
        let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
        (lambda, mu)
    }
}

impl Law for LinearElastic {
    const NAME: &'static str = "linear_elastic";
    const SUMMARY: &'static str = "plugin copy of the built-in small-strain linear elasticity";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "youngs_modulus",
            unit: "Pa",
            doc: "Young's modulus E (> 0)",
        },
        ParamDoc {
            name: "poisson_ratio",
            unit: "-",
            doc: "Poisson's ratio nu, in (-1, 0.5)",
        },
    ];
    fn validate(&self) -> Result<(), ParamError> {
        require_positive("youngs_modulus", self.youngs_modulus)?;
        let nu = self.poisson_ratio;
        if !(nu.is_finite() && nu > -1.0 && nu < 0.5) {
            return Err(ParamError::new(
                "poisson_ratio",
                nu,
                "must lie in (-1, 0.5)",
            ));
        }
        Ok(())
    }
}

const ID: [f64; 9] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];

impl SolidLaw for LinearElastic {
    fn youngs_modulus(&self) -> f64 {
        self.youngs_modulus
    }
    fn wave_modulus(&self) -> f64 {
        let (l, m) = self.lame();
        l + 2.0 * m
    }
    #[inline]
    fn stress(&self, f: &[f64; 9]) -> ([f64; 9], f64) {
        let (l, m) = self.lame();
        let g: [f64; 9] = std::array::from_fn(|k| f[k] - ID[k]);
        let eps: [f64; 9] = std::array::from_fn(|k| {
            let (i, j) = (k % 3, k / 3);
            (g[k] + g[j + 3 * i]) * 0.5
        });
        let tr = [eps[0], eps[4], eps[8]].iter().fold(0.0, |a, b| a + b);
        let lt = l * tr;
        let two_m = 2.0 * m;
        let sigma: [f64; 9] = std::array::from_fn(|k| eps[k] * two_m + ID[k] * lt);
        let w = 0.5 * (0..9).map(|k| sigma[k] * eps[k]).fold(0.0, |a, b| a + b);
        (sigma, w)
    }
}
