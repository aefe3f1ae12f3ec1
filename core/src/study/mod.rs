//! Studies: many runs of one experiment, as resumable parallel sweeps, and their report.
//!
//! * [`config`]: a study file (a base scene plus `[[vary]]` axes and an optional
//!   `[rotational]` generator) expanded into [`Case`]s, each a complete scene;
//! * [`path`]: dotted paths into the scene's TOML value tree;
//! * [`rotational`]: rotational point loading (directions, rotation onto z, caps);
//! * [`compare`]: the `[compare]` table and the elastic-only twins of rotational cases;
//! * [`cheaper`]: the report's "Cheaper models" section (criteria predicted by cheaper models);
//! * [`runner`]: the study directory, `done` markers, shards, parallel execution;
//! * [`report`]: per-case values and statistics over the cases, CSV/JSON/Markdown, charts.
//!
//! The core knows no command line: running one case is a function the caller passes to
//! [`runner::run_study`] (the `fdem` binary passes what `fdem run` does).

pub mod charts;
pub mod cheaper;
pub mod compare;
pub mod config;
pub mod path;
pub mod report;
pub mod rotational;
pub mod runner;

pub use compare::{CaseModel, CompareSpec};
pub use config::{Case, CaseInfo, Study};
pub use report::{write_report, Report};
pub use rotational::{rotation_onto_z, RotationalCase, RotationalSpec};
pub use runner::{parse_shard, run_study, shard_indices, Outcome, RunOptions, RunSummary};
