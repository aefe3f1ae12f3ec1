//! The seams a researcher swaps: five law traits, the mixed-mode rule, and the registry
//! that picks them by name from a config.
//!
//! | trait | in | out |
//! | --- | --- | --- |
//! | [`SolidLaw`] | deformation gradient F | first Piola-Kirchhoff stress P \[Pa\], strain energy density [J/m^3] |
//! | [`CohesiveLaw`] | separation (n, s, t) \[m\] + history | traction \[Pa\], damage, recoverable energy [J/m^2], mode mix |
//! | [`InitiationCriterion`] | traction \[Pa\] (+ separation) | failure index, onset fraction, mode mix |
//! | [`MixedModeRule`] | mode I/II energies and the mode mix | critical energy G_C [J/m^2] |
//! | [`ContactLaw`] | gap, slip increment, area + history | force \[N\], dissipated and stored energy \[J\] |
//! | [`BreakageCriterion`] | a run's history | broken or not, when, and the critical value |
//! | [`ExtrinsicLaw`] | facet traction \[Pa\] (insertion), then separation \[m\] + history | traction \[Pa\], damage, recoverable energy [J/m^2], mode mix |
//!
//! Laws are immutable after construction (`&self` everywhere); per-point history lives in
//! flat `f64` arrays the solver owns, sized by `n_state()`, so that hot loops stay flat and
//! a run-time plugin can be handed the same arrays.
//!
//! Every law is serde-serializable through `typetag` (the `type = "name"` key), so the
//! run directory records the laws exactly as run, with defaults filled in. Deserialization
//! goes through the [`Registry`], which knows built-ins and run-time plugins alike.

pub mod dynamic;
mod registry;

pub use registry::{
    deserialize_law, Builder, BuiltinLaw, LawInfo, LawKind, ParamDoc, Registered, Registry, Table,
};

use crate::error::ParamError;
use nalgebra::Matrix3;
use std::fmt::Debug;

/// Elastic response of the solid, per unit reference volume.
#[typetag::serde(tag = "type")]
pub trait SolidLaw: Send + Sync + Debug {
    /// Check every parameter; the error names the field and the value.
    fn validate(&self) -> Result<(), ParamError>;
    /// Young's modulus \[Pa\] (small-strain), used for default penalties.
    fn youngs_modulus(&self) -> f64;
    /// Upper bound of the P-wave modulus lambda + 2 mu \[Pa\] over the strains a run reaches;
    /// it bounds the stable time step.
    fn wave_modulus(&self) -> f64;
    /// First Piola-Kirchhoff stress P \[Pa\] and strain energy density W [J/m^3] for the
    /// deformation gradient `f`.
    fn stress(&self, f: &Matrix3<f64>) -> (Matrix3<f64>, f64);
    /// Batch form over many points; the default calls [`SolidLaw::stress`] per point, in
    /// one loop compiled for the baseline instruction set, with AVX and with AVX-512
    /// ([`stress_points`]).
    fn stress_batch(&self, f: &[Matrix3<f64>], p: &mut [Matrix3<f64>], w: &mut [f64]) {
        stress_points(self, f, p, w);
    }
    /// Lane form over the first `n` points of a batch of [`LANES`] (the tets' force loop
    /// calls it once per batch): `f[3 c + r][i]` is F_rc of point i (column-major, the
    /// storage order of `Matrix3`), and the law writes P_rc into `p[3 c + r][i]` and W
    /// into `w[i]`. Lanes from `n` on hold arbitrary values (zeros, an earlier batch's,
    /// possibly not finite); a law may compute them (a loop over every lane vectorizes
    /// without a remainder) but must not fail, panic or record anything on them, and the
    /// caller never reads them. It must give the bits of [`SolidLaw::stress`] at every
    /// point below `n`; the default does so through the law's
    /// [`SolidLaw::stress_batch`] ([`stress_lanes_by_batch`]).
    fn stress_lanes(&self, f: &[Lanes; 9], p: &mut [Lanes; 9], w: &mut Lanes, n: usize) {
        stress_lanes_by_batch(self, f, p, w, n);
    }
}

/// Points per batch of [`SolidLaw::stress_lanes`].
pub const LANES: usize = 64;

/// One value over the points of a lane batch.
pub type Lanes = [f64; LANES];

/// [`SolidLaw::stress_lanes`] by one [`SolidLaw::stress_batch`] call over the batch's `n`
/// points (each law's own batch form: one plugin call for a run-time plugin, the
/// multiversioned per-point loop [`stress_points`] by default).
pub fn stress_lanes_by_batch<L: SolidLaw + ?Sized>(
    law: &L,
    f: &[Lanes; 9],
    p: &mut [Lanes; 9],
    w: &mut Lanes,
    n: usize,
) {
    let n = n.min(LANES);
    let mut fm = [Matrix3::zeros(); LANES];
    for (i, fi) in fm[..n].iter_mut().enumerate() {
        *fi = Matrix3::from_fn(|r, c| f[3 * c + r][i]);
    }
    let mut pm = [Matrix3::zeros(); LANES];
    let mut wm = [0.0; LANES];
    law.stress_batch(&fm[..n], &mut pm[..n], &mut wm[..n]);
    for (i, (pi, &wi)) in pm[..n].iter().zip(&wm[..n]).enumerate() {
        for (e, pe) in p.iter_mut().enumerate() {
            pe[i] = pi[e];
        }
        w[i] = wi;
    }
}

/// [`SolidLaw::stress`] of `law` point by point over a batch, compiled for the baseline
/// instruction set, with AVX and with AVX-512, picked at run time (`multiversion`, or the
/// baseline under [`crate::isa::set_baseline_only`]): they encode the same IEEE
/// operations (Rust contracts nothing to FMA), so the batch gives the bits of the
/// single-point call. Each law's default [`SolidLaw::stress_batch`] instantiates it for
/// its own type, so `stress` is inlined into every version.
pub fn stress_points<L: SolidLaw + ?Sized>(
    law: &L,
    f: &[Matrix3<f64>],
    p: &mut [Matrix3<f64>],
    w: &mut [f64],
) {
    if crate::isa::baseline_only() {
        stress_loop(law, f, p, w)
    } else {
        stress_simd(law, f, p, w)
    }
}

/// [`stress_loop`] compiled for the baseline instruction set, with AVX and with AVX-512.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn stress_simd<L: SolidLaw + ?Sized>(
    law: &L,
    f: &[Matrix3<f64>],
    p: &mut [Matrix3<f64>],
    w: &mut [f64],
) {
    stress_loop(law, f, p, w)
}

/// The loop of [`stress_points`].
#[inline(always)]
fn stress_loop<L: SolidLaw + ?Sized>(
    law: &L,
    f: &[Matrix3<f64>],
    p: &mut [Matrix3<f64>],
    w: &mut [f64],
) {
    for ((fi, pi), wi) in f.iter().zip(p.iter_mut()).zip(w.iter_mut()) {
        (*pi, *wi) = law.stress(fi);
    }
}

/// What a cohesive law returns at one integration point.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CohesiveResponse {
    /// Traction (n, s, t) in the interface frame \[Pa\], acting to close the separation.
    pub traction: [f64; 3],
    /// Damage D in [0, 1]; 1 means the point carries no tension or shear any more.
    pub damage: f64,
    /// Energy that unloading would give back now [J/m^2].
    pub recoverable: f64,
    /// Mode-mix indicator chi = 1 - G_n / G_T at initiation: 0 pure tension, 1 pure shear,
    /// -1 before initiation.
    pub mode_mix: f64,
}

/// Traction-separation law of a zero-thickness cohesive interface.
#[typetag::serde(tag = "type")]
pub trait CohesiveLaw: Send + Sync + Debug {
    /// Check every parameter.
    fn validate(&self) -> Result<(), ParamError>;
    /// Number of history values per integration point.
    fn n_state(&self) -> usize;
    /// Initialise the history of integration point `point` (a stable global index, so a
    /// law can draw per-point properties from a seed).
    fn init_state(&self, point: usize, state: &mut [f64]);
    /// Largest tangent stiffness per unit area along (n, s, t) [Pa/m], for the stable step.
    fn max_stiffness(&self) -> [f64; 3];
    /// Advance one point to separation `delta` = (n, s, t) \[m\], updating its history.
    fn update(&self, delta: &[f64; 3], state: &mut [f64]) -> CohesiveResponse;
    /// Batch form; `state` holds `n_state()` values per point, back to back.
    fn update_batch(&self, delta: &[[f64; 3]], state: &mut [f64], out: &mut [CohesiveResponse]) {
        let n = self.n_state();
        for (i, (d, o)) in delta.iter().zip(out.iter_mut()).enumerate() {
            *o = self.update(d, &mut state[i * n..(i + 1) * n]);
        }
    }
    /// The law's intact branch, if it has one the solver may evaluate without the law
    /// (`None`, the default: every point goes through [`CohesiveLaw::update_batch`]).
    ///
    /// `Some(K)` promises, for every history `state` with [`CohesiveLaw::is_intact`] and
    /// every separation `delta` whose trial traction `t = K delta` (component by
    /// component, compression included) has [`CohesiveLaw::intact_index_lanes`] below 1:
    /// `update(delta, state)` returns exactly `traction = t`, `damage = 0`,
    /// `recoverable = (t_n d_n + (t_s d_s + t_t d_t)) / 2` and `mode_mix = -1`, and
    /// leaves `state` unchanged. The solver then keeps no per-step history for such
    /// points (`solver::cohesive`): an intact point's work is its elastic energy.
    fn intact_stiffness(&self) -> Option<[f64; 3]> {
        None
    }
    /// Is the point with history `state` on the intact branch (see
    /// [`CohesiveLaw::intact_stiffness`])? The default, `false`, is always safe.
    fn is_intact(&self, _state: &[f64]) -> bool {
        false
    }
    /// Failure indices of the trial tractions of `out.len()` points given as lanes,
    /// `trial[c][i]` component c of point i \[Pa\], the history of point i at
    /// `state[i * stride + first..][..n_state()]`: a point whose index is 1 or more (or
    /// NaN) leaves the intact branch and goes to [`CohesiveLaw::update`]. The default
    /// answers infinity (never stay intact).
    fn intact_index_lanes(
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

/// Outcome of an initiation check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Onset {
    /// Failure index f(t): below 1 intact, 1 or above initiated.
    pub index: f64,
    /// The fraction s in (0, 1] of the trial traction at which f(s t) = 1 along the
    /// proportional path (1 when not initiated).
    pub fraction: f64,
    /// Shear share of the energy at onset, G_shear / G_T in [0, 1].
    pub shear_ratio: f64,
}

/// Decides when an undamaged interface point starts to soften.
#[typetag::serde(tag = "type")]
pub trait InitiationCriterion: Send + Sync + Debug {
    /// Check every parameter.
    fn validate(&self) -> Result<(), ParamError>;
    /// History values per point (0 unless the criterion has per-point properties).
    fn n_state(&self) -> usize {
        0
    }
    /// Initialise per-point properties of point `point`.
    fn init_state(&self, _point: usize, _state: &mut [f64]) {}
    /// Failure index of traction `t` = (n, s, t) \[Pa\]; compression never initiates.
    fn index(&self, t: &[f64; 3], state: &[f64]) -> f64;
    /// Failure indices of many points in one call: `out[i] = index(&t[i], h_i)` with the
    /// history of point i at `h_i = state[i * stride + offset..][..n_state()]` (the layout
    /// of a cohesive law that keeps the criterion's values after its own `offset` values,
    /// `stride` per point). A built-in criterion runs an inlined loop here, so a cohesive
    /// law avoids one dynamic call per point; the default calls
    /// [`InitiationCriterion::index`] per point (what run-time plugins get).
    fn index_batch(
        &self,
        t: &[[f64; 3]],
        state: &[f64],
        stride: usize,
        offset: usize,
        out: &mut [f64],
    ) {
        let n = self.n_state();
        for (i, (ti, o)) in t.iter().zip(out.iter_mut()).enumerate() {
            let s = i * stride + offset;
            *o = self.index(ti, &state[s..s + n]);
        }
    }
    /// [`InitiationCriterion::index_batch`] with the tractions as lanes: `t[c][i]` is
    /// component c of point i's traction \[Pa\], for the `out.len()` points. A built-in
    /// criterion without history runs a loop over contiguous lanes here (packed SIMD);
    /// the default copies the lanes into points, 64 at a time, and calls `index_batch`.
    fn index_lanes(
        &self,
        t: [&[f64]; 3],
        state: &[f64],
        stride: usize,
        offset: usize,
        out: &mut [f64],
    ) {
        const N: usize = 64;
        let mut points = [[0.0; 3]; N];
        for (j, o) in out.chunks_mut(N).enumerate() {
            let base = j * N;
            for (i, p) in points[..o.len()].iter_mut().enumerate() {
                *p = [t[0][base + i], t[1][base + i], t[2][base + i]];
            }
            let st = state.get(base * stride..).unwrap_or(&[]);
            self.index_batch(&points[..o.len()], st, stride, offset, o);
        }
    }
    /// A traction magnitude \[Pa\] below which the index is certainly below 1 at every
    /// point, |t| < floor => index(t) < 1 (0: unknown). Extrinsic insertion uses it to
    /// skip facets far from their strength without evaluating their traction.
    fn strength_floor(&self) -> f64 {
        0.0
    }
    /// Full check: index, onset fraction along the proportional path and mode mix.
    ///
    /// The default finds the fraction by bisection (valid for any index that grows
    /// monotonically along a ray) and the mode mix from the energy split
    /// G_i = t_i delta_i / 2; built-ins override the fraction with their closed form.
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

/// Shear share G_shear / G_T of the energy split G_n = <t_n> <delta_n> / 2,
/// G_s + G_t = (t_s delta_s + t_t delta_t) / 2 (zero when no energy is stored), and the
/// bisection of the onset fraction: one definition, shared with the plugin SDK so plugin
/// and built-in laws compute the same numbers.
pub use fdem_plugin_sdk::{onset_fraction_by_bisection, shear_ratio};

/// Mixed-mode critical energy: the smaller seam used by cohesive laws.
#[typetag::serde(tag = "type")]
pub trait MixedModeRule: Send + Sync + Debug {
    /// Check every parameter.
    fn validate(&self) -> Result<(), ParamError>;
    /// Critical energy [J/m^2] from the pure-mode energies `g_nc`, `g_sc` [J/m^2] and the
    /// shear share `shear_ratio` = G_shear / G_T in [0, 1].
    fn critical_energy(&self, g_nc: f64, g_sc: f64, shear_ratio: f64) -> f64;
}

/// Kinematics of one contact point (a surface node against an obstacle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactKinematics {
    /// Signed gap \[m\]; negative means penetration.
    pub gap: f64,
    /// Unit normal of the obstacle at the contact, pointing towards the node.
    pub normal: [f64; 3],
    /// Relative tangential displacement increment of the node against the obstacle this
    /// step \[m\] (already projected onto the tangent plane).
    pub slip: [f64; 3],
    /// Tributary area of the node [m^2].
    pub area: f64,
    /// The solver's default normal penalty per unit area [Pa/m] for this contact
    /// (from the neighbouring element stiffness); a law may use its own instead.
    pub default_penalty: f64,
}

/// What a contact law returns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactResponse {
    /// Force on the node \[N\] (the obstacle gets the opposite).
    pub force: [f64; 3],
    /// Normal force magnitude \[N\].
    pub normal_force: f64,
    /// Energy dissipated by friction during this increment \[J\].
    pub dissipated: f64,
    /// Elastic energy stored in the penalty springs now \[J\].
    pub stored: f64,
}

/// Penalty contact between a grain surface and an obstacle (tool or fragment).
#[typetag::serde(tag = "type")]
pub trait ContactLaw: Send + Sync + Debug {
    /// Check every parameter.
    fn validate(&self) -> Result<(), ParamError>;
    /// History values per contact point (e.g. the elastic tangential force).
    fn n_state(&self) -> usize;
    /// Normal and tangential penalty per unit area [Pa/m] given the solver's default;
    /// bounds the stable step.
    fn stiffness(&self, default_penalty: f64) -> (f64, f64);
    /// Evaluate a point in contact (`gap < 0`), updating its history.
    fn evaluate(&self, k: &ContactKinematics, state: &mut [f64]) -> ContactResponse;
    /// The point left contact: reset its history.
    fn release(&self, state: &mut [f64]) {
        state.iter_mut().for_each(|s| *s = 0.0);
    }
}

/// The history a breakage criterion sees: one entry per output row.
#[derive(Debug, Clone, Copy)]
pub struct HistoryView<'a> {
    /// Time \[s\].
    pub time: &'a [f64],
    /// Tool approach (closing of the loading distance) \[m\].
    pub travel: &'a [f64],
    /// Loading force \[N\] (mean of the two tools' reactions).
    pub force: &'a [f64],
    /// Stored elastic energy E_S + E_E \[J\].
    pub stored_elastic: &'a [f64],
    /// Distance between the two contact points before loading, d \[m\].
    pub loading_distance: f64,
}

/// Verdict of a breakage criterion.
#[derive(Debug, Clone, PartialEq)]
pub struct Breakage {
    /// Has the grain broken according to this criterion?
    pub broken: bool,
    /// Row at which the critical value was reached (the peak), if any.
    pub row: Option<usize>,
    /// Row at which the criterion declared breakage (after the peak).
    pub detected_row: Option<usize>,
    /// The critical value (e.g. sigma_f \[Pa\] or maximum stored energy \[J\]).
    pub critical_value: f64,
    /// Name and unit of the critical value, e.g. `"sigma_f [Pa]"`.
    pub quantity: String,
}

/// Decides from a run's history whether, when and at what value the grain broke.
#[typetag::serde(tag = "type")]
pub trait BreakageCriterion: Send + Sync + Debug {
    /// Check every parameter.
    fn validate(&self) -> Result<(), ParamError>;
    /// Evaluate the history so far.
    fn evaluate(&self, h: &HistoryView) -> Breakage;
}

/// Traction-separation law of an extrinsic cohesive element: one that is inserted on a
/// facet of a continuous body only when the facet traction meets its initiation
/// criterion (`solver::extrinsic`), and is initially rigid (no elastic branch, so no
/// artificial compliance).
///
/// Per-point history lives in flat arrays the solver owns, `n_state()` values per point,
/// for every facet (inserted or not: a criterion may hold per-point strengths).
#[typetag::serde(tag = "type")]
pub trait ExtrinsicLaw: Send + Sync + Debug {
    /// Check every parameter.
    fn validate(&self) -> Result<(), ParamError>;
    /// Number of history values per integration point.
    fn n_state(&self) -> usize;
    /// Initialise the history of integration point `point` (a stable global index).
    fn init_state(&self, point: usize, state: &mut [f64]);
    /// Failure index of the facet traction `t` = (n, s, t) \[Pa\] at a point not yet
    /// inserted (history `state`): at 1 or above the facet is inserted.
    fn index(&self, t: &[f64; 3], state: &[f64]) -> f64;
    /// Insert the point at facet traction `t` = (n, s, t) \[Pa\] (its index reached 1 on
    /// this facet): set up its history; returns the response at zero separation (the
    /// traction t0 it starts from).
    fn insert(&self, t: &[f64; 3], state: &mut [f64]) -> CohesiveResponse;
    /// Advance an inserted point to separation `delta` = (n, s, t) \[m\].
    fn update(&self, delta: &[f64; 3], state: &mut [f64]) -> CohesiveResponse;
    /// Largest tangent stiffness per unit area [Pa/m] an inserted point can show (its
    /// compression penalty), for the stable step.
    fn max_stiffness(&self) -> f64;
    /// A facet traction magnitude \[Pa\] below which no point inserts, |t| < floor =>
    /// index(t) < 1 (0: unknown, every facet is evaluated); see
    /// [`InitiationCriterion::strength_floor`].
    fn strength_floor(&self) -> f64 {
        0.0
    }
}
