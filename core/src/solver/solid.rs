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
    let [a, b, c, d] = m.tets[e].map(|v| v as usize);
    let (p0, p1, p2, p3) = (x[a], x[b], x[c], x[d]);
    let ds = Matrix3::new(
        p1[0] - p0[0],
        p2[0] - p0[0],
        p3[0] - p0[0],
        p1[1] - p0[1],
        p2[1] - p0[1],
        p3[1] - p0[1],
        p1[2] - p0[2],
        p2[2] - p0[2],
        p3[2] - p0[2],
    );
    ds * m.tet_dm_inv[e]
}

/// Element forces [N] into `out` (4 nodes per tet) and strain energies [J] into `energy`;
/// optionally the Cauchy-like stress P (for output) into `stress`.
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
        .for_each(|(ci, (fch, wch))| {
            let start = ci * CHUNK;
            let n = fch.len();
            let mut fs = [Matrix3::<f64>::zeros(); CHUNK];
            let mut ps = [Matrix3::<f64>::zeros(); CHUNK];
            for i in 0..n {
                fs[i] = deformation_gradient(m, x, start + i);
            }
            law.stress_batch(&fs[..n], &mut ps[..n], wch);
            for i in 0..n {
                let e = start + i;
                let v0 = m.tet_volume[e];
                let h = -(ps[i] * m.tet_dm_inv[e].transpose()) * v0;
                let c1 = [h[(0, 0)], h[(1, 0)], h[(2, 0)]];
                let c2 = [h[(0, 1)], h[(1, 1)], h[(2, 1)]];
                let c3 = [h[(0, 2)], h[(1, 2)], h[(2, 2)]];
                fch[i] = [
                    [
                        -(c1[0] + c2[0] + c3[0]),
                        -(c1[1] + c2[1] + c3[1]),
                        -(c1[2] + c2[2] + c3[2]),
                    ],
                    c1,
                    c2,
                    c3,
                ];
                wch[i] *= v0;
            }
        });
}

/// Von Mises equivalent of the Cauchy stress of tet `e` [Pa] (for output).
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
