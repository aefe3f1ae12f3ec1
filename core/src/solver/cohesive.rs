//! Forces of the cohesive interface elements.
//!
//! **Integration rule: nodal (Newton-Cotes, 3 points at the node pairs, weight A/3
//! each).** Gauss points couple the three node pairs through the shape functions and,
//! with the stiff penalties of intrinsic CIEs, produce spurious traction oscillations;
//! nodal integration makes each node pair an independent spring of stiffness k A / 3,
//! which is also what the stable-step bound assumes, and gives each pair its own damage.
//!
//! Local frame, recomputed every step from the deformed mid-surface (the average of the
//! two faces): n = unit normal (from side a to side b), s along its first edge, t = n × s.
//! Separation at pair i: delta_i = R (x_b,i - x_a,i) in (n, s, t).
//! A CIE whose three points all reached D = 1 is removed: it carries no force and does no
//! further work. (Until fragment contact lands, its two faces may then pass through each
//! other; while any point is below D = 1 the undamaged compression penalty keeps the
//! faces apart.)
//!
//! Work on the interface is integrated per point by the trapezoidal rule,
//! W += A/3 (t_old + t_new)/2 · (delta_new - delta_old), so the dissipated energy is
//! W minus what the law reports recoverable.

use crate::laws::{CohesiveLaw, CohesiveResponse};
use crate::model::Model;

/// CIEs per law batch.
pub const CHUNK: usize = 64;

/// Per-CIE running data (three integration points).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct CieSlot {
    /// Traction at the previous step \[Pa\].
    pub traction: [[f64; 3]; 3],
    /// Separation at the previous step \[m\].
    pub delta: [[f64; 3]; 3],
    /// Work done on each point so far \[J\].
    pub work: [f64; 3],
    /// Damage of each point.
    pub damage: [f64; 3],
    /// Recoverable energy of each point \[J\].
    pub recoverable: [f64; 3],
    /// Mode mix chi of each point (-1 before initiation).
    pub chi: [f64; 3],
}

impl CieSlot {
    /// All three points fully damaged.
    pub fn failed(&self) -> bool {
        self.damage.iter().all(|&d| d >= 1.0)
    }
}

#[inline]
fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `v / |v|` as `v * (1 / |v|)` (one division, not three), zero where `|v| = 0`.
#[inline]
fn unit(v: [f64; 3]) -> [f64; 3] {
    let r = inverse_or_zero((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt());
    [v[0] * r, v[1] * r, v[2] * r]
}

/// `1 / len`, or 0 where `len` is not positive (a zero vector stays zero: its
/// components are 0, and 0 * 0 = 0).
#[inline(always)]
fn inverse_or_zero(len: f64) -> f64 {
    if len > 0.0 {
        1.0 / len
    } else {
        0.0
    }
}

/// Local frame rows (n, s, t) of CIE `c` at positions `x`.
#[inline]
pub fn frame(m: &Model, x: &[[f64; 3]], c: usize) -> [[f64; 3]; 3] {
    let nd = m.cie_nodes[c];
    let mid = |i: usize| {
        let a = x[nd[i] as usize];
        let b = x[nd[i + 3] as usize];
        [
            0.5 * (a[0] + b[0]),
            0.5 * (a[1] + b[1]),
            0.5 * (a[2] + b[2]),
        ]
    };
    let (m0, m1, m2) = (mid(0), mid(1), mid(2));
    let e1 = sub(&m1, &m0);
    let n = unit(cross(&e1, &sub(&m2, &m0)));
    let s = unit(e1);
    let t = cross(&n, &s);
    [n, s, t]
}

const ZERO_RESPONSE: CohesiveResponse = CohesiveResponse {
    traction: [0.0; 3],
    damage: 0.0,
    recoverable: 0.0,
    mode_mix: 0.0,
};

/// Lanes of one value over the CIEs of a batch (structure of arrays: the frame loop runs
/// over all [`CHUNK`] lanes at once, which the compiler turns into packed SIMD).
type Lanes = [f64; CHUNK];

const ZERO_LANES: Lanes = [0.0; CHUNK];

/// Scratch of one law batch. The lane loops run over every lane: lanes past the batch's
/// `n` CIEs hold values of an earlier batch (or zeros), are computed and never read; the
/// law sees only the first `3 n` points, all written first.
struct Scratch {
    /// Node positions \[m\] by pair k, side (0 = a, 1 = b), component, lane.
    pos: [[[Lanes; 3]; 2]; 3],
    /// Frame rows (n, s, t) by row, component, lane.
    frame: [[Lanes; 3]; 3],
    /// Separations \[m\] in the frame by pair, component (n, s, t), lane.
    sep: [[Lanes; 3]; 3],
    /// Weights A / 3 [m^2] by lane (the intact branch).
    weight: Lanes,
    /// Trial tractions K delta \[Pa\] by pair, component, lane (the intact branch).
    trial: [[Lanes; 3]; 3],
    /// The b-node forces \[N\] of the trial tractions by pair, global component, lane.
    force: [[Lanes; 3]; 3],
    /// The law's failure indices of `trial` by pair and lane.
    index: [Lanes; 3],
    /// Separations point by point (3 i + k), for a law's `update_batch`.
    deltas: [[f64; 3]; 3 * CHUNK],
    resp: [CohesiveResponse; 3 * CHUNK],
}

impl Scratch {
    const ZERO: Scratch = Scratch {
        pos: [[[ZERO_LANES; 3]; 2]; 3],
        frame: [[ZERO_LANES; 3]; 3],
        sep: [[ZERO_LANES; 3]; 3],
        weight: ZERO_LANES,
        trial: [[ZERO_LANES; 3]; 3],
        force: [[ZERO_LANES; 3]; 3],
        index: [ZERO_LANES; 3],
        deltas: [[0.0; 3]; 3 * CHUNK],
        resp: [ZERO_RESPONSE; 3 * CHUNK],
    };
}

thread_local! {
    /// One scratch per worker thread, in static thread-local storage: no allocation, no
    /// zeroing per batch, and it stays in the worker's cache.
    static SCRATCH: std::cell::RefCell<Scratch> = const { std::cell::RefCell::new(Scratch::ZERO) };
}

/// The forces \[N\] of one CIE on its six nodes, in the order of `Model::cie_nodes`: the
/// a nodes of pairs 0, 1, 2, then their b nodes. The a node of a pair receives exactly
/// the opposite of its b node (`set_pair`); storing both lets the node sum add every
/// entry as it is, without a sign per entry.
pub type CieForce = [[f64; 3]; 6];

/// The forces of a removed (or not yet inserted) CIE: zero b forces and their negation,
/// -0.0, on the a nodes (`set_pair` of zero), which is what the a node added when it
/// took the b force times -1.
pub const REMOVED: CieForce = [
    [-0.0; 3], [-0.0; 3], [-0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3],
];

/// The entry after the last CIE's in `Workspace::cie_force`: -0.0 everywhere, the exact
/// identity of addition (s + -0.0 = s for every s, +0.0 and -0.0 included), which pads
/// the node sum's gather records to three CIE entries (`gather::FastNode`).
pub const PAD: CieForce = [[-0.0; 3]; 6];

/// Set pair `p` of `f` from the force `fb` on its b node: the a node gets `-fb`
/// (negation is exact).
#[inline(always)]
pub(crate) fn set_pair(f: &mut CieForce, p: usize, fb: [f64; 3]) {
    f[p] = [-fb[0], -fb[1], -fb[2]];
    f[p + 3] = fb;
}

/// Evaluate the CIEs `start..start + slots.len()` (`state` and `out` are that stretch's
/// too) on the calling thread, one element block of the step (see `solver::blocks`):
/// into `out` the forces \[N\] on its six nodes ([`CieForce`]), history and per-point work
/// updated in place. CIEs go to the law in batches of [`CHUNK`] counted from `start`
/// (one `update_batch` call of `3 CHUNK` points); each CIE is evaluated on its own, so
/// the result depends neither on the blocks nor on the threads. Returns the number of
/// failed CIEs in the stretch (removed ones included), so that fragment contact need not
/// scan the slots for new failures.
///
/// With a law that has an intact branch ([`CohesiveLaw::intact_stiffness`]) a CIE whose
/// three points are intact (`intact`) is evaluated without its history: t = K delta, the
/// law's failure index of it, the force. Its slot is left as it was at the start of the
/// run (damage 0, chi -1) and its work is its elastic energy ([`intact_history`]). The
/// step a point's index reaches 1, the CIE's slot is filled in from the positions of the
/// previous step `x_prev` (what the full bookkeeping would hold there), its flag is
/// cleared, and from then on it goes point by point through [`CohesiveLaw::update`] and
/// the trapezoidal work as before.
#[allow(clippy::too_many_arguments)]
pub fn cie_forces(
    law: &dyn CohesiveLaw,
    m: &Model,
    x: &[[f64; 3]],
    x_prev: &[[f64; 3]],
    start: usize,
    state: &mut [f64],
    slots: &mut [CieSlot],
    intact: &mut [bool],
    out: &mut [CieForce],
) -> usize {
    let ns = law.n_state();
    if slots.is_empty() {
        return 0;
    }
    let stiffness = law.intact_stiffness();
    state
        .chunks_mut(CHUNK * 3 * ns.max(1))
        .zip(slots.chunks_mut(CHUNK))
        .zip(intact.chunks_mut(CHUNK))
        .zip(out.chunks_mut(CHUNK))
        .enumerate()
        .map(|(ci, (((st, sl), it), fo))| {
            let b = Batch {
                law,
                ns,
                m,
                x,
                start: start + ci * CHUNK,
            };
            with_scratch(|s| match (stiffness, crate::isa::baseline_only()) {
                (Some(k), false) => batch_intact_simd(&b, k, x_prev, st, sl, it, fo, s),
                (Some(k), true) => batch_intact(&b, k, x_prev, st, sl, it, fo, s),
                (None, false) => batch_simd(&b, st, sl, fo, s),
                (None, true) => batch(&b, st, sl, fo, s),
            })
        })
        .sum()
}

/// What every batch of a block shares.
struct Batch<'a> {
    law: &'a dyn CohesiveLaw,
    ns: usize,
    m: &'a Model,
    x: &'a [[f64; 3]],
    /// First CIE of the batch.
    start: usize,
}

/// The separations (pair by pair, in the frame), the trial tractions K delta and the
/// elastic energies of an intact CIE `c` at positions `x`, weighted by A / 3 \[J\]: what
/// the full bookkeeping holds for it ([`CieSlot::delta`], [`CieSlot::traction`],
/// [`CieSlot::work`] = [`CieSlot::recoverable`]), in the arithmetic of the batch (the
/// frame of [`frame`], the energy of the law's intact-branch contract).
pub fn intact_history(m: &Model, x: &[[f64; 3]], c: usize, k: &[f64; 3]) -> CieSlot {
    let r = frame(m, x, c);
    let nd = m.cie_nodes[c];
    let w = m.cie_area[c] / 3.0;
    let mut s = CieSlot {
        chi: [-1.0; 3],
        ..CieSlot::default()
    };
    for p in 0..3 {
        let g = sub(&x[nd[p + 3] as usize], &x[nd[p] as usize]);
        let d = [0, 1, 2].map(|i| r[i][0] * g[0] + r[i][1] * g[1] + r[i][2] * g[2]);
        let t = [k[0] * d[0], k[1] * d[1], k[2] * d[2]];
        let e = w * intact_energy(&t, &d);
        s.delta[p] = d;
        s.traction[p] = t;
        s.work[p] = e;
        s.recoverable[p] = e;
    }
    s
}

/// Elastic energy per unit area of an intact point [J/m^2] (the intact-branch contract
/// of [`CohesiveLaw::intact_stiffness`]).
#[inline(always)]
fn intact_energy(t: &[f64; 3], d: &[f64; 3]) -> f64 {
    0.5 * (t[0] * d[0] + (t[1] * d[1] + t[2] * d[2]))
}

/// This thread's scratch (see [`super::with_scratch`]).
#[inline]
fn with_scratch<R>(f: impl FnOnce(&mut Scratch) -> R) -> R {
    super::with_scratch(&SCRATCH, || Scratch::ZERO, f)
}

/// Frames and separations of every lane (the arithmetic of [`frame`], operation for
/// operation, so the results are the same bits). Inlined into the batches, so it is
/// compiled with their instruction set (with AVX four lanes per instruction, with AVX-512
/// eight, instead of two).
#[inline(always)]
fn frames_and_separations(s: &mut Scratch) {
    let Scratch {
        pos, frame, sep, ..
    } = s;
    let [[a0, b0], [a1, b1], [a2, b2]] = pos;
    let [fr_n, fr_s, fr_t] = frame;
    for i in 0..CHUNK {
        let mid = |a: &[Lanes; 3], b: &[Lanes; 3], c: usize| 0.5 * (a[c][i] + b[c][i]);
        let m0 = [mid(a0, b0, 0), mid(a0, b0, 1), mid(a0, b0, 2)];
        let m1 = [mid(a1, b1, 0), mid(a1, b1, 1), mid(a1, b1, 2)];
        let m2 = [mid(a2, b2, 0), mid(a2, b2, 1), mid(a2, b2, 2)];
        let e1 = sub(&m1, &m0);
        let c = cross(&e1, &sub(&m2, &m0));
        let rc = inverse_or_zero((c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt());
        let nv = [c[0] * rc, c[1] * rc, c[2] * rc];
        let re = inverse_or_zero((e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]).sqrt());
        let sv = [e1[0] * re, e1[1] * re, e1[2] * re];
        let tv = cross(&nv, &sv);
        for k in 0..3 {
            fr_n[k][i] = nv[k];
            fr_s[k][i] = sv[k];
            fr_t[k][i] = tv[k];
        }
        for (k, (a, b)) in [(&*a0, &*b0), (&*a1, &*b1), (&*a2, &*b2)]
            .into_iter()
            .enumerate()
        {
            let d = [b[0][i] - a[0][i], b[1][i] - a[1][i], b[2][i] - a[2][i]];
            sep[k][0][i] = nv[0] * d[0] + nv[1] * d[1] + nv[2] * d[2];
            sep[k][1][i] = sv[0] * d[0] + sv[1] * d[1] + sv[2] * d[2];
            sep[k][2][i] = tv[0] * d[0] + tv[1] * d[1] + tv[2] * d[2];
        }
    }
}

/// The frame rows (n, s, t) of lane `i`.
#[inline(always)]
fn frame_rows(frame: &[[Lanes; 3]; 3], i: usize) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|row| [frame[row][0][i], frame[row][1][i], frame[row][2][i]])
}

/// The separation of pair `k` in lane `i`.
#[inline(always)]
fn separation(sep: &[[Lanes; 3]; 3], k: usize, i: usize) -> [f64; 3] {
    [sep[k][0][i], sep[k][1][i], sep[k][2][i]]
}

/// The intact branch in every lane: trial tractions K delta and their b-node forces
/// -w R^T t (the arithmetic of [`global_force`], operation for operation; inlined as
/// [`frames_and_separations`] is).
#[inline(always)]
fn intact_lanes(s: &mut Scratch, k: &[f64; 3]) {
    let Scratch {
        frame,
        sep,
        weight,
        trial,
        force,
        ..
    } = s;
    for p in 0..3 {
        for c in 0..3 {
            for i in 0..CHUNK {
                trial[p][c][i] = k[c] * sep[p][c][i];
            }
        }
        for g in 0..3 {
            for i in 0..CHUNK {
                force[p][g][i] = -weight[i]
                    * (trial[p][0][i] * frame[0][g][i]
                        + trial[p][1][i] * frame[1][g][i]
                        + trial[p][2][i] * frame[2][g][i]);
            }
        }
    }
}

/// Gather the six node positions of the CIEs `nodes` into the lanes of `s`.
#[inline(always)]
fn gather(nodes: &[[u32; 6]], x: &[[f64; 3]], s: &mut Scratch) {
    for (i, nd) in nodes.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (x[nd[k] as usize], x[nd[k + 3] as usize]);
            let p = &mut s.pos[k];
            p[0][0][i] = a[0];
            p[0][1][i] = a[1];
            p[0][2][i] = a[2];
            p[1][0][i] = b[0];
            p[1][1][i] = b[1];
            p[1][2][i] = b[2];
        }
    }
}

/// [`batch_intact`] compiled for the baseline instruction set, with AVX and with AVX-512,
/// picked at run time (`multiversion`): AVX and AVX-512 pack the same IEEE operations (Rust
/// contracts nothing to FMA), so all give the same bits (see [`crate::isa`]).
#[allow(clippy::too_many_arguments)]
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn batch_intact_simd<'a>(
    b: &Batch<'a>,
    k: [f64; 3],
    x_prev: &[[f64; 3]],
    st: &mut [f64],
    sl: &mut [CieSlot],
    intact: &mut [bool],
    fo: &mut [CieForce],
    s: &mut Scratch,
) -> usize {
    batch_intact(b, k, x_prev, st, sl, intact, fo, s)
}

/// [`batch`] compiled as [`batch_intact_simd`] is.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn batch_simd<'a>(
    b: &Batch<'a>,
    st: &mut [f64],
    sl: &mut [CieSlot],
    fo: &mut [CieForce],
    s: &mut Scratch,
) -> usize {
    batch(b, st, sl, fo, s)
}

/// One batch of CIEs with a law that has an intact branch (see [`cie_forces`]); returns
/// how many of them have failed.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn batch_intact(
    b: &Batch<'_>,
    k: [f64; 3],
    x_prev: &[[f64; 3]],
    st: &mut [f64],
    sl: &mut [CieSlot],
    intact: &mut [bool],
    fo: &mut [CieForce],
    s: &mut Scratch,
) -> usize {
    let (n, ns, m) = (sl.len(), b.ns, b.m);
    gather(&m.cie_nodes[b.start..b.start + n], b.x, s);
    let area = &m.cie_area[b.start..b.start + n];
    for (w, &a) in s.weight.iter_mut().zip(area) {
        *w = a / 3.0;
    }
    frames_and_separations(s);
    if intact.iter().any(|&i| i) {
        intact_lanes(s, &k);
        let Scratch { trial, index, .. } = &mut *s;
        for (p, (t, ix)) in trial.iter().zip(index.iter_mut()).enumerate() {
            let lanes = [&t[0][..n], &t[1][..n], &t[2][..n]];
            b.law
                .intact_index_lanes(lanes, st, 3 * ns, p * ns, &mut ix[..n]);
        }
    }
    let Scratch {
        frame,
        sep,
        weight,
        force,
        index,
        ..
    } = s;
    let mut failed = 0;
    for (i, ((s, f), it)) in sl
        .iter_mut()
        .zip(fo.iter_mut())
        .zip(intact.iter_mut())
        .enumerate()
    {
        if *it {
            // A NaN index is not below 1: it leaves the branch.
            if index[0][i] < 1.0 && index[1][i] < 1.0 && index[2][i] < 1.0 {
                for (p, fp) in force.iter().enumerate() {
                    set_pair(f, p, [fp[0][i], fp[1][i], fp[2][i]]);
                }
                continue;
            }
            // Leaves the intact branch: the history the full bookkeeping would hold.
            *s = intact_history(m, x_prev, b.start + i, &k);
            *it = false;
        }
        if s.failed() {
            // Removed at D = 1 (all three points): no force, no further work.
            *f = REMOVED;
            s.recoverable = [0.0; 3];
            failed += 1;
            continue;
        }
        let r = frame_rows(frame, i);
        for p in 0..3 {
            let q = 3 * i + p;
            let d = separation(sep, p, i);
            let resp = b.law.update(&d, &mut st[q * ns..(q + 1) * ns]);
            set_pair(f, p, record_point(s, p, weight[i], &r, &d, &resp));
        }
        failed += s.failed() as usize;
    }
    failed
}

/// One batch of CIEs `b.start..b.start + sl.len()` with a law without an intact branch;
/// returns how many of them have failed.
#[inline(always)]
fn batch(
    b: &Batch<'_>,
    st: &mut [f64],
    sl: &mut [CieSlot],
    fo: &mut [CieForce],
    s: &mut Scratch,
) -> usize {
    let (law, ns, m, start) = (b.law, b.ns, b.m, b.start);
    let n = sl.len();
    gather(&m.cie_nodes[start..start + n], b.x, s);
    frames_and_separations(s);
    let Scratch {
        frame,
        sep,
        deltas,
        resp,
        ..
    } = s;
    let deltas = &mut deltas[..3 * n];
    for (i, d) in deltas.chunks_exact_mut(3).enumerate() {
        for (p, dp) in d.iter_mut().enumerate() {
            *dp = separation(sep, p, i);
        }
    }
    let resp = &mut resp[..3 * n];
    law.update_batch(deltas, &mut st[..3 * n * ns], resp);
    let area = &m.cie_area[start..start + n];
    let mut failed = 0;
    for (i, (((s, f), &a), (rp, dl))) in sl
        .iter_mut()
        .zip(fo.iter_mut())
        .zip(area)
        .zip(resp.chunks_exact(3).zip(deltas.chunks_exact(3)))
        .enumerate()
    {
        if s.failed() {
            // Removed at D = 1 (all three points): no force, no further work.
            *f = REMOVED;
            s.recoverable = [0.0; 3];
            failed += 1;
            continue;
        }
        let w = a / 3.0;
        let r = frame_rows(frame, i);
        for k in 0..3 {
            set_pair(f, k, record_point(s, k, w, &r, &dl[k], &rp[k]));
        }
        failed += s.failed() as usize;
    }
    failed
}

/// Book point `k` of a CIE after its law answered `p` at separation `d` (local frame
/// rows `r`, weight `w` = A / 3 [m^2]): the trapezoidal work, the slot's traction,
/// separation, damage, recoverable energy and mode mix; returns the global force on the
/// b node \[N\] (it pulls it back to a; the a node gets the opposite). Shared by the
/// intrinsic batch and the inserted extrinsic CIEs.
#[inline(always)]
pub(crate) fn record_point(
    s: &mut CieSlot,
    k: usize,
    w: f64,
    r: &[[f64; 3]; 3],
    d: &[f64; 3],
    p: &CohesiveResponse,
) -> [f64; 3] {
    let t = p.traction;
    let dw = 0.5
        * ((t[0] + s.traction[k][0]) * (d[0] - s.delta[k][0])
            + (t[1] + s.traction[k][1]) * (d[1] - s.delta[k][1])
            + (t[2] + s.traction[k][2]) * (d[2] - s.delta[k][2]));
    s.work[k] += w * dw;
    s.traction[k] = t;
    s.delta[k] = *d;
    s.damage[k] = p.damage;
    s.recoverable[k] = w * p.recoverable;
    s.chi[k] = p.mode_mix;
    global_force(w, r, &t)
}

/// The force on the b node \[N\] of a point with traction `t` \[Pa\] in the frame rows `r`
/// and weight `w` = A / 3 [m^2].
#[inline(always)]
fn global_force(w: f64, r: &[[f64; 3]; 3], t: &[f64; 3]) -> [f64; 3] {
    [
        -w * (t[0] * r[0][0] + t[1] * r[1][0] + t[2] * r[2][0]),
        -w * (t[0] * r[0][1] + t[1] * r[1][1] + t[2] * r[2][1]),
        -w * (t[0] * r[0][2] + t[1] * r[1][2] + t[2] * r[2][2]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`set_pair`] gives the a node the exact negation of the b force, sign bit
    /// included, and [`REMOVED`] is what it gives for zero b forces (the a nodes -0.0,
    /// as the old gather's -1 times 0.0 gave).
    #[test]
    // The multiplication by -1 is the point: the old gather's operation.
    #[allow(clippy::neg_multiply)]
    fn pairs_negate_exactly() {
        let bits = |f: &CieForce| f.iter().flatten().map(|c| c.to_bits()).collect::<Vec<_>>();
        let mut f = PAD;
        for p in 0..3 {
            set_pair(&mut f, p, [0.0; 3]);
        }
        assert_eq!(bits(&f), bits(&REMOVED));
        let fb = [1.25e-3, -0.0, f64::MIN_POSITIVE / 4.0];
        set_pair(&mut f, 1, fb);
        for c in 0..3 {
            assert_eq!(f[1][c].to_bits(), (-1.0 * fb[c]).to_bits());
            assert_eq!(f[4][c].to_bits(), fb[c].to_bits());
        }
    }

    /// The lane loop gives the frames and separations of the scalar [`frame`] bit for
    /// bit (tolerance zero: the same operations in the same order), for a batch of
    /// arbitrary triangles and openings, including a degenerate (zero-area) one.
    #[test]
    fn lanes_equal_the_scalar_frame() {
        let n = 37;
        let mut seed: u64 = 7;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut m = Model::default();
        for c in 0..n {
            let base = (6 * c) as u32;
            m.cie_nodes
                .push([base, base + 1, base + 2, base + 3, base + 4, base + 5]);
            let tri: Vec<[f64; 3]> = (0..3).map(|_| [rnd(), rnd(), rnd()]).collect();
            let degenerate = c == 5;
            for k in 0..6 {
                if degenerate {
                    m.x.push([0.25; 3]);
                } else {
                    let p = tri[k % 3];
                    m.x.push([0, 1, 2].map(|d| p[d] + 1e-6 * rnd()));
                }
            }
        }
        let mut s = Scratch::ZERO;
        for (i, nd) in m.cie_nodes.iter().enumerate() {
            for k in 0..3 {
                for d in 0..3 {
                    s.pos[k][0][d][i] = m.x[nd[k] as usize][d];
                    s.pos[k][1][d][i] = m.x[nd[k + 3] as usize][d];
                }
            }
        }
        frames_and_separations(&mut s);
        let bits = |v: f64| v.to_bits();
        for c in 0..n {
            let r = frame(&m, &m.x, c);
            let nd = m.cie_nodes[c];
            for (lanes, rr) in s.frame.iter().zip(&r) {
                for (lane, v) in lanes.iter().zip(rr) {
                    assert_eq!(bits(lane[c]), bits(*v), "CIE {c}");
                }
            }
            for k in 0..3 {
                let g = sub(&m.x[nd[k + 3] as usize], &m.x[nd[k] as usize]);
                for (got, rr) in separation(&s.sep, k, c).iter().zip(&r) {
                    let want = rr[0] * g[0] + rr[1] * g[1] + rr[2] * g[2];
                    assert_eq!(bits(*got), bits(want), "CIE {c} pair {k}");
                }
            }
        }
        assert!(s.frame[0][0][5] == 0.0 && s.frame[1][0][5] == 0.0);
        // The intact branch in lanes (the widest SIMD version the CPU has) against the
        // scalar point formulas compiled for the baseline: trial tractions K delta and
        // the b-node force of record_point, bit for bit.
        let k = [9.44e13, 4.22e13, 4.1e13];
        for (i, w) in s.weight.iter_mut().enumerate() {
            *w = (1.0 + i as f64) * 1e-9 / 3.0;
        }
        intact_lanes(&mut s, &k);
        for c in 0..n {
            let r = frame_rows(&s.frame, c);
            for p in 0..3 {
                let d = separation(&s.sep, p, c);
                let t = [k[0] * d[0], k[1] * d[1], k[2] * d[2]];
                let f = global_force(s.weight[c], &r, &t);
                for q in 0..3 {
                    assert_eq!(bits(s.trial[p][q][c]), bits(t[q]), "CIE {c} pair {p}");
                    assert_eq!(bits(s.force[p][q][c]), bits(f[q]), "CIE {c} pair {p}");
                }
            }
        }
    }
}
