//! Tetrahedral and triangle meshes as plain arrays, and their topology.
//!
//! A [`TetMesh`] is what a reader returns and a generator produces: shared nodes, 4-node
//! tets with positive orientation (the signed volume of `[a, b, c, d]` is
//! `(b-a)·((c-a)×(d-a))/6 > 0`), optional boundary triangles, tags and named sets.
//! FDEM node duplication and cohesive interfaces are built from it in [`topology`].

pub mod bisect;
pub mod gmsh_run;
pub mod mesher;
pub mod reorder;
pub mod sphere_refine;
pub mod structured;
pub mod topology;

use std::collections::BTreeMap;

/// A 3D point \[m\].
pub type Point = [f64; 3];

/// A tetrahedral mesh with shared nodes.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TetMesh {
    /// Node coordinates \[m\].
    pub points: Vec<Point>,
    /// 4-node tetrahedra, 0-based node ids, positively oriented.
    pub tets: Vec<[usize; 4]>,
    /// Region tag per tet (Gmsh physical tag, Abaqus element set index, ...); empty or one per tet.
    pub tet_tags: Vec<i64>,
    /// Boundary or tagged triangles listed in the file (may be empty).
    pub triangles: Vec<[usize; 3]>,
    /// Tag per triangle; empty or one per triangle.
    pub triangle_tags: Vec<i64>,
    /// Named node sets (0-based node ids).
    pub node_sets: BTreeMap<String, Vec<usize>>,
    /// Named element sets (0-based tet ids).
    pub element_sets: BTreeMap<String, Vec<usize>>,
}

/// A triangulated surface.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SurfaceMesh {
    /// Vertex coordinates \[m\].
    pub points: Vec<Point>,
    /// Triangles, counter-clockwise seen from outside for a closed surface.
    pub triangles: Vec<[usize; 3]>,
}

/// Signed volume of the tet `a, b, c, d` [m^3]; positive when `d` lies on the side of
/// `(b-a)×(c-a)`.
#[inline]
pub fn tet_volume(a: &Point, b: &Point, c: &Point, d: &Point) -> f64 {
    let u = sub(b, a);
    let v = sub(c, a);
    let w = sub(d, a);
    dot(&u, &cross(&v, &w)) / 6.0
}

/// `a - b`.
#[inline]
pub fn sub(a: &Point, b: &Point) -> Point {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `a · b`.
#[inline]
pub fn dot(a: &Point, b: &Point) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// `a × b`.
#[inline]
pub fn cross(a: &Point, b: &Point) -> Point {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// Euclidean norm.
#[inline]
pub fn norm(a: &Point) -> f64 {
    dot(a, a).sqrt()
}

impl TetMesh {
    /// Signed volume of tet `i` [m^3].
    pub fn volume_of(&self, i: usize) -> f64 {
        let [a, b, c, d] = self.tets[i];
        tet_volume(
            &self.points[a],
            &self.points[b],
            &self.points[c],
            &self.points[d],
        )
    }

    /// Total volume [m^3].
    pub fn volume(&self) -> f64 {
        (0..self.tets.len()).map(|i| self.volume_of(i)).sum()
    }

    /// Axis-aligned bounding box `(min, max)` of the points.
    pub fn bounding_box(&self) -> (Point, Point) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.points {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    /// Multiply every coordinate by `factor` (unit conversion on read).
    pub fn scale(&mut self, factor: f64) {
        for p in &mut self.points {
            for c in p.iter_mut() {
                *c *= factor;
            }
        }
    }

    /// Ids of tets whose signed volume is below `tol` times the mean absolute volume,
    /// split into (inverted: clearly negative, degenerate: near zero).
    pub fn bad_tets(&self, rel_tol: f64) -> (Vec<usize>, Vec<usize>) {
        let n = self.tets.len().max(1) as f64;
        let mean = (0..self.tets.len())
            .map(|i| self.volume_of(i).abs())
            .sum::<f64>()
            / n;
        let mut inverted = Vec::new();
        let mut degenerate = Vec::new();
        for i in 0..self.tets.len() {
            let v = self.volume_of(i);
            if !v.is_finite() || v.abs() <= rel_tol * mean {
                degenerate.push(i);
            } else if v < 0.0 {
                inverted.push(i);
            }
        }
        (inverted, degenerate)
    }

    /// Swap two nodes of every inverted tet so all volumes are positive; returns the ids fixed.
    pub fn reorient(&mut self) -> Vec<usize> {
        let mut fixed = Vec::new();
        for i in 0..self.tets.len() {
            if self.volume_of(i) < 0.0 {
                self.tets[i].swap(2, 3);
                fixed.push(i);
            }
        }
        fixed
    }

    /// Check that every index is in range and every coordinate finite.
    pub fn check_indices(&self) -> std::result::Result<(), String> {
        let n = self.points.len();
        for (i, p) in self.points.iter().enumerate() {
            if p.iter().any(|c| !c.is_finite()) {
                return Err(format!("node {i} has a non-finite coordinate {p:?}"));
            }
        }
        for (i, t) in self.tets.iter().enumerate() {
            if let Some(&bad) = t.iter().find(|&&v| v >= n) {
                return Err(format!(
                    "tet {i} refers to node {bad}, but there are {n} nodes"
                ));
            }
        }
        for (i, t) in self.triangles.iter().enumerate() {
            if let Some(&bad) = t.iter().find(|&&v| v >= n) {
                return Err(format!(
                    "triangle {i} refers to node {bad}, but there are {n} nodes"
                ));
            }
        }
        Ok(())
    }

    /// Drop nodes no tet uses, renumbering tets, triangles and node sets; returns how many were dropped.
    pub fn drop_unreferenced_nodes(&mut self) -> usize {
        let mut used = vec![false; self.points.len()];
        for t in &self.tets {
            for &v in t {
                used[v] = true;
            }
        }
        let mut map = vec![usize::MAX; self.points.len()];
        let mut pts = Vec::with_capacity(self.points.len());
        for (i, p) in self.points.iter().enumerate() {
            if used[i] {
                map[i] = pts.len();
                pts.push(*p);
            }
        }
        let dropped = self.points.len() - pts.len();
        if dropped == 0 {
            return 0;
        }
        self.points = pts;
        for t in &mut self.tets {
            for v in t.iter_mut() {
                *v = map[*v];
            }
        }
        let mut tris = Vec::new();
        let mut tags = Vec::new();
        for (i, t) in self.triangles.iter().enumerate() {
            if t.iter().all(|&v| map[v] != usize::MAX) {
                tris.push([map[t[0]], map[t[1]], map[t[2]]]);
                if let Some(&g) = self.triangle_tags.get(i) {
                    tags.push(g);
                }
            }
        }
        self.triangles = tris;
        self.triangle_tags = tags;
        for set in self.node_sets.values_mut() {
            *set = set
                .iter()
                .filter(|&&v| map[v] != usize::MAX)
                .map(|&v| map[v])
                .collect();
        }
        dropped
    }
}
