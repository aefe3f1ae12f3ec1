//! Bulk viscosity, as explicit codes offer it (off by default).
//!
//! Each tet gets a viscous pressure from its volumetric strain rate e_vol = tr(D),
//! D = sym(Fdot F^-1) with Fdot from the half-step velocities:
//!
//! ```text
//! s = b1 rho c_d L e_vol - rho (b2 L)^2 e_vol^2   (quadratic term only when e_vol < 0)
//! ```
//!
//! added to the Cauchy stress as s I (P += J s F^-T, objective), with c_d = sqrt(M / rho) the
//! dilatational wave speed and L the tet's smallest height. It damps the volumetric
//! ringing of the highest modes (b1 = 0.06 is about 6 % of critical damping there) and the
//! quadratic term smears shock fronts. The stable step shrinks to
//! dt_crit (sqrt(1 + b1^2) - b1).
//!
//! Energy: the viscous force of step n, computed from v_{n-1/2}, acts over the central
//! displacement dt (v_{n-1/2} + v_{n+1/2}) / 2, so its work is booked one step later, when
//! v_{n+1/2} is known: dE_V = J V s_n (e_vol(v_{n-1/2}) + e_vol(v_{n+1/2})) / 2 dt. This is the
//! same central-difference accounting as the reactions of prescribed nodes; booking
//! s e_vol dt at once instead errs by the sign flips of the highest modes.

use super::solid::{deformation_gradient, edge_matrix, lane_force_offset, GROUP};
use crate::model::Model;
use crate::scene::BulkViscosity;

/// Per-tet state of the viscous term: the last viscous stress \[Pa\], the volumetric strain
/// rate it came from [1/s], and the energy dissipated so far \[J\].
#[derive(Debug, Clone, Copy, Default, serde::Serialize, serde::Deserialize)]
pub struct ViscousSlot {
    /// Viscous stress s of the last evaluation \[Pa\].
    pub stress: f64,
    /// Volumetric strain rate of the last evaluation [1/s].
    pub rate: f64,
    /// Energy dissipated so far \[J\].
    pub dissipated: f64,
}

/// Add the bulk-viscous forces at velocities `v` to the forces of the tets
/// `start..start + slots.len()` (`out`: their stretch of the tet-force lanes, from
/// `start`, a batch start, see `super::solid::lane_force_offset`), booking the work of
/// the previous evaluation's forces over the step `dt`, on the calling thread (one element
/// block of the step, see `solver::blocks`).
#[allow(clippy::too_many_arguments)]
pub fn add_bulk_viscosity(
    bv: &BulkViscosity,
    rho: f64,
    wave_speed: f64,
    m: &Model,
    x: &[[f64; 3]],
    v: &[[f64; 3]],
    dt: f64,
    start: usize,
    out: &mut [f64],
    slots: &mut [ViscousSlot],
) {
    debug_assert_eq!(
        start % super::solid::GROUP,
        0,
        "the lanes of a block start at a group"
    );
    for (i, de) in slots.iter_mut().enumerate() {
        let e = start + i;
        let vs = edge_matrix(m, v, e);
        let f = deformation_gradient(m, x, e);
        let Some(finv) = f.try_inverse() else {
            continue;
        };
        let l = vs * m.tet_dm_inv[e] * finv;
        let e_vol = l.trace();
        let h = m.tet_height[e];
        let mut s = bv.linear * rho * wave_speed * h * e_vol;
        if e_vol < 0.0 {
            s -= rho * (bv.quadratic * h * e_vol).powi(2);
        }
        let vol = m.tet_volume[e];
        let j = f.determinant();
        de.dissipated += vol * j * de.stress * 0.5 * (de.rate + e_vol) * dt;
        de.stress = s;
        de.rate = e_vol;
        // Cauchy s I as first Piola-Kirchhoff P = J s F^-T (objective: no force under
        // rigid rotation); node forces -V0 P grad N_a = columns of -V0 P Dm^-T.
        let h = -(finv.transpose() * m.tet_dm_inv[e].transpose()) * (vol * j * s);
        let mut sum = [0.0; 3];
        for k in 0..3 {
            let o = lane_force_offset(i, k + 1);
            for jj in 0..3 {
                out[o + jj * GROUP] += h[(jj, k)];
                sum[jj] += h[(jj, k)];
            }
        }
        let o = lane_force_offset(i, 0);
        for jj in 0..3 {
            out[o + jj * GROUP] -= sum[jj];
        }
    }
}
