//! Per-fragment properties from the current state, in flat loops over the tets.
//!
//! Each tet carries its mass `m_t = rho V0_t` (reference volume; mass is conserved)
//! spread uniformly over its current volume, so for a tet with current vertices p_a:
//! * mass centre: `m_t (p_0 + p_1 + p_2 + p_3) / 4`;
//! * second moment about a point c, with `q_a = p_a - c` and `s = sum_a q_a`:
//!   `int rho q q^T dV = m_t / 20 (sum_a q_a q_a^T + s s^T)` (exact for a linear tet);
//! * inertia tensor `I = tr(S) 1 - S`, principal moments its eigenvalues.
//!
//! The same mass centre and momentum follow from the solver's lumped nodal masses (each
//! tet gives `m_t / 4` to each of its nodes), so the fragment velocity is the solver's
//! momentum of the fragment over its mass.

use super::FragmentTracker;
use crate::analysis::fractal::equivalent_diameter;
use crate::model::Model;
use crate::solver::tool_contact::ContactSlot;
use nalgebra::{Matrix3, SymmetricEigen};
use serde::Serialize;

/// One fragment's properties (SI units).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FragmentProps {
    /// Fragment id (its smallest tet id).
    pub id: u32,
    /// Number of tets.
    pub tets: usize,
    /// Reference (undeformed) volume [m^3].
    pub volume_ref: f64,
    /// Current volume [m^3].
    pub volume: f64,
    /// Mass \[kg\].
    pub mass: f64,
    /// Mass centre at the current positions \[m\].
    pub centre: [f64; 3],
    /// Velocity of the mass centre [m/s] (from the solver's velocities, which are those
    /// of the last half step).
    pub velocity: [f64; 3],
    /// Principal moments of inertia about the mass centre, ascending [kg m^2].
    pub principal_inertia: [f64; 3],
    /// Equivalent-volume diameter `(6 V0 / pi)^(1/3)` of the reference volume \[m\].
    pub diameter: f64,
    /// Indices (into `Model::tools`) of the tools it touches: a fragment touches a tool
    /// when one of its outer-surface nodes is in contact with it.
    pub tools: Vec<usize>,
}

/// Tet volume (signed, positive for positively oriented tets) [m^3].
#[inline]
fn tet_volume(p: &[[f64; 3]; 4]) -> f64 {
    let e = [0, 1, 2].map(|k| {
        [
            p[k + 1][0] - p[0][0],
            p[k + 1][1] - p[0][1],
            p[k + 1][2] - p[0][2],
        ]
    });
    (e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1])
        - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0])
        + e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]))
        / 6.0
}

/// The properties of every fragment of `tracker`, ascending by id, at the current
/// positions `model.x` and velocities `model.v`; `density` [kg/m^3] is the material's.
/// `contact` holds the tool-contact slots (surface node major, one per tool, as
/// [`crate::solver::Workspace::contact_slots`]); pass an empty slice for no tools.
pub fn properties(
    tracker: &FragmentTracker,
    model: &Model,
    density: f64,
    contact: &[ContactSlot],
) -> Vec<FragmentProps> {
    let labels = tracker.labels();
    let nt = model.tets.len();
    // Fragment id -> dense index, flat over tet ids (an id is a tet id).
    let mut index = vec![u32::MAX; nt];
    let mut out: Vec<FragmentProps> = Vec::new();
    for (t, &l) in labels.iter().enumerate() {
        if l as usize == t {
            index[t] = out.len() as u32;
            out.push(FragmentProps {
                id: l,
                tets: 0,
                volume_ref: 0.0,
                volume: 0.0,
                mass: 0.0,
                centre: [0.0; 3],
                velocity: [0.0; 3],
                principal_inertia: [0.0; 3],
                diameter: 0.0,
                tools: Vec::new(),
            });
        }
    }
    let n = out.len();
    // Pass 1: volumes, mass, first moments, momentum.
    let mut first = vec![[0.0f64; 3]; n];
    let mut momentum = vec![[0.0f64; 3]; n];
    for t in 0..nt {
        let f = index[labels[t] as usize] as usize;
        let tet = model.tets[t];
        let p = tet.map(|v| model.x[v as usize]);
        let v = tet.map(|v| model.v[v as usize]);
        let m = density * model.tet_volume[t];
        let o = &mut out[f];
        o.tets += 1;
        o.volume_ref += model.tet_volume[t];
        o.volume += tet_volume(&p);
        o.mass += m;
        for k in 0..3 {
            first[f][k] += 0.25 * m * (p[0][k] + p[1][k] + p[2][k] + p[3][k]);
            momentum[f][k] += 0.25 * m * (v[0][k] + v[1][k] + v[2][k] + v[3][k]);
        }
    }
    for (f, o) in out.iter_mut().enumerate() {
        o.centre = first[f].map(|s| s / o.mass);
        o.velocity = momentum[f].map(|s| s / o.mass);
        o.diameter = equivalent_diameter(o.volume_ref);
    }
    // Pass 2: second moments about each fragment's mass centre.
    let mut second = vec![[0.0f64; 6]; n];
    for t in 0..nt {
        let f = index[labels[t] as usize] as usize;
        let c = out[f].centre;
        let q = model.tets[t].map(|v| {
            let x = model.x[v as usize];
            [x[0] - c[0], x[1] - c[1], x[2] - c[2]]
        });
        let s = [0, 1, 2].map(|k| q[0][k] + q[1][k] + q[2][k] + q[3][k]);
        let w = density * model.tet_volume[t] / 20.0;
        const IJ: [(usize, usize); 6] = [(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)];
        for (slot, &(i, j)) in IJ.iter().enumerate() {
            let mut a = s[i] * s[j];
            for qa in &q {
                a += qa[i] * qa[j];
            }
            second[f][slot] += w * a;
        }
    }
    for (f, o) in out.iter_mut().enumerate() {
        let [sxx, syy, szz, sxy, sxz, syz] = second[f];
        let tr = sxx + syy + szz;
        let inertia = Matrix3::new(
            tr - sxx,
            -sxy,
            -sxz,
            -sxy,
            tr - syy,
            -syz,
            -sxz,
            -syz,
            tr - szz,
        );
        let mut ev: Vec<f64> = SymmetricEigen::new(inertia)
            .eigenvalues
            .iter()
            .copied()
            .collect();
        ev.sort_by(|a, b| a.total_cmp(b));
        o.principal_inertia = [ev[0], ev[1], ev[2]];
    }
    // Tools touched.
    let ntools = model.tools.len();
    if ntools > 0 && contact.len() >= model.surface_nodes.len() * ntools {
        let mut touch = vec![false; n * ntools];
        for (i, &v) in model.surface_nodes.iter().enumerate() {
            let Some(&e) = model.node_tets.of(v as usize).first() else {
                continue;
            };
            let f = index[labels[(e / 4) as usize] as usize] as usize;
            for t in 0..ntools {
                if contact[i * ntools + t].active {
                    touch[f * ntools + t] = true;
                }
            }
        }
        for (f, o) in out.iter_mut().enumerate() {
            o.tools = (0..ntools).filter(|&t| touch[f * ntools + t]).collect();
        }
    }
    out
}
