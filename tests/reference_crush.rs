//! The reference crush on the coarse mesh (the fine one runs as an example: see
//! configs/sphere_crush.toml and docs/STATUS.md for its figures).

mod common;

use fdem_core::model::{build_model, grain_mesh};
use fdem_core::solver::{NoObserver, Simulation, StopReason};
use std::path::Path;

/// Pre-peak figures of a crush from its history rows (`peak` the row of F_max): F_max, the
/// largest |balance| / E_W over all rows (E_W > 1e-9 J), the largest E_K / E_int after the
/// 2 us ramp up to the peak, and the largest | |F_top| - |F_bot| | / F over the rows with
/// F > 0.1 F_max up to the peak (as tools/crush_symmetry.py).
struct Figures {
    f_max: f64,
    worst_balance: f64,
    worst_qs: f64,
    worst_sym: f64,
}

fn figures(sim: &Simulation, peak: usize) -> Figures {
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
    let f_max = rows[peak][cf];
    let (mut worst_balance, mut worst_qs, mut worst_sym) = (0.0f64, 0.0f64, 0.0f64);
    for (i, r) in rows.iter().enumerate() {
        if r[cw] > 1e-9 {
            worst_balance = worst_balance.max(r[cb].abs() / r[cw]);
        }
        if i <= peak && r[1] >= 2e-6 {
            worst_qs = worst_qs.max(r[cq]);
        }
        if i <= peak && r[cf] > 0.1 * f_max {
            worst_sym = worst_sym.max((r[ct].abs() - r[cbot].abs()).abs() / r[cf]);
        }
    }
    Figures {
        f_max,
        worst_balance,
        worst_qs,
        worst_sym,
    }
}

/// A 1 mm sphere (898 tets, 1,606 CIEs, reference quartz parameters) between flat
/// platens closing at 0.2 m/s each runs past its peak force to a load drop below half
/// the peak. Along the way:
/// * |energy balance error| < 1 % of the external work at every row (the scheme's
///   integration error is O(dt^2); the dynamic failure at the drop is the hardest part);
/// * E_K < 10 % of the internal energy from the end of the tools' ramp to the peak
///   (quasi-static loading, PHYSICS.md section 2);
/// * the two platens' forces agree within 2 % at the peak (equilibrium);
/// * before the peak (F >= 0.1 F_max) they differ by up to 6.5 % (6.2 % in the file's tet
///   order, 0.26 N at 24 um travel,
///   F = 4.1 N): a local crushing event stiffens one contact, its platen force rises
///   0.26 N within 2 us while the other's does not, and the grain then rattles between
///   its two contact stiffnesses (F_top + F_bot = M a_cm changes sign every 2-5 us). The
///   test bounds that transient at 10 % and prints it; the 2 % throughout is not
///   met. Bulk viscosity does not change it (6.3 % at b1 = 0.06, b2 = 1.2; 6.2 % at
///   b1 = 0.5): it damps volumetric straining at a ratio ~ b1 L omega / c_d ~ 1e-3 for this
///   mode. Nor do a 10 us ramp (6.1 %), rows every 20 steps (6.35 %: no aliasing at the
///   default ~0.3 us rows), k_t / k_n = 0.1 (6.0 %) or a 0.3x platen penalty (6.7 %);
///   see tools/crush_symmetry.py;
/// * that difference is inertia, not a static imbalance: its impulse over the pre-peak
///   window equals the change of the grain's momentum, M (v_cm(t1) - v_cm(t0)), and
///   M |v_cm| <= sqrt(2 M E_K) (Cauchy-Schwarz over the nodes), so
///   |int (F_top + F_bot) dt| <= 2 sqrt(2 M max E_K). Measured: 0.06 of that bound
///   (8.5e-8 N s, against 8.9e-6 N s for int |F_top + F_bot| dt); the remaining margin
///   covers the trapezoid rule on the history rows. A bias of 0.15 % of F between the
///   platens over the window would already exceed the bound.
#[test]
fn coarse_sphere_crush_passes_its_peak_quasi_statically_with_balanced_energy() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/sphere_crush_coarse.toml");
    let scene = fdem_core::scene::load(&path, &common::registry()).unwrap();
    let (mesh, _) = grain_mesh(&scene).unwrap();
    let (model, report) = build_model(&scene, &mesh).unwrap();
    assert_eq!((report.tets, report.cies), (898, 1606));
    let mass = report.mass;
    let mut sim = Simulation::new(&scene, model, report).unwrap();
    let reason = sim.run(&mut NoObserver).unwrap();
    assert_eq!(reason, StopReason::Breakage);
    let b = sim.breakage();
    assert!(b[0].broken, "stress criterion: {b:?}");
    let peak = b[0].row.unwrap();
    let Figures {
        f_max,
        worst_balance,
        worst_qs,
        worst_sym,
    } = figures(&sim, peak);
    let header = sim.history_header();
    let col = |name: &str| header.iter().position(|h| h.starts_with(name)).unwrap();
    let (ctime, ck, cf) = (col("time"), col("E_K"), col("force"));
    let (ct, cbot) = (col("top_force_axial"), col("bottom_force_axial"));
    let rows = &sim.rows;
    // Impulse of the net axial tool force F_top + F_bot (trapezoids on the rows) from the
    // first row with F > 0.1 F_max to the peak, its absolute counterpart, and the
    // largest E_K there.
    let first = rows[..peak]
        .iter()
        .position(|r| r[cf] > 0.1 * f_max)
        .unwrap();
    let (mut impulse, mut impulse_abs, mut ek_max) = (0.0, 0.0, rows[first][ck]);
    for w in rows[first..=peak].windows(2) {
        let dt = w[1][ctime] - w[0][ctime];
        let (n0, n1) = (w[0][ct] + w[0][cbot], w[1][ct] + w[1][cbot]);
        impulse += 0.5 * (n0 + n1) * dt;
        impulse_abs += 0.5 * (n0.abs() + n1.abs()) * dt;
        ek_max = ek_max.max(w[1][ck]);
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
    let bound = 2.0 * (2.0 * mass * ek_max).sqrt();
    eprintln!(
        "pre-peak impulse of F_top + F_bot {impulse:.3e} N s (int |.| dt {impulse_abs:.3e}); momentum bound {bound:.3e} N s"
    );
    assert!(impulse.abs() < bound);
}

/// The coarse counterpart of configs/sphere_crush_poles.toml (the shipped config with
/// h = 0.15 mm and the pole zones scaled with it: 50 um spacing within 120 um of each
/// pole; 720 tets, 1,280 CIEs, platens closing at 0.2 m/s): the criteria of the
/// reference crush, all of them: a load drop past the peak, |balance| < 1 % of E_W,
/// E_K < 10 % of E_int before the peak, and the platens within 2 % of each other from
/// 0.1 F_max to the peak (the bound; measured 0.43 %, where the uniform Gmsh
/// coarse mesh above gives 6.5 %: a regression in the contact or the refinement would
/// show here).
#[test]
fn coarse_pole_refined_crush_keeps_its_platens_within_two_percent() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/sphere_crush_poles.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let coarse = text
        .replace("mesh = { h = 75e-6,", "mesh = { h = 150e-6,")
        .replace(
            "size = 25e-6, radius = 60e-6",
            "size = 50e-6, radius = 120e-6",
        );
    assert_ne!(coarse, text);
    let scene = fdem_core::scene::load_str(&coarse, &path, &common::registry()).unwrap();
    let (mesh, _) = grain_mesh(&scene).unwrap();
    let (model, report) = build_model(&scene, &mesh).unwrap();
    assert_eq!((report.tets, report.cies), (720, 1280));
    let mut sim = Simulation::new(&scene, model, report).unwrap();
    assert_eq!(sim.run(&mut NoObserver).unwrap(), StopReason::Breakage);
    let b = sim.breakage();
    assert!(b[0].broken, "stress criterion: {b:?}");
    let f = figures(&sim, b[0].row.unwrap());
    eprintln!(
        "F_max {:.4} N; steps {}; worst |balance|/E_W {:.4}; worst E_K/E_int before peak {:.4}; worst platen asymmetry {:.4}",
        f.f_max, sim.step, f.worst_balance, f.worst_qs, f.worst_sym
    );
    assert!(f.worst_balance < 0.01);
    assert!(f.worst_qs < 0.1);
    assert!(f.worst_sym < 0.02);
}
