//! `fdem bench --series`: the cost of the step against the mesh size.
//!
//! The series times the bench scene of [`crate::bench`] (CIEs on every interior facet,
//! the reference laws, two platens, fragment contact at its default: on) on
//!
//! * `gmsh-1mm`: the reference Gmsh sphere (`data/meshes/sphere_h75um.msh`, 6,041 tets),
//!   reported on its own;
//! * `ellipsoid`: the 2.6 x 1.3 x 0.65 mm ellipsoid of `configs/ellipsoid_platens.toml`
//!   (built-in mesher, h = 0.15 mm), loaded along its smallest dimension;
//! * `sphere-1x`, `sphere-8x`, `sphere-64x`: the 1 mm sphere from the built-in mesher at
//!   h = 0.075, 0.0375 and 0.01875 mm. Halving h gives 8 times the tets, and the growth
//!   exponent of the cost is measured on these three only, so that every size of the fit
//!   comes from the same mesher.
//!
//! Each mesh runs in a child process of the same binary (`fdem bench --child NAME`), so
//! the peak resident memory (VmHWM) of that child is the memory of that mesh alone: mesh
//! generation, model build and one simulation at a time (each thread count builds a fresh
//! simulation on the same mesh). The child prints one JSON line on stdout; the parent
//! prints the tables and writes `bench_series.csv` and `bench_growth.csv`.

use crate::bench;
use fdem_core::error::{Error, Result};
use fdem_core::model::grain_mesh;
use fdem_core::scene::{load_str, Scene};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// Tets of the reference Gmsh sphere: `--steps` is the timed step count for a mesh of
/// this size.
pub const REFERENCE_TETS: usize = 6041;

/// Prefix of the child's result line on stdout.
const JSON_PREFIX: &str = "fdem-bench-series: ";

/// Role of a mesh in the series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// The Gmsh reference mesh (reported separately).
    Gmsh,
    /// Another shape (reported, not in the growth fit).
    Shape,
    /// A size of the built-in-mesher series (enters the growth fit).
    Series,
}

impl Family {
    fn label(self) -> &'static str {
        match self {
            Family::Gmsh => "gmsh",
            Family::Shape => "shape",
            Family::Series => "series",
        }
    }
}

/// Where a series grain comes from (lengths in metres).
#[derive(Debug, Clone, PartialEq)]
pub enum GrainSource {
    /// A mesh file of the source tree (relative to the working directory, else to the
    /// source tree).
    File(&'static str),
    /// The built-in sphere generator.
    Sphere {
        /// Diameter [m].
        diameter: f64,
        /// Icosphere level of the surface (20 4^k triangles).
        subdivisions: u32,
        /// Element size at the surface [m].
        h: f64,
    },
    /// The built-in ellipsoid generator.
    Ellipsoid {
        /// Full principal lengths along x, y, z [m].
        dimensions: [f64; 3],
        /// Icosphere level of the surface (20 4^k triangles).
        subdivisions: u32,
        /// Element size at the surface [m].
        h: f64,
    },
}

/// One mesh of the series.
#[derive(Debug, Clone, PartialEq)]
pub struct SeriesMesh {
    /// Name used on the command line and in the CSV.
    pub name: &'static str,
    /// Role in the series.
    pub family: Family,
    /// Intended tet count relative to `sphere-1x` (series meshes only).
    pub nominal_ratio: Option<f64>,
    /// Grain source.
    pub source: GrainSource,
}

/// Element size of `sphere-1x` [m] (that of the reference Gmsh mesh).
const H_REF: f64 = 7.5e-5;

/// The meshes of the series, in the order they are run.
pub fn series() -> Vec<SeriesMesh> {
    let sphere = |name, ratio: f64, subdivisions| SeriesMesh {
        name,
        family: Family::Series,
        nominal_ratio: Some(ratio),
        source: GrainSource::Sphere {
            diameter: 1e-3,
            subdivisions,
            // Tets grow as h^-3: ratio r needs h / r^(1/3).
            h: H_REF / ratio.cbrt(),
        },
    };
    vec![
        SeriesMesh {
            name: "gmsh-1mm",
            family: Family::Gmsh,
            nominal_ratio: None,
            source: GrainSource::File(bench::DEFAULT_MESH),
        },
        SeriesMesh {
            name: "ellipsoid",
            family: Family::Shape,
            nominal_ratio: None,
            source: GrainSource::Ellipsoid {
                dimensions: [2.6e-3, 1.3e-3, 0.65e-3],
                subdivisions: 3,
                h: 1.5e-4,
            },
        },
        // The surface level follows h (surface triangles about as fine as the mesh), as a
        // user refining the grain would set it.
        sphere("sphere-1x", 1.0, 3),
        sphere("sphere-8x", 8.0, 4),
        sphere("sphere-64x", 64.0, 5),
    ]
}

/// Find a series mesh by name.
pub fn find(name: &str) -> Result<SeriesMesh> {
    series()
        .into_iter()
        .find(|m| m.name == name)
        .ok_or_else(|| {
            Error::Other(format!(
                "bench: no series mesh `{name}` (known: {})",
                names()
            ))
        })
}

fn names() -> String {
    series()
        .iter()
        .map(|m| m.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// Format a length [m] in mm for descriptions.
fn mm(v: f64) -> String {
    let s = format!("{:.5}", v * 1e3);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

impl SeriesMesh {
    /// One line saying what the mesh is.
    pub fn description(&self) -> String {
        match &self.source {
            GrainSource::File(p) => format!("Gmsh sphere 1 mm, h = 0.075 mm ({p})"),
            GrainSource::Sphere {
                diameter,
                subdivisions,
                h,
            } => format!(
                "built-in mesher sphere {} mm, h = {} mm, surface level {subdivisions}",
                mm(*diameter),
                mm(*h)
            ),
            GrainSource::Ellipsoid {
                dimensions: d,
                subdivisions,
                h,
            } => format!(
                "built-in mesher ellipsoid {} x {} x {} mm, h = {} mm, surface level {subdivisions}",
                mm(d[0]),
                mm(d[1]),
                mm(d[2]),
                mm(*h)
            ),
        }
    }

    /// Body of the `[grain]` section (TOML, metres).
    pub fn grain_toml(&self) -> String {
        match &self.source {
            GrainSource::File(p) => {
                let here = PathBuf::from(p);
                let path = if here.exists() {
                    here
                } else {
                    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
                };
                let s = toml::Value::String(path.display().to_string()).to_string();
                format!("mesh = {s}\nunits = \"m\"")
            }
            GrainSource::Sphere {
                diameter,
                subdivisions,
                h,
            } => format!(
                "generator = {{ type = \"sphere\", diameter = {diameter:e}, \
                 surface_subdivisions = {subdivisions}, mesh = {{ h = {h:e} }} }}"
            ),
            GrainSource::Ellipsoid {
                dimensions: d,
                subdivisions,
                h,
            } => format!(
                "generator = {{ type = \"ellipsoid\", dimensions = [{:e}, {:e}, {:e}], \
                 surface_subdivisions = {subdivisions}, mesh = {{ h = {h:e} }} }}",
                d[0], d[1], d[2]
            ),
        }
    }

    /// The bench scene on this grain with `threads` worker threads.
    pub fn scene(&self, threads: usize) -> Result<Scene> {
        let what = match self.source {
            GrainSource::Ellipsoid { .. } => "ellipsoid",
            _ => "sphere",
        };
        let text = bench::scene_text(what, &self.grain_toml(), threads);
        let registry = Arc::new(fdem_plugins::builtin_registry());
        load_str(
            &text,
            Path::new(&format!("bench-{}.toml", self.name)),
            &registry,
        )
    }
}

/// How many steps each mesh runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct StepPlan {
    /// Timed steps for a mesh of [`REFERENCE_TETS`] tets (at most this many on any mesh).
    pub steps: u64,
    /// Fewest timed steps on a large mesh.
    pub min_steps: u64,
    /// Untimed steps before timing, on every mesh.
    pub warmup: u64,
}

impl StepPlan {
    /// Reject a plan that times nothing.
    pub fn check(&self) -> Result<()> {
        if self.steps == 0 || self.min_steps == 0 {
            return Err(Error::Other(format!(
                "bench: --steps ({}) and --min-steps ({}) must be at least 1",
                self.steps, self.min_steps
            )));
        }
        Ok(())
    }

    /// Timed steps on a mesh of `tets` tets: `steps` scaled by `REFERENCE_TETS / tets`
    /// (the same work per mesh), clamped to `[min(min_steps, steps), steps]`.
    pub fn timed_steps(&self, tets: usize) -> u64 {
        let scaled = (self.steps as f64 * REFERENCE_TETS as f64 / tets.max(1) as f64).round();
        let lo = self.min_steps.min(self.steps);
        (scaled as u64).clamp(lo, self.steps)
    }
}

/// One thread count on one mesh.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThreadRun {
    /// Worker threads.
    pub threads: usize,
    /// Model build (`build_model`) on the generated mesh [s].
    pub build_s: f64,
    /// Simulation setup (`Simulation::new`: buffers, stable step, contact search) [s].
    pub setup_s: f64,
    /// Wall time per timed step [ms].
    pub ms_per_step: f64,
    /// CPU time of all threads per timed step [ms] (idle workers spin: for 1 thread only
    /// is it the cost of the step).
    pub cpu_ms_per_step: f64,
    /// (tets + CIEs) x steps / wall time [1/s].
    pub element_steps_per_s: f64,
    /// 1-minute load average before and after the timed steps.
    pub load_before: f64,
    /// See `load_before`.
    pub load_after: f64,
    /// State digest after warm-up and timed steps.
    pub digest: u64,
    /// Instructions per timed step (`--callgrind` only) [-].
    #[serde(default)]
    pub instructions_per_step: Option<f64>,
    /// Positions bit-identical to the first thread count's.
    pub identical: bool,
}

/// Everything measured on one mesh (the child's result).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshRun {
    /// Series name.
    pub name: String,
    /// Role in the series.
    pub family: Family,
    /// What the mesh is.
    pub description: String,
    /// Tets.
    pub tets: usize,
    /// Cohesive interface elements.
    pub cies: usize,
    /// Nodes of the FDEM model (4 per tet).
    pub nodes: usize,
    /// Nodes of the mesh (shared between tets).
    pub mesh_nodes: usize,
    /// Outer surface nodes of the model.
    pub surface_nodes: usize,
    /// Time step [s].
    pub dt: f64,
    /// Power-iteration sweeps of the full operator for the stable step (most of the
    /// setup time).
    #[serde(default)]
    pub dt_iterations: usize,
    /// Fragment contact on.
    pub fragment_contact: bool,
    /// Mesh generation (or reading) time [s].
    pub mesh_s: f64,
    /// Untimed steps.
    pub warmup: u64,
    /// Timed steps.
    pub steps: u64,
    /// Tool contacts active after the last run.
    pub tool_contacts: usize,
    /// Peak resident memory of the child process (VmHWM) [bytes].
    pub peak_bytes: Option<u64>,
    /// VmHWM of the child before the mesh was made [bytes] (the binary's own footprint).
    pub start_bytes: Option<u64>,
    /// One entry per thread count.
    pub runs: Vec<ThreadRun>,
}

/// 1-minute load average (NaN if the OS does not report it).
pub fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(f64::NAN)
}

/// Measure one mesh in this process (the child's work). Progress goes to stderr.
pub fn run_mesh(m: &SeriesMesh, threads: &[usize], plan: &StepPlan) -> Result<MeshRun> {
    let start_bytes = bench::peak_memory_bytes();
    let first = threads.first().copied().unwrap_or(1);
    let scene = m.scene(first)?;
    let t = Instant::now();
    let (mesh, _warnings) = grain_mesh(&scene)?;
    let mesh_s = t.elapsed().as_secs_f64();
    let steps = plan.timed_steps(mesh.tets.len());
    eprintln!(
        "{}: {} tets from {} in {:.2} s; {} warm-up + {} timed steps per thread count",
        m.name,
        mesh.tets.len(),
        m.description(),
        mesh_s,
        plan.warmup,
        steps
    );
    let mut reference_x: Option<Vec<[f64; 3]>> = None;
    let mut runs = Vec::new();
    let mut facts = None;
    // Under callgrind: count the timed steps only (crate::callgrind).
    let on_valgrind = crate::callgrind::running_on_valgrind();
    for &n in threads {
        let scene = m.scene(n)?;
        let t_build = Instant::now();
        let (model, report) = fdem_core::model::build_model(&scene, &mesh)?;
        let build_s = t_build.elapsed().as_secs_f64();
        let t_setup = Instant::now();
        let mut sim = fdem_core::solver::Simulation::new(&scene, model, report)?;
        let setup_s = t_setup.elapsed().as_secs_f64();
        sim.advance(plan.warmup);
        let load_before = load_average();
        let c0 = bench::cpu_seconds().unwrap_or(f64::NAN);
        let t0 = Instant::now();
        if on_valgrind {
            crate::callgrind::start();
        }
        sim.advance(steps);
        if on_valgrind {
            crate::callgrind::stop(&format!("{} threads {n} timed steps {steps}", m.name));
        }
        let wall = t0.elapsed().as_secs_f64();
        let cpu = bench::cpu_seconds().unwrap_or(f64::NAN) - c0;
        let load_after = load_average();
        let elements = sim.model.tets.len() + sim.model.cie_nodes.len();
        let identical = bench::same_as_first(&mut reference_x, &sim.model.x);
        let run = ThreadRun {
            threads: n,
            build_s,
            setup_s,
            ms_per_step: wall * 1e3 / steps as f64,
            cpu_ms_per_step: cpu * 1e3 / steps as f64,
            element_steps_per_s: elements as f64 * steps as f64 / wall,
            load_before,
            load_after,
            digest: bench::state_digest(&sim),
            identical,
            instructions_per_step: None,
        };
        eprintln!(
            "{}: {} thread(s): {:.3} ms/step, CPU {:.3} ms/step, load {:.2} -> {:.2}",
            m.name, n, run.ms_per_step, run.cpu_ms_per_step, load_before, load_after
        );
        runs.push(run);
        facts = Some((
            sim.model.tets.len(),
            sim.model.cie_nodes.len(),
            sim.model.n_nodes(),
            sim.model.surface_nodes.len(),
            sim.dt,
            sim.dt_report.iterations,
            sim.ws.fragment_contact.is_some(),
            sim.ws.contact_slots.iter().filter(|s| s.active).count(),
        ));
    }
    let (tets, cies, nodes, surface_nodes, dt, dt_iterations, fragment_contact, tool_contacts) =
        facts.ok_or_else(|| Error::Other("bench: no thread count given".into()))?;
    Ok(MeshRun {
        name: m.name.to_string(),
        family: m.family,
        description: m.description(),
        tets,
        cies,
        nodes,
        mesh_nodes: mesh.points.len(),
        surface_nodes,
        dt,
        dt_iterations,
        fragment_contact,
        mesh_s,
        warmup: plan.warmup,
        steps,
        tool_contacts,
        peak_bytes: bench::peak_memory_bytes(),
        start_bytes,
        runs,
    })
}

/// `fdem bench --child NAME`: measure one mesh, print its JSON line on stdout.
pub fn child(name: &str, threads: &str, plan: &StepPlan) -> Result<std::process::ExitCode> {
    let threads = bench::parse_threads(threads)?;
    plan.check()?;
    let m = find(name)?;
    let run = run_mesh(&m, &threads, plan)?;
    let json = serde_json::to_string(&run)
        .map_err(|e| Error::Other(format!("bench: cannot encode the result: {e}")))?;
    println!("{JSON_PREFIX}{json}");
    Ok(std::process::ExitCode::SUCCESS)
}

/// Run one mesh in a child process of this binary; with `callgrind = Some(dir)` under
/// `valgrind --tool=callgrind --instr-atstart=no`, the profile in `dir`, and the
/// instructions per timed step read back from it.
fn spawn_child(
    name: &str,
    threads: &str,
    plan: &StepPlan,
    callgrind: Option<&Path>,
) -> Result<MeshRun> {
    let exe = std::env::current_exe()
        .map_err(|e| Error::Other(format!("bench: cannot find the fdem binary: {e}")))?;
    let profile = callgrind.map(|d| d.join(format!("callgrind.{name}.out")));
    let mut cmd = match &profile {
        None => std::process::Command::new(&exe),
        Some(p) => {
            let dir = p.parent().unwrap_or(Path::new("."));
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
            let mut c = std::process::Command::new("valgrind");
            c.args(["-q", "--tool=callgrind", "--instr-atstart=no"])
                .arg(format!("--callgrind-out-file={}", p.display()))
                .arg(&exe);
            c
        }
    };
    let out = cmd
        .args(["bench", "--child", name, "--threads", threads])
        .args(["--steps", &plan.steps.to_string()])
        .args(["--min-steps", &plan.min_steps.to_string()])
        .args(["--warmup", &plan.warmup.to_string()])
        .stderr(std::process::Stdio::inherit())
        .output()
        .map_err(|e| {
            let what = if profile.is_some() {
                "valgrind"
            } else {
                "the fdem binary"
            };
            Error::Other(format!(
                "bench: cannot start {what} ({}): {e}",
                exe.display()
            ))
        })?;
    if !out.status.success() {
        return Err(Error::Other(format!(
            "bench: the child for `{name}` failed ({}; a signal 9 is usually the kernel's \
             out-of-memory killer)",
            out.status
        )));
    }
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout
        .lines()
        .rev()
        .find_map(|l| l.strip_prefix(JSON_PREFIX))
        .ok_or_else(|| Error::Other(format!("bench: the child for `{name}` printed no result")))?;
    let mut run: MeshRun = serde_json::from_str(line).map_err(|e| {
        Error::Other(format!(
            "bench: bad result from the child for `{name}`: {e}"
        ))
    })?;
    if let Some(p) = &profile {
        // Part k (file `<out>.k`) holds the timed steps of the k-th thread count.
        for (k, t) in run.runs.iter_mut().enumerate() {
            let part = PathBuf::from(format!("{}.{}", p.display(), k + 1));
            let text = std::fs::read_to_string(&part).map_err(|e| Error::io(&part, e))?;
            let ir = profile_instructions(&text).ok_or_else(|| {
                Error::Other(format!(
                    "bench: no `summary:` line in the callgrind profile {}",
                    part.display()
                ))
            })?;
            t.instructions_per_step = Some(ir as f64 / run.steps as f64);
        }
    }
    Ok(run)
}

/// The instruction count (`summary:` line, event Ir) of a callgrind profile's text.
pub fn profile_instructions(text: &str) -> Option<u64> {
    text.lines()
        .find_map(|l| l.strip_prefix("summary:"))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
}

fn mb(b: Option<u64>) -> String {
    b.map(|b| format!("{:.1}", b as f64 / 1e6))
        .unwrap_or_else(|| "n/a".into())
}

/// Speed-up of each run against the 1-thread run (else the first).
fn speedups(r: &MeshRun) -> Vec<f64> {
    let base = r
        .runs
        .iter()
        .find(|t| t.threads == 1)
        .or(r.runs.first())
        .map(|t| t.ms_per_step)
        .unwrap_or(f64::NAN);
    r.runs.iter().map(|t| base / t.ms_per_step).collect()
}

/// The table of one mesh, as printed.
pub fn mesh_table(r: &MeshRun) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "== {} ({}): {}", r.name, r.family.label(), r.description);
    let _ = writeln!(
        s,
        "   {} tets, {} CIEs, {} nodes ({} mesh nodes, {} surface); dt {:.4e} s ({} Lanczos iterations); fragment contact {}",
        r.tets,
        r.cies,
        r.nodes,
        r.mesh_nodes,
        r.surface_nodes,
        r.dt,
        r.dt_iterations,
        if r.fragment_contact { "on" } else { "off" }
    );
    let _ = writeln!(
        s,
        "   mesh {:.2} s; {} warm-up + {} timed steps; {} tool contacts active at the end",
        r.mesh_s, r.warmup, r.steps, r.tool_contacts
    );
    let _ = writeln!(
        s,
        "   peak memory {} MB (VmHWM of its own process; {} MB before meshing)",
        mb(r.peak_bytes),
        mb(r.start_bytes)
    );
    let counted = r.runs.iter().all(|t| t.instructions_per_step.is_some());
    if !counted {
        let _ = writeln!(
            s,
            "   {:>7}  {:>7}  {:>7}  {:>10}  {:>11}  {:>15}  {:>8}  {:>9}  {:>11}",
            "threads",
            "build s",
            "setup s",
            "ms/step",
            "CPU ms/step",
            "element-steps/s",
            "speed-up",
            "identical",
            "load 1 min"
        );
    }
    for (t, su) in r.runs.iter().zip(speedups(r)) {
        if let Some(ir) = t.instructions_per_step {
            let _ = writeln!(
                s,
                "   {:>7}  callgrind: {:.4e} instructions per step ({:.1} per element-step)",
                t.threads,
                ir,
                ir / (r.tets + r.cies) as f64
            );
            continue;
        }
        let _ = writeln!(
            s,
            "   {:>7}  {:>7.2}  {:>7.2}  {:>10.4}  {:>11.4}  {:>15.4e}  {:>8.2}  {:>9}  {:>5.2}-{:<5.2}",
            t.threads,
            t.build_s,
            t.setup_s,
            t.ms_per_step,
            t.cpu_ms_per_step,
            t.element_steps_per_s,
            su,
            if t.identical { "yes" } else { "NO" },
            t.load_before,
            t.load_after
        );
    }
    s
}

/// Growth exponent `ln(c_b / c_a) / ln(n_b / n_a)` of a cost `c` against a size `n`
/// (1 = linear); NaN when undefined.
pub fn exponent(n_a: f64, c_a: f64, n_b: f64, c_b: f64) -> f64 {
    (c_b / c_a).ln() / (n_b / n_a).ln()
}

/// Least-squares slope of `ln c` against `ln n` over `(n, c)` points (NaN with fewer
/// than two distinct sizes).
pub fn fitted_exponent(points: &[(f64, f64)]) -> f64 {
    let k = points.len() as f64;
    let (mut sx, mut sy) = (0.0, 0.0);
    for &(n, c) in points {
        sx += n.ln();
        sy += c.ln();
    }
    let (mx, my) = (sx / k, sy / k);
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for &(n, c) in points {
        sxx += (n.ln() - mx).powi(2);
        sxy += (n.ln() - mx) * (c.ln() - my);
    }
    sxy / sxx
}

/// One growth figure: from one series size to the next, or the fit over all of them.
#[derive(Debug, Clone, PartialEq)]
pub struct Growth {
    /// `pair` or `fit`.
    pub basis: &'static str,
    /// Worker threads.
    pub threads: usize,
    /// First mesh.
    pub from: String,
    /// Last mesh.
    pub to: String,
    /// Tet ratio last / first.
    pub tet_ratio: f64,
    /// Exponent of the wall time per step.
    pub wall: f64,
    /// Exponent of the CPU time per step.
    pub cpu: f64,
    /// Exponent of the instructions per step (NaN without `--callgrind`).
    pub instructions: f64,
}

/// Instructions per step of a run (NaN when not counted).
fn ir(t: &ThreadRun) -> f64 {
    t.instructions_per_step.unwrap_or(f64::NAN)
}

/// Growth exponents of the series meshes (family `Series`, in size order) for every
/// thread count they all ran.
pub fn growth(runs: &[MeshRun]) -> Vec<Growth> {
    let mut series: Vec<&MeshRun> = runs.iter().filter(|r| r.family == Family::Series).collect();
    series.sort_by_key(|r| r.tets);
    let mut out = Vec::new();
    if series.len() < 2 {
        return out;
    }
    let threads: Vec<usize> = series[0].runs.iter().map(|t| t.threads).collect();
    for n in threads {
        let at = |r: &MeshRun| r.runs.iter().find(|t| t.threads == n).cloned();
        let pts: Vec<(f64, ThreadRun)> = series
            .iter()
            .filter_map(|r| at(r).map(|t| (r.tets as f64, t)))
            .collect();
        if pts.len() != series.len() {
            continue;
        }
        for (w, pair) in series.windows(2).zip(pts.windows(2)) {
            out.push(Growth {
                basis: "pair",
                threads: n,
                from: w[0].name.clone(),
                to: w[1].name.clone(),
                tet_ratio: pair[1].0 / pair[0].0,
                wall: exponent(
                    pair[0].0,
                    pair[0].1.ms_per_step,
                    pair[1].0,
                    pair[1].1.ms_per_step,
                ),
                cpu: exponent(
                    pair[0].0,
                    pair[0].1.cpu_ms_per_step,
                    pair[1].0,
                    pair[1].1.cpu_ms_per_step,
                ),
                instructions: exponent(pair[0].0, ir(&pair[0].1), pair[1].0, ir(&pair[1].1)),
            });
        }
        if series.len() > 2 {
            let wall: Vec<(f64, f64)> = pts.iter().map(|(n, t)| (*n, t.ms_per_step)).collect();
            let cpu: Vec<(f64, f64)> = pts.iter().map(|(n, t)| (*n, t.cpu_ms_per_step)).collect();
            let ins: Vec<(f64, f64)> = pts.iter().map(|(n, t)| (*n, ir(t))).collect();
            out.push(Growth {
                basis: "fit",
                threads: n,
                from: series[0].name.clone(),
                to: series[series.len() - 1].name.clone(),
                tet_ratio: pts[pts.len() - 1].0 / pts[0].0,
                wall: fitted_exponent(&wall),
                cpu: fitted_exponent(&cpu),
                instructions: fitted_exponent(&ins),
            });
        }
    }
    out
}

/// The growth table, as printed.
pub fn growth_table(g: &[Growth]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "growth of the cost per step with size (built-in mesher spheres only): \
         exponent = ln(cost ratio) / ln(tet ratio), 1 = linear"
    );
    let _ = writeln!(
        s,
        "   {:>5}  {:>7}  {:>24}  {:>9}  {:>9}  {:>9}  {:>12}",
        "basis", "threads", "meshes", "tet ratio", "wall", "CPU", "instructions"
    );
    for r in g {
        let _ = writeln!(
            s,
            "   {:>5}  {:>7}  {:>24}  {:>9.2}  {:>9.3}  {:>9.3}  {:>12.3}",
            r.basis,
            r.threads,
            format!("{} -> {}", r.from, r.to),
            r.tet_ratio,
            r.wall,
            r.cpu,
            r.instructions
        );
    }
    let _ = writeln!(
        s,
        "   (under --callgrind only the instruction exponent means anything; otherwise CPU with 2+ \
         threads counts spinning idle workers and the 1-thread CPU exponent is the robust one)"
    );
    s
}

/// Header of `bench_series.csv`.
pub const SERIES_COLUMNS: [&str; 27] = [
    "mesh",
    "family",
    "description",
    "tets",
    "cies",
    "nodes",
    "mesh_nodes",
    "surface_nodes",
    "dt_s",
    "fragment_contact",
    "mesh_s",
    "build_s",
    "setup_s",
    "warmup_steps",
    "timed_steps",
    "threads",
    "ms_per_step",
    "cpu_ms_per_step",
    "element_steps_per_s",
    "instructions_per_step",
    "speedup",
    "peak_mb",
    "start_mb",
    "load1_before",
    "load1_after",
    "identical",
    "digest",
];

/// Header of `bench_growth.csv`.
pub const GROWTH_COLUMNS: [&str; 8] = [
    "basis",
    "threads",
    "from",
    "to",
    "tet_ratio",
    "exponent_wall",
    "exponent_cpu",
    "exponent_instructions",
];

fn opt_mb(b: Option<u64>) -> String {
    b.map(|b| format!("{:.3}", b as f64 / 1e6))
        .unwrap_or_default()
}

/// `bench_series.csv`: one row per mesh and thread count.
pub fn series_csv(runs: &[MeshRun]) -> String {
    let mut s = SERIES_COLUMNS.join(",");
    s.push('\n');
    for r in runs {
        for (t, su) in r.runs.iter().zip(speedups(r)) {
            let row = [
                r.name.clone(),
                r.family.label().to_string(),
                format!("\"{}\"", r.description.replace('"', "\"\"")),
                r.tets.to_string(),
                r.cies.to_string(),
                r.nodes.to_string(),
                r.mesh_nodes.to_string(),
                r.surface_nodes.to_string(),
                format!("{:e}", r.dt),
                r.fragment_contact.to_string(),
                format!("{:.4}", r.mesh_s),
                format!("{:.4}", t.build_s),
                format!("{:.4}", t.setup_s),
                r.warmup.to_string(),
                r.steps.to_string(),
                t.threads.to_string(),
                format!("{:.6}", t.ms_per_step),
                format!("{:.6}", t.cpu_ms_per_step),
                format!("{:.6e}", t.element_steps_per_s),
                t.instructions_per_step
                    .map(|v| format!("{v:.0}"))
                    .unwrap_or_default(),
                format!("{:.4}", su),
                opt_mb(r.peak_bytes),
                opt_mb(r.start_bytes),
                format!("{:.2}", t.load_before),
                format!("{:.2}", t.load_after),
                t.identical.to_string(),
                format!("{:016x}", t.digest),
            ];
            s.push_str(&row.join(","));
            s.push('\n');
        }
    }
    s
}

/// `bench_growth.csv`: one row per growth figure.
pub fn growth_csv(g: &[Growth]) -> String {
    let mut s = GROWTH_COLUMNS.join(",");
    s.push('\n');
    for r in g {
        let _ = writeln!(
            s,
            "{},{},{},{},{:.6},{:.6},{:.6},{:.6}",
            r.basis, r.threads, r.from, r.to, r.tet_ratio, r.wall, r.cpu, r.instructions
        );
    }
    s
}

/// Arguments of `fdem bench --series`.
pub struct SeriesArgs {
    /// Thread counts, e.g. `1,2`.
    pub threads: String,
    /// Steps.
    pub plan: StepPlan,
    /// Only these meshes (comma-separated names); all when `None`.
    pub only: Option<String>,
    /// Output directory of the CSVs.
    pub out: PathBuf,
    /// Run every child under callgrind (profiles in `out/callgrind`) and report
    /// instructions per step instead of times.
    pub callgrind: bool,
}

/// `fdem bench --series`: every mesh in its own child process, the tables, the growth
/// exponents and the CSVs.
pub fn run_series(args: &SeriesArgs) -> Result<std::process::ExitCode> {
    let threads = bench::parse_threads(&args.threads)?;
    args.plan.check()?;
    if args.callgrind && threads != [1] {
        return Err(Error::Other(format!(
            "bench: --callgrind counts the instructions of one worker thread: use --threads 1 \
             (got --threads {})",
            args.threads
        )));
    }
    let profiles = args.callgrind.then(|| args.out.join("callgrind"));
    let meshes: Vec<SeriesMesh> = match &args.only {
        None => series(),
        Some(list) => list
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(find)
            .collect::<Result<_>>()?,
    };
    if meshes.is_empty() {
        return Err(Error::Other(format!(
            "bench: --only names no mesh (known: {})",
            names()
        )));
    }
    say(format_args!(
        "bench series: {} mesh(es), threads {}, {} warm-up steps, timed steps {} x {} / tets (at least {}); load at start {:.2}",
        meshes.len(),
        args.threads,
        args.plan.warmup,
        args.plan.steps,
        REFERENCE_TETS,
        args.plan.min_steps.min(args.plan.steps),
        load_average()
    ));
    let mut runs = Vec::new();
    let mut failed = Vec::new();
    for m in &meshes {
        match spawn_child(m.name, &args.threads, &args.plan, profiles.as_deref()) {
            Ok(r) => {
                say(format_args!("{}", mesh_table(&r).trim_end_matches('\n')));
                runs.push(r);
            }
            Err(e) => {
                say(format_args!("== {}: FAILED: {e}", m.name));
                failed.push(m.name);
            }
        }
    }
    let g = growth(&runs);
    if !g.is_empty() {
        say(format_args!("{}", growth_table(&g).trim_end_matches('\n')));
    }
    let series_path = args.out.join("bench_series.csv");
    let growth_path = args.out.join("bench_growth.csv");
    fdem_core::io::atomic_write(&series_path, series_csv(&runs).as_bytes())?;
    fdem_core::io::atomic_write(&growth_path, growth_csv(&g).as_bytes())?;
    say(format_args!(
        "wrote {} and {}",
        series_path.display(),
        growth_path.display()
    ));
    if !failed.is_empty() {
        return Err(Error::Other(format!(
            "bench: {} failed: {}",
            if failed.len() == 1 {
                "a mesh"
            } else {
                "meshes"
            },
            failed.join(", ")
        )));
    }
    if runs.iter().flat_map(|r| &r.runs).any(|t| !t.identical) {
        return Err(Error::Other(
            "results differ between thread counts: the step is not deterministic".into(),
        ));
    }
    Ok(std::process::ExitCode::SUCCESS)
}

/// Print one line on stdout, dropping it if stdout is gone: `fdem bench --series` keeps
/// SIGPIPE ignored (see `main`), so a closed pipe neither ends it before its CSVs are
/// written nor makes it panic. (This file is also compiled into the benches, without
/// `commands`, hence its own copy of `commands::say`.)
fn say(line: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{line}");
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A cost c = a n^p gives back p exactly, pairwise and fitted (closed form; the
    /// tolerance covers the rounding of three logarithms, ~1e-15 relative each).
    #[test]
    fn exponent_of_a_power_law() {
        let cost = |n: f64| 0.37 * n.powf(1.2);
        let (a, b) = (6041.0, 48_328.0);
        assert!((exponent(a, cost(a), b, cost(b)) - 1.2).abs() < 1e-12);
        let pts: Vec<(f64, f64)> = [7760.0, 62_080.0, 496_640.0]
            .iter()
            .map(|&n| (n, cost(n)))
            .collect();
        assert!((fitted_exponent(&pts) - 1.2).abs() < 1e-12);
        // Linear cost: exponent 1.
        assert!((exponent(10.0, 2.0, 80.0, 16.0) - 1.0).abs() < 1e-12);
    }

    /// The step plan keeps the work per mesh constant (steps x tets), within the clamp.
    #[test]
    fn timed_steps_scale_with_size() {
        let p = StepPlan {
            steps: 1000,
            min_steps: 20,
            warmup: 200,
        };
        assert_eq!(p.timed_steps(REFERENCE_TETS), 1000);
        assert_eq!(p.timed_steps(8 * REFERENCE_TETS), 125);
        // 1000 / 64 = 15.6: raised to the minimum.
        assert_eq!(p.timed_steps(64 * REFERENCE_TETS), 20);
        // Smaller meshes never run more than `steps`.
        assert_eq!(p.timed_steps(REFERENCE_TETS / 3), 1000);
        // steps == min_steps: exactly that many on every mesh (the callgrind recipe).
        let q = StepPlan {
            steps: 100,
            min_steps: 100,
            warmup: 100,
        };
        for tets in [100, REFERENCE_TETS, 500_000] {
            assert_eq!(q.timed_steps(tets), 100);
        }
        assert!(q.check().is_ok());
        let none = StepPlan { steps: 0, ..q };
        assert!(none
            .check()
            .unwrap_err()
            .to_string()
            .contains("--steps (0)"));
    }

    /// Split one CSV line on commas outside double quotes.
    fn fields(line: &str) -> Vec<String> {
        let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
        for c in line.chars() {
            match c {
                '"' => quoted = !quoted,
                ',' if !quoted => out.push(std::mem::take(&mut cur)),
                _ => cur.push(c),
            }
        }
        out.push(cur);
        out
    }

    fn fake_run(name: &str, family: Family, tets: usize, ms: [f64; 2]) -> MeshRun {
        let t = |threads, ms: f64| ThreadRun {
            threads,
            build_s: 0.25,
            setup_s: 0.5,
            ms_per_step: ms,
            cpu_ms_per_step: ms * threads as f64,
            element_steps_per_s: 3.0 * tets as f64 / (ms * 1e-3),
            load_before: 1.0,
            load_after: 1.5,
            digest: 0xabc,
            identical: true,
            instructions_per_step: Some(1.5e4 * tets as f64),
        };
        MeshRun {
            name: name.into(),
            family,
            description: "ellipsoid 2.6 x 1.3 x 0.65 mm, h = 0.15 mm".into(),
            tets,
            cies: 2 * tets,
            nodes: 4 * tets,
            mesh_nodes: tets / 5,
            surface_nodes: tets / 3,
            dt: 1e-8,
            dt_iterations: 400,
            fragment_contact: true,
            mesh_s: 0.1,
            warmup: 200,
            steps: 100,
            tool_contacts: 4,
            peak_bytes: Some(50_000_000),
            start_bytes: Some(3_000_000),
            runs: vec![t(1, ms[0]), t(2, ms[1])],
        }
    }

    /// Every CSV row has the header's columns (the description, which holds commas, is
    /// quoted) and carries the run's figures; the speed-up is ms(1) / ms(n).
    #[test]
    fn series_csv_columns() {
        let runs = [
            fake_run("ellipsoid", Family::Shape, 2000, [1.0, 0.6]),
            fake_run("sphere-1x", Family::Series, 8000, [2.0, 1.25]),
        ];
        let csv = series_csv(&runs);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines.len(), 1 + 4);
        assert_eq!(fields(lines[0]), SERIES_COLUMNS.to_vec());
        let col = |name: &str| SERIES_COLUMNS.iter().position(|c| *c == name).unwrap();
        for l in &lines[1..] {
            assert_eq!(fields(l).len(), SERIES_COLUMNS.len(), "{l}");
        }
        let r = fields(lines[4]);
        assert_eq!(r[col("mesh")], "sphere-1x");
        assert_eq!(r[col("family")], "series");
        assert_eq!(r[col("tets")], "8000");
        assert_eq!(r[col("threads")], "2");
        assert_eq!(r[col("speedup")], "1.6000");
        assert_eq!(r[col("peak_mb")], "50.000");
        assert_eq!(r[col("description")], runs[1].description);
    }

    /// Growth uses the series meshes only (the shape is left out), pairwise and fitted;
    /// for exactly linear costs every exponent is 1 (closed form).
    #[test]
    fn growth_uses_series_meshes_only() {
        let runs = [
            fake_run("ellipsoid", Family::Shape, 2000, [9.0, 9.0]),
            fake_run("sphere-8x", Family::Series, 64_000, [16.0, 10.0]),
            fake_run("sphere-1x", Family::Series, 8000, [2.0, 1.25]),
            fake_run("sphere-64x", Family::Series, 512_000, [128.0, 80.0]),
        ];
        let g = growth(&runs);
        // 2 pairs + 1 fit, for each of 2 thread counts.
        assert_eq!(g.len(), 6);
        assert_eq!(
            (g[0].from.as_str(), g[0].to.as_str()),
            ("sphere-1x", "sphere-8x")
        );
        assert_eq!(g[2].basis, "fit");
        for r in &g {
            assert!(
                (r.wall - 1.0).abs() < 1e-12 && (r.cpu - 1.0).abs() < 1e-12,
                "{r:?}"
            );
            assert!((r.instructions - 1.0).abs() < 1e-12, "{r:?}");
        }
        let csv = growth_csv(&g);
        assert_eq!(csv.lines().next(), Some(GROWTH_COLUMNS.join(",").as_str()));
        assert_eq!(csv.lines().count(), 7);
    }

    /// The instruction count is read from the `summary:` line of a callgrind part (the
    /// header layout of valgrind 3.19's callgrind output, as written by a DUMP_STATS_AT
    /// request), not from `totals:` or any other line.
    #[test]
    fn callgrind_summary() {
        let text = "# callgrind format\nversion: 1\ncreator: callgrind-3.19.0\npid: 31783\n\
                    cmd:  fdem bench --child gmsh-1mm\npart: 1\n\ndesc: I1 cache: \n\
                    desc: Trigger: Client Request: gmsh-1mm threads 1 timed steps 20\n\n\
                    positions: line\nevents: Ir\nsummary: 306892744\n\n\
                    fl=(1) ???\nfn=(1) 0x0000000000025090\n0 12\ntotals: 1\n";
        assert_eq!(profile_instructions(text), Some(306_892_744));
        assert_eq!(profile_instructions("events: Ir\ntotals: 5\n"), None);
    }

    /// Series names are unique and `find` rejects an unknown one with the known names.
    #[test]
    fn series_names() {
        let s = series();
        let mut n: Vec<_> = s.iter().map(|m| m.name).collect();
        n.sort_unstable();
        n.dedup();
        assert_eq!(n.len(), s.len());
        let e = find("sphere-3x").unwrap_err().to_string();
        assert!(e.contains("sphere-3x") && e.contains("sphere-64x"), "{e}");
    }
}

#[cfg(test)]
mod mesh_tests {
    use super::*;

    fn tets_of(name: &str) -> usize {
        let m = find(name).unwrap_or_else(|e| panic!("{e}"));
        let scene = m.scene(1).unwrap_or_else(|e| panic!("{e}"));
        let (mesh, _) = grain_mesh(&scene).unwrap_or_else(|e| panic!("{e}"));
        mesh.tets.len()
    }

    /// The built-in-mesher spheres have about 8 and 64 times the tets of `sphere-1x`
    /// (measured: 7,760, 59,920 and 510,480 tets, ratios 7.72 and 65.8). The band is
    /// +-10 %: the growth exponent is computed from the actual counts, so the band only
    /// guards that the sizes stay what their names say (the mesher's layers are whole
    /// shells and whole icosphere levels, so the counts cannot hit 8^k exactly); a ratio
    /// 10 % off moves ln(ratio) by ln 1.1 / ln 8 = 4.6 % of a size step.
    #[test]
    fn series_tet_ratios() {
        let base = tets_of("sphere-1x") as f64;
        for (name, nominal) in [("sphere-8x", 8.0), ("sphere-64x", 64.0)] {
            let m = find(name).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(m.nominal_ratio, Some(nominal));
            assert!(matches!(m.source, GrainSource::Sphere { .. }));
            let ratio = tets_of(name) as f64 / base;
            assert!(
                (ratio / nominal - 1.0).abs() < 0.10,
                "{name}: {ratio:.2} x the tets of sphere-1x, meant {nominal}"
            );
        }
    }
}
