//! Internal forces of the tets: F = Ds Dm^-1, the solid law gives P, and node a of a tet
//! receives f_a = -V0 P grad N_a (the columns of -V0 P Dm^-T, node 0 the negative sum).
//! One constant-strain point per tet (exact for linear tets).

use crate::laws::{Lanes, SolidLaw, LANES};
use crate::model::Model;
use nalgebra::Matrix3;
use rayon::prelude::*;

/// Tets per law batch: one lane batch of the solid law ([`crate::laws::LANES`]).
pub const CHUNK: usize = LANES;

/// Rows of one group in the step's tet-force buffer: the force component c on local
/// node k of each tet of the group in row 3 k + c, one lane per tet.
pub const FORCE_ROWS: usize = 12;

/// Tets per group of the step's tet-force buffer: groups of [`FORCE_ROWS`] rows of
/// `GROUP` lanes (one cache line per row), so that the node sum, which reads the tets'
/// nodes in order, walks the buffer front to back (with rows of all [`LANES`] lanes its
/// three loads per node fell on three lines 512 bytes apart: 5 % slower).
pub const GROUP: usize = 8;

/// Values per batch of [`CHUNK`] tets in the step's tet-force buffer.
pub const BATCH_LEN: usize = FORCE_ROWS * CHUNK;

/// Length of the step's tet-force buffer of `nt` tets (whole batches: lanes past the
/// last tet are written but never read).
pub fn lane_force_len(nt: usize) -> usize {
    nt.div_ceil(CHUNK) * BATCH_LEN
}

/// Where component 0 of the force on local node `k` of tet `t` sits in the step's
/// tet-force buffer (groups of [`GROUP`] tets counted from tet 0, so a batch of
/// [`CHUNK`] is [`BATCH_LEN`] values); component c is `c * GROUP` further on.
#[inline(always)]
pub fn lane_force_offset(t: usize, k: usize) -> usize {
    (t / GROUP) * (FORCE_ROWS * GROUP) + 3 * k * GROUP + t % GROUP
}

/// The forces \[N\] on the four nodes of tet `t` from the step's tet-force buffer.
pub fn lane_force(buf: &[f64], t: usize) -> [[f64; 3]; 4] {
    std::array::from_fn(|k| {
        let o = lane_force_offset(t, k);
        [buf[o], buf[o + GROUP], buf[o + 2 * GROUP]]
    })
}

/// Dm^-1 and V0 of every tet in lanes, batch by batch from tet 0: what the step's batches
/// read in place of a copy per tet. A snapshot of the reference geometry taken when the
/// simulation is built (`Model::tet_dm_inv` and `Model::tet_volume` do not change after
/// that; the gather records rest on the same assumption).
#[derive(Debug, Clone, Default)]
pub struct TetLanes {
    /// Dm^-1 (column-major, entry (r, c) in row 3 c + r) per batch.
    dm: Vec<[Lanes; 9]>,
    /// V0 \[m^3\] per batch.
    vol: Vec<Lanes>,
}

impl TetLanes {
    /// The lanes of model `m` (lanes past the last tet hold zeros).
    pub fn new(m: &Model) -> TetLanes {
        let nt = m.tets.len();
        assert!(
            m.tet_dm_inv.len() == nt && m.tet_volume.len() == nt,
            "{nt} tets but {} Dm^-1 and {} volumes",
            m.tet_dm_inv.len(),
            m.tet_volume.len()
        );
        let nb = nt.div_ceil(CHUNK);
        let mut dm = vec![[[0.0; LANES]; 9]; nb];
        let mut vol = vec![[0.0; LANES]; nb];
        for (t, (d, &v)) in m.tet_dm_inv.iter().zip(&m.tet_volume).enumerate() {
            let (b, i) = (t / CHUNK, t % CHUNK);
            for (e, &x) in d.as_slice().iter().enumerate() {
                dm[b][e][i] = x;
            }
            vol[b][i] = v;
        }
        TetLanes { dm, vol }
    }
}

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
    /// F, then (after the law) the force matrix -V0 P Dm^-T \[N\].
    f: [Lanes; 9],
    /// P \[Pa\].
    p: [Lanes; 9],
    /// Strain energy density [J/m^3].
    w: Lanes,
}

impl Scratch {
    const ZERO: Scratch = Scratch {
        pos: [[[0.0; LANES]; 3]; 4],
        f: [[0.0; LANES]; 9],
        p: [[0.0; LANES]; 9],
        w: [0.0; LANES],
    };
}

thread_local! {
    /// One scratch per worker thread, in static thread-local storage: no allocation, no
    /// zeroing per batch, and it stays in the worker's cache.
    static SCRATCH: std::cell::RefCell<Scratch> = const { std::cell::RefCell::new(Scratch::ZERO) };
}

/// Element forces \[N\] into `out` (4 nodes per tet) and strain energies \[J\] into `energy`.
/// Tets go to the law in batches of [`CHUNK`]; the result does not depend on the number
/// of worker threads. Dm^-1 and V0 come from `lanes` ([`TetLanes`] of `m`). Each batch
/// goes through the step's own [`tet_forces_serial`] into lanes and is read back per
/// tet ([`lane_force`]), so both forms give the same bits.
pub fn tet_forces(
    law: &dyn SolidLaw,
    lanes: &TetLanes,
    m: &Model,
    x: &[[f64; 3]],
    out: &mut [[[f64; 3]; 4]],
    energy: &mut [f64],
) {
    out.par_chunks_mut(CHUNK)
        .zip(energy.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(ci, (fch, wch))| {
            // One batch in the step's lanes, read back tet by tet: the step's own
            // assembly of the nodes' forces, so the same bits.
            let mut buf = [0.0; BATCH_LEN];
            tet_forces_serial(law, lanes, m, x, ci * CHUNK, &mut buf, wch);
            for (i, fe) in fch.iter_mut().enumerate() {
                *fe = lane_force(&buf, i);
            }
        });
}

/// The step's tet forces of the tets `start..start + energy.len()` on the calling thread
/// (one element block of the step, see `solver::blocks`), in lanes: `out` is that
/// stretch of the step's tet-force buffer ([`lane_force_offset`], from tet `start`, a
/// multiple of [`CHUNK`]), `energy` the strain energies \[J\]. Dm^-1 and V0 come from
/// `lanes` ([`TetLanes`] of `m`). The same batches and bits as [`tet_forces`].
pub fn tet_forces_serial(
    law: &dyn SolidLaw,
    lanes: &TetLanes,
    m: &Model,
    x: &[[f64; 3]],
    start: usize,
    out: &mut [f64],
    energy: &mut [f64],
) {
    assert_eq!(start % CHUNK, 0, "tet blocks start at a batch");
    for (ci, (fch, wch)) in out
        .chunks_mut(BATCH_LEN)
        .zip(energy.chunks_mut(CHUNK))
        .enumerate()
    {
        let start = start + ci * CHUNK;
        let vol = &lanes.vol[start / CHUNK];
        with_scratch(|s| {
            let n = wch.len();
            if crate::isa::baseline_only() {
                batch(law, lanes, m, x, start, n, s);
                write_lanes(s, vol, fch, wch);
            } else {
                batch_simd(law, lanes, m, x, start, n, s);
                write_lanes_simd(s, vol, fch, wch);
            }
        });
    }
}

/// This thread's scratch (see [`super::with_scratch`]).
#[inline]
fn with_scratch<R>(f: impl FnOnce(&mut Scratch) -> R) -> R {
    super::with_scratch(&SCRATCH, || Scratch::ZERO, f)
}

/// [`batch`] compiled for the baseline instruction set, with AVX and with AVX-512, picked
/// at run time (`multiversion`): AVX and AVX-512 encode the same IEEE operations (Rust
/// contracts nothing to FMA), so all give the same bits (see [`crate::isa`]).
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn batch_simd(
    law: &dyn SolidLaw,
    lanes: &TetLanes,
    m: &Model,
    x: &[[f64; 3]],
    start: usize,
    n: usize,
    s: &mut Scratch,
) {
    batch(law, lanes, m, x, start, n, s)
}

/// One batch of tets `start..start + n` (`start` a multiple of [`CHUNK`]), in lanes, into
/// `s.f` (the force matrix) and `s.w` (energy densities): the arithmetic of
/// `edge_matrix * Dm^-1`, of the law and of `-(P Dm^-T) V0` as `nalgebra` evaluates it
/// (each matrix entry summed left to right over k, from the first product), so the bits
/// of the per-tet matrix form.
#[inline(always)]
fn batch(
    law: &dyn SolidLaw,
    lanes: &TetLanes,
    m: &Model,
    x: &[[f64; 3]],
    start: usize,
    n: usize,
    s: &mut Scratch,
) {
    let tets = &m.tets[start..start + n];
    for (i, t) in tets.iter().enumerate() {
        for (k, &v) in t.iter().enumerate() {
            for (lane, &c) in s.pos[k].iter_mut().zip(&x[v as usize]) {
                lane[i] = c;
            }
        }
    }
    let b = start / CHUNK;
    let (dm, vol) = (&lanes.dm[b], &lanes.vol[b]);
    let Scratch { pos, f, p, w } = s;
    deformation_lanes(pos, dm, f);
    law.stress_lanes(f, p, w, n);
    force_lanes(dm, p, vol, f);
}

/// [`write_lanes`] compiled as [`batch_simd`] is.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn write_lanes_simd(s: &Scratch, vol: &Lanes, out: &mut [f64], energy: &mut [f64]) {
    write_lanes(s, vol, out, energy)
}

/// The forces of a batch from its force matrix `s.f` into its rows of the step's
/// tet-force buffer (node 0 the negated column sum, nodes 1 to 3 the columns), and the
/// energies w V0 (`vol` the batch's V0).
#[inline(always)]
fn write_lanes(s: &Scratch, vol: &Lanes, out: &mut [f64], energy: &mut [f64]) {
    let h = &s.f;
    let groups = out[..BATCH_LEN].chunks_exact_mut(FORCE_ROWS * GROUP);
    for (g, group) in groups.enumerate() {
        let l0 = g * GROUP;
        let (node0, rest) = group.split_at_mut(3 * GROUP);
        for (r, row) in node0.chunks_exact_mut(GROUP).enumerate() {
            for (j, o) in row.iter_mut().enumerate() {
                let i = l0 + j;
                *o = -(h[r][i] + h[3 + r][i] + h[6 + r][i]);
            }
        }
        for (row, he) in rest.chunks_exact_mut(GROUP).zip(h) {
            row.copy_from_slice(&he[l0..l0 + GROUP]);
        }
    }
    // Lanes past the last tet (the model's last batch) computed what the scratch held:
    // zeros in their place, so the buffer (and a checkpoint of it) does not depend on
    // which thread ran the batch before.
    let n = energy.len();
    if n < CHUNK {
        for (g, group) in out[..BATCH_LEN]
            .chunks_exact_mut(FORCE_ROWS * GROUP)
            .enumerate()
            .skip(n / GROUP)
        {
            let first = n.saturating_sub(g * GROUP);
            for row in group.chunks_exact_mut(GROUP) {
                row[first..].fill(0.0);
            }
        }
    }
    for ((we, &wi), &v0) in energy.iter_mut().zip(&s.w).zip(vol) {
        *we = wi * v0;
    }
}

/// F = Ds Dm^-1 in every lane, Ds_rk = p_(k+1),r - p_0,r.
#[inline(always)]
fn deformation_lanes(pos: &[[Lanes; 3]; 4], dm: &[Lanes; 9], f: &mut [Lanes; 9]) {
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

/// The force matrix H = -(P Dm^-T) V0 in every lane, into `h` (F is not needed after
/// the law): H_rc = -(sum_k P_rk Dm_ck) V0, its columns the forces on nodes 1 to 3.
#[inline(always)]
fn force_lanes(dm: &[Lanes; 9], p: &[Lanes; 9], vol: &Lanes, h: &mut [Lanes; 9]) {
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
