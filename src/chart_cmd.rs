//! `fdem chart`: speed-accuracy, stability and mesh-dependence charts of a finished study.

use fdem_core::error::Result;
use fdem_core::study::charts::{
    write_mesh_dependence, write_speed_accuracy, write_stability, Written,
};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Which chart (`all`: every one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Kind {
    /// Accuracy (peak force, initial stiffness, Hertz) against wall time, Pareto front.
    SpeedAccuracy,
    /// Stable / energy balance broken / quasi-static ratio exceeded / failed, per case.
    Stability,
    /// sigma_f and pattern against element size.
    MeshDependence,
    /// All three.
    All,
}

/// `fdem chart KIND STUDY_DIR [--out DIR]` (default out: STUDY_DIR/charts).
pub fn chart(kind: Kind, dir: &Path, out: Option<PathBuf>, quiet: bool) -> Result<ExitCode> {
    let out = out.unwrap_or_else(|| dir.join("charts"));
    let mut done: Vec<Written> = Vec::new();
    if matches!(kind, Kind::SpeedAccuracy | Kind::All) {
        done.push(write_speed_accuracy(dir, &out)?);
    }
    if matches!(kind, Kind::Stability | Kind::All) {
        done.push(write_stability(dir, &out)?);
    }
    if matches!(kind, Kind::MeshDependence | Kind::All) {
        done.push(write_mesh_dependence(dir, &out)?);
    }
    if !quiet {
        for w in &done {
            for n in &w.notes {
                println!("note: {n}");
            }
            for p in &w.csv {
                println!("wrote {}", p.display());
            }
            for p in &w.charts {
                println!("wrote {}.svg and .png", p.display());
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
