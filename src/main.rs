//! The `fdem` command: subcommands only, no physics.
//!
//! Exit codes (stable, for scripts):
//! * 0: success;
//! * 2: bad input (usage, config, mesh, plugin);
//! * 3: the solver stopped a run (instability, energy balance, non-finite values);
//! * 4: an I/O error while writing results;
//! * 130: interrupted (SIGINT) after writing what was computed and a checkpoint
//!   (`fdem run CONFIG --restart` continues it; a second SIGINT quits at once).
//! * killed by SIGPIPE (141 in a shell) when the reader of stdout goes away
//!   (`fdem plugins | head`), as other Unix tools are; `fdem run`, `fdem study` and
//!   `fdem bench --series` instead finish and write their results, and drop what they
//!   cannot print.

mod bench;
mod bench_series;
mod callgrind;
mod chart_cmd;
mod commands;
mod ct_cmd;
mod study_cmd;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

/// Combined finite-discrete element simulation of brittle grain breakage.
#[derive(Parser)]
#[command(name = "fdem", version, about, long_about = None)]
struct Cli {
    /// Print nothing but errors.
    #[arg(short, long, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run an experiment from a TOML config.
    Run {
        /// The config file.
        config: PathBuf,
        /// Run directory (default: the config's `output.dir`, else runs/<config name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: the config's `solver.threads`, else all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Continue from the run directory's last checkpoint (the config and mesh must be
        /// those of the checkpointed run; only the thread count may change).
        #[arg(long)]
        restart: bool,
    },
    /// Validate a config and print the model, the stable time step and the cost estimate.
    Check {
        /// The config file.
        config: PathBuf,
    },
    /// Shape measures of a grain: a surface (.stl .obj .ply .off), a tet mesh, or a config.
    Shape {
        /// Surface file, mesh file or config (.toml).
        input: PathBuf,
        /// Loading directions spread by equal spherical angles (plus the 3 principal axes).
        #[arg(long, default_value_t = 30)]
        directions: usize,
        /// Write the full report (every vertex and diameter) as JSON here.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Length unit of a mesh or surface file: m, mm or um.
        #[arg(long, default_value = "m")]
        units: String,
    },
    /// Time the explicit step on the reference sphere crush (CIEs everywhere); with
    /// `--series`, on a size series of meshes (docs/bench.md).
    Bench {
        /// Grain mesh [m] (default data/meshes/sphere_h75um.msh).
        #[arg(long, conflicts_with_all = ["series", "child"])]
        mesh: Option<PathBuf>,
        /// Steps timed per thread count (default 1000). With --series: for a mesh of
        /// 6,041 tets; larger meshes run proportionally fewer, at least --min-steps.
        #[arg(long)]
        steps: Option<u64>,
        /// Untimed steps first, to get tool contact and CIE loading going (default 500;
        /// with --series 50, on every mesh).
        #[arg(long)]
        warmup: Option<u64>,
        /// Thread counts, comma-separated.
        #[arg(long, default_value = "1,2")]
        threads: String,
        /// Time every thread count this many times, alternating (1, 2, 1, 2, ...), and
        /// print the minimum, median and maximum: on a shared machine single runs move by
        /// tens of percent (not with --series).
        #[arg(long, default_value_t = 1, conflicts_with_all = ["series", "child"])]
        repeat: u32,
        /// Time the thread counts in lockstep: one simulation each, ROUNDS rounds of
        /// --steps steps (default 250) per thread count, and the speed-up of each round
        /// from its own pair of times, a fraction of a second apart (the scaling
        /// estimate that drifting load on a shared machine disturbs least).
        #[arg(long, value_name = "ROUNDS", conflicts_with_all = ["series", "child", "repeat"])]
        paired: Option<u32>,
        /// Time the size series (Gmsh reference, ellipsoid, built-in-mesher spheres with
        /// 1x, 8x and 64x the tets), each mesh in its own process; print the tables and
        /// the growth exponent, write bench_series.csv and bench_growth.csv.
        #[arg(long)]
        series: bool,
        /// With --series: only these meshes (comma-separated: gmsh-1mm, ellipsoid,
        /// sphere-1x, sphere-8x, sphere-64x).
        #[arg(long, requires = "series")]
        only: Option<String>,
        /// With --series: directory of the CSVs.
        #[arg(long, default_value = "runs/bench", requires = "series")]
        out: PathBuf,
        /// With --series: run each mesh under `valgrind --tool=callgrind` and report the
        /// instructions per timed step (profiles in OUT/callgrind; --threads 1).
        #[arg(long, requires = "series")]
        callgrind: bool,
        /// With --series: fewest timed steps on a large mesh.
        #[arg(long, default_value_t = 20)]
        min_steps: u64,
        /// Measure one series mesh in this process and print its result as JSON (what
        /// --series runs per mesh; also for profilers such as valgrind).
        #[arg(long, hide = true, conflicts_with = "series")]
        child: Option<String>,
        /// Run the hot loops in their baseline x86-64 versions, not AVX-512 or AVX (the
        /// same bits; to time what the SIMD versions buy). Not with --series.
        #[arg(long, conflicts_with = "series")]
        baseline_isa: bool,
    },
    /// Run a study (a base scene plus variations) case by case, in parallel, resumable;
    /// then write its report.
    Study {
        /// The study config file.
        config: PathBuf,
        /// Study directory (default: the study's `dir`, else runs/<study name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Cases run at the same time (default: cores / threads-per-case).
        #[arg(long)]
        jobs: Option<usize>,
        /// Run only every n-th case, starting at case i (1-based): `--shard i/n`.
        #[arg(long)]
        shard: Option<String>,
        /// Worker threads of each case.
        #[arg(long, default_value_t = 1)]
        threads_per_case: usize,
        /// Expand and validate every case, print them, run nothing.
        #[arg(long)]
        check: bool,
        /// Run in a directory holding results of a different study config.
        #[arg(long)]
        force: bool,
        /// Run failed cases again.
        #[arg(long)]
        retry_failed: bool,
        /// Do not write the report after running.
        #[arg(long)]
        no_report: bool,
    },
    /// Charts of a finished study: speed-accuracy, stability map, mesh dependence (CSV,
    /// SVG, PNG; see docs/charts.md).
    Chart {
        /// speed-accuracy, stability, mesh-dependence or all.
        #[arg(value_enum)]
        kind: chart_cmd::Kind,
        /// The study directory.
        dir: PathBuf,
        /// Output folder (default: DIR/charts).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Build the report of a study directory (merging every finished case under it).
    Report {
        /// The study directory.
        dir: PathBuf,
    },
    /// CT scan to grain: filter, segment, surface, SH fit; writes the intermediate results
    /// (filtered and label slices, STL surfaces, SH coefficients, a JSON report per grain).
    Ct {
        /// A config whose grain is `[grain.ct]`, or an image: a folder of TIFF slices, a
        /// multi-page TIFF or a raw volume's .toml header.
        input: PathBuf,
        /// Output folder.
        #[arg(long)]
        out: PathBuf,
        /// Voxel edge of an image, with its unit (e.g. "3.3 um") or in metres.
        #[arg(long)]
        voxel: Option<String>,
        /// Grey threshold: "otsu" (default) or a grey value.
        #[arg(long)]
        threshold: Option<String>,
        /// Which grain: "largest" (default), "all" or a voxel "i,j,k".
        #[arg(long)]
        pick: Option<String>,
        /// Median filter half-width per slice [voxels] (default 1; 0: none).
        #[arg(long)]
        median: Option<usize>,
        /// SH fit degree (default 15).
        #[arg(long)]
        sh_degree: Option<usize>,
        /// Largest accepted radial fit error or fold depth, relative to the mean radius
        /// (default 0.1).
        #[arg(long)]
        max_error: Option<f64>,
    },
    /// List every law (built-in and from the config's plugins) with its parameters.
    Plugins {
        /// Also load the plugins named in this config.
        #[arg(long)]
        config: Option<PathBuf>,
    },
}

/// What a write to a pipe whose reader went away does.
///
/// Commands that print as they go (`fdem plugins | head`) end quietly on it, as Unix
/// tools do: Rust's runtime ignores SIGPIPE, so such a write returns EPIPE and
/// `println!` panics with a backtrace; with the default disposition the process ends on
/// the signal instead (`fdem shape` writes its `--out` file before it prints).
/// `fdem run`, `fdem study` and `fdem bench --series` keep it ignored: they print with
/// writes whose failure is dropped (`commands::say`, `commands::say_err`), so a closed
/// stdout or stderr can neither end them before their results are written nor make
/// them panic.
#[cfg(unix)]
fn sigpipe(default: bool) {
    let disposition = if default {
        libc::SIG_DFL
    } else {
        libc::SIG_IGN
    };
    // SAFETY: `signal` with SIG_DFL or SIG_IGN installs no handler; it runs in `main`
    // before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, disposition);
    }
}

#[cfg(not(unix))]
fn sigpipe(_default: bool) {}

fn main() -> ExitCode {
    // The default first, for clap's help and errors too.
    sigpipe(true);
    let cli = Cli::parse();
    if matches!(
        cli.command,
        Command::Run { .. } | Command::Study { .. } | Command::Bench { series: true, .. }
    ) {
        sigpipe(false);
    }
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(if cli.quiet {
        "error"
    } else {
        "warn"
    }))
    .init();
    let result = match cli.command {
        Command::Run {
            config,
            out,
            threads,
            restart,
        } => commands::run(&config, out, threads, restart, cli.quiet),
        Command::Check { config } => commands::check(&config),
        Command::Shape {
            input,
            directions,
            out,
            units,
        } => commands::shape(&input, directions, out.as_deref(), &units),
        Command::Bench {
            mesh,
            steps,
            warmup,
            threads,
            repeat,
            paired,
            series,
            only,
            out,
            min_steps,
            callgrind,
            child,
            baseline_isa,
        } => {
            fdem_core::isa::set_baseline_only(baseline_isa);
            let plan = bench_series::StepPlan {
                steps: steps.unwrap_or(1000),
                min_steps,
                warmup: warmup.unwrap_or(50),
            };
            if let Some(name) = child {
                bench_series::child(&name, &threads, &plan)
            } else if series {
                bench_series::run_series(&bench_series::SeriesArgs {
                    threads,
                    plan,
                    only,
                    out,
                    callgrind,
                })
            } else if let Some(rounds) = paired {
                let (steps, warmup) = (steps.unwrap_or(250), warmup.unwrap_or(500));
                bench::paired(mesh, steps, warmup, &threads, rounds)
            } else {
                let (steps, warmup) = (steps.unwrap_or(1000), warmup.unwrap_or(500));
                bench::bench(mesh, steps, warmup, &threads, repeat)
            }
        }
        Command::Study {
            config,
            out,
            jobs,
            shard,
            threads_per_case,
            check,
            force,
            retry_failed,
            no_report,
        } => study_cmd::study(
            study_cmd::StudyArgs {
                config,
                out,
                jobs,
                shard,
                threads_per_case,
                check,
                force,
                retry_failed,
                no_report,
            },
            cli.quiet,
        ),
        Command::Chart { kind, dir, out } => chart_cmd::chart(kind, &dir, out, cli.quiet),
        Command::Report { dir } => study_cmd::report(&dir, cli.quiet),
        Command::Plugins { config } => commands::plugins(config.as_deref()),
        Command::Ct {
            input,
            out,
            voxel,
            threshold,
            pick,
            median,
            sh_degree,
            max_error,
        } => ct_cmd::ct(
            &input,
            &out,
            &ct_cmd::CtArgs {
                voxel,
                threshold,
                pick,
                median,
                sh_degree,
                max_error,
            },
        ),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(commands::exit_code(&e))
        }
    }
}
