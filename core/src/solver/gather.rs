//! The per-node gather plan of the force sum.
//!
//! In an FDEM body every node belongs to exactly one tet and to at most three CIEs (the
//! faces of its tet that meet at it). [`NodeGather`] stores those entries per node in a
//! fixed-size record, so the gather loop of [`super::Simulation`] reads one record instead
//! of walking two compressed lists; nodes with any other pattern (continuum bodies,
//! region-limited CIEs) keep the general lists. The entries are the same and in the same
//! order as in `Model::node_tets` and `Model::node_cies`, so the sums are bit for bit
//! those of the general path.
//!
//! [`NodeSum`] is the sum itself over a node range, with the accelerations and, when the
//! solver's loops chain steps, the next step's integration (`super::Next`).

use super::tool_contact::ContactSlot;
use super::{central_difference, A_SIDE};
use crate::model::{Csr, Model};

/// `n_cie` of a node that takes the general path.
pub const GENERAL: u32 = u32::MAX;

/// One node's force sources.
#[derive(Debug, Clone, Copy)]
pub struct FastNode {
    /// Flat tet-force entry (4 t + local node).
    pub tet: u32,
    /// Number of CIE entries used (0 to 3), or [`GENERAL`].
    pub n_cie: u32,
    /// CIE entries recoded as in `Workspace::cie_gather` (3 c + pair, with
    /// [`super::A_SIDE`] for a-side nodes).
    pub cie: [u32; 3],
}

/// Gather records of every node (static: built from the model, not checkpointed).
#[derive(Debug, Clone, Default)]
pub struct NodeGather {
    /// One record per node.
    pub nodes: Vec<FastNode>,
}

impl NodeGather {
    /// Records from the model's lists and the recoded CIE entries `cie_gather` (in
    /// `m.node_cies` order).
    pub fn new(m: &Model, cie_gather: &[u32]) -> NodeGather {
        let nodes = (0..m.n_nodes())
            .map(|v| {
                let tets = m.node_tets.of(v);
                let range = m.node_cies.ptr[v] as usize..m.node_cies.ptr[v + 1] as usize;
                let cies = &cie_gather[range];
                if tets.len() == 1 && cies.len() <= 3 {
                    let mut cie = [0; 3];
                    cie[..cies.len()].copy_from_slice(cies);
                    FastNode {
                        tet: tets[0],
                        n_cie: cies.len() as u32,
                        cie,
                    }
                } else {
                    FastNode {
                        tet: 0,
                        n_cie: GENERAL,
                        cie: [0; 3],
                    }
                }
            })
            .collect();
        NodeGather { nodes }
    }
}

/// The sources of the node force sum of one step, and the sum itself. A struct of
/// slices rather than a closure: its loops are compiled once, with every slice held in
/// registers across the nodes.
pub(crate) struct NodeSum<'a> {
    /// Gather records ([`NodeGather::nodes`]).
    pub plan: &'a [FastNode],
    /// Tet forces, flat (4 t + local node).
    pub tet: &'a [[f64; 3]],
    /// CIE forces on the b nodes, flat (3 c + pair).
    pub cie: &'a [[f64; 3]],
    /// General path: tet entries per node.
    pub node_tets: &'a Csr,
    /// General path: offsets of each node's entries in `cie_gather`.
    pub node_cies: &'a Csr,
    /// General path: recoded CIE entries (`Workspace::cie_gather`).
    pub cie_gather: &'a [u32],
    /// Node -> surface index, or `u32::MAX`.
    pub surface_index: &'a [u32],
    /// Tool contact slots per (surface node, tool).
    pub contact: &'a [ContactSlot],
    /// Number of tools.
    pub n_tools: usize,
    /// Fragment contact forces per node, unless all zero.
    pub fragment: Option<&'a [[f64; 3]]>,
    /// Node masses and gravity, when gravity is not zero.
    pub gravity: Option<(&'a [f64], [f64; 3])>,
    /// Inverse lumped masses.
    pub inv_mass: &'a [f64],
}

/// Positions and velocities of a node range, and where the next step's go.
pub(crate) type Predict<'a> = (
    (&'a [[f64; 3]], &'a [[f64; 3]]),
    (&'a mut [[f64; 3]], &'a mut [[f64; 3]]),
);

#[inline(always)]
fn add(s: &mut [f64; 3], f: &[f64; 3]) {
    s[0] += f[0];
    s[1] += f[1];
    s[2] += f[2];
}

/// Add the CIE entry `e` of the flat `cf` (3 c + pair, [`A_SIDE`] for an a-side node,
/// which takes the opposite of the stored b force) to `s`. The sign is a multiplication
/// by -1 or 1, both exact.
#[inline(always)]
fn add_cie(s: &mut [f64; 3], cf: &[[f64; 3]], e: u32) {
    let fe = &cf[(e & !A_SIDE) as usize];
    let sign = if e & A_SIDE != 0 { -1.0 } else { 1.0 };
    s[0] += sign * fe[0];
    s[1] += sign * fe[1];
    s[2] += sign * fe[2];
}

impl NodeSum<'_> {
    /// The force on node `v` with record `p` and surface index `si`: gravity, its
    /// tet(s), its CIEs, tool contacts, fragment contact, summed in that fixed order.
    /// Compiled for each combination of gravity `G` (masses `mass`, acceleration `g`)
    /// and fragment contact `FRAG` (forces `frag`), so the loop tests neither per node.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn force_with<const G: bool, const FRAG: bool>(
        &self,
        v: usize,
        p: &FastNode,
        si: u32,
        mass: &[f64],
        g: [f64; 3],
        frag: &[[f64; 3]],
    ) -> [f64; 3] {
        // Without gravity start from zero (the same bits: m 0 + f = f).
        let mut s = if G {
            [mass[v] * g[0], mass[v] * g[1], mass[v] * g[2]]
        } else {
            [0.0; 3]
        };
        let cf = self.cie;
        if p.n_cie != GENERAL {
            // One tet, at most three CIEs (the FDEM body): one fixed record. Most nodes
            // have three; the match unrolls each count.
            add(&mut s, &self.tet[p.tet as usize]);
            let c = &p.cie;
            match p.n_cie {
                3 => {
                    add_cie(&mut s, cf, c[0]);
                    add_cie(&mut s, cf, c[1]);
                    add_cie(&mut s, cf, c[2]);
                }
                2 => {
                    add_cie(&mut s, cf, c[0]);
                    add_cie(&mut s, cf, c[1]);
                }
                1 => add_cie(&mut s, cf, c[0]),
                0 => {}
                // `NodeGather::new` records at most three (more take the general path).
                n => unreachable!("a gather record with {n} CIE entries"),
            }
        } else {
            for &e in self.node_tets.of(v) {
                add(&mut s, &self.tet[e as usize]);
            }
            let ptr = &self.node_cies.ptr;
            for &e in &self.cie_gather[ptr[v] as usize..ptr[v + 1] as usize] {
                add_cie(&mut s, cf, e);
            }
        }
        if si != u32::MAX {
            let nt = self.n_tools;
            for slot in &self.contact[si as usize * nt..(si as usize + 1) * nt] {
                add(&mut s, &slot.force);
            }
        }
        if FRAG {
            // fcontact: fragment contact (own contact and face reactions)
            add(&mut s, &frag[v]);
        }
        s
    }

    /// Forces `f` and accelerations `a` of the nodes `v0..v0 + f.len()`; with `next`,
    /// also the next step's positions and velocities ([`central_difference`], as the
    /// integration pass).
    pub fn range(
        &self,
        v0: usize,
        f: &mut [[f64; 3]],
        a: &mut [[f64; 3]],
        next: Option<Predict<'_>>,
        dt: f64,
    ) {
        match (self.gravity.is_some(), self.fragment.is_some()) {
            (false, false) => self.range_with::<false, false>(v0, f, a, next, dt),
            (false, true) => self.range_with::<false, true>(v0, f, a, next, dt),
            (true, false) => self.range_with::<true, false>(v0, f, a, next, dt),
            (true, true) => self.range_with::<true, true>(v0, f, a, next, dt),
        }
    }

    /// [`NodeSum::range`] compiled for gravity `G` and fragment contact `FRAG`.
    fn range_with<const G: bool, const FRAG: bool>(
        &self,
        v0: usize,
        f: &mut [[f64; 3]],
        a: &mut [[f64; 3]],
        next: Option<Predict<'_>>,
        dt: f64,
    ) {
        let (mass, g) = self.gravity.unwrap_or((&[], [0.0; 3]));
        let frag = self.fragment.unwrap_or(&[]);
        let n = f.len();
        let (plan, si) = (&self.plan[v0..v0 + n], &self.surface_index[v0..v0 + n]);
        let nodes = f
            .iter_mut()
            .zip(a.iter_mut())
            .zip(self.inv_mass[v0..v0 + n].iter().zip(plan.iter().zip(si)))
            .enumerate();
        match next {
            None => {
                for (j, ((f, a), (&im, (p, &si)))) in nodes {
                    let s = self.force_with::<G, FRAG>(v0 + j, p, si, mass, g, frag);
                    *f = s;
                    *a = [s[0] * im, s[1] * im, s[2] * im];
                }
            }
            Some(((x, v), (xn, vn))) => {
                let next = x.iter().zip(v).zip(xn.iter_mut().zip(vn.iter_mut()));
                for ((j, ((f, a), (&im, (p, &si)))), ((x, v), (xn, vn))) in nodes.zip(next) {
                    let s = self.force_with::<G, FRAG>(v0 + j, p, si, mass, g, frag);
                    *f = s;
                    let acc = [s[0] * im, s[1] * im, s[2] * im];
                    *a = acc;
                    (*xn, *vn) = central_difference(x, v, &acc, dt);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The records hold exactly the entries of the general lists, in their order, for
    /// every node that fits (one tet, at most three CIEs), and send the others to the
    /// general path.
    #[test]
    fn records_match_the_lists() {
        let mut m = Model {
            x: vec![[0.0; 3]; 4],
            ..Default::default()
        };
        // Node 0: one tet, two CIEs; node 1: two tets; node 2: one tet, four CIEs;
        // node 3: one tet, no CIE.
        m.node_tets = Csr::from_pairs(4, &[(0, 5), (1, 2), (1, 7), (2, 9), (3, 11)]);
        let cie_pairs: Vec<(u32, u32)> = [(0, 0), (0, 1), (1, 2), (2, 3), (2, 4), (2, 5)]
            .into_iter()
            .chain([(2, 6)])
            .collect();
        m.node_cies = Csr::from_pairs(4, &cie_pairs);
        let gather: Vec<u32> = vec![4 | super::super::A_SIDE, 7, 9, 10, 11, 12, 13];
        let g = NodeGather::new(&m, &gather);
        assert_eq!(g.nodes.len(), 4);
        let n0 = g.nodes[0];
        assert_eq!((n0.tet, n0.n_cie), (5, 2));
        assert_eq!(n0.cie[..2], [4 | super::super::A_SIDE, 7]);
        assert_eq!(g.nodes[1].n_cie, GENERAL);
        assert_eq!(g.nodes[2].n_cie, GENERAL);
        assert_eq!((g.nodes[3].tet, g.nodes[3].n_cie), (11, 0));
    }
}
