//! Extrinsic insertion of cohesive elements (issue 8 item 2; docs/physics.md
//! "Extrinsic insertion").
//!
//! The model is built as the FDEM body of the region (a CIE on every facet), but every
//! CIE starts *inactive*: its node copies are tied ([`super::tied`]), so the body starts
//! as the continuum one, with none of the artificial compliance of intrinsic CIEs.
//!
//! Every `check_every` steps, before the forces, the facet traction of each inactive CIE
//! is computed from the Cauchy stresses of its two tets, t = (sigma_a + sigma_b)/2 n,
//! and expressed in the CIE's frame (n, s, t) of [`super::cohesive::frame`]; where the
//! law's criterion reaches 1 the CIE is *inserted*: its points start from the law's
//! insertion traction t0 at zero separation and its node groups are split. Inserted CIEs
//! then act through [`CieSlot`]s and `Workspace::cie_force` like intrinsic ones (damage,
//! chi, work, recoverable energy, removal at D = 1), so fragments, fragment contact, the
//! ledger and the outputs see them unchanged.
//!
//! Cost: the stresses are computed only for tets next to an inactive CIE, in batches
//! through [`SolidLaw::stress_batch`]; a facet whose two tets' stresses are below the
//! law's [`ExtrinsicLaw::strength_floor`] (|t| <= (|sigma_a|_F + |sigma_b|_F) / 2) is
//! skipped without forming its traction; the rest go through the criterion. Both passes
//! are parallel over flat arrays and their results do not depend on the thread count.
//! Insertions are applied in CIE order.

use super::cohesive::{frame, record_point, set_pair, CieSlot};
use super::solid::tet_edge_matrix;
use super::tied::TiedGroups;
use crate::laws::{ExtrinsicLaw, SolidLaw};
use crate::model::Model;
use nalgebra::Matrix3;
use rayon::prelude::*;

/// Tets per stress batch.
const TET_CHUNK: usize = 64;
/// CIEs per criterion or force batch.
const CIE_CHUNK: usize = 64;

/// Dynamic state of extrinsic insertion (stored in checkpoints with the workspace).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Extrinsic {
    /// Per CIE: not inserted yet.
    pub inactive: Vec<bool>,
    /// Inserted CIEs, in insertion order.
    pub active: Vec<u32>,
    /// Per CIE: the step count at which it was inserted (`u64::MAX`: not inserted).
    pub inserted_at: Vec<u64>,
    /// Law history, `n_state` values per point, 3 points per CIE (every CIE).
    pub state: Vec<f64>,
    /// The tied node groups.
    pub groups: TiedGroups,
    /// Per tet: number of inactive CIEs on its facets.
    inactive_around: Vec<u8>,
    /// Scratch: symmetric Cauchy stress per tet (xx yy zz yz xz xy) \[Pa\].
    #[serde(skip)]
    sigma: Vec<[f64; 6]>,
    /// Scratch: Frobenius norm of each tet's Cauchy stress \[Pa\] (for the screening).
    #[serde(skip)]
    sigma_norm: Vec<f64>,
    /// Scratch: failure index per CIE.
    #[serde(skip)]
    index: Vec<f64>,
}

impl Extrinsic {
    /// Every CIE of `m` inactive, the law's history initialised, the groups built.
    pub fn new(m: &Model, law: &dyn ExtrinsicLaw) -> Extrinsic {
        let nc = m.cie_nodes.len();
        let ns = law.n_state().max(1);
        let mut state = vec![0.0; nc * 3 * ns];
        let n = law.n_state();
        for p in 0..nc * 3 {
            law.init_state(p, &mut state[p * ns..p * ns + n]);
        }
        let inactive = vec![true; nc];
        let mut inactive_around = vec![0u8; m.tets.len()];
        for t in &m.cie_tets {
            inactive_around[t[0] as usize] += 1;
            inactive_around[t[1] as usize] += 1;
        }
        Extrinsic {
            groups: TiedGroups::build(m, &inactive),
            inactive,
            active: Vec::new(),
            inserted_at: vec![u64::MAX; nc],
            state,
            inactive_around,
            sigma: vec![[0.0; 6]; m.tets.len()],
            sigma_norm: vec![0.0; m.tets.len()],
            index: vec![0.0; nc],
        }
    }

    /// Inserted CIEs so far.
    pub fn inserted(&self) -> usize {
        self.active.len()
    }

    /// Give every surface copy of a tied group the largest default contact penalty of
    /// the group's copies [Pa/m], so that tool contact on a group is the continuum
    /// node's (the continuum takes the largest E / h of the node's boundary tets).
    pub fn tie_surface_penalties(&self, m: &mut Model) {
        let mut sidx = vec![u32::MAX; m.n_nodes()];
        for (i, &v) in m.surface_nodes.iter().enumerate() {
            sidx[v as usize] = i as u32;
        }
        for g in 0..self.groups.span.len() {
            let members = self.groups.of(g);
            let p = members
                .iter()
                .filter(|&&v| sidx[v as usize] != u32::MAX)
                .map(|&v| m.surface_penalty[sidx[v as usize] as usize])
                .fold(0.0, f64::max);
            for &v in members {
                if sidx[v as usize] != u32::MAX {
                    m.surface_penalty[sidx[v as usize] as usize] = p;
                }
            }
        }
    }

    /// Facet traction (n, s, t) \[Pa\] of CIE `c` from the stresses in `sigma`, and its frame.
    #[inline]
    fn facet_traction(
        m: &Model,
        x: &[[f64; 3]],
        sigma: &[[f64; 6]],
        c: usize,
    ) -> ([f64; 3], [[f64; 3]; 3]) {
        let r = frame(m, x, c);
        let [ta, tb] = m.cie_tets[c];
        let (sa, sb) = (sigma[ta as usize], sigma[tb as usize]);
        let s: [f64; 6] = std::array::from_fn(|i| 0.5 * (sa[i] + sb[i]));
        let n = r[0];
        // sigma n with the symmetric storage xx yy zz yz xz xy.
        let tv = [
            s[0] * n[0] + s[5] * n[1] + s[4] * n[2],
            s[5] * n[0] + s[1] * n[1] + s[3] * n[2],
            s[4] * n[0] + s[3] * n[1] + s[2] * n[2],
        ];
        let dot = |a: &[f64; 3]| a[0] * tv[0] + a[1] * tv[1] + a[2] * tv[2];
        ([dot(&r[0]), dot(&r[1]), dot(&r[2])], r)
    }

    /// Cauchy stresses sigma = P F^T / J of the tets next to an inactive CIE.
    fn stresses(&mut self, solid: &dyn SolidLaw, m: &Model, x: &[[f64; 3]]) {
        let around = &self.inactive_around;
        self.sigma
            .par_chunks_mut(TET_CHUNK)
            .zip(self.sigma_norm.par_chunks_mut(TET_CHUNK))
            .enumerate()
            .for_each(|(ci, (out, norm))| {
                let start = ci * TET_CHUNK;
                let mut f = [Matrix3::<f64>::zeros(); TET_CHUNK];
                let mut p = [Matrix3::<f64>::zeros(); TET_CHUNK];
                let mut w = [0.0; TET_CHUNK];
                let mut ids = [0usize; TET_CHUNK];
                let mut n = 0;
                let range = start..start + out.len();
                for (i, (&a, (tet, dm))) in around[range.clone()]
                    .iter()
                    .zip(m.tets[range.clone()].iter().zip(&m.tet_dm_inv[range]))
                    .enumerate()
                {
                    if a > 0 {
                        f[n] = tet_edge_matrix(tet, x) * dm;
                        ids[n] = i;
                        n += 1;
                    }
                }
                if n == 0 {
                    return;
                }
                solid.stress_batch(&f[..n], &mut p[..n], &mut w[..n]);
                for i in 0..n {
                    let v = cauchy(&p[i], &f[i]);
                    norm[ids[i]] = (v[0] * v[0]
                        + v[1] * v[1]
                        + v[2] * v[2]
                        + 2.0 * (v[3] * v[3] + v[4] * v[4] + v[5] * v[5]))
                        .sqrt();
                    out[ids[i]] = v;
                }
            });
    }

    /// The insertion check at positions `x` (step count `step`): insert every inactive
    /// CIE whose facet traction meets the law's criterion; returns how many were inserted.
    pub fn check(
        &mut self,
        law: &dyn ExtrinsicLaw,
        solid: &dyn SolidLaw,
        m: &Model,
        x: &[[f64; 3]],
        slots: &mut [CieSlot],
        step: u64,
    ) -> usize {
        if self.active.len() == self.inactive.len() {
            return 0;
        }
        // Scratch is not stored in checkpoints: size it after a restart.
        if self.sigma.len() != m.tets.len() {
            self.sigma = vec![[0.0; 6]; m.tets.len()];
            self.sigma_norm = vec![0.0; m.tets.len()];
        }
        if self.index.len() != self.inactive.len() {
            self.index = vec![0.0; self.inactive.len()];
        }
        self.stresses(solid, m, x);
        let ns = law.n_state().max(1);
        let nl = law.n_state();
        // Screening: |t| <= |sigma_avg|_F <= (|sigma_a|_F + |sigma_b|_F) / 2, so a facet
        // below the law's strength floor cannot insert and its traction is not formed.
        let floor = law.strength_floor();
        let (sigma, norm, inactive) = (&self.sigma, &self.sigma_norm, &self.inactive);
        self.index
            .par_chunks_mut(CIE_CHUNK)
            .zip(self.state.par_chunks(CIE_CHUNK * 3 * ns))
            .enumerate()
            .for_each(|(ci, (idx, st))| {
                let start = ci * CIE_CHUNK;
                for (i, out) in idx.iter_mut().enumerate() {
                    let c = start + i;
                    *out = 0.0;
                    if !inactive[c] {
                        continue;
                    }
                    let [ta, tb] = m.cie_tets[c];
                    if 0.5 * (norm[ta as usize] + norm[tb as usize]) < floor {
                        continue;
                    }
                    let t = Self::facet_traction(m, x, sigma, c).0;
                    for k in 0..3 {
                        let p = (3 * i + k) * ns;
                        *out = out.max(law.index(&t, &st[p..p + nl]));
                    }
                }
            });
        let mut inserted = 0;
        for c in 0..self.inactive.len() {
            if self.index[c] >= 1.0 {
                self.insert(law, m, x, slots, c, step);
                inserted += 1;
            }
        }
        inserted
    }

    /// Insert CIE `c`: start its points at the law's insertion traction, split its groups.
    fn insert(
        &mut self,
        law: &dyn ExtrinsicLaw,
        m: &Model,
        x: &[[f64; 3]],
        slots: &mut [CieSlot],
        c: usize,
        step: u64,
    ) {
        let ns = law.n_state().max(1);
        let (t, _) = Self::facet_traction(m, x, &self.sigma, c);
        let s = &mut slots[c];
        for k in 0..3 {
            let p = (3 * c + k) * ns;
            let r = law.insert(&t, &mut self.state[p..p + law.n_state()]);
            s.traction[k] = r.traction;
            s.delta[k] = [0.0; 3];
            s.damage[k] = r.damage;
            s.chi[k] = r.mode_mix;
            s.recoverable[k] = 0.0;
        }
        self.inactive[c] = false;
        self.active.push(c as u32);
        self.inserted_at[c] = step;
        for &tet in &m.cie_tets[c] {
            self.inactive_around[tet as usize] -= 1;
        }
        self.groups.split(m, &self.inactive, c);
    }

    /// Forces of the inserted CIEs into `out` (on their six nodes, as
    /// [`super::cohesive::cie_forces`]); inactive CIEs are skipped (their slots stay
    /// zero). Work per point by the trapezoidal rule; a CIE whose three points reached
    /// D = 1 is removed (no force, no further work).
    pub fn forces(
        &mut self,
        law: &dyn ExtrinsicLaw,
        m: &Model,
        x: &[[f64; 3]],
        slots: &mut [CieSlot],
        out: &mut [super::cohesive::CieForce],
    ) {
        if self.active.is_empty() {
            return;
        }
        let ns = law.n_state().max(1);
        let nl = law.n_state();
        let inactive = &self.inactive;
        self.state
            .par_chunks_mut(CIE_CHUNK * 3 * ns)
            .zip(slots.par_chunks_mut(CIE_CHUNK))
            .zip(out.par_chunks_mut(CIE_CHUNK))
            .enumerate()
            .for_each(|(ci, ((st, sl), fo))| {
                let start = ci * CIE_CHUNK;
                for i in 0..sl.len() {
                    let c = start + i;
                    if inactive[c] {
                        continue;
                    }
                    let s = &mut sl[i];
                    let f = &mut fo[i];
                    if s.failed() {
                        *f = super::cohesive::REMOVED;
                        s.recoverable = [0.0; 3];
                        continue;
                    }
                    let r = frame(m, x, c);
                    let nd = m.cie_nodes[c];
                    let w = m.cie_area[c] / 3.0;
                    for k in 0..3 {
                        let (a, b) = (x[nd[k] as usize], x[nd[k + 3] as usize]);
                        let dg = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
                        let d = [
                            r[0][0] * dg[0] + r[0][1] * dg[1] + r[0][2] * dg[2],
                            r[1][0] * dg[0] + r[1][1] * dg[1] + r[1][2] * dg[2],
                            r[2][0] * dg[0] + r[2][1] * dg[1] + r[2][2] * dg[2],
                        ];
                        let p = (3 * i + k) * ns;
                        let resp = law.update(&d, &mut st[p..p + nl]);
                        set_pair(f, k, record_point(s, k, w, &r, &d, &resp));
                    }
                }
            });
    }
}

/// Symmetric part of the Cauchy stress sigma = P F^T / J \[Pa\] (xx yy zz yz xz xy) from
/// the first Piola-Kirchhoff stress `p` and the deformation gradient `f` (J = det F; P
/// itself where J = 0).
#[inline(always)]
fn cauchy(p: &Matrix3<f64>, f: &Matrix3<f64>) -> [f64; 6] {
    let j = f[(0, 0)] * (f[(1, 1)] * f[(2, 2)] - f[(1, 2)] * f[(2, 1)])
        - f[(0, 1)] * (f[(1, 0)] * f[(2, 2)] - f[(1, 2)] * f[(2, 0)])
        + f[(0, 2)] * (f[(1, 0)] * f[(2, 1)] - f[(1, 1)] * f[(2, 0)]);
    let inv = if j != 0.0 { 1.0 / j } else { 1.0 };
    let pf = |a: usize, b: usize| {
        (p[(a, 0)] * f[(b, 0)] + p[(a, 1)] * f[(b, 1)] + p[(a, 2)] * f[(b, 2)]) * inv
    };
    let sym = |a: usize, b: usize| 0.5 * (pf(a, b) + pf(b, a));
    [
        pf(0, 0),
        pf(1, 1),
        pf(2, 2),
        sym(1, 2),
        sym(0, 2),
        sym(0, 1),
    ]
}
