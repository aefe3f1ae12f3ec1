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
//! `NodeSum` is the sum itself over a node range, with the accelerations and, when the
//! solver's loops chain steps, the next step's integration (`super::Next`).

use super::blocks::NodeSplit;
use super::central_difference;
use super::solid::{lane_force_offset, GROUP};
use super::tool_contact::ContactSlot;
use crate::model::{Csr, Model};

/// `n_cie` of a node that takes the general path.
pub const GENERAL: u32 = u32::MAX;

/// One node's force sources.
#[derive(Debug, Clone, Copy)]
pub struct FastNode {
    /// Where the force of its tet on it starts in the tet-force lanes
    /// (`super::solid::lane_force_offset` of the entry 4 t + k of `Model::node_tets`).
    pub tet: u32,
    /// Number of CIE entries (0 to 3), or [`GENERAL`].
    pub n_cie: u32,
    /// CIE entries as in `Model::node_cies` (6 c + k, k the node's place in
    /// `Model::cie_nodes`), which index the flat CIE forces
    /// (`super::cohesive::CieForce`); after the node's `n_cie` entries, the padding
    /// entry 6 n_cies (`super::cohesive::PAD`, -0.0), so that the sum adds three
    /// entries without a branch and with the bits of the node's own entries alone.
    pub cie: [u32; 3],
}

/// Gather records of every node (static: built from the model, not checkpointed).
#[derive(Debug, Clone, Default)]
pub struct NodeGather {
    /// One record per node.
    pub nodes: Vec<FastNode>,
}

impl NodeGather {
    /// Records from the model's lists.
    pub fn new(m: &Model) -> NodeGather {
        let pad = 6 * m.cie_nodes.len() as u32;
        let nodes = (0..m.n_nodes())
            .map(|v| {
                let tets = m.node_tets.of(v);
                let cies = m.node_cies.of(v);
                if tets.len() == 1 && cies.len() <= 3 {
                    let mut cie = [pad; 3];
                    cie[..cies.len()].copy_from_slice(cies);
                    FastNode {
                        tet: u32::try_from(tet_offset(tets[0]))
                            .expect("a model of at most 358M tets (32-bit lane offsets)"),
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

/// The tet-force lane offset of a `Model::node_tets` entry 4 t + k.
#[inline(always)]
fn tet_offset(e: u32) -> usize {
    lane_force_offset(e as usize / 4, e as usize % 4)
}

/// Add the tet-force entry at lane offset `o` of `tf` (its components `GROUP` apart).
#[inline(always)]
fn add_tet(s: &mut [f64; 3], tf: &[f64], o: usize) {
    // One bounds check for the three loads.
    let t = &tf[o..o + 2 * GROUP + 1];
    s[0] += t[0];
    s[1] += t[GROUP];
    s[2] += t[2 * GROUP];
}

/// The sources of the node force sum of one step, and the sum itself. A struct of
/// slices rather than a closure: its loops are compiled once, with every slice held in
/// registers across the nodes.
pub(crate) struct NodeSum<'a> {
    /// Gather records ([`NodeGather::nodes`]).
    pub plan: &'a [FastNode],
    /// Tet forces in lanes (`Workspace::tet_force`).
    pub tet: &'a [f64],
    /// CIE forces on their nodes, flat (6 c + k).
    pub cie: &'a [[f64; 3]],
    /// General path: tet entries per node.
    pub node_tets: &'a Csr,
    /// General path: CIE entries per node.
    pub node_cies: &'a Csr,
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

/// What the force sum of a node range writes besides the forces.
pub(crate) enum Then<'a> {
    /// The accelerations f / m.
    Accelerations(&'a mut [[f64; 3]]),
    /// The next step's positions and velocities ([`super::Next`]) instead: a chained
    /// step needs no accelerations, and not writing them spares the sum a store of 24
    /// bytes per node (`Model::a` is filled in from the forces when it is read, see
    /// `Next::a_pending`).
    Predict(Predict<'a>),
}

impl NodeSplit for Then<'_> {
    fn cut(self, n: usize) -> (Self, Self) {
        match self {
            Then::Accelerations(a) => {
                let (a0, a1) = a.cut(n);
                (Then::Accelerations(a0), Then::Accelerations(a1))
            }
            Then::Predict(p) => {
                let (p0, p1) = p.cut(n);
                (Then::Predict(p0), Then::Predict(p1))
            }
        }
    }
}

#[inline(always)]
fn add(s: &mut [f64; 3], f: &[f64; 3]) {
    s[0] += f[0];
    s[1] += f[1];
    s[2] += f[2];
}

/// Add the CIE entry `e` of the flat `cf` (6 c + k) to `s`.
#[inline(always)]
fn add_cie(s: &mut [f64; 3], cf: &[[f64; 3]], e: u32) {
    add(s, &cf[e as usize]);
}

impl NodeSum<'_> {
    /// The force on node `v0 + j` with record `p` and surface index `si`: gravity, its
    /// tet(s), its CIEs, tool contacts, fragment contact, summed in that fixed order.
    /// Compiled for each combination of gravity `G` (masses `mass`, acceleration `g`)
    /// and fragment contact `FRAG` (forces `frag`), so the loop tests neither per node;
    /// `mass` and `frag` start at node `v0`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn force_with<const G: bool, const FRAG: bool>(
        &self,
        v0: usize,
        j: usize,
        p: &FastNode,
        si: u32,
        mass: &[f64],
        g: [f64; 3],
        frag: &[[f64; 3]],
    ) -> [f64; 3] {
        // Without gravity start from zero (the same bits: m 0 + f = f).
        let mut s = if G {
            [mass[j] * g[0], mass[j] * g[1], mass[j] * g[2]]
        } else {
            [0.0; 3]
        };
        let cf = self.cie;
        if p.n_cie != GENERAL {
            // One tet, at most three CIEs (the FDEM body): one fixed record, padded to
            // three CIE entries with -0.0.
            add_tet(&mut s, self.tet, p.tet as usize);
            add_cie(&mut s, cf, p.cie[0]);
            add_cie(&mut s, cf, p.cie[1]);
            add_cie(&mut s, cf, p.cie[2]);
        } else {
            let v = v0 + j;
            for &e in self.node_tets.of(v) {
                add_tet(&mut s, self.tet, tet_offset(e));
            }
            for &e in self.node_cies.of(v) {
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
            add(&mut s, &frag[j]);
        }
        s
    }

    /// Forces `f` of the nodes `v0..v0 + f.len()`, and `then` their accelerations or
    /// the next step's positions and velocities ([`central_difference`], as the
    /// integration pass); returns the largest squared next velocity (0 with the
    /// accelerations).
    pub fn range(&self, v0: usize, f: &mut [[f64; 3]], then: Then<'_>, dt: f64) -> f64 {
        match (self.gravity.is_some(), self.fragment.is_some()) {
            (false, false) => range_pick::<false, false>(self, v0, f, then, dt),
            (false, true) => range_pick::<false, true>(self, v0, f, then, dt),
            (true, false) => range_pick::<true, false>(self, v0, f, then, dt),
            (true, true) => range_pick::<true, true>(self, v0, f, then, dt),
        }
    }
}

/// [`range_with`] in the instruction set of [`crate::isa`].
#[inline(always)]
fn range_pick<const G: bool, const FRAG: bool>(
    sum: &NodeSum<'_>,
    v0: usize,
    f: &mut [[f64; 3]],
    then: Then<'_>,
    dt: f64,
) -> f64 {
    if crate::isa::baseline_only() {
        range_with::<G, FRAG>(sum, v0, f, then, dt)
    } else {
        range_simd::<G, FRAG>(sum, v0, f, then, dt)
    }
}

/// [`range_with`] compiled for the baseline instruction set, with AVX and with AVX-512,
/// picked at run time (`multiversion`, as the CIE batches in `cohesive`): AVX and AVX-512
/// encode the same IEEE operations (Rust contracts nothing to FMA), so all give the same
/// bits.
#[multiversion::multiversion(targets("x86_64+avx512f+avx512vl", "x86_64+avx"))]
fn range_simd<const G: bool, const FRAG: bool>(
    sum: &NodeSum<'_>,
    v0: usize,
    f: &mut [[f64; 3]],
    then: Then<'_>,
    dt: f64,
) -> f64 {
    range_with::<G, FRAG>(sum, v0, f, then, dt)
}

/// [`NodeSum::range`] compiled for gravity `G` and fragment contact `FRAG`.
#[inline(always)]
fn range_with<const G: bool, const FRAG: bool>(
    sum: &NodeSum<'_>,
    v0: usize,
    f: &mut [[f64; 3]],
    then: Then<'_>,
    dt: f64,
) -> f64 {
    let n = f.len();
    // Every per-node slice cut to the range up front, so one index walks them all
    // without bounds checks.
    let (mass, g) = match sum.gravity {
        Some((m, g)) => (&m[v0..v0 + n], g),
        None => (&[][..], [0.0; 3]),
    };
    let frag = sum.fragment.map_or(&[][..], |fr| &fr[v0..v0 + n]);
    let plan = &sum.plan[v0..v0 + n];
    let si = &sum.surface_index[v0..v0 + n];
    let im = &sum.inv_mass[v0..v0 + n];
    match then {
        Then::Accelerations(a) => {
            let a = &mut a[..n];
            for j in 0..n {
                let s = sum.force_with::<G, FRAG>(v0, j, &plan[j], si[j], mass, g, frag);
                f[j] = s;
                a[j] = [s[0] * im[j], s[1] * im[j], s[2] * im[j]];
            }
            0.0
        }
        Then::Predict(((x, v), (xn, vn))) => {
            let (x, v) = (&x[..n], &v[..n]);
            let (xn, vn) = (&mut xn[..n], &mut vn[..n]);
            let mut speed2: f64 = 0.0;
            for j in 0..n {
                let s = sum.force_with::<G, FRAG>(v0, j, &plan[j], si[j], mass, g, frag);
                f[j] = s;
                let acc = [s[0] * im[j], s[1] * im[j], s[2] * im[j]];
                let (xj, vj) = central_difference(&x[j], &v[j], &acc, dt);
                speed2 = super::max_or_nan(speed2, super::norm2(&vj));
                (xn[j], vn[j]) = (xj, vj);
            }
            speed2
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
        let cie_pairs: Vec<(u32, u32)> = [(0, 10), (0, 3), (1, 2), (2, 3), (2, 4), (2, 5)]
            .into_iter()
            .chain([(2, 6)])
            .collect();
        m.node_cies = Csr::from_pairs(4, &cie_pairs);
        m.cie_nodes = vec![[0; 6]; 2];
        let g = NodeGather::new(&m);
        assert_eq!(g.nodes.len(), 4);
        let n0 = g.nodes[0];
        // Entry 5 = tet 1, local node 1: group 0, row 3, lane 1.
        assert_eq!((n0.tet, n0.n_cie), (3 * GROUP as u32 + 1, 2));
        // Two entries, then the padding entry 6 n_cies.
        assert_eq!(n0.cie, [10, 3, 12]);
        assert_eq!(g.nodes[1].n_cie, GENERAL);
        assert_eq!(g.nodes[2].n_cie, GENERAL);
        // Entry 11 = tet 2, local node 3: row 9, lane 2.
        assert_eq!(
            (g.nodes[3].tet, g.nodes[3].n_cie),
            (9 * GROUP as u32 + 2, 0)
        );
        assert_eq!(g.nodes[3].cie, [12; 3]);
    }

    /// The padding is exact: adding -0.0 returns every value bit for bit, signed zeros,
    /// subnormals and infinities included (+0.0 would turn -0.0 into +0.0).
    #[test]
    fn negative_zero_pads_exactly() {
        let pad = super::super::cohesive::PAD[0][0];
        for x in [
            0.0,
            -0.0,
            1.5e-310,
            -2.0,
            f64::MAX,
            f64::INFINITY,
            -f64::INFINITY,
        ] {
            assert_eq!((x + pad).to_bits(), x.to_bits(), "{x:e}");
        }
        assert_ne!((-0.0f64 + 0.0).to_bits(), (-0.0f64).to_bits());
    }
}
