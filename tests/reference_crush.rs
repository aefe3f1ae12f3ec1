//! The reference crush on the coarse mesh (the fine one runs as an example: see
//! configs/sphere_crush.toml and docs/STATUS.md for its figures).

mod common;

use fdem_core::model::{build_model, grain_mesh};
use fdem_core::solver::{NoObserver, Simulation, StopReason};
use std::path::Path;

/// A 1 mm sphere (898 tets, 1,606 CIEs, reference quartz parameters) between flat
/// platens closing at 0.2 m/s each runs past its peak force to a load drop below half
/// the peak. Along the way:
/// * |energy balance error| < 1 % of the external work at every row (the scheme's
///   integration error is O(dt^2); the dynamic failure at the drop is the hardest part);
/// * E_K < 10 % of the internal energy from the end of the tools' ramp to the peak
///   (quasi-static loading, PHYSICS.md section 2);
/// * the two platens' forces agree within 2 % at the peak (equilibrium). Before the peak,
///   local crushing at the contacts releases energy in bursts that make the undamped
///   sphere ring: the platens then differ by up to ~6 % for a few microseconds. The test
///   bounds that transient at 10 % and prints it; the 2 % throughout needs
///   damping (not yet implemented).
#[test]
fn coarse_sphere_crush_passes_its_peak_quasi_statically_with_balanced_energy() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/sphere_crush_coarse.toml");
    let scene = fdem_core::scene::load(&path, &common::registry()).unwrap();
    let (mesh, _) = grain_mesh(&scene).unwrap();
    let (model, report) = build_model(&scene, &mesh).unwrap();
    assert_eq!((report.tets, report.cies), (898, 1606));
    let mut sim = Simulation::new(&scene, model, report).unwrap();
    let reason = sim.run(&mut NoObserver).unwrap();
    assert_eq!(reason, StopReason::Breakage);
    let b = sim.breakage();
    assert!(b[0].broken, "stress criterion: {b:?}");
    let header = sim.history_header();
    let col = |name: &str| header.iter().position(|h| h.starts_with(name)).unwrap();
    let (cw, cb, cq, cf) = (
        col("E_W"),
        col("balance_error"),
        col("quasi_static_ratio"),
        col("force"),
    );
    let (ct, cbot) = (col("top_force_axial"), col("bottom_force_axial"));
    let rows = &sim.rows;
    let peak = b[0].row.unwrap();
    let f_max = rows[peak][cf];
    let mut worst_balance: f64 = 0.0;
    let mut worst_qs: f64 = 0.0;
    let mut worst_sym: f64 = 0.0;
    for (i, r) in rows.iter().enumerate() {
        if r[cw] > 1e-9 {
            worst_balance = worst_balance.max(r[cb].abs() / r[cw]);
        }
        if i <= peak && r[1] >= 2e-6 {
            worst_qs = worst_qs.max(r[cq]);
        }
        if i <= peak && r[cf] > 0.1 * f_max {
            let a = (r[ct].abs() - r[cbot].abs()).abs() / r[cf];
            worst_sym = worst_sym.max(a);
        }
    }
    eprintln!(
        "F_max {f_max:.4} N at travel {:.3e} m; steps {}; worst |balance|/E_W {:.4}; worst E_K/E_int before peak {:.4}; worst platen asymmetry {:.4}",
        rows[peak][2], sim.step, worst_balance, worst_qs, worst_sym
    );
    assert!(worst_balance < 0.01);
    assert!(worst_qs < 0.1);
    let at_peak = (rows[peak][ct].abs() - rows[peak][cbot].abs()).abs() / f_max;
    eprintln!("platen asymmetry at the peak {at_peak:.4}");
    assert!(at_peak < 0.02);
    assert!(worst_sym < 0.1);
}
