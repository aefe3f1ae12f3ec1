//! The experiment as the user describes it: a TOML file parsed into a [`Scene`].
//!
//! A scene names the grain (a mesh file or a generator), the material and every law by
//! `type = "name"`, the tools and their motion, constraints, solver settings, breakage
//! criteria and outputs. It holds no arrays and no solver state, and serializes back to
//! TOML with every default filled in (the run directory keeps it as run).
//!
//! Errors name the config file, the line, the field and the value (see [`load`]).

mod load;
mod validate;

pub use load::{load, load_str, load_with_plugins, parse_with_registry, Loaded};

use crate::laws::{
    deserialize_law, BreakageCriterion, CohesiveLaw, ContactLaw, Registered, SolidLaw,
};
use serde::{Deserialize, Deserializer, Serialize};
use std::path::PathBuf;

/// A whole experiment.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Free text shown in reports.
    #[serde(default)]
    pub title: String,
    /// Shared libraries with run-time plugin laws: paths relative to the config file, or
    /// bare library names searched in `FDEM_PLUGIN_PATH` (see `laws::dynamic`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub plugins: Vec<String>,
    /// The grain.
    pub grain: Grain,
    /// Density and solid law.
    pub material: Material,
    /// Where cohesive interfaces go and their law.
    #[serde(default)]
    pub cohesive: Cohesive,
    /// Contact law between tools and grain (and between fragments).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact: Option<Contact>,
    /// Rigid tools.
    #[serde(default)]
    pub tools: Vec<Tool>,
    /// Prescribed velocities or fixity on node sets.
    #[serde(default)]
    pub constraints: Vec<Constraint>,
    /// Time integration.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Breakage criteria and the stopping rule.
    #[serde(default)]
    pub breakage: BreakageSettings,
    /// What to write, how often, where.
    #[serde(default)]
    pub output: OutputSettings,
    /// The config file this scene was read from (set by [`load`] and [`load_str`]; not
    /// part of the TOML), so later stages can point their messages into it.
    #[serde(skip)]
    pub source: Option<Source>,
}

/// The text of a config file and its path, for messages that name a line of it.
#[derive(Debug, Clone, Default)]
pub struct Source {
    /// The config file as given.
    pub path: PathBuf,
    /// Its text.
    pub text: String,
}

impl Source {
    /// 1-based line of the `n`-th (0-based) table header `header` (e.g. `[[tools]]`),
    /// then of the first `key = ...` at or after it when `key` is given (falling back to
    /// the header's line); `None` where the text does not spell it that way.
    pub fn line(&self, header: &str, n: usize, key: Option<&str>) -> Option<usize> {
        let at = load::line_of_header(&self.text, header, n);
        match key {
            Some(k) => load::line_of_key(&self.text, k, at.unwrap_or(1)).or(at),
            None => at,
        }
    }
}

impl Scene {
    /// An error about this scene found after parsing (an empty region, a tool inside the
    /// grain...): [`Error::Config`] naming the config file and `line` when the scene was
    /// read from one, else [`Error::Model`].
    pub fn error_at(&self, line: Option<usize>, message: String) -> crate::error::Error {
        match &self.source {
            Some(s) => crate::error::Error::Config {
                file: s.path.clone(),
                line,
                message,
            },
            None => crate::error::Error::Model(message),
        }
    }

    /// Line of `key` in the `n`-th `header` table of the config, if known (see [`Source::line`]).
    pub fn line(&self, header: &str, n: usize, key: Option<&str>) -> Option<usize> {
        self.source.as_ref().and_then(|s| s.line(header, n, key))
    }
}

/// Length unit of a mesh file.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Units {
    /// Metres (no scaling).
    #[default]
    M,
    /// Millimetres (scaled by 1e-3 on read).
    Mm,
    /// Micrometres (scaled by 1e-6 on read).
    Um,
}

impl Units {
    /// Factor to metres.
    pub fn to_metres(self) -> f64 {
        match self {
            Units::M => 1.0,
            Units::Mm => 1e-3,
            Units::Um => 1e-6,
        }
    }
}

/// The grain: exactly one of `mesh` or `generator`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grain {
    /// Mesh file (Gmsh, VTU, Abaqus, ...), relative to the config file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// Unit of the mesh coordinates.
    #[serde(default)]
    pub units: Units,
    /// A built-in generator instead of a file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<Generator>,
}

fn default_subdivisions() -> u32 {
    3
}

/// Built-in grain generators. The curved ones build a surface (an icosphere of
/// 20 4^k triangles, `surface_subdivisions` = k, mapped through the shape's radius
/// function) and mesh it with the built-in star-shaped mesher (`mesh` options, `h` at
/// least).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Generator {
    /// A sphere of the given diameter [m], centred at the origin.
    Sphere {
        /// Diameter [m].
        diameter: f64,
        /// Surface triangles 20 4^k (3: 1,280; 4: 5,120).
        #[serde(default = "default_subdivisions")]
        surface_subdivisions: u32,
        /// Mesher options.
        mesh: crate::mesh::mesher::MesherOptions,
    },
    /// An ellipsoid with principal dimensions (full lengths) along x, y, z [m].
    Ellipsoid {
        /// Principal dimensions [m].
        dimensions: [f64; 3],
        /// Surface triangles 20 4^k.
        #[serde(default = "default_subdivisions")]
        surface_subdivisions: u32,
        /// Mesher options.
        mesh: crate::mesh::mesher::MesherOptions,
    },
    /// A spherical-harmonic grain from a coefficient file (relative to the config).
    ShFile {
        /// Coefficient file.
        path: PathBuf,
        /// Surface triangles 20 4^k.
        #[serde(default = "default_subdivisions")]
        surface_subdivisions: u32,
        /// Mesher options.
        mesh: crate::mesh::mesher::MesherOptions,
    },
    /// A synthetic sand-like SH grain from a seed and a spectrum.
    Synthetic {
        /// Seed of the random phases.
        seed: u64,
        /// Shape spectrum (defaults: sub-angular 1 mm sand grain).
        #[serde(default)]
        spectrum: Option<crate::geometry::SyntheticSpectrum>,
        /// Surface triangles 20 4^k.
        #[serde(default = "default_subdivisions")]
        surface_subdivisions: u32,
        /// Mesher options.
        mesh: crate::mesh::mesher::MesherOptions,
    },
    /// A box of `cells` hexahedra per axis, each split into 6 tets [m].
    Box {
        /// Lower corner [m].
        min: [f64; 3],
        /// Upper corner [m].
        max: [f64; 3],
        /// Cells per axis.
        cells: [usize; 3],
    },
}

/// Density and solid law.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Mass density [kg/m^3].
    #[serde(deserialize_with = "density")]
    pub density: f64,
    /// Elastic law of the tets.
    #[serde(deserialize_with = "deserialize_law")]
    pub solid: Box<dyn SolidLaw>,
}

/// Which interior facets carry a cohesive interface element.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Region {
    /// Every interior facet (the FDEM body).
    All,
    /// None: a continuum body with shared nodes.
    #[default]
    None,
    /// Facets whose two tets both have their centroid inside the box [m].
    Box {
        /// Lower corner [m].
        min: [f64; 3],
        /// Upper corner [m].
        max: [f64; 3],
    },
    /// Facets whose two tets both have their centroid inside the sphere [m].
    Sphere {
        /// Centre [m].
        centre: [f64; 3],
        /// Radius [m].
        radius: f64,
    },
    /// Facets between two tets of the named element set (or physical tag as a number).
    ElementSet(String),
    /// Facets between a tet of set `a` and a tet of set `b` (a pre-defined crack surface).
    Between {
        /// First element set name (or tag).
        a: String,
        /// Second element set name (or tag).
        b: String,
    },
}

/// Cohesive interfaces.
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cohesive {
    /// Where CIEs go.
    #[serde(default)]
    pub region: Region,
    /// Their traction-separation law (required unless `region = "none"`).
    #[serde(
        default,
        deserialize_with = "optional_law",
        skip_serializing_if = "Option::is_none"
    )]
    pub law: Option<Box<dyn CohesiveLaw>>,
}

/// Contact settings.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    /// Contact law for tool-grain contact.
    #[serde(deserialize_with = "deserialize_law")]
    pub law: Box<dyn ContactLaw>,
}

/// A rigid tool.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tool {
    /// Name used in histories and messages.
    pub name: String,
    /// Geometry.
    pub shape: ToolShape,
    /// Motion program.
    #[serde(default)]
    pub motion: Motion,
}

/// Tool geometry. Omitted positions are placed touching the grain.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ToolShape {
    /// A flat rigid platen: the half-space behind the plane through `point` with unit
    /// normal `normal` pointing towards the grain.
    Platen {
        /// A point of the plane [m]; omitted: touching the grain.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        point: Option<[f64; 3]>,
        /// Normal towards the grain.
        normal: [f64; 3],
    },
    /// A rigid sphere (a spherical cap or indenter).
    Sphere {
        /// Radius [m].
        radius: f64,
        /// Centre [m]; omitted: on the line from the grain's mass centre along `axis`,
        /// touching the grain.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        centre: Option<[f64; 3]>,
        /// Direction from the grain to the tool (used when `centre` is omitted).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        axis: Option<[f64; 3]>,
    },
}

/// A motion program of a rigid tool or a constrained node set.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Motion {
    /// Does not move.
    #[default]
    Fixed,
    /// Smooth (C1, smoothstep) ramp from rest to `velocity` over `ramp_time`, then constant.
    Ramp {
        /// Final velocity [m/s].
        velocity: [f64; 3],
        /// Ramp duration [s]; 0 starts at full velocity.
        #[serde(default)]
        ramp_time: f64,
    },
    /// Piecewise-linear prescribed displacement through `(times[i], values[i])`, held
    /// after the last time.
    Displacement {
        /// Increasing times [s], starting at 0.
        times: Vec<f64>,
        /// Displacements [m].
        values: Vec<[f64; 3]>,
    },
}

/// Which nodes a constraint acts on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum NodeSelector {
    /// A node set of the mesh.
    NodeSet(String),
    /// Nodes inside a box [m].
    Box {
        /// Lower corner [m].
        min: [f64; 3],
        /// Upper corner [m].
        max: [f64; 3],
    },
}

/// Prescribed motion of a node set.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Constraint {
    /// Name used in messages.
    #[serde(default)]
    pub name: String,
    /// The nodes.
    pub nodes: NodeSelector,
    /// Their motion (default: fixed).
    #[serde(default)]
    pub motion: Motion,
    /// Which components are prescribed (default: all three).
    #[serde(default = "all_components")]
    pub components: [bool; 3],
}

fn all_components() -> [bool; 3] {
    [true; 3]
}

/// When a run ends: the first of the given conditions.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndCondition {
    /// Tool approach [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel: Option<f64>,
    /// Simulated time [s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<f64>,
    /// Number of steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps: Option<u64>,
    /// Stop when a breakage criterion declares the grain broken.
    #[serde(default)]
    pub breakage: bool,
}

/// Time-integration settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSettings {
    /// Fraction of the stable step used, in (0, 1].
    #[serde(default = "default_safety", deserialize_with = "safety_factor")]
    pub safety_factor: f64,
    /// Explicit time step [s], overriding the computed one (a warning if above the limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step: Option<f64>,
    /// When the run ends.
    #[serde(default)]
    pub end: EndCondition,
    /// The run stops when |energy balance error| exceeds this fraction of the external
    /// work (checked once the work exceeds `energy_check_floor`).
    #[serde(default = "default_energy_tol", deserialize_with = "energy_tolerance")]
    pub energy_tolerance: f64,
    /// Work [J] below which the balance is not checked (noise at the start).
    #[serde(default = "default_energy_floor")]
    pub energy_check_floor: f64,
    /// Gravity [m/s^2].
    #[serde(default)]
    pub gravity: [f64; 3],
    /// Worker threads (0: all cores).
    #[serde(default)]
    pub threads: usize,
    /// Bulk viscosity (omitted: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bulk_viscosity: Option<BulkViscosity>,
}

/// Linear and quadratic bulk viscosity coefficients (see `solver::viscous`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BulkViscosity {
    /// Linear coefficient b1 [-] (about the fraction of critical damping of the highest mode).
    #[serde(default = "default_b1")]
    pub linear: f64,
    /// Quadratic coefficient b2 [-] (compression only).
    #[serde(default = "default_b2")]
    pub quadratic: f64,
}

fn default_b1() -> f64 {
    0.06
}
fn default_b2() -> f64 {
    1.2
}

fn default_safety() -> f64 {
    0.9
}
fn default_energy_tol() -> f64 {
    0.05
}
fn default_energy_floor() -> f64 {
    1e-12
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            safety_factor: default_safety(),
            time_step: None,
            end: EndCondition::default(),
            energy_tolerance: default_energy_tol(),
            energy_check_floor: default_energy_floor(),
            gravity: [0.0; 3],
            threads: 0,
            bulk_viscosity: None,
        }
    }
}

/// Breakage criteria evaluated on the history.
#[derive(Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BreakageSettings {
    /// Criteria (array of tables `[[breakage.criteria]]`); the first decides `end.breakage`.
    #[serde(default, deserialize_with = "law_list")]
    pub criteria: Vec<Box<dyn BreakageCriterion>>,
    /// Distance between the two contact points d [m]; omitted: measured between the
    /// first two tools at the start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loading_distance: Option<f64>,
    /// After breakage is detected, go on for this much more travel [m] before stopping.
    #[serde(default)]
    pub post_breakage_travel: f64,
}

/// Output settings.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSettings {
    /// Run directory; omitted: `runs/<config name>` beside the working directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dir: Option<PathBuf>,
    /// History rows: one every this many steps (omitted: about 1,000 rows per run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub history_every: Option<u64>,
    /// Mesh snapshots every this many steps (omitted: first and last only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snapshot_every: Option<u64>,
    /// Write mesh snapshots at all.
    #[serde(default = "yes")]
    pub snapshots: bool,
    /// Write a checkpoint (for `fdem run --restart`) every this many steps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_every: Option<u64>,
    /// Write a checkpoint every this many minutes of wall time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub checkpoint_minutes: Option<f64>,
    /// Keep the checkpoint before the latest one as `checkpoint.prev.bin`.
    #[serde(default)]
    pub checkpoint_keep_previous: bool,
}

fn yes() -> bool {
    true
}

impl Default for OutputSettings {
    fn default() -> Self {
        OutputSettings {
            dir: None,
            history_every: None,
            snapshot_every: None,
            snapshots: true,
            checkpoint_every: None,
            checkpoint_minutes: None,
            checkpoint_keep_previous: false,
        }
    }
}

/// A `deserialize_with` fn for an `f64` field that must satisfy `ok`; its error names the
/// field and the value, e.g. "material.density = -1: must be a finite number > 0".
macro_rules! checked_f64 {
    ($fn_name:ident, $field:literal, $ok:expr, $expected:literal) => {
        fn $fn_name<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
            let v = f64::deserialize(d)?;
            let ok: fn(f64) -> bool = $ok;
            if ok(v) {
                Ok(v)
            } else {
                Err(serde::de::Error::custom(format!(
                    "{} = {v}: {}",
                    $field, $expected
                )))
            }
        }
    };
}

checked_f64!(
    density,
    "material.density",
    |v| v.is_finite() && v > 0.0,
    "must be a finite number > 0 [kg/m^3]"
);
checked_f64!(
    energy_tolerance,
    "solver.energy_tolerance",
    |v| v.is_finite() && v > 0.0,
    "must be a finite number > 0"
);
checked_f64!(
    safety_factor,
    "solver.safety_factor",
    |v| v.is_finite() && v > 0.0 && v <= 1.0,
    "must lie in (0, 1]"
);

fn optional_law<'de, D, T>(d: D) -> Result<Option<Box<T>>, D::Error>
where
    D: Deserializer<'de>,
    T: ?Sized + Registered,
{
    deserialize_law(d).map(Some)
}

fn law_list<'de, D, T>(d: D) -> Result<Vec<Box<T>>, D::Error>
where
    D: Deserializer<'de>,
    T: ?Sized + Registered,
{
    let values = Vec::<toml::Value>::deserialize(d)?;
    values
        .into_iter()
        .map(|v| deserialize_law::<_, T>(v).map_err(serde::de::Error::custom))
        .collect()
}
