//! Internal forces of the tets: F = Ds Dm^-1, the solid law gives P, and node a of a tet
//! receives f_a = -V0 P grad N_a (the columns of -V0 P Dm^-T, node 0 the negative sum).
//! One constant-strain point per tet (exact for linear tets).

use crate::laws::{Lanes, SolidLaw, LANES};
use crate::model::Model;
use nalgebra::Matrix3;
use rayon::prelude::*;

/// Tets per law batch: one lane batch of the solid law ([`crate::laws::LANES`]).
pub const CHUNK: usize = LANES;

/// Deformation gradient of tet `e` at positions `x`.
#[inline]
pub fn deformation_gradient(m: &Model, x: &[[f64; 3]], e: usize) -> Matrix3<f64> {
    edge_matrix(m, x, e) * m.tet_dm_inv[e]
}

/// Columns p_k - p_0 (k = 1, 2, 3) of a nodal field `p` (positions or velocities) over
/// tet `e`: Ds for positions, Ds-dot for velocities.
#[inline]
pub fn edge_matrix(m: &Model, p: &[[f64; 3]], e: usize) -> Matrix3<f64> {
    tet_edge_matrix(&m.tets[e], p)
}

/// The edge matrix of the tet with nodes `t`: columns p1 - p0, p2 - p0, p3 - p0 of the
/// points `p` (the hot loop of [`tet_forces`] calls it per tet of a batch).
#[inline]
pub fn tet_edge_matrix(t: &[u32; 4], p: &[[f64; 3]]) -> Matrix3<f64> {
    let (p0, p1, p2, p3) = (
        p[t[0] as usize],
        p[t[1] as usize],
        p[t[2] as usize],
        p[t[3] as usize],
    );
    Matrix3::new(
        p1[0] - p0[0],
        p2[0] - p0[0],
        p3[0] - p0[0],
        p1[1] - p0[1],
        p2[1] - p0[1],
        p3[1] - p0[1],
        p1[2] - p0[2],
        p2[2] - p0[2],
        p3[2] - p0[2],
    )
}

/// Scratch of one batch, a structure of arrays over its tets (the lane loops run over
/// every lane, which the compiler turns into packed SIMD; lanes past the batch's `n`
/// tets hold values of an earlier batch, or zeros, and are computed but never read).
/// Matrices are nine lanes in column-major order (entry (r, c) at 3 c + r).
struct Scratch {
    /// Node positions \[m\] by local node, component, lane.
    pos: [[Lanes; 3]; 4],
    /// Dm^-1 of each tet.
    dm: [Lanes; 9],
    /// F, then (after the law) the force matrix -V0 P Dm^-T \[N\].
    f: [Lanes; 9],
    /// P \[Pa\].
    p: [Lanes; 9],
    /// Strain energy density [J/m^3].
    w: Lanes,
    /// Reference volume [m^3] of each tet.
    vol: Lanes,
}

impl Scratch {
    const ZERO: Scratch = Scratch {
        pos: [[[0.0; LANES]; 3]; 4],
        dm: [[0.0; LANES]; 9],
        f: [[0.0; LANES]; 9],
        p: [[0.0; LANES]; 9],
        w: [0.0; LANES],
        vol: [0.0; LANES],
    };
}

thread_local! {
    /// One scratch per worker thread, in static thread-local storage: no allocation, no
    /// zeroing per batch, and it stays in the worker's cache.
    static SCRATCH: std::cell::RefCell<Scratch> = const { std::cell::RefCell::new(Scratch::ZERO) };
}

/// Element forces \[N\] into `out` (4 nodes per tet) and strain energies \[J\] into `energy`.
/// Tets go to the law in batches of [`CHUNK`]; the result does not depend on the number
/// of worker threads.
pub fn tet_forces(
    law: &dyn SolidLaw,
    m: &Model,
    x: &[[f64; 3]],
    out: &mut [[[f64; 3]; 4]],
    energy: &mut [f64],
) {
    out.par_chunks_mut(CHUNK)
        .zip(energy.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(ci, (fch, wch))| tet_forces_serial(law, m, x, ci * CHUNK, fch, wch));
}

/// [`tet_forces`] of the tets `start..start + out.len()` on the calling thread (one
/// element block of the step, see `solver::blocks`): the same batches of [`CHUNK`] tets
/// counted from `start`, so the same results.
pub fn tet_forces_serial(
    law: &dyn SolidLaw,
    m: &Model,
    x: &[[f64; 3]],
    start: usize,
    out: &mut [[[f64; 3]; 4]],
    energy: &mut [f64],
) {
    for (ci, (fch, wch)) in out
        .chunks_mut(CHUNK)
        .zip(energy.chunks_mut(CHUNK))
        .enumerate()
    {
        let start = start + ci * CHUNK;
        with_scratch(|s| {
            if crate::isa::baseline_only() {
                batch(law, m, x, start, fch, wch, s)
            } else {
                batch_simd(law, m, x, start, fch, wch, s)
            }
        });
    }
}

/// This thread's scratch (see [`super::with_scratch`]).
#[inline]
fn with_scratch<R>(f: impl FnOnce(&mut Scratch) -> R) -> R {
    super::with_scratch(&SCRATCH, || Scratch::ZERO, f)
}

/// [`batch`] compiled for the baseline instruction set and with AVX, picked at run time
/// (`multiversion`): AVX encodes the same IEEE operations (Rust contracts nothing to
/// FMA), so both give the same bits (see [`crate::isa`]).
#[multiversion::multiversion(targets("x86_64+avx"))]
fn batch_simd(
    law: &dyn SolidLaw,
    m: &Model,
    x: &[[f64; 3]],
    start: usize,
    fch: &mut [[[f64; 3]; 4]],
    wch: &mut [f64],
    s: &mut Scratch,
) {
    batch(law, m, x, start, fch, wch, s)
}

/// One batch of tets `start..start + fch.len()`, in lanes: the arithmetic of
/// `edge_matrix * Dm^-1`, of the law and of `-(P Dm^-T) V0` as `nalgebra` evaluates it
/// (each matrix entry summed left to right over k, from the first product), so the bits
/// of the per-tet matrix form.
#[inline(always)]
fn batch(
    law: &dyn SolidLaw,
    m: &Model,
    x: &[[f64; 3]],
    start: usize,
    fch: &mut [[[f64; 3]; 4]],
    wch: &mut [f64],
    s: &mut Scratch,
) {
    let n = fch.len();
    let tets = &m.tets[start..start + n];
    let dm = &m.tet_dm_inv[start..start + n];
    let vol = &m.tet_volume[start..start + n];
    for (i, ((t, d), &v0)) in tets.iter().zip(dm).zip(vol).enumerate() {
        for (k, &v) in t.iter().enumerate() {
            for (lane, &c) in s.pos[k].iter_mut().zip(&x[v as usize]) {
                lane[i] = c;
            }
        }
        for e in 0..9 {
            s.dm[e][i] = d[e];
        }
        s.vol[i] = v0;
    }
    deformation_lanes(s);
    law.stress_lanes(&s.f, &mut s.p, &mut s.w, n);
    force_lanes(s);
    let Scratch { f: h, w, .. } = &*s;
    for (i, ((fe, we), &v0)) in fch.iter_mut().zip(wch.iter_mut()).zip(vol).enumerate() {
        let col = |c: usize| [h[3 * c][i], h[3 * c + 1][i], h[3 * c + 2][i]];
        let (c1, c2, c3) = (col(0), col(1), col(2));
        *fe = [
            [
                -(c1[0] + c2[0] + c3[0]),
                -(c1[1] + c2[1] + c3[1]),
                -(c1[2] + c2[2] + c3[2]),
            ],
            c1,
            c2,
            c3,
        ];
        *we = w[i] * v0;
    }
}

/// F = Ds Dm^-1 in every lane, Ds_rk = p_(k+1),r - p_0,r.
#[inline(always)]
fn deformation_lanes(s: &mut Scratch) {
    let Scratch { pos, dm, f, .. } = s;
    for i in 0..LANES {
        let ds = |r: usize, k: usize| pos[k + 1][r][i] - pos[0][r][i];
        for r in 0..3 {
            let d = [ds(r, 0), ds(r, 1), ds(r, 2)];
            for c in 0..3 {
                f[3 * c + r][i] =
                    d[0] * dm[3 * c][i] + d[1] * dm[3 * c + 1][i] + d[2] * dm[3 * c + 2][i];
            }
        }
    }
}

/// The force matrix H = -(P Dm^-T) V0 in every lane, into `s.f` (F is not needed after
/// the law): H_rc = -(sum_k P_rk Dm_ck) V0, its columns the forces on nodes 1 to 3.
#[inline(always)]
fn force_lanes(s: &mut Scratch) {
    let Scratch {
        dm, f: h, p, vol, ..
    } = s;
    for i in 0..LANES {
        for r in 0..3 {
            let pr = [p[r][i], p[3 + r][i], p[6 + r][i]];
            for c in 0..3 {
                h[3 * c + r][i] =
                    -(pr[0] * dm[c][i] + pr[1] * dm[3 + c][i] + pr[2] * dm[6 + c][i]) * vol[i];
            }
        }
    }
}

/// Von Mises equivalent of the Cauchy stress of tet `e` \[Pa\] (for output).
pub fn von_mises(law: &dyn SolidLaw, m: &Model, x: &[[f64; 3]], e: usize) -> f64 {
    let f = deformation_gradient(m, x, e);
    let (p, _) = law.stress(&f);
    let j = f.determinant();
    let s = if j.abs() > 0.0 {
        p * f.transpose() / j
    } else {
        p
    };
    let s = (s + s.transpose()) * 0.5;
    let dev = s - Matrix3::identity() * (s.trace() / 3.0);
    (1.5 * dev.component_mul(&dev).sum()).sqrt()
}
