//! Hertz over 1-10 um: a continuum quartz sphere (d = 1 mm) squeezed between two rigid
//! frictionless platens, against F = (sqrt(2)/3) E/(1-nu^2) sqrt(R) D^1.5.
//!
//! ```text
//! cargo run --release --example hertz_sphere -- [options]
//!   --fine-size UM       element size in the refined pole zones [um]        (default 10)
//!   --fine-radius UM     radius of the refined zones around each pole [um]  (default 80)
//!   --growth G           size growth per unit distance beyond the radius [-] (default 1)
//!   --h UM               element size inside the sphere [um]                (default 200)
//!   --speed V            speed of each platen [m/s]                         (default 2)
//!   --ramp US            ramp time of the platens [us]                      (default 1)
//!   --penalty-scale S    multiplier on the default contact penalty [-]      (default 6)
//!   --viscosity B1       linear bulk viscosity [-]                          (default 0.1)
//!   --d-max UM           stop at this approach (rows up to it only) [um]    (default 10.5)
//!   --threads N          worker threads                                     (default 1)
//!   --out PATH           CSV of the table                       (default hertz_sphere.csv)
//!   --mesh-only          mesh, print the mesh figures and stop
//! ```
//!
//! Measured (docs/physics.md, "Hertz over 1-10 um"): the defaults (127,382 tets, 18,361
//! steps, 12 min at 1 thread on a shared 2-core machine) give F / F_Hertz = 0.990 (at
//! 1 m/s; 0.994 at the default 2 m/s) to 1.068 over D = 1-10 um. At `--penalty-scale 3`
//! the penalty's compliance softens the small approaches: 0.977 at 1 um (1 m/s) to 1.063;
//! `--fine-radius 60` 0.980 to 1.076; the test's mesh `--fine-radius 20` 1.03 to 1.14.
//!
//! The example lives in the `fdem` package (not in `fdem-core`) because it needs the
//! built-in laws of `fdem-plugins`, which depend on `fdem-core`; it uses only public API.
//!
//! Closed form (as in tests/physics_hertz.rs). Each platen contact is a sphere of radius
//! R on a rigid flat, E* = E / (1 - nu^2); the platens move symmetrically, so each contact
//! takes half of the relative travel D and F = (4/3) E* sqrt(R) (D/2)^1.5, with contact
//! radius a = sqrt(R D / 2) (50 um at D = 10 um).
//!
//! Mesh: the built-in mesher's graded split refinement (longest-edge bisection) around both
//! poles: `fine-size` within `fine-radius` of each pole, growing by `growth` per unit
//! distance beyond, `h` inside. The mesh is rotated so its highest node sits on +z (first
//! contact there); the mesh is symmetric through the centre, so the lowest node is then at
//! -z. `h_edge` in the table is the mean length of the surface edges whose midpoints lie in
//! the ring 0.75 a..1.25 a of the top pole: the element size that resolves the contact edge.
//!
//! The CSV (written atomically) has one row per approach D = 1, 1.5, 2, 3, ..., 10 um: the
//! force (mean of both platens), Hertz, their ratio, a, the distance from the axis of the
//! outermost surface node inside the top platen (`a_nodes`, below a by up to one edge),
//! h_edge, a / h_edge, the deepest penetration into the top platen (the penalty's
//! compliance: the force lost to it is at most about 1.5 pen / (D/2)), both platen forces and
//! their relative difference, E_K / E_int, the steps and wall time so far, and
//! the run's constants (tets, dt, mesh parameters) repeated on every row.

use fdem_core::mesh::{norm, sub, TetMesh};
use fdem_core::model::build_model;
use fdem_core::scene::load_str;
use fdem_core::scene::presets::{self, HertzSqueeze};
use fdem_core::solver::Simulation;
use fdem_core::study::charts::hertz_platens;
use fdem_core::{Error, Result};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Sphere radius [m].
const R: f64 = 0.5e-3;
/// Quartz Young's modulus [Pa].
const E: f64 = 94.4e9;
/// Quartz Poisson's ratio [-].
const NU: f64 = 0.118;
/// Approaches reported [m].
const TARGETS: [f64; 11] = [
    1e-6, 1.5e-6, 2e-6, 3e-6, 4e-6, 5e-6, 6e-6, 7e-6, 8e-6, 9e-6, 10e-6,
];

/// Command-line options (lengths in SI after parsing).
#[derive(Debug, Clone)]
struct Options {
    fine_size: f64,
    fine_radius: f64,
    growth: f64,
    h: f64,
    speed: f64,
    ramp: f64,
    penalty_scale: f64,
    viscosity: f64,
    d_max: f64,
    threads: usize,
    out: PathBuf,
    mesh_only: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            fine_size: 10e-6,
            fine_radius: 80e-6,
            growth: 1.0,
            h: 200e-6,
            speed: 2.0,
            ramp: 1e-6,
            penalty_scale: 6.0,
            viscosity: 0.1,
            d_max: 10.5e-6,
            threads: 1,
            out: PathBuf::from("hertz_sphere.csv"),
            mesh_only: false,
        }
    }
}

fn bad(msg: String) -> Error {
    Error::Other(format!(
        "hertz_sphere: {msg} (see the doc comment of examples/hertz_sphere.rs)"
    ))
}

/// A positive finite number from `value` of option `name`, times `unit`.
fn positive(name: &str, value: Option<String>, unit: f64) -> Result<f64> {
    let v = value.ok_or_else(|| bad(format!("option {name} needs a value")))?;
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x * unit),
        _ => Err(bad(format!(
            "option {name} = {v:?} must be a positive finite number"
        ))),
    }
}

fn parse_args(mut args: impl Iterator<Item = String>) -> Result<Options> {
    let mut o = Options::default();
    let um = 1e-6;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--fine-size" => o.fine_size = positive(&a, args.next(), um)?,
            "--fine-radius" => o.fine_radius = positive(&a, args.next(), um)?,
            "--growth" => o.growth = positive(&a, args.next(), 1.0)?,
            "--h" => o.h = positive(&a, args.next(), um)?,
            "--speed" => o.speed = positive(&a, args.next(), 1.0)?,
            "--ramp" => o.ramp = positive(&a, args.next(), um)?,
            "--penalty-scale" => o.penalty_scale = positive(&a, args.next(), 1.0)?,
            "--viscosity" => {
                let v = args.next();
                o.viscosity = match v.as_deref().map(str::parse::<f64>) {
                    Some(Ok(x)) if x.is_finite() && x >= 0.0 => x,
                    _ => {
                        return Err(bad(format!(
                            "option --viscosity = {:?} must be a finite number >= 0",
                            v.unwrap_or_default()
                        )))
                    }
                }
            }
            "--d-max" => o.d_max = positive(&a, args.next(), um)?,
            "--threads" => {
                let v = args.next();
                o.threads = match v.as_deref().map(str::parse::<usize>) {
                    Some(Ok(n)) if n > 0 => n,
                    _ => {
                        return Err(bad(format!(
                            "option --threads = {:?} must be a positive integer",
                            v.unwrap_or_default()
                        )))
                    }
                }
            }
            "--out" => {
                o.out = PathBuf::from(
                    args.next()
                        .ok_or_else(|| bad("option --out needs a path".into()))?,
                )
            }
            "--mesh-only" => o.mesh_only = true,
            other => return Err(bad(format!("unknown option {other:?}"))),
        }
    }
    if o.fine_size > o.h {
        return Err(bad(format!(
            "--fine-size = {} um must not exceed --h = {} um",
            o.fine_size * 1e6,
            o.h * 1e6
        )));
    }
    Ok(o)
}

/// Hertz force of the two-platen squeeze at approach `d` [m] -> [N].
fn hertz(d: f64) -> f64 {
    hertz_platens(E, NU, R, d)
}

/// Hertz contact radius at approach `d` [m] -> [m].
fn contact_radius(d: f64) -> f64 {
    (R * d / 2.0).sqrt()
}

/// The graded sphere of `presets::graded_sphere` (highest surface node on +z).
/// Returns the mesh and its minimum dihedral angle [deg].
fn graded_sphere(o: &Options) -> Result<(TetMesh, f64)> {
    let clock = Instant::now();
    let (m, q) = presets::graded_sphere(R, o.fine_size, o.fine_radius, o.growth, o.h)?;
    println!(
        "mesh: {} tets, {} nodes, min dihedral {:.1} deg, max dihedral {:.1} deg, \
         min radius ratio {:.3}, volume error {:.3} %, {:.2} s",
        q.tets,
        q.nodes,
        q.min_dihedral_deg,
        q.max_dihedral_deg,
        q.min_radius_ratio,
        100.0 * q.volume_error,
        clock.elapsed().as_secs_f64()
    );
    let low = m
        .points
        .iter()
        .cloned()
        .min_by(|a, b| a[2].total_cmp(&b[2]))
        .unwrap_or([0.0, 0.0, -R]);
    println!(
        "after rotation: lowest node {:.3} um from the z axis, at z = -R + {:.3} um",
        (low[0] * low[0] + low[1] * low[1]).sqrt() * 1e6,
        (low[2] + R) * 1e6
    );
    Ok((m, q.min_dihedral_deg))
}

/// Mean length of the top-cap surface edges whose midpoints lie at a distance from the
/// z axis within [r0, r1) [m]; NaN when there is none.
fn ring_edge(m: &TetMesh, r0: f64, r1: f64) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for t in &m.triangles {
        for e in 0..3 {
            let (p, q) = (m.points[t[e]], m.points[t[(e + 1) % 3]]);
            let c = [
                0.5 * (p[0] + q[0]),
                0.5 * (p[1] + q[1]),
                0.5 * (p[2] + q[2]),
            ];
            let rc = (c[0] * c[0] + c[1] * c[1]).sqrt();
            if c[2] > 0.0 && rc >= r0 && rc < r1 {
                sum += norm(&sub(&p, &q));
                n += 1;
            }
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// One row of the table, sampled when the travel first reaches a target.
#[derive(Debug, Clone, Copy)]
struct Row {
    d: f64,
    force: f64,
    top: f64,
    bottom: f64,
    quasi_static: f64,
    /// Distance from the z axis of the outermost surface node inside the top platen [m].
    a_nodes: f64,
    /// Deepest penetration of a surface node into the top platen [m].
    penetration: f64,
    step: u64,
    wall: f64,
}

/// The top platen's contact: (largest distance from the z axis of a surface node inside
/// tool 0, deepest penetration) [m].
fn top_contact(sim: &Simulation) -> (f64, f64) {
    let m = &sim.model;
    let tool = &m.tools[0];
    let (mut a, mut pen) = (0.0f64, 0.0f64);
    for &i in &m.surface_nodes {
        let x = m.x[i as usize];
        let (g, _) = tool.gap(&x);
        if g < 0.0 {
            a = a.max((x[0] * x[0] + x[1] * x[1]).sqrt());
            pen = pen.max(-g);
        }
    }
    (a, pen)
}

fn scene_text(o: &Options) -> String {
    HertzSqueeze {
        youngs_modulus: E,
        poisson_ratio: NU,
        density: 2650.0,
        speed: o.speed,
        ramp: o.ramp,
        penalty_scale: o.penalty_scale,
        viscosity: o.viscosity,
        travel: o.d_max,
        threads: Some(o.threads),
    }
    .toml()
}

fn main() -> std::process::ExitCode {
    match run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The whole example: parse, mesh, run, print and write the table.
fn run() -> Result<()> {
    let o = parse_args(std::env::args().skip(1))?;
    // Simulation::step runs on the calling thread's rayon pool: make the global pool the
    // requested size too (the machine is shared).
    rayon::ThreadPoolBuilder::new()
        .num_threads(o.threads)
        .build_global()
        .map_err(|e| Error::Other(format!("cannot start {} worker threads: {e}", o.threads)))?;
    println!(
        "Hertz sphere: R = {} mm, fine size {:.2} um within {:.2} um of the poles, growth {}, \
         h {:.1} um; platens {} m/s each (ramp {:.2} us), penalty_scale {}, b1 {}, {} thread(s)",
        R * 1e3,
        o.fine_size * 1e6,
        o.fine_radius * 1e6,
        o.growth,
        o.h * 1e6,
        o.speed,
        o.ramp * 1e6,
        o.penalty_scale,
        o.viscosity,
        o.threads
    );
    let (mesh, min_dihedral) = graded_sphere(&o)?;
    let h_edge: Vec<f64> = TARGETS
        .iter()
        .map(|&d| {
            let a = contact_radius(d);
            ring_edge(&mesh, 0.75 * a, 1.25 * a)
        })
        .collect();
    if o.mesh_only {
        for (d, h) in TARGETS.iter().zip(&h_edge) {
            let a = contact_radius(*d);
            println!(
                "D = {:4.1} um: a = {:5.1} um, h_edge = {:5.2} um, a / h_edge = {:5.2}",
                d * 1e6,
                a * 1e6,
                h * 1e6,
                a / h
            );
        }
        return Ok(());
    }
    let registry = std::sync::Arc::new(fdem_plugins::builtin_registry());
    let scene = load_str(&scene_text(&o), Path::new("hertz_sphere.toml"), &registry)?;
    let (model, report) = build_model(&scene, &mesh)?;
    let tets = model.tets.len();
    let mut sim = Simulation::new(&scene, model, report)?;
    let dt = sim.dt;
    println!(
        "time step {:.4e} s (critical {:.4e} s, limited by {}; solids {:.3e}, contact {:.3e})",
        dt,
        sim.dt_report.critical,
        sim.dt_report.limited_by,
        sim.dt_report.solids,
        sim.dt_report.contact
    );
    let estimate = ((o.d_max / (2.0 * o.speed) + 0.5 * o.ramp) / dt).ceil();
    println!("about {estimate:.0} steps");

    let axial = |sim: &Simulation, i: usize| {
        let (f, a) = (sim.model.tools[i].force, sim.axis);
        f[0] * a[0] + f[1] * a[1] + f[2] * a[2]
    };
    let mut rows: Vec<Row> = Vec::with_capacity(TARGETS.len());
    let clock = Instant::now();
    let (mut d_prev, mut f_prev, mut top_prev, mut bot_prev) = (0.0, 0.0, 0.0, 0.0);
    let max_steps = (10.0 * estimate) as u64 + 1000;
    while sim.travel() < o.d_max {
        if sim.step > max_steps {
            return Err(Error::Other(format!(
                "hertz_sphere: travel {:.3e} m after {} steps, expected {:.3e} m",
                sim.travel(),
                sim.step,
                o.d_max
            )));
        }
        sim.step();
        let d = sim.travel();
        let f = sim.loading_force();
        let (top, bot) = (axial(&sim, 0), -axial(&sim, 1));
        if !f.is_finite() {
            return Err(Error::Other(format!(
                "hertz_sphere: non-finite force at step {} (travel {d:e} m)",
                sim.step
            )));
        }
        while rows.len() < TARGETS.len() && d >= TARGETS[rows.len()] {
            let target = TARGETS[rows.len()];
            let w = (target - d_prev) / (d - d_prev);
            let lerp = |a: f64, b: f64| a + w * (b - a);
            let (a_nodes, penetration) = top_contact(&sim);
            rows.push(Row {
                d: target,
                force: lerp(f_prev, f),
                top: lerp(top_prev, top),
                bottom: lerp(bot_prev, bot),
                quasi_static: sim.energies().quasi_static_ratio(),
                a_nodes,
                penetration,
                step: sim.step,
                wall: clock.elapsed().as_secs_f64(),
            });
            let r = rows[rows.len() - 1];
            println!(
                "  D = {:4.1} um: F / F_Hertz = {:.4}, contact nodes out to {:.1} um, \
                 penetration {:.3} um (step {}, {:.0} s)",
                r.d * 1e6,
                r.force / hertz(r.d),
                r.a_nodes * 1e6,
                r.penetration * 1e6,
                r.step,
                r.wall
            );
        }
        (d_prev, f_prev, top_prev, bot_prev) = (d, f, top, bot);
    }
    let wall = clock.elapsed().as_secs_f64();
    let e = sim.energies();

    println!(
        "\n| D [um] | F [N] | F_Hertz [N] | ratio | a [um] | a_nodes [um] | h_edge [um] | \
         a/h_edge | pen/(D/2) | (top-bottom)/F | E_K/E_int |"
    );
    println!("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    let header = "D_um,F_N,F_hertz_N,ratio,a_um,a_nodes_um,h_edge_um,a_over_h_edge,\
                  penetration_um,F_top_N,F_bottom_N,top_bottom_rel_diff,EK_over_Eint,step,\
                  wall_s,tets,dt_s,min_dihedral_deg,fine_size_um,fine_radius_um,growth,h_um,\
                  speed_m_s,penalty_scale,b1";
    let mut csv = format!("{header}\n");
    for (r, h) in rows.iter().zip(&h_edge) {
        let fh = hertz(r.d);
        let a = contact_radius(r.d);
        let rel = (r.top - r.bottom) / r.force;
        println!(
            "| {:4.1} | {:.4} | {:.4} | {:.4} | {:5.1} | {:5.1} | {:5.2} | {:5.2} | {:.4} | \
             {:+.2e} | {:.1e} |",
            r.d * 1e6,
            r.force,
            fh,
            r.force / fh,
            a * 1e6,
            r.a_nodes * 1e6,
            h * 1e6,
            a / h,
            r.penetration / (0.5 * r.d),
            rel,
            r.quasi_static
        );
        csv.push_str(&format!(
            "{},{:.6e},{:.6e},{:.6},{:.4},{:.4},{:.4},{:.4},{:.5},{:.6e},{:.6e},{:.4e},{:.4e},{},{:.2},{},{:.6e},{:.2},{},{},{},{},{},{},{}\n",
            r.d * 1e6,
            r.force,
            fh,
            r.force / fh,
            a * 1e6,
            r.a_nodes * 1e6,
            h * 1e6,
            a / h,
            r.penetration * 1e6,
            r.top,
            r.bottom,
            rel,
            r.quasi_static,
            r.step,
            r.wall,
            tets,
            dt,
            min_dihedral,
            o.fine_size * 1e6,
            o.fine_radius * 1e6,
            o.growth,
            o.h * 1e6,
            o.speed,
            o.penalty_scale,
            o.viscosity
        ));
    }
    let worst = rows
        .iter()
        .map(|r| r.force / hertz(r.d))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
            (lo.min(x), hi.max(x))
        });
    println!(
        "\n{tets} tets, min dihedral {min_dihedral:.1} deg, dt {dt:.4e} s, {} steps, \
         wall {wall:.1} s ({:.2} ms/step), E_K/E_int at the end {:.2e}, ratios {:.4}..{:.4}",
        sim.step,
        1e3 * wall / sim.step as f64,
        e.quasi_static_ratio(),
        worst.0,
        worst.1
    );
    fdem_core::io::atomic_write(&o.out, csv.as_bytes())?;
    println!("wrote {}", o.out.display());
    Ok(())
}
