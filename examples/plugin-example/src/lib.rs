//! # fdem-plugin-example
//!
//! An fdem run-time plugin, built as a `cdylib` and loaded with
//! `plugins = ["libfdem_plugin_example.so"]`. Namespace `example`:
//!
//! | type | seam | what |
//! | --- | --- | --- |
//! | `example/exp_softening` | cohesive | exponential softening on the effective separation |
//! | `example/bilinear` | cohesive | the built-in `bilinear` law re-implemented (same math) |
//! | `example/weibull_strength` | initiation | max nominal stress with Weibull-distributed strengths per CIE |
//! | `example/linear_elastic` | solid | the built-in `linear_elastic` re-implemented (same math) |
//! | `example/panics` | cohesive | test fixture: panics where told to |
//! | `example/fails_mid_run` | cohesive | test fixture: returns an error past a separation |
//! | `example/bad_intact` | cohesive | test fixture: declares an intact branch with a given stiffness |
//!
//! No `unsafe` anywhere: the SDK's macro writes the C interface.

#![deny(unsafe_code)]

pub mod bilinear;
pub mod elastic;
pub mod exp_softening;
pub mod faulty;
pub mod weibull;

fdem_plugin_sdk::export_plugin! {
    namespace: "example",
    cohesive: [
        exp_softening::ExpSoftening,
        bilinear::Bilinear,
        faulty::Panics,
        faulty::FailsMidRun,
        faulty::BadIntact,
    ],
    initiation: [weibull::WeibullStrength],
    solid: [elastic::LinearElastic],
}
