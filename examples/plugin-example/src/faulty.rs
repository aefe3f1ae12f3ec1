//! Test fixtures: laws that misbehave on purpose, to show the host survives them.
//!
//! * `example/panics`: panics in the stage named by `stage` (`"create"`, `"init_state"` or
//!   `"update"`); elastic (t = k delta) otherwise.
//! * `example/fails_mid_run`: elastic until the normal separation exceeds `fail_above`
//!   [m], then returns an error.
//! * `example/bad_intact`: elastic, declaring an intact branch whose stiffness is
//!   `declared` (not positive by default: the host refuses the law).

use fdem_plugin_sdk::{require_positive, CohesiveLaw, CohesiveResponse, Law, ParamDoc, ParamError};
use serde::{Deserialize, Serialize};

/// Panics where told to.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Panics {
    /// `"create"`, `"init_state"` or `"update"`.
    pub stage: String,
    /// Penalty stiffness [Pa/m].
    pub k: f64,
}

impl Default for Panics {
    fn default() -> Self {
        Panics {
            stage: "update".into(),
            k: 1e13,
        }
    }
}

impl Law for Panics {
    const NAME: &'static str = "panics";
    const SUMMARY: &'static str = "test fixture: panics in the stage named by `stage`";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "stage",
            unit: "-",
            doc: "\"create\", \"init_state\" or \"update\"",
        },
        ParamDoc {
            name: "k",
            unit: "Pa/m",
            doc: "penalty stiffness",
        },
    ];

    fn validate(&self) -> Result<(), ParamError> {
        require_positive("k", self.k)?;
        match self.stage.as_str() {
            "create" => panic!("example/panics was told to panic in create"),
            "init_state" | "update" => Ok(()),
            other => Err(ParamError::new(
                "stage",
                format!("{other:?}"),
                "must be \"create\", \"init_state\" or \"update\"",
            )),
        }
    }
}

impl CohesiveLaw for Panics {
    fn n_state(&self) -> usize {
        1
    }
    fn init_state(&self, point: usize, state: &mut [f64]) {
        if self.stage == "init_state" {
            panic!("example/panics was told to panic in init_state (point {point})");
        }
        state[0] = 0.0;
    }
    fn max_stiffness(&self) -> [f64; 3] {
        [self.k; 3]
    }
    fn update(&self, d: &[f64; 3], _state: &mut [f64]) -> Result<CohesiveResponse, String> {
        if self.stage == "update" {
            panic!("example/panics was told to panic in update");
        }
        Ok(elastic(self.k, d))
    }
}

fn elastic(k: f64, d: &[f64; 3]) -> CohesiveResponse {
    CohesiveResponse {
        traction: [k * d[0], k * d[1], k * d[2]],
        damage: 0.0,
        recoverable: 0.5 * k * (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]),
        mode_mix: -1.0,
    }
}

/// Elastic, then an error past `fail_above`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FailsMidRun {
    /// Normal separation beyond which `update` fails [m].
    pub fail_above: f64,
    /// Penalty stiffness [Pa/m].
    pub k: f64,
}

impl Default for FailsMidRun {
    fn default() -> Self {
        FailsMidRun {
            fail_above: 1e-6,
            k: 1e13,
        }
    }
}

impl Law for FailsMidRun {
    const NAME: &'static str = "fails_mid_run";
    const SUMMARY: &'static str = "test fixture: elastic, then an error past `fail_above`";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "fail_above",
            unit: "m",
            doc: "normal separation beyond which update fails",
        },
        ParamDoc {
            name: "k",
            unit: "Pa/m",
            doc: "penalty stiffness",
        },
    ];
    fn validate(&self) -> Result<(), ParamError> {
        require_positive("fail_above", self.fail_above)?;
        require_positive("k", self.k)
    }
}

impl CohesiveLaw for FailsMidRun {
    fn n_state(&self) -> usize {
        0
    }
    fn init_state(&self, _point: usize, _state: &mut [f64]) {}
    fn max_stiffness(&self) -> [f64; 3] {
        [self.k; 3]
    }
    fn update(&self, d: &[f64; 3], _state: &mut [f64]) -> Result<CohesiveResponse, String> {
        if d[0] > self.fail_above {
            return Err(format!(
                "normal separation {:e} m exceeds fail_above = {:e} m",
                d[0], self.fail_above
            ));
        }
        Ok(elastic(self.k, d))
    }
}

/// Elastic, declaring an intact branch with the stiffness `declared` (by default not
/// positive, which the host must refuse when it builds the law).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BadIntact {
    /// Penalty stiffness [Pa/m].
    pub k: f64,
    /// The intact-branch stiffness (n, s, t) the law declares [Pa/m].
    pub declared: [f64; 3],
}

impl Default for BadIntact {
    fn default() -> Self {
        BadIntact {
            k: 1e13,
            declared: [0.0, 1e13, 1e13],
        }
    }
}

impl Law for BadIntact {
    const NAME: &'static str = "bad_intact";
    const SUMMARY: &'static str = "test fixture: declares an intact branch with a given stiffness";
    const PARAMS: &'static [ParamDoc] = &[
        ParamDoc {
            name: "k",
            unit: "Pa/m",
            doc: "penalty stiffness",
        },
        ParamDoc {
            name: "declared",
            unit: "Pa/m",
            doc: "intact-branch stiffness (n, s, t) it declares",
        },
    ];
    fn validate(&self) -> Result<(), ParamError> {
        require_positive("k", self.k)
    }
}

impl CohesiveLaw for BadIntact {
    fn n_state(&self) -> usize {
        0
    }
    fn init_state(&self, _point: usize, _state: &mut [f64]) {}
    fn max_stiffness(&self) -> [f64; 3] {
        [self.k; 3]
    }
    fn update(&self, d: &[f64; 3], _state: &mut [f64]) -> Result<CohesiveResponse, String> {
        Ok(elastic(self.k, d))
    }
    fn intact_stiffness(&self) -> Option<[f64; 3]> {
        Some(self.declared)
    }
}
