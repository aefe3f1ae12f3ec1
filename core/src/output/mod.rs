//! The run directory: everything a run leaves behind.
//!
//! | file | content |
//! | --- | --- |
//! | `scene.toml` | the scene exactly as run, every default filled in |
//! | `history.csv` | one row per output step, columns named with units |
//! | `summary.json` | peak force, travel at peak, sigma_f, energies, breakage verdicts, time step, model facts |
//! | `snapshots/` | mesh snapshots (VTU) and `snapshots.pvd` for ParaView |
//! | `fragments.csv` | one row per fragment at the end (columns with units) |
//! | `fragment_surfaces/fragment_<id>.stl` | the closed surface of each of the largest fragments (`[fragments] fractal_largest` of them) at the end |
//! | `fragments/step_*.csv` | the same at the times and intervals of `[fragments]` |
//! | `checkpoint.bin` | the latest checkpoint (see [`crate::solver::checkpoint`]), with `checkpoint.prev.bin` the one before when kept |
//!
//! Files other than the streamed history are written atomically; the history is flushed
//! after every row, so a killed run keeps every row it reported. A restart
//! ([`RunWriter::resume`]) rewrites `history.csv` with the checkpoint's rows, dropping
//! the rows the killed run wrote after its last checkpoint (the restarted run writes
//! them again, identically), then appends.

mod snapshot;
mod summary;

pub use snapshot::write_snapshot;

pub use summary::{summarize, BreakageRecord, Summary};

use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::solver::checkpoint::{self, Checkpoint, Fingerprint, OutputState};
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
    keep_previous_checkpoint: bool,
    fingerprint: Option<Fingerprint>,
}

/// One history row as written in `history.csv`.
fn csv_line(row: &[f64]) -> String {
    let line: Vec<String> = row.iter().map(|v| format!("{v:.9e}")).collect();
    line.join(",")
}

/// Delete temporary checkpoint files a killed run left behind (`atomic_write` names
/// them `.checkpoint.bin.tmp<pid>`).
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with(".checkpoint") && name.contains(".tmp") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

fn write_scene(dir: &Path, scene: &Scene) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    remove_stale_temporaries(dir);
    let text = toml::to_string(scene)
        .map_err(|e| Error::Other(format!("cannot serialize the scene: {e}")))?;
    crate::io::atomic_write(&dir.join("scene.toml"), text.as_bytes())
}

impl RunWriter {
    /// Create (or reuse) `dir` for a fresh run and write the resolved scene into it.
    /// Checkpoints of an earlier run in `dir` are deleted (they do not belong to this one).
    pub fn create(dir: &Path, scene: &Scene) -> Result<RunWriter> {
        write_scene(dir, scene)?;
        for name in [checkpoint::FILE_NAME, checkpoint::PREVIOUS_FILE_NAME] {
            let p = dir.join(name);
            if p.exists() {
                std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
            }
        }
        Ok(RunWriter {
            dir: dir.to_path_buf(),
            history: None,
            snapshot: None,
            pvd: crate::io::PvdWriter::new(dir.join("snapshots.pvd")),
            last_snapshot: None,
            progress: None,
            interrupt: None,
            keep_previous_checkpoint: scene.output.checkpoint_keep_previous,
            fingerprint: None,
        })
    }

    /// Continue the run in `dir` from a checkpoint already restored into `sim`, with the
    /// writer state `output` read from the same checkpoint: `history.csv` is rewritten
    /// with `sim.rows` (what the checkpoint holds) and reopened for appending, and the
    /// snapshot series is reset to the checkpoint's.
    pub fn resume(
        dir: &Path,
        scene: &Scene,
        sim: &Simulation,
        output: OutputState,
    ) -> Result<RunWriter> {
        write_scene(dir, scene)?;
        let path = dir.join("history.csv");
        let header = sim.history_header().join(",");
        crate::io::atomic_write_with(&path, |w| {
            writeln!(w, "{header}")?;
            for r in &sim.rows {
                writeln!(w, "{}", csv_line(r))?;
            }
            Ok(())
        })?;
        let f = std::fs::OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(|e| Error::io(&path, e))?;
        let pvd = crate::io::PvdWriter::from_entries(dir.join("snapshots.pvd"), output.snapshots);
        if !pvd.entries().is_empty() {
            pvd.write()?;
        }
        Ok(RunWriter {
            dir: dir.to_path_buf(),
            history: Some(std::io::BufWriter::new(f)),
            snapshot: None,
            pvd,
            last_snapshot: output.last_snapshot,
            progress: None,
            interrupt: None,
            keep_previous_checkpoint: scene.output.checkpoint_keep_previous,
            fingerprint: None,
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
        )?;
        // The surfaces of the largest fragments (as many as enter the fractal fit), as
        // binary STL in metres: fragment_surfaces/fragment_<id>.stl.
        let mut by_volume = sim.fragment_properties();
        by_volume.sort_by(|a, b| b.volume_ref.total_cmp(&a.volume_ref).then(a.id.cmp(&b.id)));
        let keep: std::collections::BTreeSet<u32> = by_volume
            .iter()
            .take(sim.scene.fragments.fractal_largest)
            .map(|f| f.id)
            .collect();
        let dir = self.dir.join("fragment_surfaces");
        std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
        for (id, surface) in sim.fragment_surfaces() {
            if keep.contains(&id) {
                crate::io::write_stl(&dir.join(format!("fragment_{id}.stl")), &surface)?;
            }
        }
        Ok(())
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
        writeln!(w, "{}", csv_line(row)).map_err(|e| Error::io(&path, e))?;
        w.flush().map_err(|e| Error::io(&path, e))
    }

    /// Write `checkpoint.bin` atomically (after renaming the previous one to
    /// `checkpoint.prev.bin` when kept). Every row reported so far is already flushed to
    /// `history.csv`, and they are exactly the checkpoint's rows.
    fn checkpoint(&mut self, sim: &Simulation) -> Result<()> {
        let fingerprint = match &self.fingerprint {
            Some(f) => f.clone(),
            None => {
                let f = Fingerprint::of(sim)?;
                self.fingerprint = Some(f.clone());
                f
            }
        };
        let output = OutputState {
            snapshots: self.pvd.entries().to_vec(),
            last_snapshot: self.last_snapshot,
        };
        let bytes = Checkpoint::capture(sim, fingerprint, output).encode()?;
        let path = self.dir.join(checkpoint::FILE_NAME);
        if self.keep_previous_checkpoint && path.exists() {
            let prev = self.dir.join(checkpoint::PREVIOUS_FILE_NAME);
            std::fs::rename(&path, &prev).map_err(|e| Error::io(&prev, e))?;
        }
        crate::io::atomic_write(&path, &bytes)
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
