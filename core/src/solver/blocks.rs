//! Element blocks: the step's element loop (tets, intrinsic CIEs, tool contacts) as one
//! parallel pass over contiguous stretches of the model, each stretch evaluated by one
//! task on one thread.
//!
//! The model's nodes are numbered by first use along its tets (`mesh::topology`), which
//! are in Morton order (`mesh::reorder`), and its CIEs are sorted by their first tet. A
//! block is a range of tets together with the CIEs whose first tet is in it and the
//! surface nodes of its node range, so a block reads and writes (nearly) only the node
//! data of one stretch of the node array. The blocks are halved recursively with
//! `rayon::join`, and so are the node loops of the step (the assembly, with the next
//! step's integration when the solver chains steps, see `super::Next`, or else the
//! integration on its own: `for_each_node_range` over the blocks' node ranges, in the
//! same tree), so with two threads one thread takes the first half of the elements and
//! of the nodes and the other the second half: the node cache lines stay on the core
//! that uses them.
//!
//! Two earlier layouts broke that. With the three element kinds as three side-by-side
//! parallel loops, one thread evaluated all the CIEs and the other all the tets, and
//! every step moved the node positions between the cores. With the assembly as a rayon
//! parallel iterator over the nodes, its split followed work stealing: on the reference
//! sphere it took 0.25 ms per step on two threads against 0.27 on one; over the blocks'
//! node ranges it takes 0.17 against 0.23.
//!
//! Every element is evaluated on its own: the result does not depend on the blocks or
//! on the number of threads.

use super::cohesive::CieSlot;
use super::solid::{BATCH_LEN, CHUNK};
use super::tool_contact::ContactSlot;
use super::viscous::ViscousSlot;
use crate::model::Model;

/// Tets per block: the reference sphere (6,041 tets) gets 12 blocks.
pub const TETS_PER_BLOCK: usize = 512;

/// The cost of evaluating one intrinsic CIE, in tets, for cutting the blocks at equal
/// cost: on the reference sphere a CIE takes about 270 instructions per step (its batch
/// and the initiation index lanes), a tet about 140 (its batch and the elastic lanes).
/// Cut by tets alone, the first half of the blocks held the CIEs shared across the cut
/// (a CIE goes with its first tet) and took 51.0-51.4 % of the element time on one
/// thread (three runs, block by block); cut at equal cost it takes 49.9-50.0 %. The node
/// ranges follow the tets, so the first half's nodes take 48.0 % of the node sum instead
/// of 49.3 %: on two threads the longer half of both phases together is about 1 % shorter.
pub const CIE_COST_IN_TETS: usize = 2;

/// Block boundaries: entry b is the first (tet, CIE, surface node) of block b; the last
/// entry is one past the end of each.
#[derive(Debug, Clone, Default)]
pub struct ElementBlocks {
    pub bounds: Vec<[usize; 3]>,
    /// Entry b is the first node of block b's node range (the nodes first used by its
    /// tets); the last entry is the node count. The node loops of the step split along
    /// these, halving as `for_each_block` does, so each node stays with the thread
    /// that evaluated its elements.
    pub nodes: Vec<usize>,
}

impl ElementBlocks {
    /// Blocks over model `m`, as many as it has [`TETS_PER_BLOCK`]s of tets, of equal
    /// cost: tets plus [`CIE_COST_IN_TETS`] per CIE (which goes with its first tet).
    pub fn of(m: &Model) -> ElementBlocks {
        let nt = m.tets.len();
        let nc = m.cie_nodes.len();
        let ns = m.surface_nodes.len();
        let nb = nt.div_ceil(TETS_PER_BLOCK).max(1);
        // Nodes first used by the tets below t: ids below first_new[t].
        let mut first_new = Vec::with_capacity(nt + 1);
        let mut next = 0usize;
        first_new.push(0);
        for t in &m.tets {
            for &v in t {
                next = next.max(v as usize + 1);
            }
            first_new.push(next);
        }
        // CIEs sorted by first tet (interior facets are): blocks follow the tets. Else
        // (a model built another way) equal stretches, still correct, less local.
        let sorted = m.cie_tets.windows(2).all(|w| w[0][0] <= w[1][0]);
        debug_assert!(
            m.surface_nodes.windows(2).all(|w| w[0] < w[1]),
            "surface nodes must be ascending"
        );
        let by_first_tet = sorted && m.cie_tets.len() == nc;
        // The CIEs of the tets below t (those whose first tet is), and the cost of those
        // tets with their CIEs, in tets.
        let cies_below = |t: usize| {
            if by_first_tet {
                m.cie_tets.partition_point(|ct| (ct[0] as usize) < t)
            } else {
                t * nc / nt.max(1)
            }
        };
        let cost = |t: usize| t + CIE_COST_IN_TETS * cies_below(t);
        let total = cost(nt);
        let bounds = (0..=nb)
            .map(|b| {
                if b == nb {
                    return [nt, nc, ns];
                }
                // Equal cost per block: the first tet whose cost below reaches b / nb of
                // the total, rounded down to a batch of the tet pass (`solid::CHUNK`),
                // whose forces are stored in lanes batch by batch.
                let share = b * total / nb;
                let (mut t0, mut hi) = (0, nt);
                while t0 < hi {
                    let mid = (t0 + hi) / 2;
                    if cost(mid) < share {
                        t0 = mid + 1;
                    } else {
                        hi = mid;
                    }
                }
                let t0 = t0 / CHUNK * CHUNK;
                let c0 = if by_first_tet {
                    cies_below(t0)
                } else {
                    b * nc / nb
                };
                let n0 = first_new[t0];
                let s0 = m.surface_nodes.partition_point(|&v| (v as usize) < n0);
                [t0, c0, s0]
            })
            .collect::<Vec<_>>();
        let n_nodes = m.x.len().max(next);
        let mut nodes: Vec<usize> = bounds[..nb].iter().map(|b| first_new[b[0]]).collect();
        nodes.push(n_nodes);
        ElementBlocks { bounds, nodes }
    }
}

/// Slices (or tuples of slices) of per-node data that can be cut at a node.
pub(crate) trait NodeSplit: Sized + Send {
    /// The first `n` nodes and the rest.
    fn cut(self, n: usize) -> (Self, Self);
}

impl<T: Send> NodeSplit for &mut [T] {
    fn cut(self, n: usize) -> (Self, Self) {
        self.split_at_mut(n)
    }
}

impl<T: Sync> NodeSplit for &[T] {
    fn cut(self, n: usize) -> (Self, Self) {
        self.split_at(n)
    }
}

/// Optional per-node data: cut when present.
impl<S: NodeSplit> NodeSplit for Option<S> {
    fn cut(self, n: usize) -> (Self, Self) {
        match self {
            Some(s) => {
                let (a, b) = s.cut(n);
                (Some(a), Some(b))
            }
            None => (None, None),
        }
    }
}

impl<A: NodeSplit, B: NodeSplit> NodeSplit for (A, B) {
    fn cut(self, n: usize) -> (Self, Self) {
        let (a0, a1) = self.0.cut(n);
        let (b0, b1) = self.1.cut(n);
        ((a0, b0), (a1, b1))
    }
}

/// Run `f(first node, parts)` on the node range of every block (`nodes`, at least two
/// entries, from [`ElementBlocks::nodes`]), halving recursively with `rayon::join` in
/// the same tree as [`for_each_block`]; returns the largest value `f` returned (NaN if
/// any is; the range loops return the largest squared speed they wrote, for the drift
/// bounds).
pub(crate) fn for_each_node_range<S, F>(nodes: &[usize], parts: S, f: &F) -> f64
where
    S: NodeSplit,
    F: Fn(usize, S) -> f64 + Sync,
{
    let nb = nodes.len() - 1;
    if nb <= 1 {
        return f(nodes[0], parts);
    }
    let mid = nb / 2;
    let (left, right) = parts.cut(nodes[mid] - nodes[0]);
    let (a, b) = rayon::join(
        || for_each_node_range(&nodes[..=mid], left, f),
        || for_each_node_range(&nodes[mid..], right, f),
    );
    super::max_or_nan(a, b)
}

/// The per-element buffers of the step, or of one stretch of blocks.
pub(crate) struct Parts<'a> {
    /// The tets' stretch of the tet-force buffer (whole batches, see `solid`).
    pub tet_force: &'a mut [f64],
    pub tet_energy: &'a mut [f64],
    pub tet_viscous: &'a mut [ViscousSlot],
    pub cie_state: &'a mut [f64],
    pub cie_slots: &'a mut [CieSlot],
    pub cie_intact: &'a mut [bool],
    pub cie_force: &'a mut [super::cohesive::CieForce],
    pub contact_state: &'a mut [f64],
    pub contact_slots: &'a mut [ContactSlot],
}

/// Split `s` after `n` entries of `per` values each (the buffers always hold their
/// full stride: a shorter one would be a bug upstream, so it panics).
fn cut<T>(s: &mut [T], n: usize, per: usize) -> (&mut [T], &mut [T]) {
    s.split_at_mut(n * per)
}

impl<'a> Parts<'a> {
    /// The first `at` = (tets, CIEs, surface nodes) and the rest; `cie_per` state values
    /// per CIE, `surface_slots` contact slots and `surface_state` state values per
    /// surface node.
    fn split(
        self,
        at: [usize; 3],
        cie_per: usize,
        surface_slots: usize,
        surface_state: usize,
    ) -> (Parts<'a>, Parts<'a>) {
        // Tet blocks start at a batch (`ElementBlocks::of`): the force lanes cut there.
        debug_assert_eq!(at[0] % CHUNK, 0);
        let (f0, f1) = cut(self.tet_force, at[0] / CHUNK, BATCH_LEN);
        let (e0, e1) = cut(self.tet_energy, at[0], 1);
        let (v0, v1) = cut(self.tet_viscous, at[0], 1);
        let (s0, s1) = cut(self.cie_state, at[1], cie_per);
        let (l0, l1) = cut(self.cie_slots, at[1], 1);
        let (i0, i1) = cut(self.cie_intact, at[1], 1);
        let (c0, c1) = cut(self.cie_force, at[1], 1);
        let (q0, q1) = cut(self.contact_state, at[2], surface_state);
        let (k0, k1) = cut(self.contact_slots, at[2], surface_slots);
        (
            Parts {
                tet_force: f0,
                tet_energy: e0,
                tet_viscous: v0,
                cie_state: s0,
                cie_slots: l0,
                cie_intact: i0,
                cie_force: c0,
                contact_state: q0,
                contact_slots: k0,
            },
            Parts {
                tet_force: f1,
                tet_energy: e1,
                tet_viscous: v1,
                cie_state: s1,
                cie_slots: l1,
                cie_intact: i1,
                cie_force: c1,
                contact_state: q1,
                contact_slots: k1,
            },
        )
    }
}

/// Strides of the buffers: state values per CIE, contact slots and contact state values
/// per surface node.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Strides {
    pub cie_state: usize,
    pub surface_slots: usize,
    pub surface_state: usize,
}

/// Run `f(first (tet, CIE, surface node), parts)` on every block of `bounds` (at least
/// two entries), halving recursively with `rayon::join`; returns the sum of the results.
pub(crate) fn for_each_block<F>(
    bounds: &[[usize; 3]],
    parts: Parts<'_>,
    st: Strides,
    f: &F,
) -> usize
where
    F: Fn([usize; 3], Parts<'_>) -> usize + Sync,
{
    let nb = bounds.len() - 1;
    if nb <= 1 {
        return f(bounds[0], parts);
    }
    let mid = nb / 2;
    let at = [0, 1, 2].map(|k| bounds[mid][k] - bounds[0][k]);
    let (left, right) = parts.split(at, st.cie_state, st.surface_slots, st.surface_state);
    let (a, b) = rayon::join(
        || for_each_block(&bounds[..=mid], left, st, f),
        || for_each_block(&bounds[mid..], right, st, f),
    );
    a + b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Model;

    /// `nt` tets with private nodes (tet t uses nodes 4 t .. 4 t + 3), nothing else.
    fn private_node_tets(nt: usize) -> Model {
        let mut m = Model::default();
        for t in 0..nt as u32 {
            m.tets.push([4 * t, 4 * t + 1, 4 * t + 2, 4 * t + 3]);
        }
        m
    }

    /// Every node is visited exactly once, by the range that holds it, with the right
    /// first node: over blocks of a model whose last nodes no tet uses, on a pool of two
    /// threads, and over a single block.
    #[test]
    fn node_ranges_visit_every_node_once() {
        let nt = 1300;
        let mut m = private_node_tets(nt);
        // 37 trailing nodes used by no tet.
        m.x = vec![[0.0; 3]; 4 * nt + 37];
        let b = ElementBlocks::of(&m);
        assert!(b.nodes.len() > 2);
        assert_eq!(*b.nodes.last().unwrap(), m.x.len());
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        for nodes in [&b.nodes[..], &[0, m.x.len()][..]] {
            let mut seen = vec![(usize::MAX, 0u32); m.x.len()];
            // Each range returns its end: the largest is the node count.
            let largest = pool.install(|| {
                for_each_node_range(
                    nodes,
                    &mut seen[..],
                    &|v0: usize, part: &mut [(usize, u32)]| {
                        for (j, s) in part.iter_mut().enumerate() {
                            *s = (v0 + j, s.1 + 1);
                        }
                        (v0 + part.len()) as f64
                    },
                )
            });
            assert_eq!(largest, m.x.len() as f64);
            for (v, s) in seen.iter().enumerate() {
                assert_eq!(*s, (v, 1), "node {v}");
            }
        }
    }

    /// The blocks hold equal costs (tets + `CIE_COST_IN_TETS` CIEs), not equal tet
    /// counts: with three CIEs on each tet of the first half of the model and none on the
    /// second, every block's cost is within one batch of its share (a block starts at a
    /// batch: CHUNK tets with their three CIEs each, 7 CHUNK), and the first half of the
    /// blocks (the first thread's, of two) carries half the cost within that, where equal
    /// tet counts would have given it 7/8 of the cost.
    #[test]
    fn blocks_hold_equal_costs() {
        let nt = 4096;
        let mut m = private_node_tets(nt);
        for t in 0..(nt as u32 / 2) {
            for _ in 0..3 {
                m.cie_nodes.push([0; 6]);
                m.cie_tets.push([t, t + nt as u32 / 2]);
            }
        }
        let b = ElementBlocks::of(&m);
        let nb = b.bounds.len() - 1;
        assert_eq!(nb, nt / TETS_PER_BLOCK);
        let cost = |t0: usize, t1: usize, c0: usize, c1: usize| {
            (t1 - t0 + CIE_COST_IN_TETS * (c1 - c0)) as f64
        };
        let total = cost(0, nt, 0, m.cie_tets.len());
        let slack = ((1 + CIE_COST_IN_TETS * 3) * CHUNK) as f64;
        for w in b.bounds.windows(2) {
            let c = cost(w[0][0], w[1][0], w[0][1], w[1][1]);
            assert!(
                (c - total / nb as f64).abs() <= slack,
                "block {w:?}: cost {c}"
            );
        }
        let mid = b.bounds[nb / 2];
        let first_half = cost(0, mid[0], 0, mid[1]);
        assert!(
            (first_half - total / 2.0).abs() <= slack,
            "{first_half} of {total}"
        );
    }

    /// Bounds are monotone, start at zero, end at the totals, follow the CIEs' first tets
    /// and the node ranges of the tets.
    #[test]
    fn bounds_cover_everything_in_order() {
        let nt = 1300;
        let mut m = private_node_tets(nt);
        for t in 0..(nt as u32 - 1) {
            m.cie_nodes.push([0; 6]);
            m.cie_tets.push([t, t + 1]);
            m.cie_nodes.push([0; 6]);
            m.cie_tets.push([t, t + 1]);
        }
        m.surface_nodes = (0..4 * nt as u32).step_by(7).collect();
        let b = ElementBlocks::of(&m);
        let nb = b.bounds.len() - 1;
        assert_eq!(nb, 3);
        assert_eq!(b.bounds[0], [0, 0, 0]);
        assert_eq!(b.bounds[nb], [nt, m.cie_nodes.len(), m.surface_nodes.len()]);
        for w in b.bounds.windows(2) {
            assert!(w[0].iter().zip(&w[1]).all(|(a, b)| a <= b), "{w:?}");
        }
        assert_eq!(b.nodes.len(), nb + 1);
        assert_eq!(b.nodes[0], 0);
        assert_eq!(b.nodes[nb], 4 * nt);
        for (w, n) in b.bounds.windows(2).zip(b.nodes.windows(2)) {
            // Each block's tets use exactly its node range here (private nodes 4 t + k).
            assert_eq!(n, [4 * w[0][0], 4 * w[1][0]]);
        }
        for &[t0, c0, s0] in &b.bounds[1..nb] {
            // Tet blocks start at a batch of the tet pass (its forces are in lanes).
            assert_eq!(t0 % CHUNK, 0, "block at tet {t0}");
            // The CIEs of block b start with the first one whose first tet is t0.
            assert_eq!(m.cie_tets[c0][0] as usize, t0);
            assert!(m.cie_tets[c0 - 1][0] as usize == t0 - 1);
            // The surface nodes of block b start at node 4 t0.
            assert!(m.surface_nodes[s0] as usize >= 4 * t0);
            assert!((m.surface_nodes[s0 - 1] as usize) < 4 * t0);
        }
    }
}
