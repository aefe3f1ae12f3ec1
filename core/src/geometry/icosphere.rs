//! Icospheres: the unit sphere triangulated by midpoint subdivision of an icosahedron.
//!
//! The icosahedron with vertices at the cyclic permutations of `(0, ±1, ±φ)` is centrally
//! symmetric, and the midpoint of an edge is antipodal to the midpoint of the antipodal edge,
//! so every vertex of every subdivision level has its antipodal partner. This gives the
//! diameters of PHYSICS.md section 8: a vertex at `(theta, phi)` pairs with one at
//! `(pi - theta, phi + pi)`.

use crate::mesh::{dot, norm, sub, Point, SurfaceMesh};
use std::collections::HashMap;

/// Number of triangles of an icosphere of `subdivisions` levels: `20 * 4^k`.
pub fn icosphere_triangle_count(subdivisions: u32) -> usize {
    20 * 4usize.pow(subdivisions)
}

/// Unit icosphere (radius 1, dimensionless) with `20 * 4^subdivisions` triangles, oriented
/// counter-clockwise seen from outside. Vertex count is `10 * 4^k + 2`.
pub fn icosphere(subdivisions: u32) -> SurfaceMesh {
    let p = (1.0 + 5f64.sqrt()) / 2.0;
    let raw: [Point; 12] = [
        [-1.0, p, 0.0],
        [1.0, p, 0.0],
        [-1.0, -p, 0.0],
        [1.0, -p, 0.0],
        [0.0, -1.0, p],
        [0.0, 1.0, p],
        [0.0, -1.0, -p],
        [0.0, 1.0, -p],
        [p, 0.0, -1.0],
        [p, 0.0, 1.0],
        [-p, 0.0, -1.0],
        [-p, 0.0, 1.0],
    ];
    let mut points: Vec<Point> = raw.iter().map(normalize).collect();
    let mut triangles: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdivisions {
        let mut mid: HashMap<(usize, usize), usize> = HashMap::with_capacity(triangles.len() * 2);
        let mut next = Vec::with_capacity(triangles.len() * 4);
        for t in &triangles {
            let mut m = [0usize; 3];
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m[e] = *mid.entry(key).or_insert_with(|| {
                    let pa = points[a];
                    let pb = points[b];
                    points.push(normalize(&[
                        0.5 * (pa[0] + pb[0]),
                        0.5 * (pa[1] + pb[1]),
                        0.5 * (pa[2] + pb[2]),
                    ]));
                    points.len() - 1
                });
            }
            next.push([t[0], m[0], m[2]]);
            next.push([t[1], m[1], m[0]]);
            next.push([t[2], m[2], m[1]]);
            next.push([m[0], m[1], m[2]]);
        }
        triangles = next;
    }
    SurfaceMesh { points, triangles }
}

/// Unit vector along `a` (returns `a` unchanged if it is zero).
pub(crate) fn normalize(a: &Point) -> Point {
    let n = norm(a);
    if n > 0.0 {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        *a
    }
}

/// For each vertex, the vertex whose direction from the origin is closest to the opposite
/// direction. For an icosphere (and any icosphere mapped radially about the origin) this is
/// the exact antipodal partner. See [`antipodes_about`] for another centre.
pub fn antipodes(mesh: &SurfaceMesh) -> Vec<usize> {
    antipodes_about(mesh, &[0.0; 3])
}

/// For each vertex `i`, the vertex `j` whose direction from `centre` \[m\] is closest to
/// `-(x_i - centre)/|x_i - centre|` (largest `-u_i·u_j`). Uses a bucket grid over unit
/// directions, so it is `O(n)` for well-spread vertices.
pub fn antipodes_about(mesh: &SurfaceMesh, centre: &Point) -> Vec<usize> {
    let dirs: Vec<Point> = mesh
        .points
        .iter()
        .map(|p| normalize(&sub(p, centre)))
        .collect();
    let n = dirs.len();
    if n == 0 {
        return Vec::new();
    }
    // Grid over [-1, 1]^3 with cells about the vertex spacing on the unit sphere.
    let cells = ((n as f64 / 2.0).sqrt().ceil() as usize).clamp(1, 256);
    let cell =
        |c: f64| (((c + 1.0) * 0.5 * cells as f64).floor() as isize).clamp(0, cells as isize - 1);
    let mut grid: HashMap<(isize, isize, isize), Vec<usize>> = HashMap::new();
    for (i, d) in dirs.iter().enumerate() {
        grid.entry((cell(d[0]), cell(d[1]), cell(d[2])))
            .or_default()
            .push(i);
    }
    let mut out = vec![0usize; n];
    for (i, d) in dirs.iter().enumerate() {
        let q = [-d[0], -d[1], -d[2]];
        let (cx, cy, cz) = (cell(q[0]), cell(q[1]), cell(q[2]));
        let mut best = (f64::NEG_INFINITY, usize::MAX);
        let mut radius = 1isize;
        loop {
            for x in cx - radius..=cx + radius {
                for y in cy - radius..=cy + radius {
                    for z in cz - radius..=cz + radius {
                        if let Some(list) = grid.get(&(x, y, z)) {
                            for &j in list {
                                let s = dot(&q, &dirs[j]);
                                if s > best.0 {
                                    best = (s, j);
                                }
                            }
                        }
                    }
                }
            }
            // A hit within the searched block is the global best only if it is closer than
            // the block boundary (one cell of width 2/cells away); otherwise widen.
            let reach = radius as f64 * 2.0 / cells as f64;
            let chord = (2.0 - 2.0 * best.0.min(1.0)).max(0.0).sqrt();
            if best.1 != usize::MAX && chord <= reach || radius as usize > cells {
                break;
            }
            radius *= 2;
        }
        out[i] = best.1;
    }
    out
}
