//! Run-time plugins: laws compiled separately and loaded from shared libraries.
//!
//! A plugin is a `cdylib` written with the `fdem-plugin-sdk` crate. It exports one C
//! entry point, `fdem_plugin_v1`, describing a namespace and its laws through the
//! `#[repr(C)]` interface of `fdem_plugin_sdk::abi` (no Rust trait objects, `String`,
//! `Vec` or `Result` cross the boundary). [`load_plugin`] opens the library, checks the
//! interface version and layout fingerprint, and adds each law to a [`Registry`] as
//! `namespace/name`; the config then selects it with `type = "namespace/name"`.
//!
//! Built laws are adapters ([`PluginCohesive`], [`PluginInitiation`], [`PluginSolid`])
//! implementing the core traits. Cohesive and solid batches go to the plugin in one call
//! over the host's flat arrays.
//!
//! Trait methods return plain values, so an error a plugin reports mid-run (or a panic it
//! caught) cannot be returned from them: the adapter fills its outputs with NaN and
//! records the first error in the library's [`ErrorSlot`] (also in [`PluginInfo::errors`]).
//! The solver polls it after each step with [`check_plugins`] and stops the run with the
//! recorded [`Error::Plugin`].
//!
//! Libraries are never unloaded: each is held in an `Arc` by every law and builder made
//! from it, and on the last drop the handle is deliberately leaked (a Rust `cdylib` may have
//! registered thread-local destructors that must stay callable until the process exits).

use super::{
    CohesiveLaw, CohesiveResponse, InitiationCriterion, LawInfo, LawKind, Onset, Registry, SolidLaw,
};
use crate::error::{Error, ParamError, Result};
use fdem_plugin_sdk::abi::{
    self, Buf, CheckFn, CohesiveOut, CohesiveUpdateFn, CreateFn, DescribeFn, DestroyFn, IndexFn,
    InitStateFn, Instance, IntactIndexFn, IsIntactFn, LawEntry, OnsetOut, PluginHeader,
    SolidStressFn, Status, ABI_VERSION, FINGERPRINT, KIND_COHESIVE, KIND_INITIATION, KIND_SOLID,
    STATUS_OK, STATUS_PANIC,
};
use nalgebra::Matrix3;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr};
use std::mem::{ManuallyDrop, MaybeUninit};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Environment variable listing directories searched for bare plugin names
/// (colon-separated on Unix, semicolon-separated on Windows).
pub const PLUGIN_PATH_VAR: &str = "FDEM_PLUGIN_PATH";

/// The first error a plugin reported while a run was evaluating its laws. Shared by every
/// law built from one library; cheap to poll (one atomic load when clear).
#[derive(Clone, Default)]
pub struct ErrorSlot(Arc<SlotInner>);

#[derive(Default)]
struct SlotInner {
    set: AtomicBool,
    first: Mutex<Option<(String, String)>>,
}

impl std::fmt::Debug for ErrorSlot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_tuple("ErrorSlot").field(&self.peek()).finish()
    }
}

impl ErrorSlot {
    /// Has an error been recorded (and not taken)?
    pub fn is_set(&self) -> bool {
        self.0.set.load(Ordering::Acquire)
    }

    /// The recorded error as text, leaving it in place.
    pub fn peek(&self) -> Option<String> {
        if !self.is_set() {
            return None;
        }
        let g = self.0.first.lock().unwrap_or_else(|p| p.into_inner());
        g.as_ref().map(|(l, m)| format!("plugin {l}: {m}"))
    }

    /// Remove and return the recorded error as an [`Error::Plugin`].
    pub fn take(&self) -> Option<Error> {
        if !self.is_set() {
            return None;
        }
        let mut g = self.0.first.lock().unwrap_or_else(|p| p.into_inner());
        self.0.set.store(false, Ordering::Release);
        g.take()
            .map(|(library, message)| Error::Plugin { library, message })
    }

    /// Record an error unless one is already pending (the first cause is the useful one).
    fn record(&self, library: &str, message: String) {
        let mut g = self.0.first.lock().unwrap_or_else(|p| p.into_inner());
        if g.is_none() {
            *g = Some((library.to_string(), message));
        }
        self.0.set.store(true, Ordering::Release);
    }
}

/// What [`load_plugin`] found in a library.
#[derive(Debug, Clone)]
pub struct PluginInfo {
    /// The library as loaded.
    pub path: PathBuf,
    /// Namespace of its laws.
    pub namespace: String,
    /// Version of `fdem-plugin-sdk` it was built with.
    pub sdk_version: String,
    /// Its laws, with their full `namespace/name`.
    pub laws: Vec<LawInfo>,
    /// Errors its laws report during a run; poll with [`check_plugins`].
    pub errors: ErrorSlot,
}

/// Stop with the first error any of `plugins` recorded since the last check. Call it after
/// each solver step (cost: one atomic load per plugin).
pub fn check_plugins(plugins: &[PluginInfo]) -> Result<()> {
    for p in plugins {
        if let Some(e) = p.errors.take() {
            return Err(e);
        }
    }
    Ok(())
}

/// A human listing of a loaded plugin: library, SDK version, every law with its summary
/// and parameters (name, unit, default, doc). For `fdem plugins`.
pub fn plugin_report(info: &PluginInfo) -> String {
    let mut s = format!(
        "{} (namespace `{}`, fdem-plugin-sdk {}, interface v{ABI_VERSION})\n",
        info.path.display(),
        info.namespace,
        info.sdk_version
    );
    for law in &info.laws {
        s.push_str(&format!(
            "  {} `{}`: {}\n",
            law.kind.label(),
            law.name,
            law.summary
        ));
        for (name, unit, default, doc) in &law.params {
            s.push_str(&format!("      {name} [{unit}] = {default}: {doc}\n"));
        }
    }
    s
}

/// Where `spec` (an entry of the config's `plugins` list) points.
///
/// A spec containing a path separator, or absolute, is a path relative to `config_dir`.
/// A bare name (`foo`, `libfoo.so`) is searched in the directories of the environment
/// variable [`PLUGIN_PATH_VAR`], then in `config_dir`; `foo` also matches the platform's
/// file name for it (`libfoo.so`, `libfoo.dylib`, `foo.dll`).
pub fn resolve_plugin(spec: &str, config_dir: &Path) -> Result<PathBuf> {
    let search: Vec<PathBuf> = std::env::var_os(PLUGIN_PATH_VAR)
        .map(|v| std::env::split_paths(&v).collect())
        .unwrap_or_default();
    resolve_plugin_in(spec, config_dir, &search)
}

/// [`resolve_plugin`] with an explicit search path instead of the environment.
pub fn resolve_plugin_in(spec: &str, config_dir: &Path, search: &[PathBuf]) -> Result<PathBuf> {
    let p = Path::new(spec);
    if spec.is_empty() {
        return Err(Error::Plugin {
            library: "\"\"".into(),
            message: "empty plugin name".into(),
        });
    }
    if p.is_absolute() || p.components().count() > 1 {
        return Ok(config_dir.join(p));
    }
    let mut names = vec![spec.to_string()];
    if !spec.ends_with(std::env::consts::DLL_SUFFIX) {
        names.push(format!(
            "{}{spec}{}",
            std::env::consts::DLL_PREFIX,
            std::env::consts::DLL_SUFFIX
        ));
    }
    let dirs: Vec<&Path> = search
        .iter()
        .map(|d| d.as_path())
        .chain(std::iter::once(config_dir))
        .collect();
    for d in &dirs {
        for n in &names {
            let c = d.join(n);
            if c.is_file() {
                return Ok(c);
            }
        }
    }
    Err(Error::Plugin {
        library: spec.to_string(),
        message: format!(
            "not found: looked for {} in {} ({PLUGIN_PATH_VAR}) and next to the config",
            names.join(" or "),
            dirs.iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    })
}

/// Resolve (see [`resolve_plugin`]) and load every entry of a config's `plugins` list.
pub fn load_plugins(
    specs: &[String],
    config_dir: &Path,
    reg: &mut Registry,
) -> Result<Vec<PluginInfo>> {
    specs
        .iter()
        .map(|s| load_plugin(&resolve_plugin(s, config_dir)?, reg))
        .collect()
}

/// An open library, never closed.
struct Library {
    _lib: ManuallyDrop<libloading::Library>,
    name: String,
    errors: ErrorSlot,
}

/// The functions of one law, copied out of the plugin's table.
#[derive(Clone, Copy)]
struct Fns {
    create: CreateFn,
    destroy: DestroyFn,
    describe: DescribeFn,
    init_state: InitStateFn,
    update: Option<CohesiveUpdateFn>,
    index: Option<IndexFn>,
    check: Option<CheckFn>,
    stress: Option<SolidStressFn>,
    is_intact: Option<IsIntactFn>,
    intact_index: Option<IntactIndexFn>,
}

/// Room for a plugin's error message; longer messages are truncated.
const ERR_CAP: usize = 2048;

/// A host-owned, uninitialised error buffer (the plugin only writes into it).
struct ErrBuf {
    bytes: [MaybeUninit<u8>; ERR_CAP],
    buf: Buf,
}

impl ErrBuf {
    fn new() -> Self {
        ErrBuf {
            bytes: [MaybeUninit::uninit(); ERR_CAP],
            buf: Buf {
                ptr: std::ptr::null_mut(),
                cap: 0,
                len: 0,
            },
        }
    }
    /// The pointer to pass; valid while `self` is not moved.
    fn ptr(&mut self) -> *mut Buf {
        self.buf = Buf {
            ptr: self.bytes.as_mut_ptr() as *mut u8,
            cap: ERR_CAP,
            len: 0,
        };
        &mut self.buf
    }
    fn message(&self) -> String {
        let n = self.buf.len.min(ERR_CAP);
        // SAFETY: the plugin wrote `min(len, cap)` bytes at the start of `bytes`.
        let s = unsafe { std::slice::from_raw_parts(self.bytes.as_ptr() as *const u8, n) };
        let mut m = String::from_utf8_lossy(s).into_owned();
        if self.buf.len > ERR_CAP {
            m.push_str(" [...]");
        }
        if m.is_empty() {
            m = "(no message)".into();
        }
        m
    }
}

/// One built law: the plugin's handle and what the host needs to call it.
struct Core {
    handle: *mut c_void,
    fns: Fns,
    lib: Arc<Library>,
    /// `namespace/name`, leaked once per law at load time (typetag wants `&'static str`).
    name: &'static str,
    kind: LawKind,
    /// Resolved parameters (defaults filled in), without `type`.
    params: toml::Table,
    n_state: usize,
    max_stiffness: [f64; 3],
    youngs_modulus: f64,
    wave_modulus: f64,
    /// Cohesive laws: the stiffness of the intact branch, if the law declares one.
    intact_stiffness: Option<[f64; 3]>,
}

// SAFETY: the SDK only exports laws that are `Send + Sync` (its traits require it) and
// the interface contract lets the host call a handle from several threads at once on
// disjoint points; the handle is only destroyed in `drop`, when no call is in flight.
unsafe impl Send for Core {}
unsafe impl Sync for Core {}

impl Drop for Core {
    fn drop(&mut self) {
        // SAFETY: `handle` came from this law's `create` and is destroyed exactly once.
        unsafe { (self.fns.destroy)(self.handle) }
    }
}

impl std::fmt::Debug for Core {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PluginLaw")
            .field("type", &self.name)
            .field("library", &self.lib.name)
            .field("params", &self.params)
            .finish()
    }
}

impl Core {
    /// Record a failed call: `what` names the operation.
    fn fail(&self, status: Status, what: &str, err: &ErrBuf) {
        let verb = if status == STATUS_PANIC {
            "panicked"
        } else {
            "failed"
        };
        self.lib.errors.record(
            &self.lib.name,
            format!(
                "{} `{}` {verb} in {what}: {}",
                self.kind.label(),
                self.name,
                err.message()
            ),
        );
    }

    fn init_state(&self, point: usize, state: &mut [f64]) {
        if self.n_state == 0 {
            return;
        }
        if state.len() < self.n_state {
            self.lib.errors.record(
                &self.lib.name,
                format!(
                    "{} `{}`: init_state given {} history values, needs {}",
                    self.kind.label(),
                    self.name,
                    state.len(),
                    self.n_state
                ),
            );
            state.fill(f64::NAN);
            return;
        }
        let mut err = ErrBuf::new();
        // SAFETY: `state` has at least `n_state` values for the one point.
        let st =
            unsafe { (self.fns.init_state)(self.handle, point, 1, state.as_mut_ptr(), err.ptr()) };
        if st != STATUS_OK {
            self.fail(st, "init_state", &err);
            state[..self.n_state].fill(f64::NAN);
        }
    }
}

/// Serialize the resolved parameters; typetag adds `type = "namespace/name"`.
fn serialize_params<S: Serializer>(core: &Core, s: S) -> std::result::Result<S::Ok, S::Error> {
    core.params.serialize(s)
}

fn no_deserialize<E: serde::de::Error>(kind: LawKind) -> E {
    E::custom(format!(
        "a plugin {} cannot be deserialized directly: plugin laws are resolved through the \
         law registry (fdem_core::laws::deserialize_law) after loading their library",
        kind.label()
    ))
}

/// A cohesive law from a plugin.
#[derive(Debug)]
pub struct PluginCohesive(Core);

impl Serialize for PluginCohesive {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        serialize_params(&self.0, s)
    }
}

impl<'de> Deserialize<'de> for PluginCohesive {
    fn deserialize<D: Deserializer<'de>>(_d: D) -> std::result::Result<Self, D::Error> {
        Err(no_deserialize(LawKind::Cohesive))
    }
}

thread_local! {
    /// Per-thread output buffer of cohesive batches (the plugin writes the C layout).
    static SCRATCH: RefCell<Vec<CohesiveOut>> = const { RefCell::new(Vec::new()) };
}

/// Does the core's `CohesiveResponse` (a Rust-layout struct) happen to have the C layout
/// of `CohesiveOut`? Then batches are written in place; otherwise through `SCRATCH`.
const SAME_LAYOUT: bool = {
    use std::mem::{align_of, offset_of, size_of};
    size_of::<CohesiveResponse>() == size_of::<CohesiveOut>()
        && align_of::<CohesiveResponse>() == align_of::<CohesiveOut>()
        && offset_of!(CohesiveResponse, traction) == offset_of!(CohesiveOut, traction)
        && offset_of!(CohesiveResponse, damage) == offset_of!(CohesiveOut, damage)
        && offset_of!(CohesiveResponse, recoverable) == offset_of!(CohesiveOut, recoverable)
        && offset_of!(CohesiveResponse, mode_mix) == offset_of!(CohesiveOut, mode_mix)
};

const NAN_RESPONSE: CohesiveResponse = CohesiveResponse {
    traction: [f64::NAN; 3],
    damage: f64::NAN,
    recoverable: f64::NAN,
    mode_mix: f64::NAN,
};

#[inline]
fn from_out(o: &CohesiveOut) -> CohesiveResponse {
    CohesiveResponse {
        traction: o.traction,
        damage: o.damage,
        recoverable: o.recoverable,
        mode_mix: o.mode_mix,
    }
}

impl PluginCohesive {
    /// The law's `namespace/name`.
    pub fn name(&self) -> &str {
        self.0.name
    }
    /// The library's error slot.
    pub fn errors(&self) -> &ErrorSlot {
        &self.0.lib.errors
    }
}

#[typetag::serialize(name = self.0.name)]
impl CohesiveLaw for PluginCohesive {
    // typetag's marker for "this impl is deserializable"; plugin laws deserialize through
    // the registry instead (see `Deserialize` above).
    #[doc(hidden)]
    fn typetag_deserialize(&self) {}

    /// The plugin validated the parameters when it built the law.
    fn validate(&self) -> std::result::Result<(), ParamError> {
        Ok(())
    }

    fn n_state(&self) -> usize {
        self.0.n_state
    }

    fn init_state(&self, point: usize, state: &mut [f64]) {
        self.0.init_state(point, state)
    }

    fn max_stiffness(&self) -> [f64; 3] {
        self.0.max_stiffness
    }

    fn intact_stiffness(&self) -> Option<[f64; 3]> {
        self.0.intact_stiffness
    }

    /// One plugin call per point (the solver asks once per point when a run starts).
    fn is_intact(&self, state: &[f64]) -> bool {
        let c = &self.0;
        let (Some(_), Some(is_intact)) = (c.intact_stiffness, c.fns.is_intact) else {
            return false;
        };
        if state.len() < c.n_state {
            c.lib.errors.record(
                &c.lib.name,
                format!(
                    "cohesive law `{}`: is_intact given {} history values (needs {})",
                    c.name,
                    state.len(),
                    c.n_state
                ),
            );
            return false;
        }
        let mut out = 0u8;
        let mut err = ErrBuf::new();
        // SAFETY: `state` holds at least n_state values and `out` one byte, both alive for
        // the call.
        let st = unsafe { is_intact(c.handle, 1, state.as_ptr(), &mut out, err.ptr()) };
        if st != STATUS_OK {
            c.fail(st, "is_intact", &err);
            return false;
        }
        out != 0
    }

    /// One plugin call for the lanes; on failure every point leaves the branch (and the
    /// error stops the run at the next check).
    fn intact_index_lanes(
        &self,
        trial: [&[f64]; 3],
        state: &[f64],
        stride: usize,
        first: usize,
        out: &mut [f64],
    ) {
        let c = &self.0;
        let n = out.len();
        let Some(index) = c.fns.intact_index.filter(|_| c.intact_stiffness.is_some()) else {
            out.fill(f64::INFINITY);
            return;
        };
        if n == 0 {
            return;
        }
        let needed = abi::intact_history_len(n, stride, first, c.n_state);
        if trial.iter().any(|t| t.len() < n) || needed.is_none_or(|k| state.len() < k) {
            c.lib.errors.record(
                &c.lib.name,
                format!(
                    "cohesive law `{}`: intact index of {n} points given lanes of {:?} \
                     values and {} history values (stride {stride}, first {first})",
                    c.name,
                    trial.map(|t| t.len()),
                    state.len()
                ),
            );
            out.fill(f64::INFINITY);
            return;
        }
        let mut err = ErrBuf::new();
        // SAFETY: each lane holds n values, `state` at least the values the points read
        // (checked above), `out` n outputs; all alive for the call.
        let st = unsafe {
            index(
                c.handle,
                n,
                trial[0].as_ptr(),
                trial[1].as_ptr(),
                trial[2].as_ptr(),
                state.as_ptr(),
                state.len(),
                stride,
                first,
                out.as_mut_ptr(),
                err.ptr(),
            )
        };
        if st != STATUS_OK {
            c.fail(st, "intact_index", &err);
            out.fill(f64::INFINITY);
        }
    }

    fn update(&self, delta: &[f64; 3], state: &mut [f64]) -> CohesiveResponse {
        let mut out = [NAN_RESPONSE];
        self.update_batch(std::slice::from_ref(delta), state, &mut out);
        out[0]
    }

    /// One plugin call for the whole batch.
    fn update_batch(&self, delta: &[[f64; 3]], state: &mut [f64], out: &mut [CohesiveResponse]) {
        let c = &self.0;
        let n = delta.len();
        if out.len() != n || state.len() < n * c.n_state {
            c.lib.errors.record(
                &c.lib.name,
                format!(
                    "cohesive law `{}`: batch of {n} separations given {} outputs and {} \
                     history values (needs {} and {})",
                    c.name,
                    out.len(),
                    state.len(),
                    n,
                    n * c.n_state
                ),
            );
            out.fill(NAN_RESPONSE);
            return;
        }
        if n == 0 {
            return;
        }
        let Some(update) = c.fns.update else {
            // Checked at load; kept as an error rather than a panic.
            out.fill(NAN_RESPONSE);
            return;
        };
        if SAME_LAYOUT {
            let mut err = ErrBuf::new();
            // SAFETY: as below, and `CohesiveResponse` has the layout of `CohesiveOut`
            // (checked at compile time, `SAME_LAYOUT`), so the plugin writes `out` directly.
            let st = unsafe {
                update(
                    c.handle,
                    n,
                    delta.as_ptr() as *const f64,
                    state.as_mut_ptr(),
                    out.as_mut_ptr() as *mut CohesiveOut,
                    err.ptr(),
                )
            };
            if st != STATUS_OK {
                c.fail(st, "update", &err);
                out.fill(NAN_RESPONSE);
            }
            return;
        }
        SCRATCH.with(|s| {
            let mut s = s.borrow_mut();
            if s.len() < n {
                s.resize(n, CohesiveOut::default());
            }
            let mut err = ErrBuf::new();
            // SAFETY: `delta` is n x 3 contiguous f64, `state` has n * n_state values and
            // `s` n outputs, all alive for the call.
            let st = unsafe {
                update(
                    c.handle,
                    n,
                    delta.as_ptr() as *const f64,
                    state.as_mut_ptr(),
                    s.as_mut_ptr(),
                    err.ptr(),
                )
            };
            if st == STATUS_OK {
                for (o, r) in out.iter_mut().zip(s.iter()) {
                    *o = from_out(r);
                }
            } else {
                c.fail(st, "update", &err);
                out.fill(NAN_RESPONSE);
            }
        });
    }
}

/// An initiation criterion from a plugin.
#[derive(Debug)]
pub struct PluginInitiation(Core);

impl Serialize for PluginInitiation {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        serialize_params(&self.0, s)
    }
}

impl<'de> Deserialize<'de> for PluginInitiation {
    fn deserialize<D: Deserializer<'de>>(_d: D) -> std::result::Result<Self, D::Error> {
        Err(no_deserialize(LawKind::Initiation))
    }
}

const NAN_ONSET: Onset = Onset {
    index: f64::NAN,
    fraction: f64::NAN,
    shear_ratio: f64::NAN,
};

impl PluginInitiation {
    /// The criterion's `namespace/name`.
    pub fn name(&self) -> &str {
        self.0.name
    }
    /// The library's error slot.
    pub fn errors(&self) -> &ErrorSlot {
        &self.0.lib.errors
    }
    fn state_ok(&self, state: &[f64]) -> bool {
        if state.len() >= self.0.n_state {
            return true;
        }
        self.0.lib.errors.record(
            &self.0.lib.name,
            format!(
                "initiation criterion `{}` given {} history values, needs {}",
                self.0.name,
                state.len(),
                self.0.n_state
            ),
        );
        false
    }
}

#[typetag::serialize(name = self.0.name)]
impl InitiationCriterion for PluginInitiation {
    #[doc(hidden)]
    fn typetag_deserialize(&self) {}

    /// The plugin validated the parameters when it built the criterion.
    fn validate(&self) -> std::result::Result<(), ParamError> {
        Ok(())
    }

    fn n_state(&self) -> usize {
        self.0.n_state
    }

    fn init_state(&self, point: usize, state: &mut [f64]) {
        self.0.init_state(point, state)
    }

    fn index(&self, t: &[f64; 3], state: &[f64]) -> f64 {
        let c = &self.0;
        let (Some(index), true) = (c.fns.index, self.state_ok(state)) else {
            return f64::NAN;
        };
        let mut out = f64::NAN;
        let mut err = ErrBuf::new();
        // SAFETY: one point: 3 tractions, n_state history values, one output.
        let st = unsafe { index(c.handle, 1, t.as_ptr(), state.as_ptr(), &mut out, err.ptr()) };
        if st != STATUS_OK {
            c.fail(st, "index", &err);
            return f64::NAN;
        }
        out
    }

    fn check(&self, t: &[f64; 3], delta: &[f64; 3], state: &[f64]) -> Onset {
        let c = &self.0;
        let (Some(check), true) = (c.fns.check, self.state_ok(state)) else {
            return NAN_ONSET;
        };
        let mut out = OnsetOut::default();
        let mut err = ErrBuf::new();
        // SAFETY: one point: 3 tractions, 3 separations, n_state values, one output.
        let st = unsafe {
            check(
                c.handle,
                1,
                t.as_ptr(),
                delta.as_ptr(),
                state.as_ptr(),
                &mut out,
                err.ptr(),
            )
        };
        if st != STATUS_OK {
            c.fail(st, "check", &err);
            return NAN_ONSET;
        }
        Onset {
            index: out.index,
            fraction: out.fraction,
            shear_ratio: out.shear_ratio,
        }
    }
}

/// An elastic solid law from a plugin.
#[derive(Debug)]
pub struct PluginSolid(Core);

impl Serialize for PluginSolid {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        serialize_params(&self.0, s)
    }
}

impl<'de> Deserialize<'de> for PluginSolid {
    fn deserialize<D: Deserializer<'de>>(_d: D) -> std::result::Result<Self, D::Error> {
        Err(no_deserialize(LawKind::Solid))
    }
}

// nalgebra's `Matrix` is `repr(C)` over a `repr(transparent)` column-major array, so a
// slice of `Matrix3<f64>` is 9 n contiguous f64 in the interface's order.
const _: () = assert!(
    std::mem::size_of::<Matrix3<f64>>() == 9 * std::mem::size_of::<f64>()
        && std::mem::align_of::<Matrix3<f64>>() == std::mem::align_of::<f64>()
);

impl PluginSolid {
    /// The law's `namespace/name`.
    pub fn name(&self) -> &str {
        self.0.name
    }
    /// The library's error slot.
    pub fn errors(&self) -> &ErrorSlot {
        &self.0.lib.errors
    }
}

#[typetag::serialize(name = self.0.name)]
impl SolidLaw for PluginSolid {
    #[doc(hidden)]
    fn typetag_deserialize(&self) {}

    /// The plugin validated the parameters when it built the law.
    fn validate(&self) -> std::result::Result<(), ParamError> {
        Ok(())
    }

    fn youngs_modulus(&self) -> f64 {
        self.0.youngs_modulus
    }

    fn wave_modulus(&self) -> f64 {
        self.0.wave_modulus
    }

    fn stress(&self, f: &Matrix3<f64>) -> (Matrix3<f64>, f64) {
        let mut p = [Matrix3::from_element(f64::NAN)];
        let mut w = [f64::NAN];
        self.stress_batch(std::slice::from_ref(f), &mut p, &mut w);
        (p[0], w[0])
    }

    /// One plugin call for the whole batch.
    fn stress_batch(&self, f: &[Matrix3<f64>], p: &mut [Matrix3<f64>], w: &mut [f64]) {
        let c = &self.0;
        let n = f.len();
        let nan = Matrix3::from_element(f64::NAN);
        if p.len() != n || w.len() != n {
            c.lib.errors.record(
                &c.lib.name,
                format!(
                    "solid law `{}`: batch of {n} deformation gradients given {} stresses and \
                     {} energies",
                    c.name,
                    p.len(),
                    w.len()
                ),
            );
            p.fill(nan);
            w.fill(f64::NAN);
            return;
        }
        let Some(stress) = c.fns.stress else {
            p.fill(nan);
            w.fill(f64::NAN);
            return;
        };
        if n == 0 {
            return;
        }
        let mut err = ErrBuf::new();
        // SAFETY: `f` and `p` are 9 n contiguous f64 (layout asserted above), `w` n values.
        let st = unsafe {
            stress(
                c.handle,
                n,
                f.as_ptr() as *const f64,
                p.as_mut_ptr() as *mut f64,
                w.as_mut_ptr(),
                err.ptr(),
            )
        };
        if st != STATUS_OK {
            c.fail(st, "stress", &err);
            p.fill(nan);
            w.fill(f64::NAN);
        }
    }
}

/// Read a NUL-terminated UTF-8 string of the plugin's table.
///
/// # Safety
/// `p` is null or a NUL-terminated string alive as long as the library.
unsafe fn c_str(p: *const c_char, what: &str) -> std::result::Result<String, String> {
    if p.is_null() {
        return Err(format!("{what} is missing (null)"));
    }
    CStr::from_ptr(p)
        .to_str()
        .map(str::to_string)
        .map_err(|_| format!("{what} is not UTF-8"))
}

fn valid_ident(s: &str) -> bool {
    !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_')
}

/// The intact branch a cohesive plugin law declared (`declared`, with stiffness `k`
/// [Pa/m] and whether library `lib` exports both of its functions, `has_fns`), or the
/// refusal: the branch needs both functions (the SDK always exports them) and a finite,
/// positive stiffness, and a law that declares it otherwise is refused rather than run
/// wrongly.
fn intact_branch(
    lib: &str,
    name: &str,
    declared: bool,
    k: [f64; 3],
    has_fns: bool,
) -> std::result::Result<Option<[f64; 3]>, String> {
    if !declared {
        return Ok(None);
    }
    if !has_fns {
        return Err(format!(
            "plugin {lib} declares an intact branch for `{name}` without its functions"
        ));
    }
    if !k.iter().all(|v| v.is_finite() && *v > 0.0) {
        return Err(format!(
            "plugin {lib} declares an intact branch for `{name}` with stiffness \
             [{:e}, {:e}, {:e}] Pa/m (each component must be finite and > 0)",
            k[0], k[1], k[2]
        ));
    }
    Ok(Some(k))
}

/// Build one law: the config table without `type`, as TOML text, to `create`; then read
/// the resolved parameters back with `describe`.
fn build_core(
    lib: &Arc<Library>,
    fns: Fns,
    name: &'static str,
    kind: LawKind,
    value: toml::Value,
) -> std::result::Result<Core, String> {
    let toml::Value::Table(mut table) = value else {
        return Err("expected a table of parameters".into());
    };
    table.remove("type");
    let text = toml::to_string(&table).map_err(|e| format!("cannot pass the parameters: {e}"))?;
    let mut inst = Instance {
        handle: std::ptr::null_mut(),
        n_state: 0,
        max_stiffness: [0.0; 3],
        youngs_modulus: 0.0,
        wave_modulus: 0.0,
        intact: 0,
        intact_stiffness: [0.0; 3],
    };
    let mut err = ErrBuf::new();
    // SAFETY: `text` is alive for the call; `inst` and `err` are valid outputs.
    let st = unsafe { (fns.create)(text.as_ptr(), text.len(), &mut inst, err.ptr()) };
    if st != STATUS_OK {
        let how = if st == STATUS_PANIC {
            "panicked while building it"
        } else {
            "rejected its parameters"
        };
        return Err(format!("plugin {} {how}: {}", lib.name, err.message()));
    }
    let mut core = Core {
        handle: inst.handle,
        fns,
        lib: lib.clone(),
        name,
        kind,
        params: table,
        n_state: inst.n_state,
        max_stiffness: inst.max_stiffness,
        youngs_modulus: inst.youngs_modulus,
        wave_modulus: inst.wave_modulus,
        intact_stiffness: None,
    };
    if kind == LawKind::Cohesive {
        core.intact_stiffness = intact_branch(
            &lib.name,
            name,
            inst.intact != 0,
            inst.intact_stiffness,
            fns.is_intact.is_some() && fns.intact_index.is_some(),
        )?;
    }
    // Resolved parameters, so the run directory records the defaults the plugin filled in.
    let mut cap = 4096;
    loop {
        let mut bytes = vec![0u8; cap];
        let mut out = Buf {
            ptr: bytes.as_mut_ptr(),
            cap,
            len: 0,
        };
        let mut err = ErrBuf::new();
        // SAFETY: `bytes` has `cap` writable bytes; the handle is alive.
        let st = unsafe { (fns.describe)(core.handle, &mut out, err.ptr()) };
        if st != STATUS_OK {
            return Err(format!(
                "plugin {} could not describe the built law: {}",
                lib.name,
                err.message()
            ));
        }
        if out.len > cap {
            cap = out.len;
            continue;
        }
        bytes.truncate(out.len);
        let resolved = String::from_utf8(bytes)
            .map_err(|_| format!("plugin {} described the law in non-UTF-8 text", lib.name))?;
        core.params = toml::from_str(&resolved).map_err(|e| {
            format!(
                "plugin {} described the law in invalid TOML: {}",
                lib.name,
                e.message()
            )
        })?;
        return Ok(core);
    }
}

/// Open the shared library at `path`, check its interface, and add its laws to `reg` as
/// `namespace/name`. The library stays loaded for the rest of the process.
///
/// Errors ([`Error::Plugin`] naming the library): missing file, not a loadable shared
/// library, no `fdem_plugin_v1` entry point, interface version or layout mismatch,
/// malformed law table, or a law name already in `reg` (nothing is added then).
pub fn load_plugin(path: &Path, reg: &mut Registry) -> Result<PluginInfo> {
    let library = path.display().to_string();
    let fail = |message: String| Error::Plugin {
        library: library.clone(),
        message,
    };
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(fail("no such file".into()))
        }
        Err(e) => return Err(fail(format!("cannot read: {e}"))),
        Ok(m) if m.is_dir() => return Err(fail("is a directory, not a shared library".into())),
        Ok(_) => {}
    }
    // SAFETY: loading runs the library's initialisers. That is the contract of a plugin:
    // the user asked for this library in the config.
    let lib = unsafe { libloading::Library::new(path) }
        .map_err(|e| fail(format!("not a loadable shared library: {e}")))?;
    // Never closed, even when refused below: its initialisers and entry point have run, and
    // closing a Rust library that may have registered thread-local destructors is unsound.
    let lib = ManuallyDrop::new(lib);
    // SAFETY: the symbol's type is fixed by the interface; checked below via the version.
    let entry: abi::EntryFn = unsafe {
        *lib.get::<abi::EntryFn>(abi::ENTRY_SYMBOL).map_err(|e| {
            fail(format!(
                "no entry point `fdem_plugin_v1` (not an fdem plugin, or not built with \
                 fdem_plugin_sdk::export_plugin!): {e}"
            ))
        })?
    };
    // SAFETY: the entry point takes no arguments and must not fail (SDK: catches panics).
    let header: *const PluginHeader = unsafe { entry() };
    if header.is_null() {
        return Err(fail(
            "the entry point returned no plugin table (the plugin could not describe its laws)"
                .into(),
        ));
    }
    // SAFETY: every interface version starts with the u32 version.
    let version = unsafe { std::ptr::read(header as *const u32) };
    if version != ABI_VERSION {
        return Err(fail(format!(
            "plugin interface version {version}, but this fdem speaks version {ABI_VERSION}: \
             rebuild the plugin against fdem-plugin-sdk {}",
            fdem_plugin_sdk::SDK_VERSION
        )));
    }
    // SAFETY: same version, so the header has this layout.
    let h = unsafe { &*header };
    if h.fingerprint != FINGERPRINT {
        return Err(fail(format!(
            "plugin interface layout {:016x} differs from this fdem's {FINGERPRINT:016x} \
             (same version {ABI_VERSION}, different struct sizes): rebuild the plugin against \
             fdem-plugin-sdk {} for this platform",
            h.fingerprint,
            fdem_plugin_sdk::SDK_VERSION
        )));
    }
    // SAFETY (all `c_str` and slice reads below): the header and its strings and entries
    // live as long as the library, which we keep loaded.
    let namespace = unsafe { c_str(h.namespace, "the namespace") }.map_err(&fail)?;
    if !valid_ident(&namespace) {
        return Err(fail(format!(
            "namespace {namespace:?} must be lower-case letters, digits and `_`"
        )));
    }
    let sdk_version = unsafe { c_str(h.sdk_version, "the SDK version") }.map_err(&fail)?;
    let entries: &[LawEntry] = if h.n_laws == 0 {
        &[]
    } else if h.laws.is_null() {
        return Err(fail("the law table is null".into()));
    } else {
        unsafe { std::slice::from_raw_parts(h.laws, h.n_laws) }
    };

    let errors = ErrorSlot::default();
    let mut laws: Vec<(LawInfo, Fns)> = Vec::with_capacity(entries.len());
    for (i, e) in entries.iter().enumerate() {
        let name = unsafe { c_str(e.name, &format!("the name of law {i}")) }.map_err(&fail)?;
        let full = format!("{namespace}/{name}");
        let bad = |m: &str| fail(format!("law `{full}`: {m}"));
        if !valid_ident(&name) {
            return Err(bad("the name must be lower-case letters, digits and `_`"));
        }
        let summary = unsafe { c_str(e.summary, "the summary") }.map_err(|m| bad(&m))?;
        let params = if e.n_params == 0 {
            Vec::new()
        } else if e.params.is_null() {
            return Err(bad("the parameter table is null"));
        } else {
            let ps = unsafe { std::slice::from_raw_parts(e.params, e.n_params) };
            let mut v = Vec::with_capacity(ps.len());
            for p in ps {
                v.push(unsafe {
                    (
                        c_str(p.name, "a parameter name").map_err(|m| bad(&m))?,
                        c_str(p.unit, "a parameter unit").map_err(|m| bad(&m))?,
                        c_str(p.default, "a parameter default").map_err(|m| bad(&m))?,
                        c_str(p.doc, "a parameter doc").map_err(|m| bad(&m))?,
                    )
                });
            }
            v
        };
        let kind = match e.kind {
            KIND_COHESIVE if e.cohesive_update.is_some() => LawKind::Cohesive,
            KIND_INITIATION if e.initiation_index.is_some() && e.initiation_check.is_some() => {
                LawKind::Initiation
            }
            KIND_SOLID if e.solid_stress.is_some() => LawKind::Solid,
            KIND_COHESIVE | KIND_INITIATION | KIND_SOLID => {
                return Err(bad("the evaluation functions of its kind are missing"))
            }
            k => {
                return Err(bad(&format!(
                    "unknown law kind {k} (this fdem knows cohesive laws, initiation criteria and solid laws)"
                )))
            }
        };
        let info = LawInfo {
            kind,
            name: full.clone(),
            summary,
            params,
            origin: library.clone(),
        };
        // Refuse duplicates before adding anything, with the registry's wording.
        if let Some(old) = reg
            .all_infos()
            .into_iter()
            .find(|o| o.kind == kind && o.name == full)
            .or_else(|| {
                laws.iter()
                    .map(|(i, _)| i)
                    .find(|o| o.kind == kind && o.name == full)
            })
        {
            return Err(fail(format!(
                "{} `{full}` from {library} is already defined by {}",
                kind.label(),
                old.origin
            )));
        }
        let fns = Fns {
            create: e.create,
            destroy: e.destroy,
            describe: e.describe,
            init_state: e.init_state,
            update: e.cohesive_update,
            index: e.initiation_index,
            check: e.initiation_check,
            stress: e.solid_stress,
            is_intact: e.cohesive_is_intact,
            intact_index: e.cohesive_intact_index,
        };
        laws.push((info, fns));
    }

    let lib = Arc::new(Library {
        _lib: lib,
        name: library.clone(),
        errors: errors.clone(),
    });
    let infos: Vec<LawInfo> = laws.iter().map(|(i, _)| i.clone()).collect();
    for (info, fns) in laws {
        let name: &'static str = Box::leak(info.name.clone().into_boxed_str());
        let lib = lib.clone();
        let added = match info.kind {
            LawKind::Cohesive => reg.add::<dyn CohesiveLaw>(
                info,
                Arc::new(move |v| {
                    build_core(&lib, fns, name, LawKind::Cohesive, v)
                        .map(|c| Box::new(PluginCohesive(c)) as Box<dyn CohesiveLaw>)
                }),
            ),
            LawKind::Solid => reg.add::<dyn SolidLaw>(
                info,
                Arc::new(move |v| {
                    build_core(&lib, fns, name, LawKind::Solid, v)
                        .map(|c| Box::new(PluginSolid(c)) as Box<dyn SolidLaw>)
                }),
            ),
            _ => reg.add::<dyn InitiationCriterion>(
                info,
                Arc::new(move |v| {
                    build_core(&lib, fns, name, LawKind::Initiation, v)
                        .map(|c| Box::new(PluginInitiation(c)) as Box<dyn InitiationCriterion>)
                }),
            ),
        };
        added.map_err(fail)?;
    }
    Ok(PluginInfo {
        path: path.to_path_buf(),
        namespace,
        sdk_version,
        laws: infos,
        errors,
    })
}

#[cfg(test)]
mod intact_branch_tests {
    use super::intact_branch;

    /// A declared branch is taken with its stiffness; a branch without its functions or
    /// with a stiffness that is not finite and positive is refused with a message naming
    /// the library, the law and the values; an undeclared branch is no branch whatever
    /// the other fields hold.
    #[test]
    fn declared_branches_are_checked() {
        let k = [1e15, 5e14, 5e14];
        assert_eq!(intact_branch("lib.so", "x/law", true, k, true), Ok(Some(k)));
        assert_eq!(
            intact_branch("lib.so", "x/law", false, [f64::NAN; 3], false),
            Ok(None)
        );
        let e = intact_branch("lib.so", "x/law", true, k, false).unwrap_err();
        assert_eq!(
            e,
            "plugin lib.so declares an intact branch for `x/law` without its functions"
        );
        for bad in [
            [0.0, 1.0, 1.0],
            [1.0, -2.0, 1.0],
            [1.0, 1.0, f64::INFINITY],
            [f64::NAN; 3],
        ] {
            let e = intact_branch("lib.so", "x/law", true, bad, true).unwrap_err();
            assert!(
                e.starts_with(
                    "plugin lib.so declares an intact branch for `x/law` with stiffness ["
                ),
                "{e}"
            );
            assert!(
                e.ends_with("Pa/m (each component must be finite and > 0)"),
                "{e}"
            );
        }
    }
}
