//! Closed-form Hertz estimate of a grain loaded between two rigid tools (PHYSICS.md
//! section 10.3, "model no more than a scene needs").
//!
//! Each of the two contacts is a Hertz contact of a rigid tool (sphere of radius R_tool,
//! or a platen: 1/R_tool = 0) against the grain's surface near its contact vertex, the
//! grain taken as an elastic half-space with the local radius R_g:
//!
//! * equivalent radius of contact i: 1/R_i = 1/R_tool + 1/R_g,i \[m\];
//! * effective modulus against a rigid tool: E* = E / (1 - nu^2) \[Pa\];
//! * force against the approach D_i of contact i: F = K_i D_i^1.5 with
//!   K_i = (4/3) E* sqrt(R_i) [N/m^1.5].
//!
//! The two contacts carry the same force (in series), so their approaches add:
//! D = D_1 + D_2 = F^(2/3) C with C = K_1^(-2/3) + K_2^(-2/3) [m/N^(2/3)], hence
//! F(D) = (D / C)^1.5. The elastic energy stored in contact i is the work
//! int_0^D_i K_i s^1.5 ds = (2/5) F D_i, so the stored total is U = (2/5) F D =
//! (2/5) C F^(5/3) \[J\], and the force at which the stored energy reaches U is
//! F = (5 U / (2 C))^(3/5) \[N\], exact (no iteration).
//!
//! The grain's local radius R_g is taken from the one-ring curvedness k_C of the contact
//! vertex (`geometry::curvature`): R_g = 1 / k_C, k_C = sqrt((k_1^2 + k_2^2) / 2), exact
//! for a sphere (k_1 = k_2 = 1/R). On a surface with unequal principal curvatures it is
//! the radius of the sphere with the same root-mean-square curvature (Hertz's elliptic
//! contact is not modelled). k_C = 0 (a flat facet) gives R_g = infinity: R_i = R_tool.

use super::err;
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Effective modulus of an elastic grain pressed by a rigid tool, E* = E / (1 - nu^2) \[Pa\],
/// from Young's modulus `youngs_modulus` \[Pa\] and Poisson's ratio `poisson_ratio` [-].
///
/// Errors: E not a finite number > 0, nu outside (-1, 0.5).
pub fn rigid_contact_modulus(youngs_modulus: f64, poisson_ratio: f64) -> Result<f64> {
    const WHAT: &str = "Hertz effective modulus";
    if !(youngs_modulus.is_finite() && youngs_modulus > 0.0) {
        return Err(err(
            WHAT,
            format!("youngs_modulus = {youngs_modulus}: must be a finite number > 0 [Pa]"),
        ));
    }
    if !(poisson_ratio > -1.0 && poisson_ratio < 0.5) {
        return Err(err(
            WHAT,
            format!("poisson_ratio = {poisson_ratio}: must lie in (-1, 0.5)"),
        ));
    }
    Ok(youngs_modulus / (1.0 - poisson_ratio * poisson_ratio))
}

/// Equivalent radius 1/R = k_grain + k_tool of a contact from the curvature of the grain
/// `k_grain` [1/m] (the curvedness 1/R_g) and of the tool `k_tool` [1/m] (1/R_tool; 0 for
/// a platen); returns R \[m\].
///
/// Errors: a negative or non-finite curvature, both zero (two flat surfaces: no Hertz contact).
pub fn equivalent_radius(k_grain: f64, k_tool: f64) -> Result<f64> {
    const WHAT: &str = "Hertz equivalent radius";
    for (name, k) in [("grain curvature", k_grain), ("tool curvature", k_tool)] {
        if !(k.is_finite() && k >= 0.0) {
            return Err(err(
                WHAT,
                format!("{name} = {k}: must be a finite number >= 0 [1/m]"),
            ));
        }
    }
    let k = k_grain + k_tool;
    if k <= 0.0 {
        return Err(err(
            WHAT,
            "a flat grain surface against a platen is not a Hertz contact (both curvatures 0)",
        ));
    }
    Ok(1.0 / k)
}

/// Two Hertz contacts in series (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HertzSeries {
    /// Effective modulus E* \[Pa\].
    pub e_star: f64,
    /// Equivalent radii R_1, R_2 of the two contacts \[m\].
    pub radii: [f64; 2],
}

impl HertzSeries {
    /// Two contacts of modulus `e_star` \[Pa\] and equivalent radii `radii` \[m\].
    ///
    /// Errors: a modulus or radius that is not a finite number > 0.
    pub fn new(e_star: f64, radii: [f64; 2]) -> Result<Self> {
        if !(e_star.is_finite() && e_star > 0.0) {
            return Err(err(
                "Hertz contacts",
                format!("E* = {e_star}: must be a finite number > 0 [Pa]"),
            ));
        }
        if let Some(r) = radii.iter().find(|r| !(r.is_finite() && **r > 0.0)) {
            return Err(err(
                "Hertz contacts",
                format!("equivalent radius {r}: must be a finite number > 0 [m]"),
            ));
        }
        Ok(HertzSeries { e_star, radii })
    }

    /// The two contacts of a grain of Young's modulus `youngs_modulus` \[Pa\] and Poisson's
    /// ratio `poisson_ratio` [-] with local curvatures `k_grain` [1/m] (curvedness at the two
    /// contact vertices) between rigid spheres of radius `tool_radius` \[m\] (`None`: platens).
    ///
    /// Errors: as [`rigid_contact_modulus`], [`equivalent_radius`], a tool radius that is
    /// not a finite number > 0.
    pub fn between_tools(
        youngs_modulus: f64,
        poisson_ratio: f64,
        k_grain: [f64; 2],
        tool_radius: Option<f64>,
    ) -> Result<Self> {
        let k_tool = match tool_radius {
            None => 0.0,
            Some(r) if r.is_finite() && r > 0.0 => 1.0 / r,
            Some(r) => {
                return Err(err(
                    "Hertz contacts",
                    format!("tool radius = {r}: must be a finite number > 0 [m]"),
                ))
            }
        };
        let e_star = rigid_contact_modulus(youngs_modulus, poisson_ratio)?;
        HertzSeries::new(
            e_star,
            [
                equivalent_radius(k_grain[0], k_tool)?,
                equivalent_radius(k_grain[1], k_tool)?,
            ],
        )
    }

    /// Hertz constant K_i = (4/3) E* sqrt(R_i) of contact `i` (0 or 1) [N/m^1.5].
    pub fn stiffness(&self, i: usize) -> f64 {
        4.0 / 3.0 * self.e_star * self.radii[i].sqrt()
    }

    /// Series compliance C = K_1^(-2/3) + K_2^(-2/3) [m/N^(2/3)]: D = C F^(2/3).
    pub fn compliance(&self) -> f64 {
        self.stiffness(0).powf(-2.0 / 3.0) + self.stiffness(1).powf(-2.0 / 3.0)
    }

    /// Approaches (D_1, D_2) of the two contacts under force `force` >= 0 \[N\], in \[m\].
    pub fn approaches(&self, force: f64) -> [f64; 2] {
        let f = force.max(0.0);
        [0, 1].map(|i| (f / self.stiffness(i)).powf(2.0 / 3.0))
    }

    /// Total approach D = D_1 + D_2 under `force` >= 0 \[N\], in \[m\].
    pub fn approach(&self, force: f64) -> f64 {
        self.compliance() * force.max(0.0).powf(2.0 / 3.0)
    }

    /// Force F = (D / C)^1.5 at the total approach `approach` >= 0 \[m\], in \[N\].
    pub fn force(&self, approach: f64) -> f64 {
        (approach.max(0.0) / self.compliance()).powf(1.5)
    }

    /// Stored elastic energy U = (2/5) F D of both contacts under `force` >= 0 \[N\], in \[J\].
    pub fn energy_at_force(&self, force: f64) -> f64 {
        0.4 * force.max(0.0) * self.approach(force)
    }

    /// Force F = (5 U / (2 C))^(3/5) at which the stored energy reaches `energy` >= 0 \[J\],
    /// in \[N\]; the exact inverse of [`HertzSeries::energy_at_force`].
    pub fn force_at_energy(&self, energy: f64) -> f64 {
        (2.5 * energy.max(0.0) / self.compliance()).powf(0.6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Equal contacts: C = 2 K^(-2/3), so F(D) = K (D/2)^1.5 (each contact takes half
    /// the approach). Relative tolerance 1e-14: a few roundings of powf.
    #[test]
    fn equal_contacts_share_the_approach() {
        let h = HertzSeries::new(100e9, [1e-4, 1e-4]).expect("valid");
        let k = h.stiffness(0);
        let d = 2e-6;
        let f = h.force(d);
        assert!((f - k * (d / 2.0).powf(1.5)).abs() <= 1e-14 * f);
        let [d1, d2] = h.approaches(f);
        assert!((d1 - d / 2.0).abs() <= 1e-14 * d && (d2 - d / 2.0).abs() <= 1e-14 * d);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(rigid_contact_modulus(-1.0, 0.2).is_err());
        assert!(rigid_contact_modulus(1e9, 0.5).is_err());
        assert!(equivalent_radius(0.0, 0.0).is_err());
        assert!(equivalent_radius(f64::NAN, 1.0).is_err());
        assert!(HertzSeries::new(1e9, [0.0, 1.0]).is_err());
        assert!(HertzSeries::between_tools(1e9, 0.2, [1e3, 1e3], Some(-1.0)).is_err());
    }
}
