//! Scenes shared by the suite and the examples, so that a test and the long example that
//! extends it run the same scene.
//!
//! * [`HertzSqueeze`] and [`graded_sphere`]: a continuum sphere between two rigid
//!   frictionless platens moving towards each other, against Hertz
//!   (`study::charts::hertz_platens`); `tests/physics_hertz.rs` runs it over 1-2 um,
//!   `examples/hertz_sphere.rs` over 1-10 um.

use crate::error::Result;
use crate::mesh::mesher::RefinementPoint;
use crate::mesh::mesher::{mesh_star_shaped, MeshQuality, MesherOptions, RefinementMode};
use crate::mesh::{norm, TetMesh};
use crate::study::rotational::{rotate_mesh, rotation_onto_z};

/// A linear-elastic grain squeezed between two frictionless platens, both moving at
/// `speed` towards each other after a smooth ramp; the grain itself is given separately
/// (the scene's `[grain]` is a placeholder box: pass the mesh to `build_model`).
#[derive(Debug, Clone, PartialEq)]
pub struct HertzSqueeze {
    /// Young's modulus \[Pa\].
    pub youngs_modulus: f64,
    /// Poisson's ratio [-].
    pub poisson_ratio: f64,
    /// Density [kg/m^3].
    pub density: f64,
    /// Speed of each platen [m/s].
    pub speed: f64,
    /// Ramp time of the platens \[s\].
    pub ramp: f64,
    /// `contact.law.penalty_scale` [-].
    pub penalty_scale: f64,
    /// Linear bulk viscosity b1 [-] (quadratic 0).
    pub viscosity: f64,
    /// Relative platen travel at which the run ends \[m\].
    pub travel: f64,
    /// `solver.threads` (None: the default, all cores).
    pub threads: Option<usize>,
}

impl HertzSqueeze {
    /// The scene as TOML.
    pub fn toml(&self) -> String {
        let threads = self
            .threads
            .map(|n| format!("threads = {n}\n"))
            .unwrap_or_default();
        format!(
            r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
[material]
density = {rho:e}
[material.solid]
type = "linear_elastic"
youngs_modulus = {e:e}
poisson_ratio = {nu:e}
[contact.law]
type = "penalty_coulomb"
friction = 0.0
penalty_scale = {ps:e}
[[tools]]
name = "top"
shape = {{ type = "platen", normal = [0, 0, -1] }}
motion = {{ type = "ramp", velocity = [0, 0, {vn:e}], ramp_time = {ramp:e} }}
[[tools]]
name = "bottom"
shape = {{ type = "platen", normal = [0, 0, 1] }}
motion = {{ type = "ramp", velocity = [0, 0, {v:e}], ramp_time = {ramp:e} }}
[solver]
{threads}bulk_viscosity = {{ linear = {b1:e}, quadratic = 0.0 }}
end = {{ travel = {travel:e} }}
"#,
            rho = self.density,
            e = self.youngs_modulus,
            nu = self.poisson_ratio,
            ps = self.penalty_scale,
            vn = -self.speed,
            v = self.speed,
            ramp = self.ramp,
            b1 = self.viscosity,
            travel = self.travel,
        )
    }
}

/// A sphere of `radius` \[m\] about the origin from the built-in mesher with graded split
/// refinement at both poles (`fine_size` \[m\] within `fine_radius` \[m\] of each pole,
/// growing by `growth` per unit distance beyond, `h` \[m\] inside), rotated so that its
/// highest node sits on the +z axis (the first contact of the top platen there). Returns
/// the mesh and the mesher's quality report.
pub fn graded_sphere(
    radius: f64,
    fine_size: f64,
    fine_radius: f64,
    growth: f64,
    h: f64,
) -> Result<(TetMesh, MeshQuality)> {
    let mut o = MesherOptions::new(h);
    o.refinement_growth = growth;
    o.refinement_mode = RefinementMode::Split;
    o.refinement = [radius, -radius]
        .iter()
        .map(|&z| RefinementPoint {
            point: [0.0, 0.0, z],
            size: fine_size,
            radius: fine_radius,
        })
        .collect();
    let (m, q) = mesh_star_shaped([0.0; 3], &|_u| radius, &o)?;
    let top = m
        .points
        .iter()
        .cloned()
        .max_by(|a, b| a[2].total_cmp(&b[2]))
        .unwrap_or([0.0, 0.0, radius]);
    let r = norm(&top);
    let rot = rotation_onto_z(&[top[0] / r, top[1] / r, top[2] / r]);
    Ok((rotate_mesh(&m, &rot, &[0.0; 3]), q))
}
