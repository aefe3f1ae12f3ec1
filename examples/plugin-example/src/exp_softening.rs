//! Exponential softening on the effective separation (a cohesive law).
//!
//! With one penalty stiffness k [Pa/m] in all three directions, the effective separation
//! delta_m = sqrt(<d_n>^2 + d_s^2 + d_t^2) [m], its largest value so far delta_max, the
//! onset separation delta_0 = sigma_max / k and the softening length
//! delta_c = G_C / sigma_max - delta_0 / 2:
//!
//! * damage D = 0 for delta_max <= delta_0, else
//!   D = 1 - (delta_0 / delta_max) exp(-(delta_max - delta_0) / delta_c);
//! * traction t = (1 - D) k delta, except the normal traction in compression, k d_n
//!   (closed cracks do not interpenetrate); unloading is secant (towards the origin);
//! * on a monotonic path the effective traction is k delta_m up to sigma_max, then
//!   sigma_max exp(-(delta_m - delta_0) / delta_c).
//!
//! Dissipated energy after loading to delta > delta_0 and unloading:
//! G(delta) = sigma_max delta_0 / 2 + sigma_max delta_c (1 - e^{-x}) - sigma_max e^{-x} delta / 2,
//! x = (delta - delta_0) / delta_c, which tends to G_C = sigma_max delta_0 / 2 +
//! sigma_max delta_c (the parameter `g_c`) as delta grows: the law dissipates exactly G_C,
//! for every mode mix (it is isotropic in the effective separation).
//!
//! History: slot 0 delta_max [m], slot 1 mode mix chi = G_shear / G_T of the first
//! increment past onset (-1 before).

use fdem_plugin_sdk::{require_positive, CohesiveLaw, CohesiveResponse, Law, ParamDoc, ParamError};
use serde::{Deserialize, Serialize};

/// Exponential-softening cohesive law.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExpSoftening {
    /// Penalty stiffness k [Pa/m] (normal and shear).
    pub k: f64,
    /// Strength sigma_max [Pa] (peak effective traction).
    pub sigma_max: f64,
    /// Fracture energy G_C [J/m^2].
    pub g_c: f64,
}

impl Default for ExpSoftening {
    fn default() -> Self {
        ExpSoftening {
            k: 9.44e13,
            sigma_max: 25.3e6,
            g_c: 100.0,
        }
    }
}

impl ExpSoftening {
    /// Onset separation delta_0 = sigma_max / k [m].
    pub fn delta_0(&self) -> f64 {
        self.sigma_max / self.k
    }
    /// Softening length delta_c = G_C / sigma_max - delta_0 / 2 [m].
    pub fn delta_c(&self) -> f64 {
        self.g_c / self.sigma_max - 0.5 * self.delta_0()
    }
}

impl Law for ExpSoftening {
    const NAME: &'static str = "exp_softening";
    const SUMMARY: &'static str =
        "exponential softening on the effective separation, dissipates exactly G_C";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "k",
            unit: "Pa/m",
            doc: "penalty stiffness, normal and shear",
        },
        ParamDoc {
            name: "sigma_max",
            unit: "Pa",
            doc: "strength: peak effective traction",
        },
        ParamDoc {
            name: "g_c",
            unit: "J/m^2",
            doc: "fracture energy, > sigma_max^2 / (2 k)",
        },
    ];

    fn validate(&self) -> Result<(), ParamError> {
        require_positive("k", self.k)?;
        require_positive("sigma_max", self.sigma_max)?;
        require_positive("g_c", self.g_c)?;
        let elastic = 0.5 * self.sigma_max * self.sigma_max / self.k;
        if self.g_c <= elastic {
            return Err(ParamError::new(
                "g_c",
                self.g_c,
                &format!("must exceed the elastic energy at the peak, sigma_max^2 / (2 k) = {elastic:e} J/m^2"),
            ));
        }
        Ok(())
    }
}

impl CohesiveLaw for ExpSoftening {
    fn n_state(&self) -> usize {
        2
    }

    fn init_state(&self, _point: usize, state: &mut [f64]) {
        state[0] = 0.0;
        state[1] = -1.0;
    }

    fn max_stiffness(&self) -> [f64; 3] {
        [self.k; 3]
    }

    #[inline]
    fn update(&self, d: &[f64; 3], state: &mut [f64]) -> Result<CohesiveResponse, String> {
        let open = d[0].max(0.0);
        let shear2 = d[1] * d[1] + d[2] * d[2];
        let dm2 = open * open + shear2;
        let dm = dm2.sqrt();
        let d0 = self.delta_0();
        let dmax = state[0].max(dm);
        state[0] = dmax;
        let damage = if dmax <= d0 {
            0.0
        } else {
            if state[1] < 0.0 {
                state[1] = if dm2 > 0.0 { shear2 / dm2 } else { 0.0 };
            }
            1.0 - (d0 / dmax) * (-(dmax - d0) / self.delta_c()).exp()
        };
        let keep = 1.0 - damage;
        let tn = if d[0] >= 0.0 {
            keep * self.k * d[0]
        } else {
            self.k * d[0]
        };
        let closed = d[0].min(0.0);
        Ok(CohesiveResponse {
            traction: [tn, keep * self.k * d[1], keep * self.k * d[2]],
            damage,
            recoverable: 0.5 * self.k * (keep * dm2 + closed * closed),
            mode_mix: state[1],
        })
    }
}
