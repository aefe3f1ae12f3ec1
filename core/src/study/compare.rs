//! Cheaper models of a rotational study ("model no more than a scene needs", PHYSICS.md
//! section 10.3): the `[compare]` table and the elastic-only twin of a case.
//!
//! ```toml
//! [compare]
//! elastic_only = true        # one elastic-only twin per rotational case (no CIEs)
//! hertz = true               # the closed-form Hertz estimate in the report (no run)
//! elastic_travel = 60e-6     # optional: tool approach of the twins [m]
//! ```
//!
//! **Elastic-only twin.** The same scene as its FDEM case (same rotated grain, caps,
//! held contact vertices, motions), with `[cohesive] region = "none"` (a continuum body
//! with shared nodes: no CIE, a larger stable step) and `solver.end = { travel = T }`
//! (no breakage stop: nothing breaks). It records F(travel) and the stored elastic
//! energy E_S + E_E (E_E = 0 here) in its history like any run. The critical energy E_c
//! is only known once the FDEM cases have run, so the twin cannot stop at it: it runs to
//! the travel bound T and the report reads the force where the stored energy first
//! reaches E_c from its history by linear interpolation
//! ([`crate::analysis::surrogate::force_at_level`]). T is `elastic_travel` when given,
//! else the FDEM case's own `solver.end.travel` (a bound on the FDEM peak, so enough
//! whenever the elastic body stores E_c within the travel the FDEM body was allowed).
//! A twin that does not reach E_c within T is reported as "not reached".
//!
//! Twins are cases of their own (directory, `done` marker, resume, shards), numbered after
//! every FDEM case, so the FDEM cases keep their indices and the split-half of the
//! criteria comparison is unchanged.

use serde::{Deserialize, Serialize};
use toml::{Table, Value};

/// The `[compare]` table of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CompareSpec {
    /// Run an elastic-only twin (no CIEs) of every rotational case (default false).
    #[serde(default, deserialize_with = "elastic_only_flag")]
    pub elastic_only: bool,
    /// Add the closed-form Hertz estimate to the report (default false).
    #[serde(default, deserialize_with = "hertz_flag")]
    pub hertz: bool,
    /// Tool approach at which the twins stop \[m\]; omitted: each case's `solver.end.travel`.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "elastic_travel_value"
    )]
    pub elastic_travel: Option<f64>,
}

/// A `deserialize_with` fn for a boolean field whose type error names the field.
macro_rules! flag {
    ($fn_name:ident, $field:literal) => {
        fn $fn_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<bool, D::Error> {
            match Value::deserialize(d)? {
                Value::Boolean(b) => Ok(b),
                other => Err(serde::de::Error::custom(format!(
                    "{} = {other}: expected a bool (true or false)",
                    $field
                ))),
            }
        }
    };
}
flag!(elastic_only_flag, "compare.elastic_only");
flag!(hertz_flag, "compare.hertz");

fn elastic_travel_value<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<f64>, D::Error> {
    match Value::deserialize(d)? {
        Value::Float(x) => Ok(Some(x)),
        Value::Integer(i) => Ok(Some(i as f64)),
        other => Err(serde::de::Error::custom(format!(
            "compare.elastic_travel = {other}: expected a number [m]"
        ))),
    }
}

/// Which model a case runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseModel {
    /// The full FDEM model of the study's scene.
    #[default]
    Fdem,
    /// The elastic-only twin of an FDEM case (see the module doc).
    ElasticOnly,
}

impl CaseModel {
    /// Text used in tables and CSV.
    pub fn as_str(self) -> &'static str {
        match self {
            CaseModel::Fdem => "fdem",
            CaseModel::ElasticOnly => "elastic_only",
        }
    }
}

impl CompareSpec {
    /// Check the table: something to compare and a valid `elastic_travel`; an error
    /// message naming the field and the value.
    pub fn validate(&self) -> Result<(), String> {
        if !self.elastic_only && !self.hertz {
            return Err(
                "compare: elastic_only = false and hertz = false compare nothing; set one of them to true (or drop [compare])"
                    .into(),
            );
        }
        if let Some(t) = self.elastic_travel {
            if !(t.is_finite() && t > 0.0) {
                return Err(format!(
                    "compare.elastic_travel = {}: must be a finite number > 0 [m]",
                    crate::error::Num(t)
                ));
            }
            if !self.elastic_only {
                return Err(format!(
                    "compare.elastic_travel = {} is set but elastic_only = false: no elastic case would use it",
                    crate::error::Num(t)
                ));
            }
        }
        Ok(())
    }

    /// The travel bound of the twin of a case whose scene is `scene` \[m\]; an error
    /// message when neither `elastic_travel` nor the scene's `solver.end.travel` gives one.
    pub fn travel_for(&self, scene: &Table) -> Result<f64, String> {
        if let Some(t) = self.elastic_travel {
            return Ok(t);
        }
        match super::path::get(scene, "solver.end.travel") {
            Some(v) => match v.as_float().or_else(|| v.as_integer().map(|i| i as f64)) {
                Some(t) if t.is_finite() && t > 0.0 => Ok(t),
                _ => Err(format!(
                    "compare.elastic_only: solver.end.travel = {v} of the case is not a travel > 0 [m]; set compare.elastic_travel"
                )),
            },
            None => Err(
                "compare.elastic_only: the elastic-only cases need a travel bound: set compare.elastic_travel [m] or solver.end.travel in the base scene"
                    .into(),
            ),
        }
    }
}

/// Turn the scene `t` of an FDEM case into its elastic-only twin stopping at `travel` \[m\]:
/// no CIEs (`cohesive = { region = "none" }`), `solver.end = { travel }`, and the
/// post-breakage travel dropped; everything else unchanged.
pub fn elastic_only_scene(t: &mut Table, travel: f64) {
    let mut c = Table::new();
    c.insert("region".into(), Value::String("none".into()));
    t.insert("cohesive".into(), Value::Table(c));
    let solver = t
        .entry("solver".to_string())
        .or_insert_with(|| Value::Table(Table::new()));
    if let Value::Table(s) = solver {
        let mut end = Table::new();
        end.insert("travel".into(), Value::Float(travel));
        s.insert("end".into(), Value::Table(end));
    }
    if let Some(Value::Table(b)) = t.get_mut("breakage") {
        b.remove("post_breakage_travel");
    }
}
