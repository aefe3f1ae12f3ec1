//! The experiment as the user describes it: a TOML file parsed into a [`Scene`].
//!
//! A scene names the grain (a mesh file or a generator), the material and every law by
//! `type = "name"`, the tools and their motion, constraints, solver settings, breakage
//! criteria and outputs. It holds no arrays and no solver state, and serializes back to
//! TOML with every default filled in (the run directory keeps it as run).
//!
//! Errors name the config file, the line, the field and the value (see [`load`]).

mod fragments; // fragments (issue 4)
mod load;
pub mod presets;
mod validate;

pub use fragments::FragmentSettings; // fragments (issue 4)

pub use load::{load, load_str, load_with_plugins, parse_with_registry, Loaded};

use crate::laws::{
    deserialize_law, BreakageCriterion, CohesiveLaw, ContactLaw, ExtrinsicLaw, Registered, SolidLaw,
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
    /// Fragment classification and reporting (`[fragments]`, all optional; issue 4).
    #[serde(default)]
    pub fragments: FragmentSettings,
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
    /// grain...): [`Error::Config`](crate::error::Error::Config) naming the config file and `line` when the scene was
    /// read from one, else [`Error::Model`](crate::error::Error::Model).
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

    /// An error that a grain generator or mesher returned about the values of the table
    /// at the dotted path `table` (e.g. `grain.generator.mesh`), as an error of the config
    /// file: the last key the message names as `` `key` = `` gets its whole path
    /// (`` `grain.generator.mesh.h` = ``), else the message is prefixed with `table`; the
    /// line is that of the key, else of the nearest enclosing table the config spells
    /// (the `generator = {...}` line). Errors of other kinds, and every error of a scene
    /// not read from a file, are returned as they are.
    pub fn error_in(&self, table: &str, e: crate::error::Error) -> crate::error::Error {
        let (Some(_), crate::error::Error::Model(m) | crate::error::Error::Other(m)) =
            (&self.source, &e)
        else {
            return e;
        };
        let (message, path) = match load::last_named_key(m) {
            Some(k) => {
                let path = format!("{table}.{}", &m[k.clone()]);
                (format!("{}{path}{}", &m[..k.start], &m[k.end..]), path)
            }
            None => (format!("{table}: {m}"), table.to_string()),
        };
        self.error_at(self.line_of_path(&path), message)
    }

    /// An error of setting up the run of a built model (`solver::Simulation::new`: a
    /// stable time step that is not finite, mass scaling that cannot reach its target) as
    /// an error of the config: at the `[solver.mass_scaling]` line for the latter, else at
    /// the `[material]` line with the material's values named. Other errors, and every
    /// error of a scene not read from a file, are returned as they are.
    pub fn setup_error(&self, e: crate::error::Error) -> crate::error::Error {
        use crate::error::Num;
        let (Some(_), crate::error::Error::Model(m)) = (&self.source, &e) else {
            return e;
        };
        if m.starts_with("solver.mass_scaling") {
            return self.error_at(self.line_of_path("solver.mass_scaling"), m.clone());
        }
        self.error_at(
            self.line_of_path("material"),
            format!(
                "{m} (material.density = {} kg/m^3; material.solid `{}` has wave modulus {} Pa)",
                Num(self.material.density),
                self.material.solid.typetag_name(),
                Num(self.material.solid.wave_modulus())
            ),
        )
    }

    /// Line of the dotted `path` (e.g. `grain.generator.path`) in the config, else of the
    /// nearest enclosing table it spells; `None` without a config file.
    pub fn line_of_path(&self, path: &str) -> Option<usize> {
        self.source
            .as_ref()
            .and_then(|s| load::line_of_path(&s.text, path))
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

/// The grain: exactly one of `mesh`, `generator`, `ct` or `surface`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Grain {
    /// Mesh file (Gmsh, VTU, Abaqus, ...), relative to the config file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mesh: Option<PathBuf>,
    /// Unit of the mesh (or `surface`) coordinates.
    #[serde(default)]
    pub units: Units,
    /// A built-in generator instead of a file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<Generator>,
    /// A grain segmented from an X-ray CT scan, SH-fitted and meshed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ct: Option<CtSource>,
    /// A grain from a closed surface file (a scan surface), optionally SH-fitted, meshed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surface: Option<SurfaceSource>,
    /// Put the model's tets in Morton order of their centroids (`mesh::reorder`): the
    /// step runs faster on several threads. Outputs list tets in that order; the VTU
    /// snapshots carry each tet's id in the input mesh as `input_id`. `false` keeps the
    /// input order.
    #[serde(default = "default_renumber")]
    pub renumber: bool,
    /// With `mesh` (a spherical grain): move the file's nodes towards these contact points
    /// (r-refinement, the built-in mesher's map; topology and tet count unchanged; see
    /// `mesh::sphere_refine`). Each point: `point` \[m\], target `size` \[m\] between h/4 and
    /// h (h the mesh's mean boundary edge), `radius` of the refined region \[m\].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub refinement: Vec<crate::mesh::mesher::RefinementPoint>,
}

fn default_renumber() -> bool {
    true
}

/// Least-squares spherical-harmonic fit of a surface about its mass centre
/// (`geometry::radial`): the SH surface replaces the scanned one before meshing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShFit {
    /// Largest SH degree (0..=60); 15 resolves sand-grain roughness.
    pub degree: usize,
    /// Largest accepted radial error of the fit and depth of folds (rays crossing the
    /// surface more than once), both relative to the mean radius. Above it the grain is
    /// rejected as not representable (not star-shaped about its mass centre).
    #[serde(default = "default_max_fit_error")]
    pub max_error: f64,
}

fn default_max_fit_error() -> f64 {
    0.1
}

fn default_ct_fit() -> ShFit {
    ShFit {
        degree: 15,
        max_error: default_max_fit_error(),
    }
}

fn default_scan_subdivisions() -> u32 {
    4
}

/// Which tet mesher meshes a `ct` or `surface` grain.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MesherKind {
    /// The built-in star-shaped mesher (`mesh::mesher`).
    #[default]
    Builtin,
    /// Gmsh as a separate process (`mesh::gmsh_run`); any closed surface; only `mesh.h` is
    /// used (the interior size cap).
    Gmsh,
}

/// `[grain.surface]`: a closed triangle surface file (.stl, .obj, .ply, .off; coordinates
/// in `grain.units`).
///
/// With `sh_fit` the surface is replaced by its SH fit, sampled on an icosphere of
/// `20 4^surface_subdivisions` triangles, and meshed; without it the surface itself is
/// meshed: the built-in mesher casts rays from the mass centre (the surface must be
/// star-shaped), Gmsh keeps its triangles as the boundary.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceSource {
    /// Surface file, relative to the config file.
    pub path: PathBuf,
    /// SH fit before meshing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sh_fit: Option<ShFit>,
    /// Icosphere level of the fitted SH surface (4: 5,120 triangles).
    #[serde(default = "default_scan_subdivisions")]
    pub surface_subdivisions: u32,
    /// Which mesher.
    #[serde(default)]
    pub mesher: MesherKind,
    /// Mesher options (`h` at least).
    pub mesh: crate::mesh::mesher::MesherOptions,
}

/// Grey threshold of a CT scan: `"otsu"` or a grey value (foreground is `value >= t`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum ThresholdSpec {
    /// Otsu's method.
    #[default]
    Otsu,
    /// A grey value in the image's units.
    Value(f64),
}

/// Which components of a CT scan become the grain: `"largest"`, `"all"` (each a separate
/// body of one mesh, tagged by label) or `[i, j, k]`, the component holding that voxel
/// (0-based indices along x, y, z).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Pick {
    /// The component with the most voxels.
    #[default]
    Largest,
    /// Every component of at least `min_voxels` voxels.
    All,
    /// The component holding this voxel.
    AtVoxel([usize; 3]),
}

/// `[grain.ct]`: a grain segmented from an X-ray CT scan (see `crate::ct`): read, median
/// filter, threshold, label, pick, fill voids, surface, SH fit about the mass centre, mesh.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CtSource {
    /// A folder of TIFF slices, one multi-page TIFF, or the TOML header of a raw volume
    /// (`.toml`), relative to the config file.
    pub path: PathBuf,
    /// Voxel edge \[m\]: a number (metres), a length with its unit (`"3.3 um"`), or three of
    /// either for x, y, z.
    #[serde(deserialize_with = "voxel_size")]
    pub voxel: [f64; 3],
    /// Half-width of the median window \[voxels\]; 0 disables the filter.
    #[serde(default = "one")]
    pub median_radius: usize,
    /// Median over a cube instead of per slice.
    #[serde(default)]
    pub median_3d: bool,
    /// `"otsu"` or a grey value.
    #[serde(default)]
    pub threshold: ThresholdSpec,
    /// `"largest"`, `"all"` or `[i, j, k]`.
    #[serde(default)]
    pub pick: Pick,
    /// With `pick = "all"`: smaller components are noise and skipped.
    #[serde(default = "default_min_voxels")]
    pub min_voxels: u64,
    /// Fill internal voids (pores not connected to the outside).
    #[serde(default = "yes")]
    pub fill_voids: bool,
    /// Gaussian blur of the grain indicator before contouring \[voxels\] (0: staircase).
    #[serde(default = "default_blur")]
    pub surface_blur: f64,
    /// Contour every `surface_step`-th voxel (1: full resolution).
    #[serde(default = "one")]
    pub surface_step: usize,
    /// SH fit of the extracted surface (default degree 15, max_error 0.1).
    #[serde(default = "default_ct_fit")]
    pub sh_fit: ShFit,
    /// Icosphere level of the fitted SH surface (4: 5,120 triangles).
    #[serde(default = "default_scan_subdivisions")]
    pub surface_subdivisions: u32,
    /// Which mesher.
    #[serde(default)]
    pub mesher: MesherKind,
    /// Mesher options (`h` at least).
    pub mesh: crate::mesh::mesher::MesherOptions,
}

fn one() -> usize {
    1
}
fn default_min_voxels() -> u64 {
    1000
}
fn default_blur() -> f64 {
    1.0
}

/// A length \[m\] from a TOML value: a number (metres) or a string with a unit.
fn length_value(v: &toml::Value) -> std::result::Result<f64, String> {
    let x = match v {
        toml::Value::Float(f) => *f,
        toml::Value::Integer(i) => *i as f64,
        toml::Value::String(s) => crate::ct::parse_length(s)?,
        other => return Err(format!("expected a length, found {}", other.type_str())),
    };
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(format!(
            "{} m: must be a finite length > 0",
            crate::error::Num(x)
        ))
    }
}

fn voxel_size<'de, D: Deserializer<'de>>(d: D) -> Result<[f64; 3], D::Error> {
    let v = toml::Value::deserialize(d)?;
    let bad = |m: String| {
        serde::de::Error::custom(format!(
            "grain.ct.voxel = {v}: {m} (expected a number [m], a length such as \"3.3 um\", or \
             three of them)"
        ))
    };
    match &v {
        toml::Value::Array(a) => {
            if a.len() != 3 {
                return Err(bad(format!("{} values", a.len())));
            }
            let mut h = [0.0; 3];
            for (k, x) in a.iter().enumerate() {
                h[k] = length_value(x).map_err(bad)?;
            }
            Ok(h)
        }
        x => length_value(x).map(|h| [h; 3]).map_err(bad),
    }
}

impl<'de> Deserialize<'de> for ThresholdSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = toml::Value::deserialize(d)?;
        match &v {
            toml::Value::String(s) if s == "otsu" => Ok(ThresholdSpec::Otsu),
            toml::Value::Float(f) if f.is_finite() => Ok(ThresholdSpec::Value(*f)),
            toml::Value::Integer(i) => Ok(ThresholdSpec::Value(*i as f64)),
            _ => Err(serde::de::Error::custom(format!(
                "grain.ct.threshold = {v}: expected \"otsu\" or a grey value"
            ))),
        }
    }
}

impl Serialize for ThresholdSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            ThresholdSpec::Otsu => s.serialize_str("otsu"),
            ThresholdSpec::Value(v) => s.serialize_f64(*v),
        }
    }
}

impl<'de> Deserialize<'de> for Pick {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let v = toml::Value::deserialize(d)?;
        let bad = || {
            serde::de::Error::custom(format!(
                "grain.ct.pick = {v}: expected \"largest\", \"all\" or a voxel [i, j, k] \
                 (0-based indices)"
            ))
        };
        match &v {
            toml::Value::String(s) if s == "largest" => Ok(Pick::Largest),
            toml::Value::String(s) if s == "all" => Ok(Pick::All),
            toml::Value::Array(a) if a.len() == 3 => {
                let mut ijk = [0usize; 3];
                for (k, x) in a.iter().enumerate() {
                    ijk[k] = x
                        .as_integer()
                        .and_then(|i| usize::try_from(i).ok())
                        .ok_or_else(bad)?;
                }
                Ok(Pick::AtVoxel(ijk))
            }
            _ => Err(bad()),
        }
    }
}

impl Serialize for Pick {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Pick::Largest => s.serialize_str("largest"),
            Pick::All => s.serialize_str("all"),
            Pick::AtVoxel(v) => v.serialize(s),
        }
    }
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
    /// A sphere of the given diameter \[m\], centred at the origin.
    Sphere {
        /// Diameter \[m\].
        diameter: f64,
        /// Surface triangles 20 4^k (3: 1,280; 4: 5,120).
        #[serde(default = "default_subdivisions")]
        surface_subdivisions: u32,
        /// Mesher options.
        mesh: crate::mesh::mesher::MesherOptions,
    },
    /// An ellipsoid with principal dimensions (full lengths) along x, y, z \[m\].
    Ellipsoid {
        /// Principal dimensions \[m\].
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
    /// A box of `cells` hexahedra per axis, each split into 6 tets \[m\].
    Box {
        /// Lower corner \[m\].
        min: [f64; 3],
        /// Upper corner \[m\].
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
    /// Facets whose two tets both have their centroid inside the box \[m\].
    Box {
        /// Lower corner \[m\].
        min: [f64; 3],
        /// Upper corner \[m\].
        max: [f64; 3],
    },
    /// Facets whose two tets both have their centroid inside the sphere \[m\].
    Sphere {
        /// Centre \[m\].
        centre: [f64; 3],
        /// Radius \[m\].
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
    /// extrinsic: `"intrinsic"` (default: every CIE present and elastic from the start) or
    /// `"extrinsic"` (the body starts continuous; a CIE is inserted on a facet when its
    /// traction meets the criterion, `solver::extrinsic`).
    #[serde(default, skip_serializing_if = "Insertion::is_intrinsic")]
    pub insertion: Insertion,
    /// extrinsic: the law and settings of extrinsic insertion (required with
    /// `insertion = "extrinsic"`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extrinsic: Option<ExtrinsicSettings>,
}

/// How CIEs come to be (extrinsic: issue 8 item 2).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Insertion {
    /// Every CIE of the region is there from the start, with its elastic branch.
    #[default]
    Intrinsic,
    /// CIEs are inserted where and when the facet traction meets the criterion.
    Extrinsic,
}

impl Insertion {
    /// The default mode.
    pub fn is_intrinsic(&self) -> bool {
        *self == Insertion::Intrinsic
    }
}

/// `[cohesive.extrinsic]`: extrinsic insertion settings.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExtrinsicSettings {
    /// The extrinsic law (e.g. `{ type = "linear_softening", g_nc = 100.0 }`).
    #[serde(deserialize_with = "deserialize_law")]
    pub law: Box<dyn ExtrinsicLaw>,
    /// Steps between insertion checks (default 2: the check costs about a quarter of a
    /// step on the reference sphere, so every other step keeps it near 14 %; the
    /// insertion traction is brought back onto the strength surface either way).
    #[serde(default = "two_steps")]
    pub check_every: u64,
}

fn two_steps() -> u64 {
    2
}

/// Contact settings.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Contact {
    /// Contact law for tool-grain contact, and for fragment contact.
    #[serde(deserialize_with = "deserialize_law")]
    pub law: Box<dyn ContactLaw>,
    /// Node-to-face contact between fragments, between the crack faces of one fragment and
    /// between separate bodies of one mesh (`solver::fragment_contact`). Omitted: on when
    /// the model has CIEs or the mesh holds more than one body, off otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fragments: Option<bool>,
    /// Verlet margin of the fragment-contact broad phase \[m\] (> 0): candidate pairs are
    /// rebuilt when a contact node has moved more than half of it. Omitted: a quarter of
    /// the smallest tet height.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub search_margin: Option<f64>,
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
        /// A point of the plane \[m\]; omitted: touching the grain.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        point: Option<[f64; 3]>,
        /// Normal towards the grain.
        normal: [f64; 3],
    },
    /// A rigid sphere (a spherical cap or indenter).
    Sphere {
        /// Radius \[m\].
        radius: f64,
        /// Centre \[m\]; omitted: on the line from the grain's mass centre along `axis`,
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
        /// Ramp duration \[s\]; 0 starts at full velocity.
        #[serde(default)]
        ramp_time: f64,
    },
    /// Piecewise-linear prescribed displacement through `(times[i], values[i])`, held
    /// after the last time.
    Displacement {
        /// Increasing times \[s\], starting at 0.
        times: Vec<f64>,
        /// Displacements \[m\].
        values: Vec<[f64; 3]>,
    },
}

/// Which nodes a constraint acts on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum NodeSelector {
    /// A node set of the mesh.
    NodeSet(String),
    /// Nodes inside a box \[m\].
    Box {
        /// Lower corner \[m\].
        min: [f64; 3],
        /// Upper corner \[m\].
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
    /// Tool approach \[m\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub travel: Option<f64>,
    /// Simulated time \[s\].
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
    /// Explicit time step \[s\], overriding the computed one (a warning if above the limit).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step: Option<f64>,
    /// The step as this multiple of the computed critical step, overriding
    /// `safety_factor` and allowed above 1: for stability studies that sweep the step
    /// across the limit (a run above it is meant to go unstable and be stopped).
    /// Exclusive with `time_step` and with mass scaling.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_factor: Option<f64>,
    /// When the run ends.
    #[serde(default)]
    pub end: EndCondition,
    /// The run stops when |energy balance error| exceeds this fraction of the external
    /// work (checked once the work exceeds `energy_check_floor`).
    #[serde(default = "default_energy_tol", deserialize_with = "energy_tolerance")]
    pub energy_tolerance: f64,
    /// Work \[J\] below which the balance is not checked (noise at the start).
    #[serde(
        default = "default_energy_floor",
        deserialize_with = "energy_check_floor"
    )]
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
    /// Mass scaling (omitted: none; see `solver::mass_scaling`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass_scaling: Option<MassScaling>,
    /// The run stops when a surface node is deeper inside a tool than this fraction of
    /// its local element height (see `solver::health`).
    #[serde(default = "default_max_penetration")]
    pub max_penetration: f64,
}

/// Mass scaling: exactly one of the two fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassScaling {
    /// The time step to run at \[s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_time_step: Option<f64>,
    /// Or: the target as this multiple (> 1) of the unscaled step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factor: Option<f64>,
}

fn default_max_penetration() -> f64 {
    0.5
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
            time_step_factor: None,
            end: EndCondition::default(),
            energy_tolerance: default_energy_tol(),
            energy_check_floor: default_energy_floor(),
            gravity: [0.0; 3],
            threads: 0,
            bulk_viscosity: None,
            mass_scaling: None,
            max_penetration: default_max_penetration(),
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
    /// Distance between the two contact points d \[m\]; omitted: measured between the
    /// first two tools at the start.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loading_distance: Option<f64>,
    /// After breakage is detected, go on for this much more travel \[m\] before stopping.
    #[serde(default, deserialize_with = "post_breakage_travel")]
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
                    "{} = {}: {}",
                    $field,
                    crate::error::Num(v),
                    $expected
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
    energy_check_floor,
    "solver.energy_check_floor",
    |v| v.is_finite() && v >= 0.0,
    "must be a finite number >= 0 [J] (NaN would turn the energy check off)"
);
checked_f64!(
    post_breakage_travel,
    "breakage.post_breakage_travel",
    |v| v.is_finite() && v >= 0.0,
    "must be a finite length >= 0 [m]"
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
        .enumerate()
        .map(|(i, v)| {
            deserialize_law::<_, T>(v)
                .map_err(|e| serde::de::Error::custom(load::entry_error(i, e.message())))
        })
        .collect()
}
