//! Hertz contact: a continuum sphere squeezed between two rigid frictionless platens.
//!
//! Closed form. Each platen contact is a sphere of radius R on a rigid flat: the
//! effective radius is R (1/R_eff = 1/R + 1/infinity) and the effective modulus
//! E* = E / (1 - nu^2) (the rigid flat adds no compliance). Hertz gives, per contact,
//! F = (4/3) E* sqrt(R) delta^(3/2) with delta the approach of that contact and contact
//! radius a = sqrt(R delta). Both platens move symmetrically, so by symmetry the sphere's
//! centre stays put and each contact takes half of the platens' relative travel D:
//! delta = D / 2, and
//!
//! F = (4/3) E* sqrt(R) (D/2)^(3/2) = (sqrt(2)/3) E* sqrt(R) D^(3/2),
//!
//! the form of the issue. The same force acts on both platens (quasi-static, no body
//! force), so the mean of the two platen forces is compared.

mod common;

use common::*;
use fdem_core::mesh::mesher::{mesh_star_shaped, MesherOptions, RefinementMode, RefinementPoint};
use fdem_core::mesh::TetMesh;

const R: f64 = 0.5e-3;
const E: f64 = 94.4e9;
const NU: f64 = 0.118;

/// The graded sphere: h = 0.15 mm inside, elements of `size` within `radius` of both
/// poles, growing by half a size per unit distance beyond. The mesh is then rotated so
/// that its highest surface node sits exactly on the +z pole (first contact there).
fn graded_sphere(size: f64, radius: f64) -> TetMesh {
    let mut o = MesherOptions::new(0.15e-3);
    o.refinement_mode = RefinementMode::Split;
    o.refinement = [R, -R]
        .iter()
        .map(|&z| RefinementPoint {
            point: [0.0, 0.0, z],
            size,
            radius,
        })
        .collect();
    let (mut m, q) = mesh_star_shaped([0.0; 3], &|_u| R, &o).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "graded sphere: {} tets, {} nodes, min dihedral {:.1} deg, volume error {:.2} %",
        q.tets,
        q.nodes,
        q.min_dihedral_deg,
        100.0 * q.volume_error
    );
    // Rotate the highest node onto the z axis (Rodrigues, axis u x z).
    let top = m
        .points
        .iter()
        .cloned()
        .max_by(|a, b| a[2].total_cmp(&b[2]))
        .unwrap_or([0.0, 0.0, R]);
    let r = fdem_core::mesh::norm(&top);
    let u = [top[0] / r, top[1] / r, top[2] / r];
    let axis = [u[1], -u[0], 0.0];
    let s = fdem_core::mesh::norm(&axis);
    if s > 0.0 {
        let k = [axis[0] / s, axis[1] / s, 0.0];
        let (sin, cos) = (s, u[2]);
        for p in &mut m.points {
            let kxp = fdem_core::mesh::cross(&k, p);
            let kp = fdem_core::mesh::dot(&k, p);
            *p = [0, 1, 2].map(|i| p[i] * cos + kxp[i] * sin + k[i] * kp * (1.0 - cos));
        }
    }
    m
}

fn hertz(d: f64) -> f64 {
    2f64.sqrt() / 3.0 * E / (1.0 - NU * NU) * R.sqrt() * d.powf(1.5)
}

#[test]
fn sphere_between_platens_follows_hertz() {
    let mesh = graded_sphere(8e-6, 30e-6);
    let v = 0.5;
    let sc = scene(&format!(
        r#"
[grain]
generator = {{ type = "box", min = [0, 0, 0], max = [1, 1, 1], cells = [1, 1, 1] }}
[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = {E:e}
poisson_ratio = {NU}
[contact.law]
type = "penalty_coulomb"
friction = 0.0
penalty_scale = 10.0
[[tools]]
name = "top"
shape = {{ type = "platen", normal = [0, 0, -1] }}
motion = {{ type = "ramp", velocity = [0, 0, -{v}], ramp_time = 2e-6 }}
[[tools]]
name = "bottom"
shape = {{ type = "platen", normal = [0, 0, 1] }}
motion = {{ type = "ramp", velocity = [0, 0, {v}], ramp_time = 2e-6 }}
[solver]
bulk_viscosity = {{ linear = 0.1, quadratic = 0.0 }}
end = {{ travel = 10.5e-6 }}
"#
    ));
    let mut sim = simulation(&sc, &mesh);
    eprintln!("time step {:?}", sim.dt_report);
    let targets = [1e-6, 2e-6, 4e-6, 6e-6, 8e-6, 10e-6];
    let mut got = [f64::NAN; 6];
    let (mut d_prev, mut f_prev) = (0.0, 0.0);
    let mut next = 0;
    while next < targets.len() {
        sim.step();
        let d = sim.travel();
        let f = sim.loading_force();
        while next < targets.len() && d >= targets[next] {
            let w = (targets[next] - d_prev) / (d - d_prev);
            got[next] = f_prev + w * (f - f_prev);
            next += 1;
        }
        d_prev = d;
        f_prev = f;
    }
    for (d, f) in targets.iter().zip(&got) {
        let fh = hertz(*d);
        eprintln!(
            "D = {:.1} um: F = {f:.4} N, Hertz {fh:.4} N, ratio {:.4}, a = {:.1} um",
            d * 1e6,
            f / fh,
            (R * d / 2.0).sqrt() * 1e6
        );
    }
    eprintln!("steps {}", sim.step);
}
