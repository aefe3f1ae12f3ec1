//! PVD (ParaView data collection) time series.
//!
//! [`PvdWriter`] keeps the list of `(time, file)` entries and rewrites the whole `.pvd`
//! atomically after every [`PvdWriter::add`], so a run killed at any moment leaves a valid
//! series listing every snapshot written so far.

use crate::error::Result;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Writer of a `.pvd` collection that references VTU snapshots.
#[derive(Debug, Clone)]
pub struct PvdWriter {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl PvdWriter {
    /// A series stored at `path` (nothing is written until the first [`PvdWriter::add`]).
    pub fn new(path: impl Into<PathBuf>) -> Self {
        PvdWriter {
            path: path.into(),
            entries: Vec::new(),
        }
    }

    /// A series at `path` continuing from `entries` (time \[s\], file name as written in
    /// the `.pvd`), e.g. after a restart; nothing is written until [`PvdWriter::write`]
    /// or the next [`PvdWriter::add`].
    pub fn from_entries(path: impl Into<PathBuf>, entries: Vec<(f64, String)>) -> Self {
        PvdWriter {
            path: path.into(),
            entries,
        }
    }

    /// Rewrite the `.pvd` atomically with the current entries.
    pub fn write(&self) -> Result<()> {
        super::atomic_write(&self.path, self.xml().as_bytes())
    }

    /// The `.pvd` path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Entries so far: time \[s\] and file name as written in the `.pvd`.
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Append a snapshot at simulated time `time` \[s\] stored in `file`, then rewrite the
    /// `.pvd`. A `file` inside the `.pvd`'s folder is stored relative to it (so the run
    /// directory can be moved).
    pub fn add(&mut self, time: f64, file: &Path) -> Result<()> {
        let dir = self.path.parent().unwrap_or(Path::new(""));
        let rel = file.strip_prefix(dir).unwrap_or(file);
        let name = rel.to_string_lossy().replace('\\', "/");
        self.entries.push((time, name));
        self.write()
    }

    /// The `.pvd` text for the current entries.
    pub fn xml(&self) -> String {
        let mut s = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n",
        );
        for (t, f) in &self.entries {
            let f = f
                .replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('"', "&quot;");
            let _ = writeln!(
                s,
                "    <DataSet timestep=\"{t:e}\" group=\"\" part=\"0\" file=\"{f}\"/>"
            );
        }
        s.push_str("  </Collection>\n</VTKFile>\n");
        s
    }
}
