//! Running a study: result-directory ownership, resumption, shards, parallel cases.
//!
//! Layout of a study directory:
//!
//! | path | written | content |
//! | --- | --- | --- |
//! | `study.json` | first | study name, config file, fingerprint, case ids |
//! | `cases/<id>/case.toml`, `case.json`, (`grain.msh`) | before the case runs | the case's scene, its plan |
//! | `cases/<id>/...` | by the run | `scene.toml`, `history.csv`, `summary.json`, snapshots (see [`crate::output`]) |
//! | `cases/<id>/done` | last, atomically | status (`ok` or `failed` with the message) |
//!
//! A case directory without `done` was left by a killed run: it continues from its
//! `checkpoint.bin` when it has one written from the same `case.toml` ([`resumable`]),
//! else it is emptied and run again.
//! A directory whose `study.json` has another fingerprint is refused unless forced; forced,
//! every case whose `done` marker names another fingerprint runs again (its old results
//! belong to the other config).

use super::config::{Case, Study};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// File name of the completion marker of a case.
pub const DONE: &str = "done";

/// How a case ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseStatus {
    /// The run finished (by travel, time, steps or breakage).
    Ok,
    /// The run or its set-up failed; the message says why.
    Failed,
    /// Only in a report, never in a `done` marker: the case finished, but an output the
    /// report reads (`case.json`, `summary.json`, `history.csv`) is missing or does not
    /// parse; the message names the file and why.
    Damaged,
}

/// The content of `done`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DoneMarker {
    /// How the case ended.
    pub status: CaseStatus,
    /// The error, for a failed case.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub message: Option<String>,
    /// Fingerprint of the study config that ran it.
    pub fingerprint: String,
    /// Wall time of the case \[s\].
    pub wall_seconds: f64,
}

/// What `study.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyMarker {
    /// Study name.
    pub name: String,
    /// Title.
    pub title: String,
    /// The config file as given.
    pub file: PathBuf,
    /// Fingerprint of the config.
    pub fingerprint: String,
    /// Every case id, in index order.
    pub cases: Vec<String>,
    /// Rotational directions left out as duplicates (see [`Study::duplicates`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub duplicates: Vec<String>,
}

/// The marker of a finished case in `dir`, if any (an unreadable marker counts as absent,
/// so the case runs again).
pub fn read_done(dir: &Path) -> Option<DoneMarker> {
    let text = std::fs::read_to_string(dir.join(DONE)).ok()?;
    serde_json::from_str(&text).ok()
}

/// Write the marker of a finished case atomically (the last file of a case).
pub fn write_done(dir: &Path, marker: &DoneMarker) -> Result<()> {
    let json = serde_json::to_string_pretty(marker)
        .map_err(|e| Error::Other(format!("cannot serialize the done marker: {e}")))?;
    crate::io::atomic_write(&dir.join(DONE), json.as_bytes())
}

/// Parse `--shard i/n` (1-based `i`, `1 <= i <= n`).
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let bad = |why: &str| {
        Error::Other(format!(
            "--shard {s:?}: {why}; expected i/n with 1 <= i <= n, e.g. 2/4"
        ))
    };
    let (i, n) = s.split_once('/').ok_or_else(|| bad("no `/`"))?;
    let i: usize = i.trim().parse().map_err(|_| bad("i is not an integer"))?;
    let n: usize = n.trim().parse().map_err(|_| bad("n is not an integer"))?;
    if n == 0 || i == 0 || i > n {
        return Err(bad("shard outside the study"));
    }
    Ok((i, n))
}

/// Indices of the cases of shard `i` of `n` (1-based): every n-th case starting at `i - 1`.
/// Errors when the shard is outside `1..=n` or holds no case.
pub fn shard_indices(n_cases: usize, i: usize, n: usize) -> Result<Vec<usize>> {
    if n == 0 || i == 0 || i > n {
        return Err(Error::Other(format!(
            "shard {i}/{n} is outside the study: expected 1 <= i <= n"
        )));
    }
    if i > n_cases {
        return Err(Error::Other(format!(
            "shard {i}/{n} holds no case: the study has only {n_cases} case(s)"
        )));
    }
    Ok((i - 1..n_cases).step_by(n).collect())
}

/// Make `study.dir` this study's: write `study.json`, or check that the one there has the
/// same fingerprint. A different study's directory is an error unless `force`.
pub fn claim_dir(study: &Study, force: bool) -> Result<()> {
    let p = study.dir.join("study.json");
    if let Ok(text) = std::fs::read_to_string(&p) {
        let old: Option<StudyMarker> = serde_json::from_str(&text).ok();
        let same = old
            .as_ref()
            .is_some_and(|o| o.fingerprint == study.fingerprint);
        if !same && !force {
            return Err(Error::Other(format!(
                "{} holds results of a different study config ({}, fingerprint {}; this config {} has {}): \
                 choose another directory, or pass --force to run this config there anyway",
                study.dir.display(),
                old.as_ref()
                    .map(|o| o.file.display().to_string())
                    .unwrap_or_else(|| "unreadable study.json".into()),
                old.as_ref().map(|o| o.fingerprint.as_str()).unwrap_or("?"),
                study.file.display(),
                study.fingerprint
            )));
        }
    }
    std::fs::create_dir_all(&study.dir).map_err(|e| Error::io(&study.dir, e))?;
    let marker = StudyMarker {
        name: study.name.clone(),
        title: study.title.clone(),
        file: study.file.clone(),
        fingerprint: study.fingerprint.clone(),
        cases: study.cases.iter().map(|c| c.id.clone()).collect(),
        duplicates: study.duplicates.clone(),
    };
    let json = serde_json::to_string_pretty(&marker)
        .map_err(|e| Error::Other(format!("cannot serialize study.json: {e}")))?;
    crate::io::atomic_write(&p, json.as_bytes())
}

/// How a case run ended, as told by the caller's run function.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Finished: mark it done.
    Finished,
    /// Interrupted by the user: leave it unmarked so it runs again.
    Interrupted,
}

/// Options of [`run_study`].
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Cases run at the same time (0: one per core).
    pub jobs: usize,
    /// Only shard `(i, n)` (1-based).
    pub shard: Option<(usize, usize)>,
    /// Run in a directory that holds another study's results.
    pub force: bool,
    /// Run failed cases again.
    pub retry_failed: bool,
}

/// Progress events of [`run_study`].
#[derive(Debug, Clone)]
pub enum Event<'a> {
    /// The cases to run (after skipping finished ones): selected, already done.
    Planned {
        /// Cases in the shard.
        selected: usize,
        /// Of those, already finished.
        skipped: usize,
    },
    /// A case finished (ok or failed).
    Finished {
        /// The case.
        case: &'a Case,
        /// Its marker.
        marker: &'a DoneMarker,
    },
}

/// Counts of a [`run_study`] call.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RunSummary {
    /// Cases in the shard (all cases without one).
    pub selected: usize,
    /// Already finished, not run again.
    pub skipped: usize,
    /// Run now and finished ok.
    pub ok: usize,
    /// Run now and failed.
    pub failed: usize,
    /// Left unfinished (interrupted or never started after a stop request).
    pub unfinished: usize,
}

/// Run the study's cases (those of `opts.shard`), `opts.jobs` at a time, skipping finished
/// ones. `run_case(case, case_toml, case_dir)` runs one case whose inputs are written;
/// an error marks the case failed with its message and the study goes on. Setting `stop`
/// starts no further case.
pub fn run_study(
    study: &Study,
    opts: &RunOptions,
    run_case: &(dyn Fn(&Case, &Path, &Path) -> Result<Outcome> + Sync),
    on_event: &(dyn Fn(Event) + Sync),
    stop: &AtomicBool,
) -> Result<RunSummary> {
    let indices = match opts.shard {
        Some((i, n)) => shard_indices(study.cases.len(), i, n)?,
        None => (0..study.cases.len()).collect(),
    };
    claim_dir(study, opts.force)?;
    let mut todo = Vec::new();
    let mut skipped = 0;
    for &i in &indices {
        let c = &study.cases[i];
        match read_done(&study.case_dir(c)) {
            // A case finished under another config (a forced directory) runs again.
            Some(m)
                if m.fingerprint == study.fingerprint
                    && (m.status == CaseStatus::Ok || !opts.retry_failed) =>
            {
                skipped += 1
            }
            _ => todo.push(c),
        }
    }
    on_event(Event::Planned {
        selected: indices.len(),
        skipped,
    });
    let jobs = if opts.jobs == 0 {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    } else {
        opts.jobs
    }
    .clamp(1, todo.len().max(1));
    let (ok, failed, unfinished) = (
        AtomicUsize::new(0),
        AtomicUsize::new(0),
        AtomicUsize::new(0),
    );
    let first_io_error = std::sync::Mutex::new(None);
    // Plain worker threads taking the next case from a shared counter, not a rayon pool:
    // each case runs its solver in a rayon pool of its own, and a rayon worker that waits
    // on another pool steals work from its own meanwhile, so a rayon case loop would start
    // every case at once, nested on the stacks of the first ones.
    let next = AtomicUsize::new(0);
    let work = || loop {
        let k = next.fetch_add(1, Ordering::SeqCst);
        let Some(case) = todo.get(k).copied() else {
            break;
        };
        if stop.load(Ordering::Relaxed) {
            unfinished.fetch_add(1, Ordering::Relaxed);
            continue;
        }
        match run_one(study, case, run_case) {
            Ok(Some(marker)) => {
                if marker.status == CaseStatus::Ok {
                    ok.fetch_add(1, Ordering::Relaxed);
                } else {
                    failed.fetch_add(1, Ordering::Relaxed);
                }
                on_event(Event::Finished {
                    case,
                    marker: &marker,
                });
            }
            Ok(None) => {
                unfinished.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => {
                // Could not even record the case: stop the study with this error.
                unfinished.fetch_add(1, Ordering::Relaxed);
                stop.store(true, Ordering::Relaxed);
                if let Ok(mut g) = first_io_error.lock() {
                    g.get_or_insert(e);
                }
            }
        }
    };
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..jobs)
            .map(|i| {
                std::thread::Builder::new()
                    .name(format!("study-worker-{i}"))
                    .spawn_scoped(s, work)
            })
            .collect();
        for h in handles {
            match h {
                Ok(h) => {
                    if h.join().is_err() {
                        if let Ok(mut g) = first_io_error.lock() {
                            g.get_or_insert(Error::Other("a study worker thread panicked".into()));
                        }
                    }
                }
                Err(e) => {
                    if let Ok(mut g) = first_io_error.lock() {
                        g.get_or_insert(Error::Other(format!(
                            "cannot start a study worker thread: {e}"
                        )));
                    }
                }
            }
        }
    });
    if let Some(e) = first_io_error.into_inner().ok().flatten() {
        return Err(e);
    }
    Ok(RunSummary {
        selected: indices.len(),
        skipped,
        ok: ok.into_inner(),
        failed: failed.into_inner(),
        unfinished: unfinished.into_inner(),
    })
}

/// Can the case in `dir` continue from its checkpoint? A killed case (no `done` marker)
/// that wrote `checkpoint.bin` (`output.checkpoint_every` or `checkpoint_minutes`) from
/// the same `case.toml`: the run command then restarts from it (the checkpoint's own
/// fingerprint refuses a different model), so a long case keeps what it computed.
pub fn resumable(dir: &Path, case: &Case) -> bool {
    read_done(dir).is_none()
        && dir.join(crate::solver::checkpoint::FILE_NAME).is_file()
        && std::fs::read_to_string(dir.join("case.toml")).is_ok_and(|t| t == case.scene_text)
}

/// Run one case into a fresh directory (or its resumable one, [`resumable`]) and mark
/// it; `None` when interrupted. An error here is one of recording (the directory cannot
/// be written), not of the case.
fn run_one(
    study: &Study,
    case: &Case,
    run_case: &(dyn Fn(&Case, &Path, &Path) -> Result<Outcome> + Sync),
) -> Result<Option<DoneMarker>> {
    let dir = study.case_dir(case);
    if dir.exists() && !resumable(&dir, case) {
        // Left half-written by a killed run without a checkpoint (or failed, when
        // retrying): start afresh.
        std::fs::remove_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    }
    let t0 = std::time::Instant::now();
    let result = case
        .write_inputs(study, &dir)
        .and_then(|toml| run_case(case, &toml, &dir));
    let (status, message) = match result {
        Ok(Outcome::Interrupted) => return Ok(None),
        Ok(Outcome::Finished) => (CaseStatus::Ok, None),
        Err(e) => (CaseStatus::Failed, Some(e.to_string())),
    };
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let marker = DoneMarker {
        status,
        message,
        fingerprint: study.fingerprint.clone(),
        wall_seconds: t0.elapsed().as_secs_f64(),
    };
    write_done(&dir, &marker)?;
    Ok(Some(marker))
}
