//! Local h-refinement of a tet mesh by longest-edge bisection (Rivara's LEPP algorithm).
//!
//! A tet is refined while its longest edge exceeds the target size at its centroid. An
//! edge is bisected only when it is the longest edge of every tet around it (otherwise the
//! longer edge of the offending neighbour is bisected first, recursively: the longest-edge
//! propagation path), and bisecting it splits every tet and boundary triangle around it,
//! so the mesh stays conforming. Longest-edge bisection keeps the element shapes within
//! a bounded number of similarity classes in practice, so refinement does not collapse
//! quality the way moving nodes does. The new node of a boundary edge is moved onto the
//! true surface by `project` (a curved body keeps its curvature as it is refined), when that
//! leaves every tet around it positive; otherwise it stays on the chord.
//!
//! Cost: O(n log n) in the final tet count (hash maps of edges), a few milliseconds for
//! tens of thousands of tets.

use super::{norm, sub, tet_volume, Point, TetMesh};
use crate::error::{Error, Result};
use std::collections::HashMap;

type Edge = (usize, usize);

fn key(a: usize, b: usize) -> Edge {
    if a < b {
        (a, b)
    } else {
        (b, a)
    }
}

const TET_EDGES: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];

struct Refiner<'a> {
    mesh: &'a mut TetMesh,
    /// edge -> tets holding it.
    edge_tets: HashMap<Edge, Vec<usize>>,
    /// boundary edge -> boundary triangles holding it.
    edge_tris: HashMap<Edge, Vec<usize>>,
    project: &'a dyn Fn(&Point) -> Option<Point>,
}

impl Refiner<'_> {
    fn len2(&self, e: Edge) -> f64 {
        let d = sub(&self.mesh.points[e.0], &self.mesh.points[e.1]);
        d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
    }

    /// Longest edge of tet `t` (ties broken by the node ids, so the order is total).
    fn longest(&self, t: usize) -> Edge {
        let v = self.mesh.tets[t];
        TET_EDGES
            .iter()
            .map(|&(i, j)| key(v[i], v[j]))
            .max_by(|&a, &b| self.len2(a).total_cmp(&self.len2(b)).then(a.cmp(&b)))
            .unwrap_or((v[0], v[1]))
    }

    fn add_tet(&mut self, t: usize) {
        let v = self.mesh.tets[t];
        for &(i, j) in &TET_EDGES {
            self.edge_tets.entry(key(v[i], v[j])).or_default().push(t);
        }
    }

    fn remove_tet(&mut self, t: usize) {
        let v = self.mesh.tets[t];
        for &(i, j) in &TET_EDGES {
            let k = key(v[i], v[j]);
            if let Some(list) = self.edge_tets.get_mut(&k) {
                list.retain(|&x| x != t);
                if list.is_empty() {
                    self.edge_tets.remove(&k);
                }
            }
        }
    }

    fn add_tri(&mut self, f: usize) {
        let v = self.mesh.triangles[f];
        for i in 0..3 {
            self.edge_tris
                .entry(key(v[i], v[(i + 1) % 3]))
                .or_default()
                .push(f);
        }
    }

    fn remove_tri(&mut self, f: usize) {
        let v = self.mesh.triangles[f];
        for i in 0..3 {
            let k = key(v[i], v[(i + 1) % 3]);
            if let Some(list) = self.edge_tris.get_mut(&k) {
                list.retain(|&x| x != f);
                if list.is_empty() {
                    self.edge_tris.remove(&k);
                }
            }
        }
    }

    /// Split edge `e` at its midpoint: every tet and boundary triangle around it in two.
    fn bisect(&mut self, e: Edge) {
        let (a, b) = e;
        let (pa, pb) = (self.mesh.points[a], self.mesh.points[b]);
        let mid = [
            0.5 * (pa[0] + pb[0]),
            0.5 * (pa[1] + pb[1]),
            0.5 * (pa[2] + pb[2]),
        ];
        let m = self.mesh.points.len();
        self.mesh.points.push(mid);
        let tets = self.edge_tets.get(&e).cloned().unwrap_or_default();
        let mut around = Vec::with_capacity(2 * tets.len());
        for t in tets {
            self.remove_tet(t);
            let old = self.mesh.tets[t];
            // Replacing one end of the edge by the midpoint keeps the orientation.
            self.mesh.tets[t] = old.map(|v| if v == b { m } else { v });
            let nt = self.mesh.tets.len();
            self.mesh.tets.push(old.map(|v| if v == a { m } else { v }));
            let tag = self.mesh.tet_tags.get(t).copied();
            if let Some(tag) = tag {
                self.mesh.tet_tags.push(tag);
            }
            self.add_tet(t);
            self.add_tet(nt);
            around.push(t);
            around.push(nt);
        }
        let tris = self.edge_tris.get(&e).cloned().unwrap_or_default();
        let on_boundary = !tris.is_empty();
        for f in tris {
            self.remove_tri(f);
            let old = self.mesh.triangles[f];
            self.mesh.triangles[f] = old.map(|v| if v == b { m } else { v });
            let nf = self.mesh.triangles.len();
            self.mesh
                .triangles
                .push(old.map(|v| if v == a { m } else { v }));
            let tag = self.mesh.triangle_tags.get(f).copied();
            if let Some(tag) = tag {
                self.mesh.triangle_tags.push(tag);
            }
            self.add_tri(f);
            self.add_tri(nf);
        }
        if on_boundary {
            if let Some(p) = (self.project)(&mid) {
                self.mesh.points[m] = p;
                let ok = around.iter().all(|&t| {
                    let v = self.mesh.tets[t].map(|i| self.mesh.points[i]);
                    tet_volume(&v[0], &v[1], &v[2], &v[3]) > 0.0
                });
                if !ok {
                    self.mesh.points[m] = mid;
                }
            }
            if let Some(s) = self.mesh.node_sets.get_mut("surface") {
                s.push(m);
            }
        }
    }

    /// Bisect `e` after the longer edges along its longest-edge propagation path.
    fn refine_edge(&mut self, e: Edge) {
        let mut stack = vec![e];
        while let Some(&top) = stack.last() {
            let Some(tets) = self.edge_tets.get(&top) else {
                stack.pop();
                continue;
            };
            let longer = tets.iter().map(|&t| self.longest(t)).find(|&l| l != top);
            match longer {
                Some(l) if !stack.contains(&l) => stack.push(l),
                _ => {
                    self.bisect(top);
                    stack.pop();
                }
            }
        }
    }
}

/// Refine `mesh` in place until every tet's longest edge is at most `size(centroid)` \[m\]
/// (tets where `size` exceeds the longest edge are left alone). New nodes on boundary
/// edges are moved by `project` (onto the body's true surface; `None` keeps the chord
/// midpoint) and added to the node set "surface" when it exists. Returns the number of
/// tets added; errors when the mesh would exceed `max_tets` tets or `size` is not positive.
pub fn refine_longest_edge(
    mesh: &mut TetMesh,
    size: &dyn Fn(&Point) -> f64,
    project: &dyn Fn(&Point) -> Option<Point>,
    max_tets: usize,
) -> Result<usize> {
    let n0 = mesh.tets.len();
    let mut r = Refiner {
        mesh,
        edge_tets: HashMap::new(),
        edge_tris: HashMap::new(),
        project,
    };
    for t in 0..r.mesh.tets.len() {
        r.add_tet(t);
    }
    for f in 0..r.mesh.triangles.len() {
        r.add_tri(f);
    }
    loop {
        let mut marked = Vec::new();
        for t in 0..r.mesh.tets.len() {
            let v = r.mesh.tets[t].map(|i| r.mesh.points[i]);
            let c = [0, 1, 2].map(|k| 0.25 * (v[0][k] + v[1][k] + v[2][k] + v[3][k]));
            let s = size(&c);
            if s.is_nan() || s <= 0.0 {
                return Err(Error::Model(format!(
                    "mesher: the refinement size at {c:?} is {}: must be > 0 [m]",
                    crate::error::Num(s)
                )));
            }
            let l = r.longest(t);
            if norm(&sub(&r.mesh.points[l.0], &r.mesh.points[l.1])) > s {
                marked.push(l);
            }
        }
        if marked.is_empty() {
            break;
        }
        marked.sort_unstable();
        marked.dedup();
        for e in marked {
            r.refine_edge(e);
            if r.mesh.tets.len() > max_tets {
                return Err(Error::Model(format!(
                    "mesher: refinement would make more than {max_tets} tets: raise the refinement size or shrink its radius"
                )));
            }
        }
    }
    Ok(r.mesh.tets.len() - n0)
}
