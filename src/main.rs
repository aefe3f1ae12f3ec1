//! The `fdem` command: subcommands only, no physics.
//!
//! Exit codes (stable, for scripts):
//! * 0: success;
//! * 2: bad input (usage, config, mesh, plugin);
//! * 3: the solver stopped a run (instability, energy balance, non-finite values);
//! * 4: an I/O error while writing results;
//! * 130: interrupted (SIGINT) after writing what was computed and a checkpoint
//!   (`fdem run CONFIG --restart` continues it; a second SIGINT quits at once).

mod bench;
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
    /// Time the explicit step on the reference sphere crush (CIEs everywhere).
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
    Bench {
        /// Grain mesh [m] (default data/meshes/sphere_h75um.msh).
        #[arg(long)]
        mesh: Option<PathBuf>,
        /// Steps timed per thread count.
        #[arg(long, default_value_t = 1000)]
        steps: u64,
        /// Untimed steps first, to get tool contact and CIE loading going.
        #[arg(long, default_value_t = 500)]
        warmup: u64,
        /// Thread counts, comma-separated.
        #[arg(long, default_value = "1,2")]
        threads: String,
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

fn main() -> ExitCode {
    let cli = Cli::parse();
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
        } => bench::bench(mesh, steps, warmup, &threads),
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
