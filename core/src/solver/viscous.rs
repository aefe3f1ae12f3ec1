//! Bulk viscosity, as explicit codes offer it (off by default).
//!
//! Each tet gets a viscous pressure from its volumetric strain rate e_vol = tr(D),
//! D = sym(Fdot F^-1) with Fdot from the half-step velocities:
//!
//!     s = b1 rho c_d L e_vol - rho (b2 L)^2 e_vol^2   (quadratic term only when e_vol < 0)
//!
//! added to the stress as s I (small-strain: P += s I), with c_d = sqrt(M / rho) the
//! dilatational wave speed and L the tet's smallest height. It damps the volumetric
//! ringing of the highest modes (b1 = 0.06 is about 6 % of critical damping there) and the
//! quadratic term smears shock fronts. The dissipated energy s e_vol V dt >= 0 enters the
//! ledger as E_V; the stable step shrinks to dt_crit (sqrt(1 + b1^2) - b1).

use super::solid::deformation_gradient;
use crate::model::Model;
use crate::scene::BulkViscosity;
use nalgebra::Matrix3;
use rayon::prelude::*;

/// Add the bulk-viscous forces at velocities `v` to the tet forces and the energy
/// dissipated over a step `dt` to `dissipated` (per tet, J).
#[allow(clippy::too_many_arguments)]
pub fn add_bulk_viscosity(
    bv: &BulkViscosity,
    rho: f64,
    wave_speed: f64,
    m: &Model,
    x: &[[f64; 3]],
    v: &[[f64; 3]],
    dt: f64,
    out: &mut [[[f64; 3]; 4]],
    dissipated: &mut [f64],
) {
    out.par_iter_mut()
        .zip(dissipated.par_iter_mut())
        .enumerate()
        .for_each(|(e, (fe, de))| {
            let [a, b, c, d] = m.tets[e].map(|i| i as usize);
            let (v0, v1, v2, v3) = (v[a], v[b], v[c], v[d]);
            let vs = Matrix3::new(
                v1[0] - v0[0],
                v2[0] - v0[0],
                v3[0] - v0[0],
                v1[1] - v0[1],
                v2[1] - v0[1],
                v3[1] - v0[1],
                v1[2] - v0[2],
                v2[2] - v0[2],
                v3[2] - v0[2],
            );
            let f = deformation_gradient(m, x, e);
            let Some(finv) = f.try_inverse() else {
                return;
            };
            let l = vs * m.tet_dm_inv[e] * finv;
            let e_vol = l.trace();
            let h = m.tet_height[e];
            let mut s = bv.linear * rho * wave_speed * h * e_vol;
            if e_vol < 0.0 {
                s -= rho * (bv.quadratic * h * e_vol).powi(2);
            }
            let vol = m.tet_volume[e];
            // P_v = s I: node forces -V0 s grad N_a, grad N_a the rows of Dm^-1.
            let g = m.tet_dm_inv[e];
            let mut sum = [0.0; 3];
            for k in 0..3 {
                let fk = [
                    -vol * s * g[(k, 0)],
                    -vol * s * g[(k, 1)],
                    -vol * s * g[(k, 2)],
                ];
                for j in 0..3 {
                    fe[k + 1][j] += fk[j];
                    sum[j] += fk[j];
                }
            }
            for j in 0..3 {
                fe[0][j] -= sum[j];
            }
            *de += s * e_vol * vol * dt;
        });
}
