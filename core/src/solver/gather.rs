//! The per-node gather plan of the force sum.
//!
//! In an FDEM body every node belongs to exactly one tet and to at most three CIEs (the
//! faces of its tet that meet at it). [`NodeGather`] stores those entries per node in a
//! fixed-size record, so the gather loop of [`super::Simulation`] reads one record instead
//! of walking two compressed lists; nodes with any other pattern (continuum bodies,
//! region-limited CIEs) keep the general lists. The entries are the same and in the same
//! order as in `Model::node_tets` and `Model::node_cies`, so the sums are bit for bit
//! those of the general path.

use crate::model::Model;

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Csr;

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
