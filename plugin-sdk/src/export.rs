//! Machinery behind [`export_plugin!`](crate::export_plugin): the `extern "C"` wrappers
//! and the static law table. Not for direct use.
//!
//! Every wrapper runs its body under `catch_unwind` (a panic crossing `extern "C"` would
//! abort the host) and reports failures through the host's error buffer.

use crate::abi::{
    self, Buf, CohesiveOut, Instance, LawEntry, OnsetOut, ParamEntry, PluginHeader, Status,
    ABI_VERSION, FINGERPRINT, KIND_COHESIVE, KIND_INITIATION, KIND_SOLID, STATUS_ERROR, STATUS_OK,
    STATUS_PANIC,
};
use crate::{parse_law, CohesiveLaw, InitiationCriterion, Law, SolidLaw};
use std::ffi::{c_char, c_void, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::OnceLock;

/// Write `text` into the host buffer, truncated at a character boundary.
///
/// # Safety
/// `buf` is null or points to a valid [`Buf`] whose `ptr` has `cap` writable bytes.
pub unsafe fn write_buf(buf: *mut Buf, text: &str) {
    if buf.is_null() {
        return;
    }
    let b = &mut *buf;
    let mut n = text.len().min(b.cap);
    while !text.is_char_boundary(n) {
        n -= 1;
    }
    if n > 0 && !b.ptr.is_null() {
        std::ptr::copy_nonoverlapping(text.as_ptr(), b.ptr, n);
    }
    b.len = text.len();
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_string()
    }
}

/// Run `f`, mapping `Err` to [`STATUS_ERROR`] and a panic to [`STATUS_PANIC`] (the
/// message is then the panic's payload).
///
/// # Safety
/// As [`write_buf`] for `err`.
unsafe fn guard(err: *mut Buf, f: impl FnOnce() -> Result<(), String>) -> Status {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => STATUS_OK,
        Ok(Err(m)) => {
            write_buf(err, &m);
            STATUS_ERROR
        }
        Err(p) => {
            write_buf(err, &panic_message(p.as_ref()));
            STATUS_PANIC
        }
    }
}

unsafe fn params_text<'a>(p: *const u8, len: usize) -> Result<&'a str, String> {
    if len == 0 {
        return Ok("");
    }
    if p.is_null() {
        return Err("null parameter text".into());
    }
    std::str::from_utf8(std::slice::from_raw_parts(p, len))
        .map_err(|e| format!("parameter text is not UTF-8: {e}"))
}

unsafe extern "C" fn create_cohesive<L: CohesiveLaw>(
    p: *const u8,
    len: usize,
    out: *mut Instance,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        let law: L = parse_law(params_text(p, len)?)?;
        let intact = law.intact_stiffness();
        let inst = Instance {
            n_state: law.n_state(),
            max_stiffness: law.max_stiffness(),
            youngs_modulus: 0.0,
            wave_modulus: 0.0,
            intact: intact.is_some() as u32,
            intact_stiffness: intact.unwrap_or([0.0; 3]),
            handle: Box::into_raw(Box::new(law)) as *mut c_void,
        };
        out.write(inst);
        Ok(())
    })
}

unsafe extern "C" fn create_initiation<L: InitiationCriterion>(
    p: *const u8,
    len: usize,
    out: *mut Instance,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        let law: L = parse_law(params_text(p, len)?)?;
        let inst = Instance {
            n_state: law.n_state(),
            max_stiffness: [0.0; 3],
            youngs_modulus: 0.0,
            wave_modulus: 0.0,
            intact: 0,
            intact_stiffness: [0.0; 3],
            handle: Box::into_raw(Box::new(law)) as *mut c_void,
        };
        out.write(inst);
        Ok(())
    })
}

unsafe extern "C" fn create_solid<L: SolidLaw>(
    p: *const u8,
    len: usize,
    out: *mut Instance,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        let law: L = parse_law(params_text(p, len)?)?;
        let inst = Instance {
            n_state: 0,
            max_stiffness: [0.0; 3],
            youngs_modulus: law.youngs_modulus(),
            wave_modulus: law.wave_modulus(),
            intact: 0,
            intact_stiffness: [0.0; 3],
            handle: Box::into_raw(Box::new(law)) as *mut c_void,
        };
        out.write(inst);
        Ok(())
    })
}

/// Solids have no history: nothing to initialise.
unsafe extern "C" fn init_nothing(
    _h: *mut c_void,
    _first: usize,
    _n: usize,
    _state: *mut f64,
    _err: *mut Buf,
) -> Status {
    STATUS_OK
}

unsafe extern "C" fn solid_stress<L: SolidLaw>(
    h: *mut c_void,
    n: usize,
    f: *const f64,
    p: *mut f64,
    w: *mut f64,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        if n == 0 {
            return Ok(());
        }
        let law = &*(h as *const L);
        let f = std::slice::from_raw_parts(f as *const [f64; 9], n);
        let p = std::slice::from_raw_parts_mut(p as *mut [f64; 9], n);
        let w = std::slice::from_raw_parts_mut(w, n);
        law.stress_batch(f, p, w);
        Ok(())
    })
}

unsafe extern "C" fn destroy<L: Law>(h: *mut c_void) {
    // Dropping a law must not unwind into the host either.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        if !h.is_null() {
            drop(Box::from_raw(h as *mut L));
        }
    }));
}

unsafe extern "C" fn describe<L: Law>(h: *mut c_void, out: *mut Buf, err: *mut Buf) -> Status {
    guard(err, || {
        let law = &*(h as *const L);
        let text = toml::to_string(law).map_err(|e| format!("cannot write parameters: {e}"))?;
        write_buf(out, &text);
        Ok(())
    })
}

unsafe extern "C" fn init_cohesive<L: CohesiveLaw>(
    h: *mut c_void,
    first: usize,
    n: usize,
    state: *mut f64,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        let law = &*(h as *const L);
        let ns = law.n_state();
        if n == 0 || ns == 0 {
            return Ok(());
        }
        let s = std::slice::from_raw_parts_mut(state, n * ns);
        for (i, chunk) in s.chunks_exact_mut(ns).enumerate() {
            law.init_state(first + i, chunk);
        }
        Ok(())
    })
}

unsafe extern "C" fn init_initiation<L: InitiationCriterion>(
    h: *mut c_void,
    first: usize,
    n: usize,
    state: *mut f64,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        let law = &*(h as *const L);
        let ns = law.n_state();
        if n == 0 || ns == 0 {
            return Ok(());
        }
        let s = std::slice::from_raw_parts_mut(state, n * ns);
        for (i, chunk) in s.chunks_exact_mut(ns).enumerate() {
            law.init_state(first + i, chunk);
        }
        Ok(())
    })
}

unsafe extern "C" fn cohesive_update<L: CohesiveLaw>(
    h: *mut c_void,
    n: usize,
    delta: *const f64,
    state: *mut f64,
    out: *mut CohesiveOut,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        if n == 0 {
            return Ok(());
        }
        let law = &*(h as *const L);
        let ns = law.n_state();
        let d = std::slice::from_raw_parts(delta as *const [f64; 3], n);
        let s: &mut [f64] = if ns == 0 {
            &mut []
        } else {
            std::slice::from_raw_parts_mut(state, n * ns)
        };
        let o = std::slice::from_raw_parts_mut(out, n);
        law.update_batch(d, s, o)
    })
}

unsafe extern "C" fn cohesive_is_intact<L: CohesiveLaw>(
    h: *mut c_void,
    n: usize,
    state: *const f64,
    out: *mut u8,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        if n == 0 {
            return Ok(());
        }
        let law = &*(h as *const L);
        let ns = law.n_state();
        let s = state_slice(state, n * ns);
        let o = std::slice::from_raw_parts_mut(out, n);
        for (i, o) in o.iter_mut().enumerate() {
            *o = law.is_intact(&s[i * ns..(i + 1) * ns]) as u8;
        }
        Ok(())
    })
}

#[allow(clippy::too_many_arguments)]
unsafe extern "C" fn cohesive_intact_index<L: CohesiveLaw>(
    h: *mut c_void,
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
) -> Status {
    guard(err, || {
        if n == 0 {
            return Ok(());
        }
        let law = &*(h as *const L);
        let ns = law.n_state();
        if abi::intact_history_len(n, stride, first, ns).is_none_or(|e| e > state_len) {
            return Err(format!(
                "intact index: {n} points at stride {stride} from {first} need more than \
                 the {state_len} history values given"
            ));
        }
        let lane = |p: *const f64| std::slice::from_raw_parts(p, n);
        let trial = [lane(t_n), lane(t_s), lane(t_t)];
        let s = state_slice(state, state_len);
        let o = std::slice::from_raw_parts_mut(out, n);
        law.intact_index(trial, s, stride, first, o);
        Ok(())
    })
}

unsafe fn state_slice<'a>(state: *const f64, len: usize) -> &'a [f64] {
    if len == 0 {
        &[]
    } else {
        std::slice::from_raw_parts(state, len)
    }
}

unsafe extern "C" fn initiation_index<L: InitiationCriterion>(
    h: *mut c_void,
    n: usize,
    t: *const f64,
    state: *const f64,
    out: *mut f64,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        if n == 0 {
            return Ok(());
        }
        let law = &*(h as *const L);
        let ns = law.n_state();
        let t = std::slice::from_raw_parts(t as *const [f64; 3], n);
        let s = state_slice(state, n * ns);
        let o = std::slice::from_raw_parts_mut(out, n);
        for i in 0..n {
            o[i] = law.index(&t[i], &s[i * ns..(i + 1) * ns]);
        }
        Ok(())
    })
}

unsafe extern "C" fn initiation_check<L: InitiationCriterion>(
    h: *mut c_void,
    n: usize,
    t: *const f64,
    delta: *const f64,
    state: *const f64,
    out: *mut OnsetOut,
    err: *mut Buf,
) -> Status {
    guard(err, || {
        if n == 0 {
            return Ok(());
        }
        let law = &*(h as *const L);
        let ns = law.n_state();
        let t = std::slice::from_raw_parts(t as *const [f64; 3], n);
        let d = std::slice::from_raw_parts(delta as *const [f64; 3], n);
        let s = state_slice(state, n * ns);
        let o = std::slice::from_raw_parts_mut(out, n);
        for i in 0..n {
            o[i] = law.check(&t[i], &d[i], &s[i * ns..(i + 1) * ns]);
        }
        Ok(())
    })
}

/// A law as the macro lists it, before conversion to C strings.
pub struct LawSpec {
    kind: u32,
    name: &'static str,
    summary: &'static str,
    /// (name, unit, default as TOML, doc)
    params: Vec<[String; 4]>,
    entry: fn(
        name: *const c_char,
        summary: *const c_char,
        params: *const ParamEntry,
        n: usize,
    ) -> LawEntry,
}

fn param_docs<L: Law>() -> Vec<[String; 4]> {
    let defaults = toml::Value::try_from(L::default())
        .ok()
        .and_then(|v| v.as_table().cloned())
        .unwrap_or_default();
    L::PARAMS
        .iter()
        .map(|p| {
            let d = defaults
                .get(p.name)
                .map(|v| v.to_string())
                .unwrap_or_else(|| "(required)".into());
            [p.name.into(), p.unit.into(), d, p.doc.into()]
        })
        .collect()
}

/// The table entry of cohesive law `L`.
pub fn cohesive_spec<L: CohesiveLaw>() -> LawSpec {
    LawSpec {
        kind: KIND_COHESIVE,
        name: L::NAME,
        summary: L::SUMMARY,
        params: param_docs::<L>(),
        entry: |name, summary, params, n_params| LawEntry {
            kind: KIND_COHESIVE,
            name,
            summary,
            params,
            n_params,
            create: create_cohesive::<L>,
            destroy: destroy::<L>,
            describe: describe::<L>,
            init_state: init_cohesive::<L>,
            cohesive_update: Some(cohesive_update::<L>),
            initiation_index: None,
            initiation_check: None,
            solid_stress: None,
            cohesive_is_intact: Some(cohesive_is_intact::<L>),
            cohesive_intact_index: Some(cohesive_intact_index::<L>),
        },
    }
}

/// The table entry of initiation criterion `L`.
pub fn initiation_spec<L: InitiationCriterion>() -> LawSpec {
    LawSpec {
        kind: KIND_INITIATION,
        name: L::NAME,
        summary: L::SUMMARY,
        params: param_docs::<L>(),
        entry: |name, summary, params, n_params| LawEntry {
            kind: KIND_INITIATION,
            name,
            summary,
            params,
            n_params,
            create: create_initiation::<L>,
            destroy: destroy::<L>,
            describe: describe::<L>,
            init_state: init_initiation::<L>,
            cohesive_update: None,
            initiation_index: Some(initiation_index::<L>),
            initiation_check: Some(initiation_check::<L>),
            solid_stress: None,
            cohesive_is_intact: None,
            cohesive_intact_index: None,
        },
    }
}

/// The table entry of solid law `L`.
pub fn solid_spec<L: SolidLaw>() -> LawSpec {
    LawSpec {
        kind: KIND_SOLID,
        name: L::NAME,
        summary: L::SUMMARY,
        params: param_docs::<L>(),
        entry: |name, summary, params, n_params| LawEntry {
            kind: KIND_SOLID,
            name,
            summary,
            params,
            n_params,
            create: create_solid::<L>,
            destroy: destroy::<L>,
            describe: describe::<L>,
            init_state: init_nothing,
            cohesive_update: None,
            initiation_index: None,
            initiation_check: None,
            solid_stress: Some(solid_stress::<L>),
            cohesive_is_intact: None,
            cohesive_intact_index: None,
        },
    }
}

/// The plugin's description, built once; every pointer in it points into heap storage
/// owned here, alive as long as the library.
struct Table {
    header: PluginHeader,
    _entries: Vec<LawEntry>,
    _params: Vec<Vec<ParamEntry>>,
    _strings: Vec<CString>,
}

// SAFETY: the table is immutable after construction and its pointers refer to its own
// heap storage, so sharing it between threads is sound.
unsafe impl Send for Table {}
unsafe impl Sync for Table {}

fn c_string(strings: &mut Vec<CString>, s: &str) -> Result<*const c_char, String> {
    let c = CString::new(s).map_err(|_| format!("text contains a NUL byte: {s:?}"))?;
    let p = c.as_ptr();
    strings.push(c);
    Ok(p)
}

impl Table {
    fn build(namespace: &str, specs: Vec<LawSpec>) -> Result<Table, String> {
        let mut strings = Vec::new();
        let sdk = c_string(&mut strings, crate::SDK_VERSION)?;
        let ns = c_string(&mut strings, namespace)?;
        let mut params = Vec::with_capacity(specs.len());
        let mut entries = Vec::with_capacity(specs.len());
        for spec in &specs {
            debug_assert!([KIND_COHESIVE, KIND_INITIATION, KIND_SOLID].contains(&spec.kind));
            let mut ps = Vec::with_capacity(spec.params.len());
            for [n, u, d, doc] in &spec.params {
                ps.push(ParamEntry {
                    name: c_string(&mut strings, n)?,
                    unit: c_string(&mut strings, u)?,
                    default: c_string(&mut strings, d)?,
                    doc: c_string(&mut strings, doc)?,
                });
            }
            let name = c_string(&mut strings, spec.name)?;
            let summary = c_string(&mut strings, spec.summary)?;
            entries.push((spec.entry)(name, summary, ps.as_ptr(), ps.len()));
            params.push(ps);
        }
        Ok(Table {
            header: PluginHeader {
                abi_version: ABI_VERSION,
                fingerprint: FINGERPRINT,
                sdk_version: sdk,
                namespace: ns,
                laws: entries.as_ptr(),
                n_laws: entries.len(),
            },
            _entries: entries,
            _params: params,
            _strings: strings,
        })
    }
}

/// The static behind a plugin's entry point.
pub struct OnceTable(OnceLock<Option<Table>>);

impl Default for OnceTable {
    fn default() -> Self {
        Self::new()
    }
}

impl OnceTable {
    /// Empty.
    pub const fn new() -> Self {
        OnceTable(OnceLock::new())
    }

    /// The header, built on first use; null if the table cannot be built (a name with a
    /// NUL byte, or a panic while listing the laws).
    pub fn header(
        &'static self,
        namespace: &str,
        laws: fn() -> Vec<LawSpec>,
    ) -> *const PluginHeader {
        let built = self.0.get_or_init(|| {
            catch_unwind(AssertUnwindSafe(|| Table::build(namespace, laws())))
                .ok()
                .and_then(|r| r.ok())
        });
        match built {
            Some(t) => &t.header,
            None => std::ptr::null(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truncation keeps whole UTF-8 characters and reports the full length, so the host
    /// can tell the text was cut ("é" is 2 bytes: a 4-byte buffer holds "aé", not "aé" + half).
    #[test]
    fn write_buf_truncates_at_char_boundary() {
        let mut bytes = [0u8; 4];
        let mut b = Buf {
            ptr: bytes.as_mut_ptr(),
            cap: 4,
            len: 0,
        };
        let text = "aéé";
        unsafe { write_buf(&mut b, text) };
        assert_eq!(b.len, 5);
        assert_eq!(&bytes[..3], "aé".as_bytes());
    }

    /// A panic inside `guard` becomes STATUS_PANIC with the payload as the message.
    #[test]
    fn guard_catches_panics() {
        let mut bytes = [0u8; 64];
        let mut b = Buf {
            ptr: bytes.as_mut_ptr(),
            cap: 64,
            len: 0,
        };
        let st = unsafe { guard(&mut b, || panic!("boom {}", 7)) };
        assert_eq!(st, STATUS_PANIC);
        assert_eq!(&bytes[..b.len], b"boom 7");
        let st = unsafe { guard(&mut b, || Err("bad".into())) };
        assert_eq!(st, STATUS_ERROR);
        assert_eq!(&bytes[..b.len], b"bad");
    }
}
