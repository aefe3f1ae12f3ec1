//! Tet order for memory locality: tets sorted along a Morton (Z-order) curve of their
//! centroids, so that tets near each other in space are near each other in the arrays.
//!
//! The solver's loops run over tets, cohesive interfaces and nodes in array order, and
//! split each loop into contiguous blocks, one per worker thread. Mesh generators and
//! files often list tets in an order with little spatial coherence (the reference Gmsh
//! sphere: the two tets of an interior facet lie a median 802 places apart among 6,041),
//! so a block's interfaces read node positions that another core wrote and every step
//! moves those cache lines between the cores. In Morton order the median distance is 6
//! places, 97 % of the facets have both tets in the same half of the array (71 % in
//! file order), and two threads step the reference sphere about 15 % faster.
//!
//! Only the mesh's tets are permuted (with their tags and the element sets); mesh point
//! ids do not change, so node sets and a model's `node_origin` keep meaning the same
//! mesh points. The model's own numbering does change: its tets, its nodes (numbered by
//! first use along the tets) and its CIEs (sorted by first tet) come in the new order,
//! and so do the integration-point indices a law sees in `init_state` (a law that draws
//! per-point properties from a seed and that index, such as random strengths, gives
//! another realisation of the same distribution). `grain.renumber = false` keeps the
//! input order; a scene's fingerprint includes the setting, so a checkpoint written
//! before it existed does not resume.

use super::TetMesh;

/// Bits per axis of the Morton code (3 x 21 = 63 bits).
const BITS: u32 = 21;

/// Spread the low 21 bits of `v` to every third bit.
fn spread(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x1f00000000ffff;
    x = (x | x << 16) & 0x1f0000ff0000ff;
    x = (x | x << 8) & 0x100f00f00f00f00f;
    x = (x | x << 4) & 0x10c30c30c30c30c3;
    x = (x | x << 2) & 0x1249249249249249;
    x
}

/// Morton code of point `p` in the box `lo..lo + size` (each axis quantised to 21 bits).
fn morton(p: &[f64; 3], lo: &[f64; 3], size: f64) -> u64 {
    let max = ((1u64 << BITS) - 1) as f64;
    let q = |k: usize| {
        let t = if size > 0.0 {
            (p[k] - lo[k]) / size
        } else {
            0.0
        };
        (t.clamp(0.0, 1.0) * max) as u64
    };
    spread(q(0)) | spread(q(1)) << 1 | spread(q(2)) << 2
}

/// The tets of `mesh` in Morton order of their centroids: `order[new] = old`. Ties keep
/// the file order, so the order is a function of the mesh alone.
pub fn morton_order(mesh: &TetMesh) -> Vec<usize> {
    let centroid = |t: &[usize; 4]| {
        let mut c = [0.0; 3];
        for &v in t {
            for (ck, pk) in c.iter_mut().zip(mesh.points[v]) {
                *ck += 0.25 * pk;
            }
        }
        c
    };
    let cs: Vec<[f64; 3]> = mesh.tets.iter().map(centroid).collect();
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for c in &cs {
        for k in 0..3 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    // One cube for all axes keeps the curve's cells cubic on an elongated grain.
    let size = (0..3).map(|k| hi[k] - lo[k]).fold(0.0, f64::max);
    let codes: Vec<u64> = cs.iter().map(|c| morton(c, &lo, size)).collect();
    let mut order: Vec<usize> = (0..mesh.tets.len()).collect();
    order.sort_by_key(|&e| codes[e]);
    order
}

impl TetMesh {
    /// Reorder the tets as `order[new] = old` (a permutation of `0..tets.len()`),
    /// carrying their tags and remapping the element sets (each set keeps its ids
    /// ascending). Nodes, triangles and node sets are unchanged.
    pub fn permute_tets(&mut self, order: &[usize]) {
        assert_eq!(order.len(), self.tets.len(), "permutation length");
        let mut new_of = vec![usize::MAX; order.len()];
        for (new, &old) in order.iter().enumerate() {
            assert!(new_of[old] == usize::MAX, "not a permutation: {old} twice");
            new_of[old] = new;
        }
        self.tets = order.iter().map(|&old| self.tets[old]).collect();
        if !self.tet_tags.is_empty() {
            // A tag list of another length means tag 0 past its end (as the model
            // build reads it), so pad or cut it first: each tag stays with its tet.
            self.tet_tags.resize(order.len(), 0);
            self.tet_tags = order.iter().map(|&old| self.tet_tags[old]).collect();
        }
        for set in self.element_sets.values_mut() {
            // Ids past the last tet select nothing (as the model build reads them) and
            // stay past it.
            for e in set.iter_mut() {
                if let Some(&n) = new_of.get(*e) {
                    *e = n;
                }
            }
            set.sort_unstable();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::structured;

    #[test]
    fn spread_puts_bits_three_apart() {
        assert_eq!(spread(0b1011), 0b1_000_001_001);
        assert_eq!(spread((1 << 21) - 1), 0x1249249249249249);
        // Interleaving: x in bit 0, y in bit 1, z in bit 2.
        assert_eq!(morton(&[1.0, 0.0, 0.0], &[0.0; 3], 1.0) & 0b111, 0b001);
        assert_eq!(morton(&[0.0, 1.0, 1.0], &[0.0; 3], 1.0) & 0b111, 0b110);
    }

    /// A permutation: every tet once, tags and element sets carried with their tets.
    #[test]
    fn permutation_carries_tags_and_sets() {
        let mut mesh = structured::box_mesh([0.0; 3], [1.0; 3], [3, 2, 2]);
        let n = mesh.tets.len();
        mesh.tet_tags = (0..n as i64).collect();
        mesh.element_sets.insert("some".into(), vec![0, 5, n - 1]);
        let before = mesh.clone();
        // Reverse the file order first, so the Morton sort has work to do.
        let rev: Vec<usize> = (0..n).rev().collect();
        mesh.permute_tets(&rev);
        let order = morton_order(&mesh);
        let mut seen = order.clone();
        seen.sort_unstable();
        assert_eq!(seen, (0..n).collect::<Vec<_>>());
        mesh.permute_tets(&order);
        for (e, t) in mesh.tets.iter().enumerate() {
            let old = mesh.tet_tags[e] as usize;
            assert_eq!(*t, before.tets[old], "tet {e} lost its tag");
        }
        let set: Vec<usize> = mesh.element_sets["some"]
            .iter()
            .map(|&e| mesh.tet_tags[e] as usize)
            .collect();
        let mut want = vec![0, 5, n - 1];
        want.sort_unstable();
        let mut got = set.clone();
        got.sort_unstable();
        assert_eq!(got, want);
        assert_eq!(mesh.points, before.points);
    }

    /// Ids past the last tet stay past it (they select nothing, as the model build reads
    /// them), and a short tag list means tag 0 for the tets past its end.
    #[test]
    fn out_of_range_set_ids_and_short_tags_keep_their_meaning() {
        let mut mesh = structured::box_mesh([0.0; 3], [1.0; 3], [2, 1, 1]);
        let n = mesh.tets.len();
        mesh.tet_tags = vec![7; 3];
        mesh.element_sets.insert("s".into(), vec![1, n + 5]);
        let rev: Vec<usize> = (0..n).rev().collect();
        mesh.permute_tets(&rev);
        assert_eq!(mesh.element_sets["s"], vec![n - 2, n + 5]);
        assert_eq!(mesh.tet_tags.len(), n);
        assert_eq!(&mesh.tet_tags[n - 3..], &[7, 7, 7]);
        assert!(mesh.tet_tags[..n - 3].iter().all(|&t| t == 0));
    }

    /// The curve keeps neighbours close: on a structured box, the two tets of most
    /// interior facets end up within a few places of each other, while a random
    /// shuffle spreads them over the whole array. The bound (median distance at most 12
    /// places on 480 tets, against ~160 for a shuffle) is loose: Morton order puts the 6
    /// tets of a cube next to each other and neighbouring cubes mostly within a cell
    /// row of the curve.
    #[test]
    fn morton_order_is_local() {
        let mut mesh = structured::box_mesh([0.0; 3], [1.0; 3], [4, 4, 5]);
        let n = mesh.tets.len();
        // A deterministic shuffle (LCG), then the Morton order.
        let mut order: Vec<usize> = (0..n).collect();
        let mut s: u64 = 12345;
        for i in (1..n).rev() {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            order.swap(i, (s >> 33) as usize % (i + 1));
        }
        mesh.permute_tets(&order);
        let median_gap = |m: &TetMesh| {
            let f = crate::mesh::topology::Facets::of(m).unwrap();
            let mut d: Vec<usize> = f
                .interior
                .iter()
                .map(|f| f.tet_a.abs_diff(f.tet_b))
                .collect();
            d.sort_unstable();
            d[d.len() / 2]
        };
        let shuffled = median_gap(&mesh);
        let morton = morton_order(&mesh);
        mesh.permute_tets(&morton);
        let sorted = median_gap(&mesh);
        assert!(shuffled > 80, "shuffle median {shuffled}");
        assert!(sorted <= 12, "Morton median {sorted} (shuffled {shuffled})");
    }
}
