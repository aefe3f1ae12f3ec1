//! The stable plugin interface: `#[repr(C)]` data and `extern "C"` function pointers only
//! (plus [`intact_history_len`], the bound on the history both sides check).
//!
//! A plugin library exports one symbol, [`ENTRY_SYMBOL`] (`fdem_plugin_v1`), of type
//! [`EntryFn`]. It returns a pointer to a [`PluginHeader`] that lives as long as the
//! library. The host reads `abi_version` first (its offset is fixed for every future
//! version), then compares `fingerprint` with its own [`FINGERPRINT`] (a hash of the
//! version and of the size and alignment of every struct here) and refuses a mismatch
//! before touching anything else.
//!
//! Rules both sides follow:
//! * strings going host -> plugin are UTF-8 (pointer, length), borrowed for the call;
//! * strings in the header are NUL-terminated UTF-8 owned by the plugin, alive as long as
//!   the library;
//! * text going plugin -> host (errors, resolved parameters) is written into a
//!   host-owned [`Buf`]; nothing is ever freed on the other side of the boundary;
//! * every function returns a [`Status`]; on [`STATUS_ERROR`] or [`STATUS_PANIC`] the
//!   message is in the error buffer and the outputs are unspecified;
//! * a law handle is created by `create` and released by `destroy`, both by the plugin;
//! * evaluation is in batches over host-owned flat arrays (the shape of an Abaqus VUMAT):
//!   `n` points, 3 `f64` per point for vectors, `n_state` `f64` per point for history.
//! * functions may be called from several host threads at once on disjoint points; the
//!   plugin must not start threads of its own.

use std::ffi::{c_char, c_void};

/// Interface version; bumped on any change to this module. Version 2 added the intact
/// branch of cohesive laws ([`Instance::intact`], [`LawEntry::cohesive_is_intact`],
/// [`LawEntry::cohesive_intact_index`]).
pub const ABI_VERSION: u32 = 2;

/// Name of the entry point, NUL-terminated.
pub const ENTRY_SYMBOL: &[u8] = b"fdem_plugin_v1\0";

/// Type of the entry point. It must not fail; a plugin that cannot describe itself
/// returns a null pointer.
pub type EntryFn = unsafe extern "C" fn() -> *const PluginHeader;

/// Outcome of a call.
pub type Status = i32;
/// Success.
pub const STATUS_OK: Status = 0;
/// The plugin reported an error; the message is in the error buffer.
pub const STATUS_ERROR: Status = 1;
/// The plugin panicked and caught it; the message is in the error buffer.
pub const STATUS_PANIC: Status = 2;

/// Law kind: a cohesive traction-separation law.
pub const KIND_COHESIVE: u32 = 1;
/// Law kind: a damage-initiation criterion.
pub const KIND_INITIATION: u32 = 2;
/// Law kind: an elastic solid.
pub const KIND_SOLID: u32 = 3;

/// What the entry point returns.
#[repr(C)]
pub struct PluginHeader {
    /// Must equal [`ABI_VERSION`]; always the first field.
    pub abi_version: u32,
    /// Must equal [`FINGERPRINT`].
    pub fingerprint: u64,
    /// Version of the SDK the plugin was built with (NUL-terminated).
    pub sdk_version: *const c_char,
    /// Namespace of every law, e.g. `example` for `type = "example/exp_softening"`.
    pub namespace: *const c_char,
    /// The laws, `n_laws` entries.
    pub laws: *const LawEntry,
    /// Number of laws.
    pub n_laws: usize,
}

/// A text buffer owned by the host. The plugin writes at most `cap` bytes of UTF-8 at
/// `ptr` and sets `len` to the full length it wanted to write (so `len > cap` means the
/// text was truncated and the host may retry with a larger buffer).
#[repr(C)]
pub struct Buf {
    /// Start of the host's storage.
    pub ptr: *mut u8,
    /// Capacity in bytes.
    pub cap: usize,
    /// Bytes the plugin wanted to write.
    pub len: usize,
}

/// Documentation of one parameter (NUL-terminated strings).
#[repr(C)]
pub struct ParamEntry {
    /// Key in the config.
    pub name: *const c_char,
    /// SI unit, or "-".
    pub unit: *const c_char,
    /// Default as TOML, or "(required)".
    pub default: *const c_char,
    /// One line.
    pub doc: *const c_char,
}

/// What `create` fills in.
#[repr(C)]
pub struct Instance {
    /// Opaque law object, passed back to every call.
    pub handle: *mut c_void,
    /// History values per point.
    pub n_state: usize,
    /// Cohesive laws: largest tangent stiffness (n, s, t) [Pa/m]; zeros otherwise.
    pub max_stiffness: [f64; 3],
    /// Solid laws: Young's modulus \[Pa\]; zero otherwise.
    pub youngs_modulus: f64,
    /// Solid laws: bound of the P-wave modulus \[Pa\]; zero otherwise.
    pub wave_modulus: f64,
    /// Cohesive laws: 1 if the law has an intact branch with stiffness
    /// `intact_stiffness` (see `fdem_core::laws::CohesiveLaw::intact_stiffness`: while a
    /// point's history is intact and the failure index of t = K delta is below 1, the
    /// update returns exactly t, damage 0, recoverable (t_n d_n + (t_s d_s + t_t d_t)) / 2
    /// and mode mix -1, and leaves the history unchanged); 0 otherwise.
    pub intact: u32,
    /// Cohesive laws with `intact = 1`: K = (k_n, k_s, k_t) [Pa/m]; zeros otherwise.
    pub intact_stiffness: [f64; 3],
}

/// One point's cohesive response (see `fdem_core::laws::CohesiveResponse`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CohesiveOut {
    /// Traction (n, s, t) \[Pa\].
    pub traction: [f64; 3],
    /// Damage in [0, 1].
    pub damage: f64,
    /// Recoverable energy [J/m^2].
    pub recoverable: f64,
    /// Mode mix, -1 before initiation.
    pub mode_mix: f64,
}

/// One point's initiation check (see `fdem_core::laws::Onset`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct OnsetOut {
    /// Failure index.
    pub index: f64,
    /// Onset fraction along the proportional path.
    pub fraction: f64,
    /// Shear share of the energy at onset.
    pub shear_ratio: f64,
}

/// Build a law: `params` is the config table without `type`, as TOML text (`len` bytes).
/// On success fills `out`; on failure writes the reason into `err`.
pub type CreateFn = unsafe extern "C" fn(
    params: *const u8,
    len: usize,
    out: *mut Instance,
    err: *mut Buf,
) -> Status;

/// Release a handle made by `create`.
pub type DestroyFn = unsafe extern "C" fn(handle: *mut c_void);

/// Write the law's resolved parameters (defaults filled in) as TOML text into `out`.
pub type DescribeFn =
    unsafe extern "C" fn(handle: *mut c_void, out: *mut Buf, err: *mut Buf) -> Status;

/// Initialise the history of points `first, first + 1, ..., first + n - 1`, stored back
/// to back at `state` (`n * n_state` values).
pub type InitStateFn = unsafe extern "C" fn(
    handle: *mut c_void,
    first: usize,
    n: usize,
    state: *mut f64,
    err: *mut Buf,
) -> Status;

/// Cohesive update of `n` points: `delta` holds 3 n separations \[m\], `state` n n_state
/// values, `out` n responses.
pub type CohesiveUpdateFn = unsafe extern "C" fn(
    handle: *mut c_void,
    n: usize,
    delta: *const f64,
    state: *mut f64,
    out: *mut CohesiveOut,
    err: *mut Buf,
) -> Status;

/// Failure index of `n` points: `t` holds 3 n tractions \[Pa\], `state` n n_state values,
/// `out` n indices.
pub type IndexFn = unsafe extern "C" fn(
    handle: *mut c_void,
    n: usize,
    t: *const f64,
    state: *const f64,
    out: *mut f64,
    err: *mut Buf,
) -> Status;

/// Full initiation check of `n` points (tractions \[Pa\] and separations \[m\], 3 n each).
pub type CheckFn = unsafe extern "C" fn(
    handle: *mut c_void,
    n: usize,
    t: *const f64,
    delta: *const f64,
    state: *const f64,
    out: *mut OnsetOut,
    err: *mut Buf,
) -> Status;

/// Solid stress of `n` points: `f` holds 9 n deformation-gradient entries (each 3 x 3
/// column-major), `p` receives 9 n first Piola-Kirchhoff entries \[Pa\] (column-major) and
/// `w` n strain energy densities [J/m^3].
pub type SolidStressFn = unsafe extern "C" fn(
    handle: *mut c_void,
    n: usize,
    f: *const f64,
    p: *mut f64,
    w: *mut f64,
    err: *mut Buf,
) -> Status;

/// Which of `n` points (histories back to back, `n_state` values each, at `state`) are on
/// the intact branch: `out[i]` = 1 or 0.
pub type IsIntactFn = unsafe extern "C" fn(
    handle: *mut c_void,
    n: usize,
    state: *const f64,
    out: *mut u8,
    err: *mut Buf,
) -> Status;

/// Failure indices of the trial tractions of `n` points given as three lanes (`t_n`,
/// `t_s`, `t_t`, n values each \[Pa\]); the history of point i is at
/// `state[i * stride + first..][..n_state]` (`state_len` values in all). A point whose
/// index is 1 or more (or NaN) leaves the intact branch.
pub type IntactIndexFn = unsafe extern "C" fn(
    handle: *mut c_void,
    n: usize,
    t_n: *const f64,
    t_s: *const f64,
    t_t: *const f64,
    state: *const f64,
    state_len: usize,
    stride: usize,
    first: usize,
    out: *mut f64,
    err: *mut Buf,
) -> Status;

/// The number of history values an [`IntactIndexFn`] call over `n` points reads: the last
/// point's history ends at (n - 1) stride + first + n_state (0 when there are no points
/// or no history; `None` if that overflows). Host and plugin check the same bound.
pub fn intact_history_len(n: usize, stride: usize, first: usize, n_state: usize) -> Option<usize> {
    if n == 0 || n_state == 0 {
        return Some(0);
    }
    (n - 1)
        .checked_mul(stride)
        .and_then(|v| v.checked_add(first))
        .and_then(|v| v.checked_add(n_state))
}

/// One law of a plugin. Functions that do not apply to `kind` are `None`.
#[repr(C)]
pub struct LawEntry {
    /// [`KIND_COHESIVE`], [`KIND_INITIATION`] or [`KIND_SOLID`].
    pub kind: u32,
    /// Name inside the namespace (NUL-terminated).
    pub name: *const c_char,
    /// One line (NUL-terminated).
    pub summary: *const c_char,
    /// Parameter docs, `n_params` entries.
    pub params: *const ParamEntry,
    /// Number of parameters.
    pub n_params: usize,
    /// Constructor.
    pub create: CreateFn,
    /// Destructor.
    pub destroy: DestroyFn,
    /// Resolved parameters.
    pub describe: DescribeFn,
    /// History initialisation.
    pub init_state: InitStateFn,
    /// Cohesive laws.
    pub cohesive_update: Option<CohesiveUpdateFn>,
    /// Initiation criteria.
    pub initiation_index: Option<IndexFn>,
    /// Initiation criteria.
    pub initiation_check: Option<CheckFn>,
    /// Solid laws.
    pub solid_stress: Option<SolidStressFn>,
    /// Cohesive laws with an intact branch ([`Instance::intact`]).
    pub cohesive_is_intact: Option<IsIntactFn>,
    /// Cohesive laws with an intact branch ([`Instance::intact`]).
    pub cohesive_intact_index: Option<IntactIndexFn>,
}

const fn mix(h: u64, x: u64) -> u64 {
    // FNV-1a over the 8 bytes of x.
    let mut h = h;
    let mut i = 0;
    while i < 8 {
        h ^= (x >> (8 * i)) & 0xff;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
        i += 1;
    }
    h
}

const fn layout_fingerprint() -> u64 {
    use std::mem::{align_of, size_of};
    let parts: [usize; 17] = [
        ABI_VERSION as usize,
        size_of::<PluginHeader>(),
        align_of::<PluginHeader>(),
        size_of::<Buf>(),
        align_of::<Buf>(),
        size_of::<ParamEntry>(),
        align_of::<ParamEntry>(),
        size_of::<Instance>(),
        align_of::<Instance>(),
        size_of::<CohesiveOut>(),
        align_of::<CohesiveOut>(),
        size_of::<OnsetOut>(),
        align_of::<OnsetOut>(),
        size_of::<LawEntry>(),
        align_of::<LawEntry>(),
        size_of::<usize>(),
        size_of::<f64>(),
    ];
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut i = 0;
    while i < parts.len() {
        h = mix(h, parts[i] as u64);
        i += 1;
    }
    h
}

/// Hash of [`ABI_VERSION`] and the size and alignment of every struct of this module.
pub const FINGERPRINT: u64 = layout_fingerprint();
