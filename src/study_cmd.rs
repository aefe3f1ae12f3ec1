//! `fdem study` and `fdem report`: run a study's cases in parallel, build its report.

use crate::commands::say;
use fdem_core::error::{Error, Result};
use fdem_core::study::runner::{CaseStatus, Event};
use fdem_core::study::{parse_shard, run_study, Outcome, RunOptions, Study};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Options of `fdem study`.
pub struct StudyArgs {
    pub config: PathBuf,
    pub out: Option<PathBuf>,
    pub jobs: Option<usize>,
    pub shard: Option<String>,
    pub threads_per_case: usize,
    pub check: bool,
    pub force: bool,
    pub retry_failed: bool,
    pub no_report: bool,
}

fn load(config: &Path, out: Option<PathBuf>) -> Result<Study> {
    let registry = Arc::new(fdem_plugins::builtin_registry());
    let mut study = Study::load(config, &registry)?;
    if let Some(o) = out {
        study.dir = o;
    }
    Ok(study)
}

/// `fdem study`.
pub fn study(a: StudyArgs, quiet: bool) -> Result<ExitCode> {
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    let study = load(&a.config, a.out.clone())?;
    if let Some((i, n)) = shard {
        // A shard outside the study is an error before anything runs.
        fdem_core::study::shard_indices(study.cases.len(), i, n)?;
    }
    if a.check {
        say(format_args!(
            "study         {} ({})",
            study.name,
            a.config.display()
        ));
        if !study.title.is_empty() {
            say(format_args!("title         {}", study.title));
        }
        say(format_args!("directory     {}", study.dir.display()));
        say(format_args!("cases         {}", study.cases.len()));
        for c in &study.cases {
            say(format_args!("  {}  {}", c.id, c.label));
        }
        for d in &study.duplicates {
            say(format_args!("  (direction {d})"));
        }
        if let Some(c) = &study.compare {
            say(format_args!(
                "compare       elastic-only twins: {}, Hertz estimate: {}",
                if c.elastic_only { "yes" } else { "no" },
                if c.hertz { "yes" } else { "no" }
            ));
        }
        say(format_args!("ok"));
        return Ok(ExitCode::SUCCESS);
    }
    fdem_core::solver::check_threads(a.threads_per_case, "--threads-per-case")?;
    let threads = a.threads_per_case.max(1);
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    if let Some(j) = a.jobs {
        fdem_core::solver::check_threads(j, "--jobs")?;
    }
    let jobs = a.jobs.unwrap_or((cores / threads).max(1));
    let stop = Arc::new(AtomicBool::new(false));
    {
        // Installed before any case runs, so `fdem run`'s own handler is not installed:
        // the first Ctrl-C lets running cases finish and starts no new one; the second
        // exits at once (unfinished cases have no `done` marker and run again next time).
        let flag = stop.clone();
        let presses = AtomicUsize::new(0);
        let _ = ctrlc::set_handler(move || {
            if presses.fetch_add(1, Ordering::SeqCst) == 0 {
                flag.store(true, Ordering::SeqCst);
                eprintln!(
                    "\nfdem study: stopping after the running cases (Ctrl-C again to quit now)"
                );
            } else {
                std::process::exit(130);
            }
        });
    }
    let opts = RunOptions {
        jobs,
        shard,
        force: a.force,
        retry_failed: a.retry_failed,
    };
    let bar = indicatif::ProgressBar::new(0);
    if quiet {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} cases, ETA {eta} {msg}",
        )
        .expect("valid template"),
    );
    let failed = AtomicUsize::new(0);
    let on_event = |e: Event| match e {
        Event::Planned { selected, skipped } => {
            bar.set_length(selected as u64);
            bar.set_position(skipped as u64);
            if !quiet {
                bar.println(format!(
                    "fdem study {}: {selected} case(s){}, {skipped} already finished, {jobs} at a time x {threads} thread(s) -> {}",
                    study.name,
                    shard.map(|(i, n)| format!(" in shard {i}/{n}")).unwrap_or_default(),
                    study.dir.display()
                ));
            }
        }
        Event::Finished { case, marker } => {
            bar.inc(1);
            if marker.status == CaseStatus::Failed {
                failed.fetch_add(1, Ordering::Relaxed);
                bar.println(format!(
                    "case {} failed: {}",
                    case.id,
                    marker.message.clone().unwrap_or_default()
                ));
            } else if !quiet {
                bar.println(format!(
                    "case {} done in {:.1} s",
                    case.id, marker.wall_seconds
                ));
            }
            bar.set_message(format!("{} failed", failed.load(Ordering::Relaxed)));
        }
    };
    let run_case = |_case: &fdem_core::study::Case, toml: &Path, dir: &Path| -> Result<Outcome> {
        // A case directory the runner kept holds the checkpoint of a killed run of this
        // very case.toml (`study::runner::resumable`): continue from it.
        let restart = dir.join(fdem_core::solver::checkpoint::FILE_NAME).is_file();
        crate::commands::run(toml, Some(dir.to_path_buf()), Some(threads), restart, true)?;
        // `fdem run` ends interrupted runs with a summary too: read its stop reason.
        let s = std::fs::read_to_string(dir.join("summary.json")).map_err(|e| Error::io(dir, e))?;
        let v: serde_json::Value = serde_json::from_str(&s)
            .map_err(|e| Error::Other(format!("{}: bad summary.json: {e}", dir.display())))?;
        Ok(if says_interrupted(&v) {
            Outcome::Interrupted
        } else {
            Outcome::Finished
        })
    };
    let t0 = Instant::now();
    let summary = run_study(&study, &opts, &run_case, &on_event, &stop)?;
    bar.finish_and_clear();
    if !quiet {
        say(format_args!(
            "{} case(s): {} run ok, {} failed, {} already finished, {} unfinished ({:.1} s wall)",
            summary.selected,
            summary.ok,
            summary.failed,
            summary.skipped,
            summary.unfinished,
            t0.elapsed().as_secs_f64()
        ));
    }
    let mut damaged = 0;
    if !a.no_report {
        let rep = fdem_core::study::write_report(&study.dir)?;
        damaged = report_damaged(&rep);
        if !quiet {
            say(format_args!(
                "report of {} finished case(s): {}",
                rep.cases.len() + rep.elastic_cases.len(),
                study.dir.join("report.md").display()
            ));
        }
    }
    Ok(if summary.unfinished > 0 {
        ExitCode::from(130)
    } else if damaged > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

/// Name every damaged case of a written report on stderr (also with `--quiet`: the report
/// lacks their values); returns how many there are.
fn report_damaged(rep: &fdem_core::study::Report) -> usize {
    let damaged: Vec<_> = rep
        .cases
        .iter()
        .chain(&rep.elastic_cases)
        .filter(|c| c.status == CaseStatus::Damaged)
        .collect();
    for c in &damaged {
        crate::commands::say_err(format_args!(
            "error: case {} is damaged, left out of the statistics: {}",
            c.id,
            c.message.as_deref().unwrap_or_default()
        ));
    }
    damaged.len()
}

/// `fdem report`.
///
/// A case whose `case.json`, `summary.json` or `history.csv` is missing or does not parse
/// is listed as damaged (in the report and on stderr, naming the file): the report is
/// still written, and the exit code is 2 (bad input).
pub fn report(dir: &Path, quiet: bool) -> Result<ExitCode> {
    let rep = fdem_core::study::write_report(dir)?;
    let damaged = report_damaged(&rep);
    if !quiet {
        // Elastic-only twins are cases too: their failures count.
        let failed = rep
            .cases
            .iter()
            .chain(&rep.elastic_cases)
            .filter(|c| c.status == CaseStatus::Failed)
            .count();
        let damaged = if damaged > 0 {
            format!(", {damaged} damaged")
        } else {
            String::new()
        };
        println!(
            "{} finished case(s) ({failed} failed{damaged}){}: {}",
            rep.cases.len() + rep.elastic_cases.len(),
            rep.planned_cases
                .map(|n| format!(" of {n} planned"))
                .unwrap_or_default(),
            dir.join("report.md").display()
        );
    }
    Ok(if damaged > 0 {
        ExitCode::from(2)
    } else {
        ExitCode::SUCCESS
    })
}

/// Does a run's `summary.json` (parsed) say it was interrupted? Compared with the stop
/// reason as the run serialises it (`"interrupted"`; the check once looked for
/// `"Interrupted"` and would have marked an interrupted case finished).
fn says_interrupted(summary: &serde_json::Value) -> bool {
    serde_json::to_value(fdem_core::solver::StopReason::Interrupted)
        .is_ok_and(|i| summary.get("stop_reason") == Some(&i))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The summary of an interrupted run is recognised, one of a finished run is not.
    #[test]
    fn an_interrupted_summary_is_recognised() {
        let v: serde_json::Value =
            serde_json::from_str(r#"{"stop_reason": "interrupted"}"#).unwrap();
        assert!(says_interrupted(&v));
        let v: serde_json::Value = serde_json::from_str(r#"{"stop_reason": "travel"}"#).unwrap();
        assert!(!says_interrupted(&v));
        assert!(!says_interrupted(&serde_json::json!({})));
    }
}
