//! `fdem bench`: time the explicit step on the reference scene.
//!
//! The scene is the reference crush of `configs/sphere_crush.toml` built in code: a
//! grain mesh (default the 1 mm sphere at 0.075 mm), CIEs on every interior facet, the
//! reference quartz and bilinear parameters, two flat platens closing at 0.2 m/s each.
//! For each thread count a fresh simulation is advanced `warmup` steps (so tool contact
//! is active and the CIE laws see loading), then `steps` steps are timed. The final
//! positions of every thread count are compared bit for bit with the first one.

use fdem_core::error::{Error, Result};
use fdem_core::mesh::TetMesh;
use fdem_core::model::{build_model, grain_mesh};
use fdem_core::scene::{load_str, Scene};
use fdem_core::solver::Simulation;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Default mesh, relative to the working directory (falls back to the source tree).
pub const DEFAULT_MESH: &str = "data/meshes/sphere_h75um.msh";

/// The reference scene text (`configs/sphere_crush.toml` without outputs and criteria)
/// on `mesh` (metres) with `threads` worker threads.
pub fn reference_scene_text(mesh: &Path, threads: usize) -> String {
    let mesh = toml::Value::String(mesh.display().to_string()).to_string();
    scene_text("sphere", &format!("mesh = {mesh}\nunits = \"m\""), threads)
}

/// The reference scene text with `grain` as the body of the `[grain]` section (TOML
/// lines, lengths in metres) and `what` naming the grain in the title: the same
/// material, CIEs on every interior facet, laws, platens and solver settings as
/// [`reference_scene_text`], whatever the grain.
pub fn scene_text(what: &str, grain: &str, threads: usize) -> String {
    format!(
        r#"
title = "bench: {what} between flat platens, CIEs everywhere"
[grain]
{grain}
[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.118
[cohesive]
region = "all"
[cohesive.law]
type = "bilinear"
k_n = 9.44e13
k_s = 4.22e13
k_t = 4.22e13
g_nc = 100.0
g_sc = 200.0
initiation = {{ type = "max_nominal_stress", n_max = 25.3e6, s_max = 12.6e6, t_max = 12.6e6 }}
mixed_mode = {{ type = "bk", eta = 2.0 }}
[contact.law]
type = "penalty_coulomb"
friction = 0.5
[[tools]]
name = "top"
shape = {{ type = "platen", normal = [0, 0, -1] }}
motion = {{ type = "ramp", velocity = [0, 0, -0.2], ramp_time = 2e-6 }}
[[tools]]
name = "bottom"
shape = {{ type = "platen", normal = [0, 0, 1] }}
motion = {{ type = "ramp", velocity = [0, 0, 0.2], ramp_time = 2e-6 }}
[solver]
safety_factor = 0.9
threads = {threads}
end = {{ travel = 60e-6 }}
[output]
snapshots = false
"#
    )
}

/// Parse the reference scene on `mesh` with `threads` worker threads.
pub fn reference_scene(mesh: &Path, threads: usize) -> Result<Scene> {
    let registry = Arc::new(fdem_plugins::builtin_registry());
    load_str(
        &reference_scene_text(mesh, threads),
        Path::new("bench.toml"),
        &registry,
    )
}

/// Build a ready-to-step simulation of `scene`.
pub fn simulation(scene: &Scene) -> Result<Simulation<'_>> {
    let (mesh, _warnings) = grain_mesh(scene)?;
    simulation_on(scene, &mesh)
}

/// Build a ready-to-step simulation of `scene` on an already built grain `mesh` [m]
/// (the scene's own grain source is not read).
pub fn simulation_on<'s>(scene: &'s Scene, mesh: &TetMesh) -> Result<Simulation<'s>> {
    let (model, report) = build_model(scene, mesh)?;
    Simulation::new(scene, model, report)
}

/// Resolve the mesh argument: as given, else the default in the working directory or,
/// failing that, in the source tree.
pub fn mesh_path(mesh: Option<PathBuf>) -> PathBuf {
    mesh.unwrap_or_else(|| {
        let here = PathBuf::from(DEFAULT_MESH);
        if here.exists() {
            here
        } else {
            Path::new(env!("CARGO_MANIFEST_DIR")).join(DEFAULT_MESH)
        }
    })
}

/// Peak resident memory of this process (VmHWM) [bytes], if the OS reports it.
pub fn peak_memory_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Are `x` the same bits as the positions of the first run (kept in `first`, which the
/// first call fills and answers true)?
pub fn same_as_first(first: &mut Option<Vec<[f64; 3]>>, x: &[[f64; 3]]) -> bool {
    match first {
        None => {
            *first = Some(x.to_vec());
            true
        }
        Some(f) => f
            .iter()
            .zip(x)
            .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits)),
    }
}

/// CPU time used so far by all threads of this process [s] (from the scheduler's
/// per-thread run times), if the OS reports it.
pub fn cpu_seconds() -> Option<f64> {
    let mut ns: u64 = 0;
    for t in std::fs::read_dir("/proc/self/task").ok()? {
        let p = t.ok()?.path().join("schedstat");
        let s = std::fs::read_to_string(p).ok()?;
        ns += s.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// FNV-1a digest of the bits of the positions and velocities: equal digests mean
/// bit-identical states (to compare thread counts, builds and versions).
pub fn state_digest(sim: &Simulation) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for p in sim.model.x.iter().chain(&sim.model.v) {
        for c in p {
            for b in c.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    h
}

/// Time one fresh simulation on `n` threads: `warmup` untimed steps, then `steps` timed;
/// `first` prints the model and its state. The final positions are compared with the
/// first run's (`reference_x`).
fn time_one(
    mesh: &Path,
    n: usize,
    warmup: u64,
    steps: u64,
    first: bool,
    reference_x: &mut Option<Vec<[f64; 3]>>,
) -> Result<Timing> {
    let scene = reference_scene(mesh, n)?;
    let t_setup = Instant::now();
    let mut sim = simulation(&scene)?;
    let setup = t_setup.elapsed().as_secs_f64();
    sim.advance(warmup);
    sim.timing = Default::default();
    let c0 = cpu_seconds().unwrap_or(f64::NAN);
    let t0 = Instant::now();
    sim.advance(steps);
    let wall = t0.elapsed().as_secs_f64();
    let cpu = cpu_seconds().unwrap_or(f64::NAN) - c0;
    let elements = sim.model.tets.len() + sim.model.cie_nodes.len();
    if first {
        let active = sim.ws.contact_slots.iter().filter(|s| s.active).count();
        let damaged = sim
            .ws
            .cie_slots
            .iter()
            .filter(|s| s.damage.iter().any(|&d| d > 0.0))
            .count();
        let loaded = sim
            .cie_forces()
            .iter()
            .filter(|f| f.iter().any(|p| p.iter().any(|&v| v != 0.0)))
            .count();
        print_model(mesh, &sim, Some(setup));
        println!(
            "state         after {} steps: {} tool contacts active, {} CIEs carrying force, {} damaged",
            warmup + steps,
            active,
            loaded,
            damaged
        );
    }
    let identical = same_as_first(reference_x, &sim.model.x);
    Ok(Timing {
        threads: n,
        ms_per_step: wall * 1e3 / steps as f64,
        cpu_ms_per_step: cpu * 1e3 / steps as f64,
        element_steps_per_s: elements as f64 * steps as f64 / wall,
        digest: state_digest(&sim),
        identical,
        phases: sim.timing,
    })
}

/// The mesh, the instruction set of the hot loops and the model of a bench, with the
/// setup time when it was measured.
fn print_model(mesh: &Path, sim: &Simulation, setup: Option<f64>) {
    println!("mesh          {}", mesh.display());
    println!("hot loops     {}", fdem_core::isa::active());
    let setup = setup.map_or(String::new(), |s| format!("; setup {s:.2} s"));
    println!(
        "model         {} nodes, {} tets, {} CIEs, {} surface nodes; dt {:.4e} s{setup}",
        sim.model.n_nodes(),
        sim.model.tets.len(),
        sim.model.cie_nodes.len(),
        sim.model.surface_nodes.len(),
        sim.dt,
    );
}

/// The table of one run per thread count.
fn print_single(rows: &[Timing]) {
    let base = rows
        .iter()
        .find(|r| r.threads == 1)
        .map(|r| r.ms_per_step)
        .unwrap_or(rows[0].ms_per_step);
    println!(
        "{:>7}  {:>10}  {:>14}  {:>16}  {:>8}  {:>9}  {:>16}",
        "threads",
        "ms/step",
        "CPU ms/step",
        "element-steps/s",
        "speed-up",
        "identical",
        "state digest"
    );
    for r in rows {
        println!(
            "{:>7}  {:>10.4}  {:>14.4}  {:>16.4e}  {:>8.2}  {:>9}  {:>16x}",
            r.threads,
            r.ms_per_step,
            r.cpu_ms_per_step,
            r.element_steps_per_s,
            base / r.ms_per_step,
            if r.identical { "yes" } else { "NO" },
            r.digest
        );
    }
    println!("              ms/step is wall time (noisy on a shared machine); CPU ms/step sums all threads (idle workers spin, so it is not a scaling measure)");
}

/// `fdem bench --paired ROUNDS`: one simulation per thread count, advanced in lockstep.
/// After `warmup` untimed steps each, every round times `steps` steps of each simulation
/// in turn (the order reversed every other round), so the members of a round time the
/// same stretch of the loading within a fraction of a second of each other. A round's
/// speed-up is the ratio of its times: load on a shared host that drifts over seconds
/// slows both members of a pair alike and largely cancels in it, where the ratio of two
/// separate runs (`--repeat`) carries the drift between them. Prints ms per step and the
/// speed-up against one thread (else the first count) as minimum / quartiles / maximum
/// over the rounds; the final states must agree bit for bit.
pub fn paired(
    mesh: Option<PathBuf>,
    steps: u64,
    warmup: u64,
    threads: &str,
    rounds: u32,
) -> Result<std::process::ExitCode> {
    let threads = parse_plan(threads, steps)?;
    if rounds < 2 {
        return Err(Error::Other(format!(
            "--paired {rounds}: at least 2 rounds are needed for a spread"
        )));
    }
    let mesh = mesh_path(mesh);
    let scenes = threads
        .iter()
        .map(|&n| reference_scene(&mesh, n))
        .collect::<Result<Vec<_>>>()?;
    let mut sims = scenes.iter().map(simulation).collect::<Result<Vec<_>>>()?;
    for sim in &mut sims {
        sim.advance(warmup);
    }
    // ms[r][i]: round r, thread count threads[i].
    let mut ms = vec![vec![0.0; threads.len()]; rounds as usize];
    for (r, row) in ms.iter_mut().enumerate() {
        let mut order: Vec<usize> = (0..threads.len()).collect();
        if r % 2 == 1 {
            order.reverse();
        }
        for i in order {
            let t0 = Instant::now();
            sims[i].advance(steps);
            row[i] = t0.elapsed().as_secs_f64() * 1e3 / steps as f64;
        }
    }
    let mut reference_x = None;
    let identical: Vec<bool> = sims
        .iter()
        .map(|s| same_as_first(&mut reference_x, &s.model.x))
        .collect();
    print_model(&mesh, &sims[0], None);
    println!(
        "paired        {rounds} rounds of {steps} steps per thread count after {warmup} warm-up steps; {} steps in all per simulation",
        warmup + rounds as u64 * steps
    );
    let base = threads.iter().position(|&n| n == 1).unwrap_or(0);
    println!(
        "{:>7}  {:>10}  {:>40}  {:>11}  {:>16}  {:>9}  {:>16}",
        "threads",
        "ms/step med",
        "speed-up min / q1 / median / q3 / max",
        "ms/step min",
        "fastest speed-up",
        "identical",
        "state digest"
    );
    let base_fastest = quartiles(ms.iter().map(|r| r[base]).collect())[0];
    for (i, &n) in threads.iter().enumerate() {
        let t = quartiles(ms.iter().map(|r| r[i]).collect());
        let up = quartiles(ms.iter().map(|r| r[base] / r[i]).collect());
        println!(
            "{:>7}  {:>11.4}  {:>9.2} / {:>4.2} / {:>6.2} / {:>4.2} / {:>5.2}  {:>11.4}  {:>16.2}  {:>9}  {:>16x}",
            n,
            t[2],
            up[0],
            up[1],
            up[2],
            up[3],
            up[4],
            t[0],
            base_fastest / t[0],
            if identical[i] { "yes" } else { "NO" },
            state_digest(&sims[i])
        );
    }
    println!("              a round's speed-up is the ratio of its members' wall times, taken within a fraction of a second;");
    println!("              the fastest speed-up is the ratio of each thread count's fastest round (a shared host only adds time,");
    println!("              so the fastest round is the closest to the code's own cost; the median says what this host gave)");
    success_if_identical(identical.iter().all(|&b| b))
}

/// Success when every thread count ended in the same state, else the error that says
/// the step is not deterministic.
fn success_if_identical(identical: bool) -> Result<std::process::ExitCode> {
    if identical {
        Ok(std::process::ExitCode::SUCCESS)
    } else {
        Err(Error::Other(
            "results differ between thread counts: the step is not deterministic".into(),
        ))
    }
}

/// (minimum, lower quartile, median, upper quartile, maximum) of `v` (not empty), the
/// quartiles by linear interpolation between the sorted values (the median of an even
/// count is the mean of the middle two).
pub fn quartiles(mut v: Vec<f64>) -> [f64; 5] {
    v.sort_by(f64::total_cmp);
    let at = |p: f64| {
        let x = p * (v.len() - 1) as f64;
        let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
        v[lo] + (x - lo as f64) * (v[hi] - v[lo])
    };
    [at(0.0), at(0.25), at(0.5), at(0.75), at(1.0)]
}

/// (minimum, median, maximum) of `v` (not empty).
pub fn spread(v: Vec<f64>) -> (f64, f64, f64) {
    let q = quartiles(v);
    (q[0], q[2], q[4])
}

/// The table of repeated runs: ms per step and the speed-up against one thread of the
/// same repetition (or the first thread count), each as minimum / median / maximum.
fn print_repeated(runs: &[Vec<Timing>], threads: &[usize]) {
    let base = threads.iter().position(|&n| n == 1).unwrap_or(0);
    println!(
        "{:>7}  {:>26}  {:>20}  {:>9}  {:>16}   ({} runs each, alternating)",
        "threads",
        "ms/step min / median / max",
        "speed-up min / med / max",
        "identical",
        "state digest",
        runs.len()
    );
    for (i, &n) in threads.iter().enumerate() {
        let ms = spread(runs.iter().map(|r| r[i].ms_per_step).collect());
        let up = spread(
            runs.iter()
                .map(|r| r[base].ms_per_step / r[i].ms_per_step)
                .collect(),
        );
        let identical = runs.iter().all(|r| r[i].identical);
        println!(
            "{:>7}  {:>8.4} / {:>6.4} / {:>6.4}  {:>6.2} / {:>5.2} / {:>5.2}  {:>9}  {:>16x}",
            n,
            ms.0,
            ms.1,
            ms.2,
            up.0,
            up.1,
            up.2,
            if identical { "yes" } else { "NO" },
            runs[0][i].digest
        );
    }
    println!("              ms/step is wall time; the minimum is the least disturbed run on a shared machine");
}

/// The thread counts of `--threads`, with `--steps` checked (at least one step timed).
fn parse_plan(threads: &str, steps: u64) -> Result<Vec<usize>> {
    let threads = parse_threads(threads)?;
    if steps == 0 {
        return Err(Error::Other("--steps must be at least 1".into()));
    }
    Ok(threads)
}

/// Parse a thread list such as `1,2`.
pub fn parse_threads(list: &str) -> Result<Vec<usize>> {
    let mut out = Vec::new();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        match item.parse::<usize>() {
            Ok(n) if n > 0 => {
                fdem_core::solver::check_threads(n, "--threads")?;
                out.push(n)
            }
            _ => {
                return Err(Error::Other(format!(
                "--threads: `{item}` is not a positive thread count (expected a list such as 1,2)"
            )))
            }
        }
    }
    if out.is_empty() {
        return Err(Error::Other(
            "--threads: the list is empty (expected e.g. 1,2)".into(),
        ));
    }
    Ok(out)
}

/// One timed configuration.
struct Timing {
    threads: usize,
    ms_per_step: f64,
    cpu_ms_per_step: f64,
    element_steps_per_s: f64,
    digest: u64,
    identical: bool,
    /// Phase times of the timed steps (the simulation's own timers).
    phases: fdem_core::solver::phase_times::PhaseTimes,
}

/// `fdem bench`: print ms per step, element-steps per second, thread scaling and peak
/// memory for each thread count in `threads`; with `repeat` > 1, every thread count is
/// timed `repeat` times, alternating, and the minimum, median and maximum are printed.
pub fn bench(
    mesh: Option<PathBuf>,
    steps: u64,
    warmup: u64,
    threads: &str,
    repeat: u32,
) -> Result<std::process::ExitCode> {
    let threads = parse_plan(threads, steps)?;
    if repeat == 0 {
        return Err(Error::Other("--repeat must be at least 1".into()));
    }
    let mesh = mesh_path(mesh);
    let mut reference_x: Option<Vec<[f64; 3]>> = None;
    // runs[r][i]: repetition r of thread count threads[i].
    let mut runs: Vec<Vec<Timing>> = Vec::new();
    for _ in 0..repeat {
        let mut rows = Vec::new();
        for &n in &threads {
            let first = runs.is_empty() && rows.is_empty();
            rows.push(time_one(&mesh, n, warmup, steps, first, &mut reference_x)?);
        }
        runs.push(rows);
    }
    if repeat == 1 {
        print_single(&runs[0]);
    } else {
        print_repeated(&runs, &threads);
    }
    // Phases of each thread count's fastest run.
    let fastest: Vec<&Timing> = (0..threads.len())
        .map(|i| {
            runs.iter()
                .map(|r| &r[i])
                .min_by(|a, b| a.ms_per_step.total_cmp(&b.ms_per_step))
                .expect("at least one run")
        })
        .collect();
    println!(
        "{:>7}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}  {:>10}   (ms/step by phase, timed on the calling thread{})",
        "threads", "integrate", "insertion", "elements", "fragments", "assemble", "bookkeep",
        if repeat > 1 { "; of the fastest run; the integration itself is in assemble" } else { "; the integration itself is in assemble" }
    );
    for r in &fastest {
        let p = &r.phases;
        let ms = |t: f64| t * 1e3 / p.steps.max(1) as f64;
        println!(
            "{:>7}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}  {:>10.4}",
            r.threads,
            ms(p.integrate),
            ms(p.insertion_check),
            ms(p.element_forces),
            ms(p.fragment_contact),
            ms(p.assemble),
            ms(p.bookkeeping)
        );
    }
    match peak_memory_bytes() {
        Some(b) => println!("peak memory   {:.1} MB (VmHWM)", b as f64 / 1e6),
        None => println!("peak memory   unknown (no /proc/self/status)"),
    }
    success_if_identical(runs.iter().flatten().all(|r| r.identical))
}

#[cfg(test)]
mod tests {
    /// Minimum, median (the middle value, or the mean of the two middle values) and
    /// maximum, whatever the order of the runs.
    #[test]
    fn spread_of_runs() {
        use super::spread;
        assert_eq!(spread(vec![0.9, 0.7, 0.8]), (0.7, 0.8, 0.9));
        assert_eq!(spread(vec![4.0, 1.0, 3.0, 2.0]), (1.0, 2.5, 4.0));
        assert_eq!(spread(vec![0.5]), (0.5, 0.5, 0.5));
    }

    /// Quartiles by interpolation between order statistics: 1..=5 in any order gives
    /// exactly 1, 2, 3, 4, 5; four values put q1 a quarter of the way from the first to
    /// the second gap (1 + 0.75 (2 - 1) = 1.75), the median at the mean of the middle two.
    #[test]
    fn quartiles_of_rounds() {
        use super::quartiles;
        assert_eq!(
            quartiles(vec![5.0, 3.0, 1.0, 4.0, 2.0]),
            [1.0, 2.0, 3.0, 4.0, 5.0]
        );
        assert_eq!(
            quartiles(vec![4.0, 1.0, 3.0, 2.0]),
            [1.0, 1.75, 2.5, 3.25, 4.0]
        );
        assert_eq!(quartiles(vec![0.5]), [0.5; 5]);
    }
}
