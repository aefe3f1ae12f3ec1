//! Internal forces of the tets: F = Ds Dm^-1, the solid law gives P, and node a of a tet
//! receives f_a = -V0 P grad N_a (the columns of -V0 P Dm^-T, node 0 the negative sum).
//! One constant-strain point per tet (exact for linear tets).

use crate::laws::SolidLaw;
use crate::model::Model;
use nalgebra::Matrix3;
use rayon::prelude::*;

/// Tets per law batch.
pub const CHUNK: usize = 128;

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

const ZERO: Matrix3<f64> = Matrix3::from_array_storage(nalgebra::ArrayStorage([[0.0; 3]; 3]));

/// Scratch of one law batch: the law sees only the first `n` entries, all written first.
struct Scratch {
    f: [Matrix3<f64>; CHUNK],
    p: [Matrix3<f64>; CHUNK],
}

impl Scratch {
    const ZERO: Scratch = Scratch {
        f: [ZERO; CHUNK],
        p: [ZERO; CHUNK],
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

/// One batch of tets `start..start + fch.len()`.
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
    let (fs, ps) = (&mut s.f[..n], &mut s.p[..n]);
    let tets = &m.tets[start..start + n];
    let dm = &m.tet_dm_inv[start..start + n];
    for ((f, t), d) in fs.iter_mut().zip(tets).zip(dm) {
        *f = tet_edge_matrix(t, x) * d;
    }
    law.stress_batch(fs, ps, wch);
    let vol = &m.tet_volume[start..start + n];
    for (((fe, w), (p, d)), &v0) in fch
        .iter_mut()
        .zip(wch.iter_mut())
        .zip(ps.iter().zip(dm))
        .zip(vol)
    {
        let h = -(p * d.transpose()) * v0;
        let c1 = [h[(0, 0)], h[(1, 0)], h[(2, 0)]];
        let c2 = [h[(0, 1)], h[(1, 1)], h[(2, 1)]];
        let c3 = [h[(0, 2)], h[(1, 2)], h[(2, 2)]];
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
        *w *= v0;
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
