//! # fdem-plugin-sdk
//!
//! Write fdem laws in your own crate, compile it as a `cdylib`, and load it at run time
//! with `plugins = ["path/to/libyours.so"]` in the config; the laws are then available as
//! `type = "namespace/name"`.
//!
//! A plugin implements the safe traits of this crate ([`CohesiveLaw`],
//! [`InitiationCriterion`], [`SolidLaw`]) on serde types, and invokes [`export_plugin!`] once:
//!
//! ```text
//! fdem_plugin_sdk::export_plugin! {
//!     namespace: "example",
//!     cohesive: [ExpSoftening],
//!     initiation: [WeibullStrength],
//! }
//! ```
//!
//! The macro generates the C entry point (`fdem_plugin_v1`) and one `extern "C"`
//! function per law operation; each catches panics and turns them into error codes, so a
//! plugin never aborts the host. Parameters arrive as TOML text, are parsed with serde
//! (use `#[serde(deny_unknown_fields)]`) and checked by [`Law::validate`]; errors name the
//! field and the value. Laws are evaluated in batches over host-owned arrays (see
//! [`abi`]), so a call costs about what a built-in law costs.
//!
//! Rules: no `unsafe` needed in plugin code; do not start threads (the host may call a
//! law from several threads at once on disjoint points, hence `Send + Sync`); do not
//! build the plugin with `panic = "abort"` (panics could then not be caught).

pub mod abi;
#[doc(hidden)]
pub mod export;

pub use abi::{CohesiveOut as CohesiveResponse, OnsetOut as Onset};
#[doc(hidden)]
pub use export as __private;

use serde::de::DeserializeOwned;
use serde::Serialize;

/// Version of this SDK, recorded in every plugin.
pub const SDK_VERSION: &str = env!("CARGO_PKG_VERSION");

/// Documentation of one parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamDoc {
    /// Key in the config.
    pub name: &'static str,
    /// SI unit, or "-" for dimensionless.
    pub unit: &'static str,
    /// One line of explanation.
    pub doc: &'static str,
}

/// A rejected parameter; displays as fdem's built-ins do: `` `field` = value: expected ``.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamError {
    /// Parameter name as written in the config.
    pub field: String,
    /// The offending value, formatted.
    pub value: String,
    /// What was expected instead.
    pub expected: String,
}

impl ParamError {
    /// Build an error for `field` holding `value`. A number is written in its shortest
    /// form, in exponent notation below 1e-4 and from 1e16 in magnitude (`1e308`, not its
    /// 309 digits), as fdem writes numbers in messages.
    pub fn new(field: &str, value: impl std::fmt::Display, expected: &str) -> Self {
        ParamError {
            field: field.to_string(),
            value: short_number(value.to_string()),
            expected: expected.to_string(),
        }
    }
}

/// `text` in exponent form when it is an `f64` written by `{}` with a magnitude below
/// 1e-4 or from 1e16; any other text (a name, an integer `{}` would not write so) is
/// returned as it is.
fn short_number(text: String) -> String {
    match text.parse::<f64>() {
        Ok(x) if x.to_string() == text => {
            let a = x.abs();
            if a.is_finite() && a != 0.0 && !(1e-4..1e16).contains(&a) {
                format!("{x:e}")
            } else {
                text
            }
        }
        _ => text,
    }
}

impl std::fmt::Display for ParamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "`{}` = {}: {}", self.field, self.value, self.expected)
    }
}

impl std::error::Error for ParamError {}

/// Check `value > 0` and finite.
pub fn require_positive(field: &str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(field, value, "must be a finite number > 0"))
    }
}

/// Check `value >= 0` and finite.
pub fn require_non_negative(field: &str, value: f64) -> Result<(), ParamError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(
            field,
            value,
            "must be a finite number >= 0",
        ))
    }
}

/// What every plugin law provides. `Default` gives the reference parameters, which are
/// also the defaults of omitted keys (use `#[serde(default)]`); `Serialize` writes the
/// resolved parameters back into the run directory.
pub trait Law: Default + Serialize + DeserializeOwned + Send + Sync + 'static {
    /// Name inside the plugin's namespace: lower case letters, digits and `_`.
    const NAME: &'static str;
    /// One line.
    const SUMMARY: &'static str;
    /// Every parameter.
    const PARAMS: &'static [ParamDoc];
    /// Check every parameter; the error names the field and the value.
    fn validate(&self) -> Result<(), ParamError>;
}

/// Parse and validate a law from its parameters as TOML text (the config table without
/// `type`). The messages have the same form as fdem's built-in laws.
pub fn parse_law<L: Law>(text: &str) -> Result<L, String> {
    let table: toml::Table =
        toml::from_str(text).map_err(|e| format!("parameters are not a TOML table: {e}"))?;
    let law = L::deserialize(toml::Value::Table(table.clone()))
        .map_err(|e| name_the_key::<L>(&table, first_line(e.message())))?;
    law.validate().map_err(|e| e.to_string())?;
    Ok(law)
}

/// The first line of a toml error message, without any key context after it.
fn first_line(message: &str) -> &str {
    message.lines().next().unwrap_or("").trim()
}

/// serde's type errors ("invalid type: string \"x\", expected f64") name no key: find the
/// key whose value alone (the others at their defaults) reproduces `message` and prefix
/// it as "`key` = value: ", as fdem's built-in laws do. Other messages are returned as
/// they are.
fn name_the_key<L: Law>(table: &toml::Table, message: &str) -> String {
    if ["invalid type", "invalid value", "invalid length"]
        .iter()
        .any(|p| message.starts_with(p))
    {
        for (key, v) in table {
            let mut one = toml::Table::new();
            one.insert(key.clone(), v.clone());
            if let Err(e) = L::deserialize(toml::Value::Table(one)) {
                if first_line(e.message()) == message {
                    return format!("`{key}` = {v}: {message}");
                }
            }
        }
    }
    message.to_string()
}

/// Traction-separation law of a zero-thickness cohesive interface (the plugin side of
/// `fdem_core::laws::CohesiveLaw`).
pub trait CohesiveLaw: Law {
    /// History values per integration point.
    fn n_state(&self) -> usize;
    /// Initialise the history of point `point` (a stable global index).
    fn init_state(&self, point: usize, state: &mut [f64]);
    /// Largest tangent stiffness per unit area (n, s, t) [Pa/m].
    fn max_stiffness(&self) -> [f64; 3];
    /// Advance one point to separation `delta` = (n, s, t) \[m\]. An `Err` stops the run
    /// with that message.
    fn update(&self, delta: &[f64; 3], state: &mut [f64]) -> Result<CohesiveResponse, String>;
    /// Batch form; `state` holds `n_state()` values per point, back to back. The default
    /// calls [`CohesiveLaw::update`] per point.
    fn update_batch(
        &self,
        delta: &[[f64; 3]],
        state: &mut [f64],
        out: &mut [CohesiveResponse],
    ) -> Result<(), String> {
        let n = self.n_state();
        for (i, (d, o)) in delta.iter().zip(out.iter_mut()).enumerate() {
            *o = self.update(d, &mut state[i * n..(i + 1) * n])?;
        }
        Ok(())
    }
    /// The stiffness K of the law's intact branch, if it has one (see
    /// `fdem_core::laws::CohesiveLaw::intact_stiffness`). `Some(K)` promises, for every
    /// history with [`CohesiveLaw::is_intact`] and every separation whose trial traction
    /// t = K delta has [`CohesiveLaw::intact_index`] below 1: `update` returns exactly
    /// `traction = t`, `damage = 0`, `recoverable = (t_n d_n + (t_s d_s + t_t d_t)) / 2`
    /// and `mode_mix = -1`, and leaves the history unchanged. fdem then evaluates such
    /// points itself, without calling the plugin per step, so an intact interface costs
    /// what the built-in laws' does. The default, `None`, is always safe.
    fn intact_stiffness(&self) -> Option<[f64; 3]> {
        None
    }
    /// Is the point with history `state` on the intact branch? Asked once per point when
    /// a run starts.
    fn is_intact(&self, _state: &[f64]) -> bool {
        false
    }
    /// Failure indices of trial tractions given as lanes (`trial[c][i]` component c of
    /// point i \[Pa\]; history of point i at `state[i * stride + first..][..n_state()]`);
    /// the same index `update` compares with 1. The default answers infinity (never
    /// stay intact).
    fn intact_index(
        &self,
        _trial: [&[f64]; 3],
        _state: &[f64],
        _stride: usize,
        _first: usize,
        out: &mut [f64],
    ) {
        out.fill(f64::INFINITY);
    }
}

/// Decides when an undamaged interface point starts to soften (the plugin side of
/// `fdem_core::laws::InitiationCriterion`).
pub trait InitiationCriterion: Law {
    /// History values per point (per-point properties).
    fn n_state(&self) -> usize {
        0
    }
    /// Initialise per-point properties of point `point` (a stable global index: draw
    /// random properties from it and a seed, never from evaluation order).
    fn init_state(&self, _point: usize, _state: &mut [f64]) {}
    /// Failure index of traction `t` = (n, s, t) \[Pa\].
    fn index(&self, t: &[f64; 3], state: &[f64]) -> f64;
    /// Index, onset fraction and mode mix. The default bisects the fraction (60 halvings)
    /// and takes the mode mix from [`shear_ratio`], as fdem's trait default does.
    fn check(&self, t: &[f64; 3], delta: &[f64; 3], state: &[f64]) -> Onset {
        let index = self.index(t, state);
        let fraction = if index >= 1.0 {
            onset_fraction_by_bisection(|tm| self.index(tm, state), t)
        } else {
            1.0
        };
        Onset {
            index,
            fraction,
            shear_ratio: shear_ratio(t, delta),
        }
    }
}

/// Elastic response of the solid per unit reference volume (the plugin side of
/// `fdem_core::laws::SolidLaw`). Matrices are 3 x 3 in column-major order (entry (i, j)
/// at index `i + 3 j`, nalgebra's storage order).
pub trait SolidLaw: Law {
    /// Young's modulus \[Pa\] (small strain), used for default penalties.
    fn youngs_modulus(&self) -> f64;
    /// Upper bound of the P-wave modulus lambda + 2 mu \[Pa\] over the strains a run reaches.
    fn wave_modulus(&self) -> f64;
    /// First Piola-Kirchhoff stress P \[Pa\] and strain energy density W [J/m^3] for the
    /// deformation gradient `f`.
    fn stress(&self, f: &[f64; 9]) -> ([f64; 9], f64);
    /// Batch form; the default calls [`SolidLaw::stress`] per point.
    fn stress_batch(&self, f: &[[f64; 9]], p: &mut [[f64; 9]], w: &mut [f64]) {
        for ((fi, pi), wi) in f.iter().zip(p.iter_mut()).zip(w.iter_mut()) {
            let (s, e) = self.stress(fi);
            *pi = s;
            *wi = e;
        }
    }
}

/// Shear share G_shear / G_T of the energy split G_n = <t_n> <delta_n> / 2,
/// G_s + G_t = (t_s delta_s + t_t delta_t) / 2 (identical to `fdem_core::laws::shear_ratio`).
#[inline]
pub fn shear_ratio(t: &[f64; 3], delta: &[f64; 3]) -> f64 {
    let gn = 0.5 * t[0].max(0.0) * delta[0].max(0.0);
    let gs = 0.5 * (t[1] * delta[1] + t[2] * delta[2]).abs();
    let total = gn + gs;
    if total > 0.0 {
        gs / total
    } else {
        0.0
    }
}

/// The fraction s in (0, 1] of the trial traction `t` at which `index(s t)` reaches 1,
/// by 60 halvings (1e-18 resolution); valid for any index that grows along the ray. The
/// default of both the host's and the SDK's initiation traits.
pub fn onset_fraction_by_bisection(index: impl Fn(&[f64; 3]) -> f64, t: &[f64; 3]) -> f64 {
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if index(&[t[0] * mid, t[1] * mid, t[2] * mid]) >= 1.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// Export the plugin's laws: generates the `fdem_plugin_v1` entry point.
///
/// ```text
/// fdem_plugin_sdk::export_plugin! {
///     namespace: "example",
///     cohesive: [ExpSoftening, Bilinear],
///     initiation: [WeibullStrength],
/// }
/// ```
/// Each list may be omitted (`solid: [...]` comes last). Use it once per library.
#[macro_export]
macro_rules! export_plugin {
    (
        namespace: $ns:expr
        $(, cohesive: [$($c:ty),* $(,)?])?
        $(, initiation: [$($i:ty),* $(,)?])?
        $(, solid: [$($s:ty),* $(,)?])?
        $(,)?
    ) => {
        /// Entry point of this fdem plugin (generated by `export_plugin!`).
        #[allow(unsafe_code)]
        #[no_mangle]
        pub extern "C" fn fdem_plugin_v1() -> *const $crate::abi::PluginHeader {
            static TABLE: $crate::__private::OnceTable = $crate::__private::OnceTable::new();
            TABLE.header($ns, || {
                #[allow(unused_mut)]
                let mut laws = ::std::vec::Vec::new();
                $($( laws.push($crate::__private::cohesive_spec::<$c>()); )*)?
                $($( laws.push($crate::__private::initiation_spec::<$i>()); )*)?
                $($( laws.push($crate::__private::solid_spec::<$s>()); )*)?
                laws
            })
        }
    };
}
