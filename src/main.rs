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
mod commands;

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
        Command::Plugins { config } => commands::plugins(config.as_deref()),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(commands::exit_code(&e))
        }
    }
}
