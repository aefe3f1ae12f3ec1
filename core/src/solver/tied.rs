//! Tied node groups of extrinsic insertion (see [`super::extrinsic`]).
//!
//! The model is an FDEM body (every tet owns its nodes, a CIE on every facet of the
//! region). While a CIE is not inserted, the copies of one mesh node that it joins must
//! move as one node: the copies of a mesh node joined through not-yet-inserted CIEs form
//! a *group*. After the per-node force gather, each group's forces and masses are summed
//! in a fixed order (member order) and a = sum f / sum m is written to every member.
//! Members start with equal positions and velocities, so they stay bit-identical, and
//! before any insertion the body moves exactly as the continuum one (up to the order of
//! the force sums).
//!
//! Groups only ever split: when a CIE is inserted, the copies of each of its three mesh
//! nodes are re-partitioned by union-find over the still-inactive CIEs between them
//! (local to the mesh node: a few dozen copies at most).
//!
//! Layout: `members` holds every grouped node once; group g owns
//! `members[span[g][0]..span[g][0] + span[g][1]]`. A split reorders the group's own
//! slice into its components and appends spans for all but the first, so `members`
//! never changes size. Groups of fewer than two members are dropped (span length 0).

use crate::model::Model;
use rayon::prelude::*;

/// No group.
pub const NONE: u32 = u32::MAX;

/// Nodes per parallel task in [`TiedGroups::reduce`].
const NODES_PER_TASK: usize = 2048;

/// The tied groups of a model.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct TiedGroups {
    /// Grouped nodes, group by group.
    pub members: Vec<u32>,
    /// Per group: (start in `members`, member count); count < 2: dissolved.
    pub span: Vec<[u32; 2]>,
    /// Per group: total mass \[kg\].
    pub mass: Vec<f64>,
    /// Per node: its group, or [`NONE`].
    pub node_group: Vec<u32>,
    /// Per group: acceleration of the last reduction [m/s^2] (scratch).
    acc: Vec<[f64; 3]>,
    /// Union-find scratch of a split (parent per local member).
    #[serde(skip)]
    parent: Vec<u32>,
    /// Scratch: (root, member) pairs of a split.
    #[serde(skip)]
    order: Vec<(u32, u32)>,
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Union keeping the smaller index as the root (deterministic).
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra != rb {
        let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
        parent[hi as usize] = lo;
    }
}

/// Side-b partner of CIE entry `e` (= 6 c + k of `Model::node_cies`) and back.
#[inline]
fn partner(m: &Model, e: u32) -> (usize, u32) {
    let (c, k) = ((e / 6) as usize, (e % 6) as usize);
    let other = if k < 3 { k + 3 } else { k - 3 };
    (c, m.cie_nodes[c][other])
}

impl TiedGroups {
    /// Groups of `m` with every CIE for which `inactive(c)` holds tying its node pairs.
    pub fn build(m: &Model, inactive: &[bool]) -> TiedGroups {
        let n = m.n_nodes();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        for (c, nd) in m.cie_nodes.iter().enumerate() {
            if inactive[c] {
                for k in 0..3 {
                    union(&mut parent, nd[k], nd[k + 3]);
                }
            }
        }
        // Components of two or more nodes, ordered by their smallest node (the root),
        // members ascending.
        let mut size = vec![0u32; n];
        for v in 0..n as u32 {
            let r = find(&mut parent, v);
            size[r as usize] += 1;
        }
        let mut group_of_root = vec![NONE; n];
        let mut span: Vec<[u32; 2]> = Vec::new();
        let mut start = 0u32;
        for r in 0..n {
            if parent[r] == r as u32 && size[r] >= 2 {
                group_of_root[r] = span.len() as u32;
                span.push([start, 0]);
                start += size[r];
            }
        }
        let mut members = vec![0u32; start as usize];
        let mut node_group = vec![NONE; n];
        for v in 0..n as u32 {
            let g = group_of_root[find(&mut parent, v) as usize];
            if g != NONE {
                let s = &mut span[g as usize];
                members[(s[0] + s[1]) as usize] = v;
                s[1] += 1;
                node_group[v as usize] = g;
            }
        }
        let mass = span
            .iter()
            .map(|s| {
                members[s[0] as usize..(s[0] + s[1]) as usize]
                    .iter()
                    .map(|&v| m.mass[v as usize])
                    .sum()
            })
            .collect();
        let ng = span.len();
        let mut span_cap = Vec::with_capacity(members.len() / 2 + 1);
        span_cap.extend_from_slice(&span);
        TiedGroups {
            acc: vec![[0.0; 3]; ng],
            members,
            span: span_cap,
            mass,
            node_group,
            parent: Vec::new(),
            order: Vec::new(),
        }
    }

    /// Number of live groups (two or more members).
    pub fn live(&self) -> usize {
        self.span.iter().filter(|s| s[1] >= 2).count()
    }

    /// Members of group `g`.
    #[inline]
    pub fn of(&self, g: usize) -> &[u32] {
        let s = self.span[g];
        &self.members[s[0] as usize..(s[0] + s[1]) as usize]
    }

    /// CIE `c` was inserted (`inactive[c]` already false): re-partition the groups of
    /// its nodes through the CIEs still inactive.
    pub fn split(&mut self, m: &Model, inactive: &[bool], c: usize) {
        for k in 0..3 {
            let g = self.node_group[m.cie_nodes[c][k] as usize];
            if g != NONE {
                self.split_group(m, inactive, g as usize);
            }
        }
    }

    fn split_group(&mut self, m: &Model, inactive: &[bool], g: usize) {
        let [start, len] = self.span[g];
        let (s0, n) = (start as usize, len as usize);
        self.parent.clear();
        self.parent.extend(0..len);
        for i in 0..n {
            let v = self.members[s0 + i] as usize;
            for &e in m.node_cies.of(v) {
                let (c, w) = partner(m, e);
                if !inactive[c] {
                    continue;
                }
                // The partner is a copy of the same mesh node, in this group.
                if let Some(j) = self.members[s0..s0 + n].iter().position(|&u| u == w) {
                    union(&mut self.parent, i as u32, j as u32);
                }
            }
        }
        self.order.clear();
        for i in 0..n as u32 {
            let r = find(&mut self.parent, i);
            self.order.push((r, self.members[s0 + i as usize]));
        }
        // Components by root (their smallest local index), members in their old order.
        self.order.sort_unstable();
        let mut i = 0;
        let mut first = true;
        while i < n {
            let r = self.order[i].0;
            let mut j = i;
            while j < n && self.order[j].0 == r {
                self.members[s0 + j] = self.order[j].1;
                j += 1;
            }
            let size = (j - i) as u32;
            let id = if size < 2 {
                NONE
            } else if first {
                first = false;
                self.span[g] = [start + i as u32, size];
                g as u32
            } else {
                self.span.push([start + i as u32, size]);
                self.mass.push(0.0);
                self.acc.push([0.0; 3]);
                (self.span.len() - 1) as u32
            };
            let mut mass = 0.0;
            for q in i..j {
                let v = self.members[s0 + q] as usize;
                self.node_group[v] = id;
                mass += m.mass[v];
            }
            if id != NONE {
                self.mass[id as usize] = mass;
            }
            i = j;
        }
        if first {
            self.span[g] = [start, 0];
        }
    }

    /// Tie the accelerations: for every group, a = (sum of member forces `f`) / (group
    /// mass), summed in member order, written to every member of `a` [m/s^2].
    /// Parallel over groups, then over nodes; independent of the thread count.
    pub fn reduce(&mut self, f: &[[f64; 3]], a: &mut [[f64; 3]]) {
        let members = &self.members;
        self.acc
            .par_iter_mut()
            .zip(self.span.par_iter().zip(self.mass.par_iter()))
            .with_min_len(256)
            .for_each(|(acc, (s, &mass))| {
                if s[1] < 2 {
                    return;
                }
                let mut sum = [0.0; 3];
                for &v in &members[s[0] as usize..(s[0] + s[1]) as usize] {
                    let fv = f[v as usize];
                    sum[0] += fv[0];
                    sum[1] += fv[1];
                    sum[2] += fv[2];
                }
                *acc = [sum[0] / mass, sum[1] / mass, sum[2] / mass];
            });
        let (acc, node_group) = (&self.acc, &self.node_group);
        a.par_iter_mut()
            .zip(node_group.par_iter())
            .with_min_len(NODES_PER_TASK)
            .for_each(|(av, &g)| {
                if g != NONE {
                    *av = acc[g as usize];
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Csr;

    /// Three tets in a ring around the edge AB (t0 = ABPQ, t1 = ABQR, t2 = ABRP), every
    /// tet with its own copies (FDEM), a CIE on each of the three shared faces.
    fn ring() -> Model {
        let cie_nodes = vec![[0, 1, 3, 4, 5, 6], [4, 5, 7, 8, 9, 10], [8, 9, 11, 0, 1, 2]];
        let mut pairs = Vec::new();
        for (c, nd) in cie_nodes.iter().enumerate() {
            for (k, &v) in nd.iter().enumerate() {
                pairs.push((v, (6 * c + k) as u32));
            }
        }
        Model {
            x: vec![[0.0; 3]; 12],
            mass: (0..12).map(|i| 1.0 + i as f64).collect(),
            node_cies: Csr::from_pairs(12, &pairs),
            cie_nodes,
            ..Default::default()
        }
    }

    fn groups(g: &TiedGroups) -> Vec<Vec<u32>> {
        let mut v: Vec<Vec<u32>> = (0..g.span.len())
            .filter(|&i| g.span[i][1] >= 2)
            .map(|i| {
                let mut m = g.of(i).to_vec();
                m.sort();
                m
            })
            .collect();
        v.sort();
        v
    }

    /// Groups are the copies joined through inactive CIEs; inserting one face of the ring
    /// keeps the edge nodes tied around the other two faces (only its own third node
    /// splits), inserting a second one separates the copy between them; the reduction
    /// gives every member sum f / sum m (exact here: small integers) and leaves the
    /// others alone.
    #[test]
    fn ring_splits_topologically_and_reduces() {
        let m = ring();
        let mut inactive = vec![true; 3];
        let mut g = TiedGroups::build(&m, &inactive);
        assert_eq!(
            groups(&g),
            vec![
                vec![0, 4, 8],
                vec![1, 5, 9],
                vec![2, 11],
                vec![3, 6],
                vec![7, 10]
            ]
        );
        inactive[0] = false;
        g.split(&m, &inactive, 0);
        assert_eq!(
            groups(&g),
            vec![vec![0, 4, 8], vec![1, 5, 9], vec![2, 11], vec![7, 10]]
        );
        inactive[1] = false;
        g.split(&m, &inactive, 1);
        assert_eq!(groups(&g), vec![vec![0, 8], vec![1, 9], vec![2, 11]]);
        assert_eq!(g.node_group[4], NONE);
        let f: Vec<[f64; 3]> = (0..12).map(|i| [i as f64, 1.0, -2.0]).collect();
        let mut a = vec![[7.0; 3]; 12];
        g.reduce(&f, &mut a);
        // Group {0, 8}: masses 1 + 9, forces 0 + 8 in x.
        assert_eq!(a[0], [0.8, 0.2, -0.4]);
        assert_eq!(a[8], a[0]);
        assert_eq!(
            a[4], [7.0; 3],
            "an ungrouped node keeps its own acceleration"
        );
    }
}
