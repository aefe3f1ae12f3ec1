//! The run directory: everything a run leaves behind.
//!
//! | file | content |
//! | --- | --- |
//! | `scene.toml` | the scene exactly as run, every default filled in |
//! | `history.csv` | one row per output step, columns named with units |
//! | `summary.json` | peak force, travel at peak, sigma_f, energies, breakage verdicts, time step, model facts |
//! | `snapshots/` | mesh snapshots (VTU) and `snapshots.pvd` for ParaView |
//! | `fragments.csv` | one row per fragment at the end (columns with units) |
//! | `fragments/step_*.csv` | the same at the times and intervals of `[fragments]` |
//!
//! Files other than the streamed history are written atomically; the history is flushed
//! after every row, so a killed run keeps every row it reported.

mod snapshot;
mod summary;

pub use snapshot::write_snapshot;

pub use summary::{summarize, BreakageRecord, Summary};

use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::solver::{Observer, Simulation};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Writes snapshots of a simulation (the VTU writer plugs in here).
pub type SnapshotFn = fn(&Simulation, &Path) -> Result<()>;

/// An [`Observer`] that fills a run directory.
pub struct RunWriter {
    dir: PathBuf,
    history: Option<std::io::BufWriter<std::fs::File>>,
    snapshot: Option<SnapshotFn>,
    pvd: crate::io::PvdWriter,
    last_snapshot: Option<u64>,
    progress: Option<Box<dyn FnMut(f64) + Send>>,
    interrupt: Option<Arc<AtomicBool>>,
}

impl RunWriter {
    /// Create (or reuse) `dir` and write the resolved scene into it.
    pub fn create(dir: &Path, scene: &Scene) -> Result<RunWriter> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        let text = toml::to_string(scene)
            .map_err(|e| Error::Other(format!("cannot serialize the scene: {e}")))?;
        crate::io::atomic_write(&dir.join("scene.toml"), text.as_bytes())?;
        Ok(RunWriter {
            dir: dir.to_path_buf(),
            history: None,
            snapshot: None,
            pvd: crate::io::PvdWriter::new(dir.join("snapshots.pvd")),
            last_snapshot: None,
            progress: None,
            interrupt: None,
        })
    }

    /// Write mesh snapshots with `f`.
    pub fn with_snapshots(mut self, f: SnapshotFn) -> Self {
        self.snapshot = Some(f);
        self
    }

    /// Report progress to `f`.
    pub fn with_progress(mut self, f: Box<dyn FnMut(f64) + Send>) -> Self {
        self.progress = Some(f);
        self
    }

    /// Stop cleanly when `flag` is set (e.g. by SIGINT).
    pub fn with_interrupt(mut self, flag: Arc<AtomicBool>) -> Self {
        self.interrupt = Some(flag);
        self
    }

    /// The run directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Write `fragments.csv` (the fragments at the current step) atomically.
    pub fn write_fragments(&self, sim: &Simulation) -> Result<()> {
        crate::io::atomic_write(
            &self.dir.join("fragments.csv"),
            sim.fragments_csv().as_bytes(),
        )
    }

    /// Write the summary atomically.
    pub fn write_summary(&self, summary: &Summary) -> Result<()> {
        let json = serde_json::to_string_pretty(summary)
            .map_err(|e| Error::Other(format!("cannot serialize the summary: {e}")))?;
        crate::io::atomic_write(&self.dir.join("summary.json"), json.as_bytes())
    }
}

impl Observer for RunWriter {
    fn row(&mut self, sim: &Simulation, row: &[f64]) -> Result<()> {
        let path = self.dir.join("history.csv");
        if self.history.is_none() {
            let f = std::fs::File::create(&path).map_err(|e| Error::io(&path, e))?;
            let mut w = std::io::BufWriter::new(f);
            let header = sim.history_header().join(",");
            writeln!(w, "{header}").map_err(|e| Error::io(&path, e))?;
            self.history = Some(w);
        }
        let w = self.history.as_mut().expect("opened above");
        let line: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
        writeln!(w, "{}", line.join(",")).map_err(|e| Error::io(&path, e))?;
        w.flush().map_err(|e| Error::io(&path, e))
    }

    fn snapshot(&mut self, sim: &Simulation) -> Result<()> {
        let Some(f) = self.snapshot else {
            return Ok(());
        };
        if self.last_snapshot == Some(sim.step) {
            return Ok(());
        }
        let name = PathBuf::from(format!("snapshots/step_{:09}.vtu", sim.step));
        f(sim, &self.dir.join(&name))?;
        self.last_snapshot = Some(sim.step);
        self.pvd.add(sim.time, &name)
    }

    fn fragments(&mut self, sim: &Simulation) -> Result<()> {
        let dir = self.dir.join("fragments");
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        let path = dir.join(format!("step_{:09}.csv", sim.step));
        crate::io::atomic_write(&path, sim.fragments_csv().as_bytes())
    }

    fn progress(&mut self, fraction: f64) {
        if let Some(p) = self.progress.as_mut() {
            p(fraction);
        }
    }

    fn interrupted(&self) -> bool {
        self.interrupt
            .as_ref()
            .map(|f| f.load(Ordering::Relaxed))
            .unwrap_or(false)
    }
}
