//! Mixed-mode critical energies.

use fdem_core::error::{require_positive, ParamError};
use fdem_core::laws::{BuiltinLaw, MixedModeRule, ParamDoc};
use serde::{Deserialize, Serialize};

/// Benzeggagh-Kenane: G_C = G_nC + (G_sC - G_nC) (G_shear/G_T)^eta.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Bk {
    /// BK exponent eta [-].
    pub eta: f64,
}

impl Default for Bk {
    fn default() -> Self {
        Bk { eta: 2.0 }
    }
}

impl BuiltinLaw for Bk {
    const NAME: &'static str = "bk";
    const SUMMARY: &'static str = "Benzeggagh-Kenane: G_C = G_nC + (G_sC - G_nC) (G_shear/G_T)^eta";
    const PARAMS: &'static [ParamDoc] = &[ParamDoc {
        name: "eta",
        unit: "-",
        doc: "BK exponent (> 0)",
    }];
}

#[typetag::serde(name = "bk")]
impl MixedModeRule for Bk {
    fn validate(&self) -> Result<(), ParamError> {
        require_positive("eta", self.eta)
    }
    #[inline]
    fn critical_energy(&self, g_nc: f64, g_sc: f64, shear_ratio: f64) -> f64 {
        g_nc + (g_sc - g_nc) * shear_ratio.clamp(0.0, 1.0).powf(self.eta)
    }
}

/// Power law: (G_n/G_nC)^alpha + (G_shear/G_sC)^alpha = 1 at failure, which with
/// G_n = (1-b) G_C and G_shear = b G_C (b the shear ratio) gives
/// G_C = [((1-b)/G_nC)^alpha + (b/G_sC)^alpha]^(-1/alpha).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PowerLaw {
    /// Exponent alpha [-] (1: linear interaction, 2: quadratic).
    pub alpha: f64,
}

impl Default for PowerLaw {
    fn default() -> Self {
        PowerLaw { alpha: 1.0 }
    }
}

impl BuiltinLaw for PowerLaw {
    const NAME: &'static str = "power_law";
    const SUMMARY: &'static str = "power law: (G_n/G_nC)^alpha + (G_shear/G_sC)^alpha = 1";
    const PARAMS: &'static [ParamDoc] = &[ParamDoc {
        name: "alpha",
        unit: "-",
        doc: "interaction exponent (> 0)",
    }];
}

#[typetag::serde(name = "power_law")]
impl MixedModeRule for PowerLaw {
    fn validate(&self) -> Result<(), ParamError> {
        require_positive("alpha", self.alpha)
    }
    #[inline]
    fn critical_energy(&self, g_nc: f64, g_sc: f64, shear_ratio: f64) -> f64 {
        let b = shear_ratio.clamp(0.0, 1.0);
        let a = self.alpha;
        (((1.0 - b) / g_nc).powf(a) + (b / g_sc).powf(a)).powf(-1.0 / a)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pure modes recover G_nC and G_sC; BK with eta = 2 at b = 1/2 gives
    /// 100 + 100/4 = 125 J/m^2 (closed form); round-off only.
    #[test]
    fn pure_and_mixed_modes() {
        let bk = Bk::default();
        assert_eq!(bk.critical_energy(100.0, 200.0, 0.0), 100.0);
        assert_eq!(bk.critical_energy(100.0, 200.0, 1.0), 200.0);
        assert!((bk.critical_energy(100.0, 200.0, 0.5) - 125.0).abs() < 1e-12);
        let pl = PowerLaw { alpha: 1.0 };
        assert!((pl.critical_energy(100.0, 200.0, 0.0) - 100.0).abs() < 1e-12);
        assert!((pl.critical_energy(100.0, 200.0, 1.0) - 200.0).abs() < 1e-12);
        // alpha = 1, b = 1/2: G = 1 / (0.5/100 + 0.5/200) = 133.33...
        assert!((pl.critical_energy(100.0, 200.0, 0.5) - 400.0 / 3.0).abs() < 1e-9);
    }
}
