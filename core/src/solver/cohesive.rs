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
use rayon::prelude::*;

/// CIEs per law batch.
pub const CHUNK: usize = 64;

/// Per-CIE running data (three integration points).
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct CieSlot {
    /// Traction at the previous step [Pa].
    pub traction: [[f64; 3]; 3],
    /// Separation at the previous step [m].
    pub delta: [[f64; 3]; 3],
    /// Work done on each point so far [J].
    pub work: [f64; 3],
    /// Damage of each point.
    pub damage: [f64; 3],
    /// Recoverable energy of each point [J].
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

#[inline]
fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if n > 0.0 {
        [v[0] / n, v[1] / n, v[2] / n]
    } else {
        [0.0; 3]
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

/// Scratch of one law batch: the law sees only the first `3 n` points, all written first.
struct Scratch {
    frames: [[[f64; 3]; 3]; CHUNK],
    deltas: [[f64; 3]; 3 * CHUNK],
    resp: [CohesiveResponse; 3 * CHUNK],
}

impl Scratch {
    const ZERO: Scratch = Scratch {
        frames: [[[0.0; 3]; 3]; CHUNK],
        deltas: [[0.0; 3]; 3 * CHUNK],
        resp: [ZERO_RESPONSE; 3 * CHUNK],
    };
}

thread_local! {
    /// One scratch per worker thread, in static thread-local storage: no allocation, no
    /// zeroing per batch, and it stays in the worker's cache.
    static SCRATCH: std::cell::RefCell<Scratch> = const { std::cell::RefCell::new(Scratch::ZERO) };
}

/// Evaluate every CIE: into `out` the force [N] on the b node of each of its three node
/// pairs (the a node receives the opposite), history and per-point work updated in place. CIEs go to the law in batches of [`CHUNK`] (one
/// `update_batch` call of `3 CHUNK` points); the result does not depend on the number
/// of worker threads.
pub fn cie_forces(
    law: &dyn CohesiveLaw,
    m: &Model,
    x: &[[f64; 3]],
    state: &mut [f64],
    slots: &mut [CieSlot],
    out: &mut [[[f64; 3]; 3]],
) {
    let ns = law.n_state();
    if slots.is_empty() {
        return;
    }
    state
        .par_chunks_mut(CHUNK * 3 * ns.max(1))
        .zip(slots.par_chunks_mut(CHUNK))
        .zip(out.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(ci, ((st, sl), fo))| {
            SCRATCH.with(|cell| match cell.try_borrow_mut() {
                Ok(mut s) => batch(law, ns, m, x, ci * CHUNK, st, sl, fo, &mut s),
                // Re-entered on this thread (a law that itself runs parallel work):
                // use a scratch on the stack.
                Err(_) => {
                    let mut s = Scratch::ZERO;
                    batch(law, ns, m, x, ci * CHUNK, st, sl, fo, &mut s)
                }
            })
        });
}

/// One batch of CIEs `start..start + sl.len()`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn batch(
    law: &dyn CohesiveLaw,
    ns: usize,
    m: &Model,
    x: &[[f64; 3]],
    start: usize,
    st: &mut [f64],
    sl: &mut [CieSlot],
    fo: &mut [[[f64; 3]; 3]],
    s: &mut Scratch,
) {
    let n = sl.len();
    let nodes = &m.cie_nodes[start..start + n];
    let frames = &mut s.frames[..n];
    let deltas = &mut s.deltas[..3 * n];
    let resp = &mut s.resp[..3 * n];
    for i in 0..n {
        let nd = nodes[i];
        let p = [
            x[nd[0] as usize],
            x[nd[1] as usize],
            x[nd[2] as usize],
            x[nd[3] as usize],
            x[nd[4] as usize],
            x[nd[5] as usize],
        ];
        let mid = |k: usize| {
            let (a, b) = (p[k], p[k + 3]);
            [
                0.5 * (a[0] + b[0]),
                0.5 * (a[1] + b[1]),
                0.5 * (a[2] + b[2]),
            ]
        };
        let (m0, m1, m2) = (mid(0), mid(1), mid(2));
        let e1 = sub(&m1, &m0);
        let nv = unit(cross(&e1, &sub(&m2, &m0)));
        let sv = unit(e1);
        let tv = cross(&nv, &sv);
        let r = [nv, sv, tv];
        frames[i] = r;
        for k in 0..3 {
            let d = sub(&p[k + 3], &p[k]);
            deltas[3 * i + k] = [
                r[0][0] * d[0] + r[0][1] * d[1] + r[0][2] * d[2],
                r[1][0] * d[0] + r[1][1] * d[1] + r[1][2] * d[2],
                r[2][0] * d[0] + r[2][1] * d[1] + r[2][2] * d[2],
            ];
        }
    }
    law.update_batch(deltas, &mut st[..3 * n * ns], resp);
    let area = &m.cie_area[start..start + n];
    for i in 0..n {
        let w = area[i] / 3.0;
        let r = frames[i];
        let s = &mut sl[i];
        let f = &mut fo[i];
        if s.failed() {
            // Removed at D = 1 (all three points): no force, no further work.
            *f = [[0.0; 3]; 3];
            s.recoverable = [0.0; 3];
            continue;
        }
        for k in 0..3 {
            let p = &resp[3 * i + k];
            let d = deltas[3 * i + k];
            let t = p.traction;
            let dw = 0.5
                * ((t[0] + s.traction[k][0]) * (d[0] - s.delta[k][0])
                    + (t[1] + s.traction[k][1]) * (d[1] - s.delta[k][1])
                    + (t[2] + s.traction[k][2]) * (d[2] - s.delta[k][2]));
            s.work[k] += w * dw;
            s.traction[k] = t;
            s.delta[k] = d;
            s.damage[k] = p.damage;
            s.recoverable[k] = w * p.recoverable;
            s.chi[k] = p.mode_mix;
            // Global force on the b node (pulls it back to a); a gets the opposite.
            f[k] = [
                -w * (t[0] * r[0][0] + t[1] * r[1][0] + t[2] * r[2][0]),
                -w * (t[0] * r[0][1] + t[1] * r[1][1] + t[2] * r[2][1]),
                -w * (t[0] * r[0][2] + t[1] * r[1][2] + t[2] * r[2][2]),
            ];
        }
    }
}
