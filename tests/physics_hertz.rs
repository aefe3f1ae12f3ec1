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
use fdem_core::mesh::TetMesh;
use fdem_core::scene::presets::{self, HertzSqueeze};
use fdem_core::study::charts::hertz_platens;

const R: f64 = 0.5e-3;
const E: f64 = 94.4e9;
const NU: f64 = 0.118;

/// The graded sphere of [`presets::graded_sphere`] (highest node on +z).
fn graded_sphere(size: f64, radius: f64, growth: f64, h: f64) -> TetMesh {
    let (m, q) =
        presets::graded_sphere(R, size, radius, growth, h).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "graded sphere: {} tets, {} nodes, min dihedral {:.1} deg, volume error {:.2} %",
        q.tets,
        q.nodes,
        q.min_dihedral_deg,
        100.0 * q.volume_error
    );
    m
}

fn hertz(d: f64) -> f64 {
    hertz_platens(E, NU, R, d)
}

/// Mean length of the surface edges within `r` of the +z pole [m].
fn pole_edge(m: &TetMesh, r: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0);
    for t in &m.triangles {
        for e in 0..3 {
            let (p, q) = (m.points[t[e]], m.points[t[(e + 1) % 3]]);
            if (p[0] * p[0] + p[1] * p[1]).sqrt() < r && p[2] > 0.0 {
                sum += fdem_core::mesh::norm(&fdem_core::mesh::sub(&p, &q));
                n += 1;
            }
        }
    }
    sum / n.max(1) as f64
}

/// The force-approach curve of a 1 mm sphere between frictionless platens against Hertz
/// for approaches D = 1, 1.5 and 2 um (contact radius a = sqrt(R D / 2) = 15.8-22.4 um).
/// Mesh: 10 um elements within 20 um of each pole (graded split refinement), size equal
/// to the distance beyond, 0.2 mm inside: 10,616 tets, so the contact zone of the tested
/// approaches lies in the refined cap. Quasi-static: the platens ramp smoothly to 0.5 m/s
/// each over 1 us (several periods of the sphere's lowest modes, ~0.3 us) and light bulk
/// viscosity (b1 = 0.1) damps the ringing. The penalty is 3 E/h: its compliance (peak
/// pressure p0 / k ~ 0.06 E h / (3 E) ~ 0.1 um at 2 um) costs about 1 % of the force.
///
/// Tolerance: -2 % / +8 % (the band). Linear tets over-stiffen the contact zone
/// (a few elements across a resolve the pressure peak only coarsely) and a faceted cap
/// touches early; measured +2.8 % at 1 um, +7.6 % at 1.5 um, +7.5 % at 2 um (E_K / E_int
/// 1e-4 at the end: quasi-static; a run at twice the speed gave the same to 0.1 %). Beyond
/// the refined cap the error grows (+11 % at 4 um, +14 % at 10 um with this mesh: the
/// contact edge then lies in 20-40 um elements). Keeping 1-10 um within band needs the fine
/// zone out beyond a = 50 um (10 um elements within 80 um of each pole and penalty_scale 6:
/// 127,382 tets, 0.990 to 1.068 of Hertz over 1-10 um), too slow for the suite: see
/// `examples/hertz_sphere.rs` and "Hertz over 1-10 um" in docs/physics.md.
#[test]
fn sphere_between_platens_follows_hertz() {
    let mesh = graded_sphere(10e-6, 20e-6, 1.0, 0.2e-3);
    eprintln!(
        "mean surface edge within 20 um of the pole: {:.2} um",
        pole_edge(&mesh, 20e-6) * 1e6
    );
    let v = 0.5;
    let sc = scene(
        &HertzSqueeze {
            youngs_modulus: E,
            poisson_ratio: NU,
            density: 2650.0,
            speed: v,
            ramp: 1e-6,
            penalty_scale: 3.0,
            viscosity: 0.1,
            travel: 2.1e-6,
            threads: None,
        }
        .toml(),
    );
    let mut sim = simulation(&sc, &mesh);
    eprintln!("time step {:?}", sim.dt_report);
    let targets = [1e-6, 1.5e-6, 2e-6];
    let mut got = [f64::NAN; 3];
    let (mut d_prev, mut f_prev) = (0.0, 0.0);
    let mut next = 0;
    let clock = std::time::Instant::now();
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
    eprintln!(
        "steps {} in {:.1} s",
        sim.step,
        clock.elapsed().as_secs_f64()
    );
    let e = sim.energies();
    eprintln!("E_K / E_int at the end {:.2e}", e.quasi_static_ratio());
    // Cost of the health checks against a step (printed for the docs, not asserted).
    let clock = std::time::Instant::now();
    sim.advance(20);
    let step = clock.elapsed().as_secs_f64() / 20.0;
    let clock = std::time::Instant::now();
    for _ in 0..20 {
        let m = &sim.model;
        assert!(fdem_core::solver::health::first_inverted(m, &m.x).is_none());
        assert!(
            fdem_core::solver::health::worst_penetration(m, &m.x, &sim.surface_heights, 0.5)
                .is_none()
        );
    }
    let check = clock.elapsed().as_secs_f64() / 20.0;
    eprintln!(
        "health checks {:.3} ms vs one step {:.3} ms",
        check * 1e3,
        step * 1e3
    );
    for (d, f) in targets.iter().zip(&got) {
        let ratio = f / hertz(*d);
        assert!(
            (0.98..=1.08).contains(&ratio),
            "D = {d:e} m: F = {f} N is {ratio} of Hertz"
        );
    }
}
