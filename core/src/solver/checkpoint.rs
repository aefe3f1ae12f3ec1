//! Checkpoint and restart.
//!
//! A checkpoint holds every piece of *dynamic* state of a [`Simulation`] ([`SimState`]),
//! a [`Fingerprint`] of what the state belongs to (the scene as run and the model's
//! sizes and static arrays) and what the run writer needs to carry on its outputs
//! ([`OutputState`]). Static data (mesh, model, masses, gather lists, laws, time step
//! report) is not stored: the build is deterministic, so a restart rebuilds it from the
//! config and then overwrites the dynamic state. A restarted run therefore takes exactly
//! the same floating-point operations from the checkpoint's step on as an uninterrupted
//! one, and produces the same history bit for bit.
//!
//! File layout (little endian):
//!
//! | bytes | content |
//! | --- | --- |
//! | 8 | magic `FDEMCKPT` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 8 | payload length |
//! | 4 | CRC-32 (IEEE) of the payload |
//! | n | payload: [`Checkpoint`] encoded with postcard (f64 stored as its 8 bytes) |
//!
//! A truncated, corrupt or foreign file is reported as an error naming the file and the
//! byte offset, never a panic. Files are written atomically (temporary file, fsync,
//! rename), so a run killed at any moment leaves the previous checkpoint intact.

use super::ledger::{HistoryColumns, WorkTerms};
use super::{Simulation, Workspace};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// First bytes of every checkpoint file.
pub const MAGIC: &[u8; 8] = b"FDEMCKPT";

/// Version of the file layout and of [`Checkpoint`]'s encoding; bump it whenever a
/// field is added to, removed from or reordered in any type stored in a checkpoint.
pub const FORMAT_VERSION: u32 = 11; // 3: extrinsic insertion state; 4: no per-node area in fragment contact; 5: fragment contact keeps the nodes its forces touched; 6: intact CIE flags; 7: CIE forces on all six nodes; 8: the time-step switch; 9: the fragment-contact drift bound; 10: tet forces in lanes; 11: the outer part of a fragment contact's area

/// Name of the latest checkpoint in a run directory.
pub const FILE_NAME: &str = "checkpoint.bin";

/// Name of the one before it (kept when `output.checkpoint_keep_previous = true`).
pub const PREVIOUS_FILE_NAME: &str = "checkpoint.prev.bin";

const HEADER_LEN: usize = 8 + 4 + 8 + 4;

/// Every piece of dynamic state a restart needs to continue a run bit for bit.
///
/// **Every new dynamic field of [`Simulation`], [`crate::model::Model`] or the tools
/// must be added here** (one field; the compiler then asks for it in
/// [`SimState::capture`] and [`SimState::restore`], which list every field without
/// `..`). Fields of [`Workspace`] need nothing: the whole workspace is stored (a new
/// workspace field only needs its type to derive `Serialize` and `Deserialize`).
/// Remember to bump [`FORMAT_VERSION`].
///
/// Borrowed when captured (no copy of the big arrays), owned when read back.
#[derive(Debug, Serialize, Deserialize)]
pub struct SimState<'a> {
    /// Steps done.
    pub step: u64,
    /// Simulated time \[s\].
    pub time: f64,
    /// Time step \[s\] (checked against the rebuilt one).
    pub dt: f64,
    /// Node positions \[m\].
    pub x: Cow<'a, [[f64; 3]]>,
    /// Node velocities at the last half step [m/s].
    pub v: Cow<'a, [[f64; 3]]>,
    /// Node accelerations [m/s^2].
    pub a: Cow<'a, [[f64; 3]]>,
    /// Node forces \[N\].
    pub f: Cow<'a, [[f64; 3]]>,
    /// Displacement of each tool \[m\].
    pub tool_displacement: Vec<[f64; 3]>,
    /// Force of each tool on the grain \[N\].
    pub tool_force: Vec<[f64; 3]>,
    /// The step loop's buffers, law histories and running sums, whole.
    pub ws: Cow<'a, Workspace>,
    /// Work terms integrated so far \[J\].
    pub work: Cow<'a, WorkTerms>,
    /// History columns kept for the breakage criteria.
    pub hist: Cow<'a, HistoryColumns>,
    /// Every history row so far.
    pub rows: Cow<'a, [Vec<f64>]>,
    /// Travel at which a breakage criterion first declared the grain broken \[m\].
    pub broken_at_travel: Option<f64>,
    /// The peak loading force sampled at every step.
    pub peak: super::peak::PeakForce,
    /// The tet -> fragment labelling.
    pub fragments: Cow<'a, crate::fragments::FragmentTracker>,
}

impl<'a> SimState<'a> {
    /// The dynamic state of `sim`, borrowed.
    pub fn capture(sim: &'a Simulation) -> SimState<'a> {
        // The run loop settles the accelerations before it hands the simulation out.
        debug_assert!(!sim.ws.next.a_pending, "accelerations not settled");
        let m = &sim.model;
        SimState {
            step: sim.step,
            time: sim.time,
            dt: sim.dt,
            x: Cow::Borrowed(&m.x),
            v: Cow::Borrowed(&m.v),
            a: Cow::Borrowed(&m.a),
            f: Cow::Borrowed(&m.f),
            tool_displacement: m.tools.iter().map(|t| t.displacement).collect(),
            tool_force: m.tools.iter().map(|t| t.force).collect(),
            ws: Cow::Borrowed(&sim.ws),
            work: Cow::Borrowed(&sim.work),
            hist: Cow::Borrowed(&sim.hist),
            rows: Cow::Borrowed(&sim.rows),
            broken_at_travel: sim.broken_at_travel,
            peak: sim.peak,
            fragments: Cow::Borrowed(&sim.fragments),
        }
    }

    /// Overwrite the dynamic state of `sim` (freshly built from the same scene) with this
    /// one. Fails, leaving `sim` untouched, when the sizes or the time step do not
    /// match (the fingerprint should have caught that first).
    pub fn restore(self, sim: &mut Simulation) -> Result<()> {
        let SimState {
            step,
            time,
            dt,
            x,
            v,
            a,
            f,
            tool_displacement,
            tool_force,
            ws,
            work,
            hist,
            rows,
            broken_at_travel,
            peak,
            fragments,
        } = self;
        let n = sim.model.n_nodes();
        let nt = sim.model.tools.len();
        let sizes = [
            ("x", x.len(), n),
            ("v", v.len(), n),
            ("a", a.len(), n),
            ("f", f.len(), n),
            ("tool displacements", tool_displacement.len(), nt),
            ("tool forces", tool_force.len(), nt),
            ("tool work terms", work.tools.len(), nt),
        ];
        for (what, got, want) in sizes.into_iter().chain(ws.lengths_against(&sim.ws)) {
            if got != want {
                return Err(Error::Other(format!(
                    "the checkpoint holds {got} {what} but the model has {want}: it belongs to another model"
                )));
            }
        }
        for (what, got, want) in [
            (
                "fragment contact",
                ws.fragment_contact.is_some(),
                sim.ws.fragment_contact.is_some(),
            ),
            (
                "extrinsic insertion",
                ws.extrinsic.is_some(),
                sim.ws.extrinsic.is_some(),
            ),
        ] {
            if got != want {
                return Err(Error::Other(format!(
                    "the checkpoint {} {what} but the scene {}: it belongs to another scene",
                    if got { "holds" } else { "has no" },
                    if want { "has it" } else { "has none" }
                )));
            }
        }
        // Static arrays, rebuilt from the model: the checkpoint's must be the same.
        let same_masses = ws
            .inv_mass
            .iter()
            .zip(&sim.ws.inv_mass)
            .all(|(a, b)| a.to_bits() == b.to_bits());
        if ws.surface_index != sim.ws.surface_index || !same_masses {
            return Err(Error::Other(
                "the checkpoint's surface nodes or masses are not the model's: it belongs to another model".into(),
            ));
        }
        if let Some(m) = fragments.mismatch(&sim.fragments) {
            return Err(Error::Other(format!(
                "the checkpoint does not fit the model: {m}"
            )));
        }
        // The step of the checkpoint's phase (`Simulation::dt_before_contact`).
        let rebuilt = ws
            .dt_switch
            .report(sim.dt_before_contact.as_ref(), &sim.dt_report)
            .used;
        if dt.to_bits() != rebuilt.to_bits() {
            return Err(Error::Other(format!(
                "the checkpoint's time step {dt:e} s differs from the rebuilt one {rebuilt:e} s: it was written by another build of fdem or for another scene"
            )));
        }
        sim.dt = dt;
        let m = &mut sim.model;
        m.x = x.into_owned();
        m.v = v.into_owned();
        m.a = a.into_owned();
        m.f = f.into_owned();
        for ((t, u), fo) in m.tools.iter_mut().zip(tool_displacement).zip(tool_force) {
            t.displacement = u;
            t.force = fo;
        }
        sim.ws = ws.into_owned();
        // The padding entry is not state: whatever the file holds, it is -0.0.
        if let Some(pad) = sim.ws.cie_force.last_mut() {
            *pad = super::cohesive::PAD;
        }
        sim.work = work.into_owned();
        sim.hist = hist.into_owned();
        sim.rows = rows.into_owned();
        sim.step = step;
        sim.time = time;
        sim.broken_at_travel = broken_at_travel;
        sim.peak = peak;
        sim.fragments = fragments.into_owned();
        Ok(())
    }
}

/// What the run writer needs to carry on its outputs after a restart.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct OutputState {
    /// The snapshot series so far: simulated time \[s\] and file name relative to the run
    /// directory.
    pub snapshots: Vec<(f64, String)>,
    /// Step of the last snapshot written.
    pub last_snapshot: Option<u64>,
}

/// Sizes of the model a checkpoint belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelSizes {
    /// Nodes.
    pub nodes: u64,
    /// Tets.
    pub tets: u64,
    /// CIEs.
    pub cies: u64,
    /// Outer surface nodes.
    pub surface_nodes: u64,
    /// Tools.
    pub tools: u64,
    /// Prescribed node constraints.
    pub constraints: u64,
}

/// What a checkpoint belongs to: the scene as run (minus the settings that cannot
/// change the results: worker threads, run directory, checkpoint settings, and the mesh
/// file's path, whose content counts instead), the model sizes and a hash of the model's
/// static arrays (so a changed mesh file is caught even when the config text is the
/// same, and a moved one is accepted).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// The resolved scene as TOML, without the keys in [`NEUTRAL_KEYS`].
    pub scene: String,
    /// Model sizes.
    pub sizes: ModelSizes,
    /// FNV-1a hash of the reference positions, masses, tets, CIE nodes and surface nodes.
    pub model_hash: u64,
}

/// Scene keys that may differ between a run and its restart.
pub const NEUTRAL_KEYS: [(&str, &str); 6] = [
    ("grain", "mesh"),
    ("solver", "threads"),
    ("output", "dir"),
    ("output", "checkpoint_every"),
    ("output", "checkpoint_minutes"),
    ("output", "checkpoint_keep_previous"),
];

impl Fingerprint {
    /// The fingerprint of `sim`'s scene and model.
    pub fn of(sim: &Simulation) -> Result<Fingerprint> {
        let cannot = |e: &dyn std::fmt::Display| {
            Error::Other(format!(
                "cannot serialize the scene for its fingerprint: {e}"
            ))
        };
        let mut value = toml::Value::try_from(sim.scene).map_err(|e| cannot(&e))?;
        if let Some(t) = value.as_table_mut() {
            for (section, key) in NEUTRAL_KEYS {
                if let Some(s) = t.get_mut(section).and_then(|s| s.as_table_mut()) {
                    s.remove(key);
                }
            }
        }
        let scene = toml::to_string(&value).map_err(|e| cannot(&e))?;
        let m = &sim.model;
        let mut h = Fnv::new();
        for p in &m.x0 {
            p.iter().for_each(|c| h.f64(*c));
        }
        m.mass.iter().for_each(|c| h.f64(*c));
        m.tets.iter().flatten().for_each(|&i| h.u32(i));
        m.cie_nodes.iter().flatten().for_each(|&i| h.u32(i));
        m.surface_nodes.iter().for_each(|&i| h.u32(i));
        Ok(Fingerprint {
            scene,
            sizes: ModelSizes {
                nodes: m.n_nodes() as u64,
                tets: m.tets.len() as u64,
                cies: m.cie_nodes.len() as u64,
                surface_nodes: m.surface_nodes.len() as u64,
                tools: m.tools.len() as u64,
                constraints: m.constraints.len() as u64,
            },
            model_hash: h.0,
        })
    }

    /// What differs from `now`, one line each (empty when they match): scene keys as
    /// dotted paths with both values, then model sizes, then the model hash.
    pub fn differences(&self, now: &Fingerprint) -> Vec<String> {
        let mut out = Vec::new();
        match (
            self.scene.parse::<toml::Table>(),
            now.scene.parse::<toml::Table>(),
        ) {
            (Ok(a), Ok(b)) => diff_tables("", &a, &b, &mut out),
            _ => {
                if self.scene != now.scene {
                    out.push("the scene differs".into());
                }
            }
        }
        let (a, b) = (self.sizes, now.sizes);
        for (what, x, y) in [
            ("nodes", a.nodes, b.nodes),
            ("tets", a.tets, b.tets),
            ("CIEs", a.cies, b.cies),
            ("surface nodes", a.surface_nodes, b.surface_nodes),
            ("tools", a.tools, b.tools),
            ("constraints", a.constraints, b.constraints),
        ] {
            if x != y {
                out.push(format!("model {what}: {x} in the checkpoint, {y} now"));
            }
        }
        if out.is_empty() && self.model_hash != now.model_hash {
            out.push(
                "the model's reference positions, masses or connectivity differ (was the mesh file changed?)"
                    .into(),
            );
        }
        out
    }
}

/// Recursive difference of two TOML tables, keys as dotted paths.
fn diff_tables(prefix: &str, a: &toml::Table, b: &toml::Table, out: &mut Vec<String>) {
    let path = |k: &str| {
        if prefix.is_empty() {
            k.to_string()
        } else {
            format!("{prefix}.{k}")
        }
    };
    for (k, va) in a {
        match (va, b.get(k)) {
            (_, None) => out.push(format!("{} = {va} in the checkpoint, absent now", path(k))),
            (toml::Value::Table(ta), Some(toml::Value::Table(tb))) => {
                diff_tables(&path(k), ta, tb, out)
            }
            (_, Some(vb)) if va != vb => {
                out.push(format!("{}: {va} in the checkpoint, {vb} now", path(k)))
            }
            _ => {}
        }
    }
    for (k, vb) in b {
        if !a.contains_key(k) {
            out.push(format!("{} = {vb} now, absent in the checkpoint", path(k)));
        }
    }
}

/// 64-bit FNV-1a over the bytes fed to it.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= x as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f64(&mut self, v: f64) {
        self.bytes(&v.to_bits().to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
}

/// The content of a checkpoint file.
#[derive(Debug, Serialize, Deserialize)]
pub struct Checkpoint<'a> {
    /// Version of fdem-core that wrote it.
    pub fdem_version: String,
    /// What the state belongs to.
    pub fingerprint: Fingerprint,
    /// The simulation's dynamic state.
    pub state: SimState<'a>,
    /// The run writer's state.
    pub output: OutputState,
}

impl<'a> Checkpoint<'a> {
    /// A checkpoint of `sim` (borrowing its arrays) with a precomputed fingerprint.
    pub fn capture(
        sim: &'a Simulation,
        fingerprint: Fingerprint,
        output: OutputState,
    ) -> Checkpoint<'a> {
        Checkpoint {
            fdem_version: env!("CARGO_PKG_VERSION").to_string(),
            fingerprint,
            state: SimState::capture(sim),
            output,
        }
    }

    /// The file bytes: header then payload.
    pub fn encode(&self) -> Result<Vec<u8>> {
        // The payload is encoded behind room for the header (no second copy).
        let mut out = postcard::to_extend(self, vec![0u8; HEADER_LEN])
            .map_err(|e| Error::Other(format!("cannot encode the checkpoint: {e}")))?;
        let len = (out.len() - HEADER_LEN) as u64;
        let crc = crc32fast::hash(&out[HEADER_LEN..]);
        out[..8].copy_from_slice(MAGIC);
        out[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
        out[12..20].copy_from_slice(&len.to_le_bytes());
        out[20..24].copy_from_slice(&crc.to_le_bytes());
        Ok(out)
    }

    /// Write atomically to `path`.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::io::atomic_write(path, &self.encode()?)
    }
}

impl Checkpoint<'static> {
    /// Decode file bytes; `path` names the file in errors.
    pub fn decode(bytes: &[u8], path: &Path) -> Result<Checkpoint<'static>> {
        let bad = |at: usize, msg: String| {
            Error::Other(format!(
                "{}: byte {at}: not a usable checkpoint: {msg}",
                path.display()
            ))
        };
        if bytes.len() < HEADER_LEN {
            return Err(bad(
                bytes.len(),
                format!(
                    "the file has {} bytes, shorter than the {HEADER_LEN}-byte header (truncated?)",
                    bytes.len()
                ),
            ));
        }
        if &bytes[..8] != MAGIC {
            return Err(bad(0, "it does not start with FDEMCKPT".into()));
        }
        let word = |r: std::ops::Range<usize>| {
            let mut b = [0u8; 8];
            b[..r.len()].copy_from_slice(&bytes[r]);
            u64::from_le_bytes(b)
        };
        let version = word(8..12);
        if version != FORMAT_VERSION as u64 {
            return Err(bad(
                8,
                format!("format version {version}, this fdem reads version {FORMAT_VERSION}"),
            ));
        }
        let len = word(12..20);
        let have = (bytes.len() - HEADER_LEN) as u64;
        if len != have {
            return Err(bad(
                bytes.len(),
                format!(
                    "the header announces {len} payload bytes, the file holds {have} (truncated or overwritten?)"
                ),
            ));
        }
        let crc = word(20..24) as u32;
        let payload = &bytes[HEADER_LEN..];
        if crc32fast::hash(payload) != crc {
            return Err(bad(
                HEADER_LEN,
                "the payload's CRC-32 does not match the header (the file is corrupt)".into(),
            ));
        }
        let (ck, rest): (Checkpoint<'static>, _) =
            postcard::take_from_bytes(payload).map_err(|e| {
                bad(
                    HEADER_LEN,
                    format!("cannot decode the payload ({e}): written by another version of fdem?"),
                )
            })?;
        if !rest.is_empty() {
            return Err(bad(
                bytes.len() - rest.len(),
                format!("{} bytes left over after the payload", rest.len()),
            ));
        }
        Ok(ck)
    }

    /// Read and decode the file at `path`.
    pub fn read(path: &Path) -> Result<Checkpoint<'static>> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Checkpoint::decode(&bytes, path)
    }

    /// Refuse with a message naming `path` and every difference when the checkpoint does
    /// not belong to the scene and model fingerprinted as `now`.
    pub fn ensure_matches(&self, now: &Fingerprint, path: &Path) -> Result<()> {
        let diffs = self.fingerprint.differences(now);
        if diffs.is_empty() {
            return Ok(());
        }
        const SHOWN: usize = 12;
        let mut msg = format!(
            "{}: the checkpoint was written for a different scene or model ({} difference{}); refusing to restart:",
            path.display(),
            diffs.len(),
            if diffs.len() == 1 { "" } else { "s" }
        );
        for d in diffs.iter().take(SHOWN) {
            msg.push_str("\n  ");
            msg.push_str(d);
        }
        if diffs.len() > SHOWN {
            msg.push_str(&format!("\n  ... and {} more", diffs.len() - SHOWN));
        }
        Err(Error::Other(msg))
    }
}

/// The checkpoint to restart from in `dir`: [`FILE_NAME`], else [`PREVIOUS_FILE_NAME`]
/// (a run killed between rotating and writing leaves only the previous one).
pub fn latest_in(dir: &Path) -> Result<PathBuf> {
    for name in [FILE_NAME, PREVIOUS_FILE_NAME] {
        let p = dir.join(name);
        if p.is_file() {
            return Ok(p);
        }
    }
    Err(Error::Other(format!(
        "{}: no checkpoint to restart from (no {FILE_NAME} or {PREVIOUS_FILE_NAME}); set output.checkpoint_every or output.checkpoint_minutes, or interrupt a run with ctrl-c, to write one",
        dir.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// FNV-1a 64 of "a" and "foobar": the published test vectors.
    #[test]
    fn fnv_matches_the_reference_vectors() {
        for (text, want) in [
            ("a", 0xaf63_dc4c_8601_ec8c),
            ("foobar", 0x8594_4171_f739_67e8),
        ] {
            let mut h = Fnv::new();
            h.bytes(text.as_bytes());
            assert_eq!(h.0, want, "{text}");
        }
    }

    /// Nested keys are named by their dotted path, in both directions.
    #[test]
    fn table_differences_name_dotted_paths() {
        let a: toml::Table = "x = 1\n[s]\ny = 2.0\nz = \"a\"\n".parse().unwrap();
        let b: toml::Table = "x = 1\n[s]\ny = 2.5\nw = true\n".parse().unwrap();
        let mut out = Vec::new();
        diff_tables("", &a, &b, &mut out);
        assert_eq!(
            out,
            vec![
                "s.y: 2.0 in the checkpoint, 2.5 now".to_string(),
                "s.z = \"a\" in the checkpoint, absent now".to_string(),
                "s.w = true now, absent in the checkpoint".to_string(),
            ]
        );
    }
}
