//! The subcommands.

use fdem_core::error::{Error, Result};
use fdem_core::laws::Registry;
use fdem_core::model::{build_model, grain_mesh};
use fdem_core::output::{summarize, RunWriter};
use fdem_core::scene::Loaded;
use fdem_core::solver::checkpoint::{self, Checkpoint, Fingerprint};
use fdem_core::solver::{Simulation, StopReason};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

/// Map an error to the documented exit code.
pub fn exit_code(e: &Error) -> u8 {
    match e {
        Error::Config { .. } | Error::Mesh { .. } | Error::Model(_) | Error::Plugin { .. } => 2,
        Error::Solver { .. } => 3,
        Error::Io { .. } => 4,
        Error::Other(_) => 2,
    }
}

fn registry() -> Arc<Registry> {
    Arc::new(fdem_plugins::builtin_registry())
}

fn load(config: &Path) -> Result<Loaded> {
    fdem_core::scene::load_with_plugins(config, fdem_plugins::builtin_registry())
}

fn fmt_count(n: usize) -> String {
    let s = n.to_string();
    let mut out = String::new();
    for (i, c) in s.chars().enumerate() {
        if i > 0 && (s.len() - i) % 3 == 0 {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// `fdem check`.
pub fn check(config: &Path) -> Result<ExitCode> {
    let Loaded { scene, plugins, .. } = load(config)?;
    let (mesh, warnings) = grain_mesh(&scene)?;
    let (model, report) = build_model(&scene, &mesh)?;
    for p in &plugins {
        println!(
            "plugin        {}",
            fdem_core::laws::dynamic::plugin_report(p)
                .lines()
                .next()
                .unwrap_or_default()
        );
    }
    let t0 = Instant::now();
    let sim = Simulation::new(&scene, model, report).map_err(|e| scene.setup_error(e))?;
    let setup = t0.elapsed().as_secs_f64();
    let r = &sim.build;
    let dt = &sim.dt_report;
    println!("config        {}", config.display());
    if !scene.title.is_empty() {
        println!("title         {}", scene.title);
    }
    for w in warnings.iter().chain(&r.warnings) {
        println!("warning       {w}");
    }
    println!(
        "mesh          {} nodes, {} tets, {} interior facets, {} surface triangles",
        fmt_count(r.mesh_nodes),
        fmt_count(r.tets),
        fmt_count(r.interior_facets),
        fmt_count(r.surface_faces)
    );
    println!(
        "model         {} nodes, {} tets, {} CIEs; volume {:.4e} m^3, mass {:.4e} kg, smallest tet height {:.3e} m",
        fmt_count(r.nodes),
        fmt_count(r.tets),
        fmt_count(r.cies),
        r.volume,
        r.mass,
        r.min_height
    );
    for t in &sim.model.tools {
        println!(
            "tool          {}: {:?}, motion {:?}",
            t.name, t.geometry, t.motion
        );
    }
    if let Some(d) = r.loading_distance {
        println!(
            "loading       distance d = {:.4e} m along {:?}",
            d,
            r.loading_axis.unwrap_or_default()
        );
    }
    println!(
        "time step     {:.4e} s used = {} x critical {:.4e} s, limited by {} (solids {:.3e} s, CIE springs {:.3e} s, contact {:.3e} s; textbook h sqrt(rho/M) = {:.3e} s)",
        dt.used, dt.safety_factor, dt.critical, dt.limited_by, dt.solids, dt.cohesive, dt.contact, dt.textbook_estimate
    );
    if let Some(b) = &sim.dt_before_contact {
        println!(
            "time step     {:.4e} s (= {} x critical {:.4e} s, limited by {}) until fragment contact can act (a CIE fails or a node comes within the search margin of a face), then the step above",
            b.used, b.safety_factor, b.critical, b.limited_by
        );
    }
    if dt.used > dt.critical {
        println!(
            "warning       the explicit time step {:.4e} s exceeds the computed limit {:.4e} s: the run will be unstable",
            dt.used, dt.critical
        );
    }
    match sim.estimated_steps() {
        Some(n) => {
            let per_step = estimate_step_seconds(&sim);
            println!(
                "steps         about {} (end condition {:?}); estimated wall time {:.1} s at {:.3} ms per step",
                fmt_count(n as usize),
                scene.solver.end,
                n as f64 * per_step,
                per_step * 1e3
            );
            if n > 10_000_000 {
                println!(
                    "warning       {} steps is very many: driven by the time step {:.3e} s (limited by {}) and the end condition {:?}",
                    fmt_count(n as usize), dt.used, dt.limited_by, scene.solver.end
                );
            }
        }
        None => println!(
            "steps         unknown in advance (end condition {:?})",
            scene.solver.end
        ),
    }
    println!("setup         {:.2} s (mesh, model, stable step)", setup);
    println!("ok");
    Ok(ExitCode::SUCCESS)
}

/// Time a few steps of a clone of the simulation to estimate the wall time per step.
fn estimate_step_seconds(sim: &Simulation) -> f64 {
    let mut probe = Simulation::new(sim.scene, sim.model.clone(), sim.build.clone());
    let Ok(p) = probe.as_mut() else {
        return f64::NAN;
    };
    let n = 20;
    let t0 = Instant::now();
    for _ in 0..n {
        p.step();
    }
    t0.elapsed().as_secs_f64() / n as f64
}

/// Print one line on stdout, dropping it if stdout is gone (a closed pipe): the summary
/// lines of `fdem run` and `fdem study`, which come after their results are written and
/// must not turn a finished run into a panic (see `main`'s SIGPIPE note).
pub fn say(line: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout().lock(), "{line}");
}

/// [`say`] on stderr: the progress lines of `fdem run`, which must not end a run either.
pub fn say_err(line: std::fmt::Arguments<'_>) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}

/// The flag set by SIGINT (ctrl-c), cleared for this run. The handler is installed once
/// per process; a second SIGINT while the first is being handled quits at once with 130.
fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    let flag = FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        if let Err(e) = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        }) {
            match e {
                // A study installs its own handler first and stops its cases itself.
                ctrlc::Error::MultipleHandlers => {
                    log::debug!("ctrl-c already handled by the caller ({e})")
                }
                _ => log::warn!(
                    "cannot install the ctrl-c handler ({e}): ctrl-c will not stop cleanly"
                ),
            }
        }
        flag
    });
    flag.store(false, Ordering::SeqCst);
    flag.clone()
}

/// `fdem run`: a fresh run, or with `restart` the continuation of the run directory's
/// last checkpoint.
pub fn run(
    config: &Path,
    out: Option<PathBuf>,
    threads: Option<usize>,
    restart: bool,
    quiet: bool,
) -> Result<ExitCode> {
    let Loaded {
        mut scene, plugins, ..
    } = load(config)?;
    if let Some(t) = threads {
        fdem_core::solver::check_threads(t, "--threads")?;
        scene.solver.threads = t;
    }
    let dir = out.or_else(|| scene.output.dir.clone()).unwrap_or_else(|| {
        let stem = config
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "run".into());
        PathBuf::from("runs").join(stem)
    });
    let (mesh, warnings) = grain_mesh(&scene)?;
    for w in &warnings {
        log::warn!("{w}");
    }
    let (model, report) = build_model(&scene, &mesh)?;
    let mut sim = Simulation::new(&scene, model, report).map_err(|e| scene.setup_error(e))?;
    sim.plugins = plugins;
    let writer = if restart {
        let path = checkpoint::latest_in(&dir)?;
        let ck = Checkpoint::read(&path)?;
        ck.ensure_matches(&Fingerprint::of(&sim)?, &path)?;
        let output = ck.output;
        ck.state
            .restore(&mut sim)
            .map_err(|e| Error::Other(format!("{}: {e}", path.display())))?;
        if !quiet {
            say_err(format_args!(
                "fdem: restarting from {} at step {} (t = {:.6e} s)",
                path.display(),
                sim.step,
                sim.time
            ));
        }
        RunWriter::resume(&dir, &scene, &sim, output)?
    } else {
        RunWriter::create(&dir, &scene)?
    };
    let mut writer = writer
        .with_interrupt(interrupt_flag())
        .with_snapshots(fdem_core::output::write_snapshot);
    let est = sim.estimated_steps();
    let bar = if quiet {
        None
    } else {
        let pb = indicatif::ProgressBar::new(1000);
        pb.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {percent:>3}% ETA {eta}",
            )
            .expect("valid template"),
        );
        // Only draw for runs that take longer than a second.
        pb.set_draw_target(indicatif::ProgressDrawTarget::hidden());
        Some(pb)
    };
    if let Some(pb) = bar.clone() {
        let start = Instant::now();
        writer = writer.with_progress(Box::new(move |f| {
            if start.elapsed().as_secs_f64() > 1.0 && pb.is_hidden() {
                pb.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            }
            pb.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
        }));
    }
    if !quiet {
        say_err(format_args!(
            "fdem: {} tets, {} CIEs, dt = {:.3e} s ({}), {} steps expected -> {}",
            sim.build.tets,
            sim.build.cies,
            sim.dt,
            sim.dt_now().limited_by,
            est.map(|n| n.to_string()).unwrap_or_else(|| "?".into()),
            dir.display()
        ));
    }
    let t0 = Instant::now();
    let result = sim.run(&mut writer);
    if let Some(pb) = &bar {
        pb.finish_and_clear();
    }
    let wall = t0.elapsed().as_secs_f64();
    let (reason, failure) = match result {
        Ok(r) => (r, None),
        Err(e) => (StopReason::Failed, Some(e)),
    };
    let summary = summarize(&sim, reason.clone(), wall);
    writer.write_summary(&summary)?;
    writer.write_fragments(&sim)?;
    if let Some(e) = failure {
        return Err(e);
    }
    if !quiet {
        say(format_args!(
            "stopped by {:?} after {} steps ({:.2} s wall, {:.3} ms/step): F_max = {:.4e} N at travel {:.4e} m, sigma_f = {:.4e} Pa, max stored elastic energy {:.4e} J, |balance| <= {:.2} % of E_W",
            reason,
            sim.step,
            wall,
            1e3 * wall / sim.step.max(1) as f64,
            summary.f_max,
            summary.travel_at_f_max,
            summary.sigma_f,
            summary.max_stored_elastic,
            100.0 * summary.max_balance_ratio
        ));
        let t = &sim.timing;
        let total = t.total().max(f64::MIN_POSITIVE);
        let pc = |x: f64| 100.0 * x / total;
        say(format_args!(
            "step time     {:.1} % integrate, {:.1} % insertion check, {:.1} % element forces, {:.1} % fragment contact, {:.1} % assemble, {:.1} % bookkeeping (of {:.2} s in steps; summary.json \"timing\")",
            pc(t.integrate),
            pc(t.insertion_check),
            pc(t.element_forces),
            pc(t.fragment_contact),
            pc(t.assemble),
            pc(t.bookkeeping),
            t.total()
        ));
        say(format_args!("results in {}", dir.display()));
        if reason == StopReason::Interrupted {
            say(format_args!(
                "interrupted: checkpoint {} written; continue with `fdem run {} --restart`",
                dir.join(checkpoint::FILE_NAME).display(),
                config.display()
            ));
        }
    }
    Ok(if reason == StopReason::Interrupted {
        ExitCode::from(130)
    } else {
        ExitCode::SUCCESS
    })
}

/// `fdem plugins`.
pub fn plugins(config: Option<&Path>) -> Result<ExitCode> {
    let (reg, plugins) = match config {
        Some(c) => {
            let l = load(c)?;
            (l.registry, l.plugins)
        }
        None => (registry(), Vec::new()),
    };
    for p in &plugins {
        println!("{}", fdem_core::laws::dynamic::plugin_report(p));
    }
    let mut last_kind = None;
    for info in reg.all_infos() {
        if last_kind != Some(info.kind) {
            println!("\n== {}s ==", info.kind.label());
            last_kind = Some(info.kind);
        }
        println!("\n{}  [{}]\n  {}", info.name, info.origin, info.summary);
        for (name, unit, default, doc) in &info.params {
            println!("    {name:<18} {unit:<7} default {default:<24} {doc}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `fdem shape`.
pub fn shape(input: &Path, directions: usize, out: Option<&Path>, units: &str) -> Result<ExitCode> {
    use fdem_core::geometry::report::{check_directions, MAX_DIRECTIONS};
    check_directions(directions, MAX_DIRECTIONS, "--directions")?;
    let scale = match units {
        "m" => 1.0,
        "mm" => 1e-3,
        "um" => 1e-6,
        other => {
            return Err(Error::Other(format!(
                "--units {other:?}: expected m, mm or um"
            )))
        }
    };
    let ext = input
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    let surface = match ext.as_str() {
        "stl" | "obj" | "ply" | "off" => fdem_core::io::read_surface(input, scale)?,
        "toml" => {
            let Loaded { scene, .. } = load(input)?;
            fdem_core::mesh::topology::boundary_surface(&grain_mesh(&scene)?.0)?
        }
        _ => {
            fdem_core::mesh::topology::boundary_surface(&fdem_core::io::read_mesh(input, scale)?.0)?
        }
    };
    let r = fdem_core::geometry::shape_report(&surface, directions);
    // The file first: a reader of stdout that goes away ends the printing (SIGPIPE).
    if let Some(p) = out {
        let json = serde_json::to_string_pretty(&r)
            .map_err(|e| Error::Other(format!("cannot serialize the shape report: {e}")))?;
        fdem_core::io::atomic_write(p, json.as_bytes())?;
    }
    println!("input                {}", input.display());
    println!(
        "surface              {} vertices, {} triangles",
        r.vertices, r.triangles
    );
    println!(
        "volume               {:.6e} m^3 (equivalent diameter {:.6e} m)",
        r.volume, r.equivalent_diameter
    );
    println!("surface area         {:.6e} m^2", r.surface_area);
    println!("mass centre          {:?} m", r.centre);
    println!(
        "principal dimensions {:.6e} {:.6e} {:.6e} m (elongation {:.4}, flatness {:.4})",
        r.principal_dimensions[0],
        r.principal_dimensions[1],
        r.principal_dimensions[2],
        r.elongation,
        r.flatness
    );
    for (k, a) in r.principal_axes.iter().enumerate() {
        println!(
            "principal axis {k}     [{:.5}, {:.5}, {:.5}]",
            a[0], a[1], a[2]
        );
    }
    println!(
        "curvedness           min {:.4e} mean {:.4e} max {:.4e} 1/m; Gauss-Bonnet check {:.9}",
        r.curvedness.min, r.curvedness.mean, r.curvedness.max, r.gauss_bonnet
    );
    println!(
        "diameters            {} vertex-antipodal diameters",
        r.diameters.len()
    );
    println!(
        "loading directions   (label, direction, contact vertices, distance d [m], k_com [1/m])"
    );
    for d in &r.directions {
        println!(
            "  {:<10} [{:+.4}, {:+.4}, {:+.4}]  {:>6} {:>6}  {:.6e}  {:.4e}",
            d.label,
            d.direction[0],
            d.direction[1],
            d.direction[2],
            d.vertex_a,
            d.vertex_b,
            d.distance,
            d.k_com
        );
    }
    if let Some(p) = out {
        println!("report written to {}", p.display());
    }
    Ok(ExitCode::SUCCESS)
}
