//! Broad phase of fragment contact: which (node, face) pairs can come within reach.
//!
//! A uniform grid hashed by cell: every face's bounding box, inflated by its reach (the
//! penetration depth limit plus the Verlet margin), is entered in every cell it
//! overlaps; a node looks only in its own cell and keeps the faces whose inflated box
//! holds it. The cell edge is the mean inflated box extent, so a face covers a few cells
//! and a cell holds a few faces: the cost grows linearly with the number of faces (plus
//! one sort of the (cell, face) entries).
//!
//! Cells are keyed by a hash of their integer coordinates; a collision only adds faces
//! that the box test then drops. Entries are sorted and deduplicated, so every node's
//! candidate list is in ascending face order whatever the number of threads.

use crate::model::Csr;
use rayon::prelude::*;

/// Axis-aligned box \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// Lower corner \[m\].
    pub lo: [f64; 3],
    /// Upper corner \[m\].
    pub hi: [f64; 3],
}

impl Aabb {
    /// Box of a triangle's corners, inflated by `reach` \[m\] on every side.
    #[inline]
    pub fn of_triangle(p: &[[f64; 3]; 3], reach: f64) -> Aabb {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for q in p {
            for k in 0..3 {
                lo[k] = lo[k].min(q[k]);
                hi[k] = hi[k].max(q[k]);
            }
        }
        Aabb {
            lo: lo.map(|v| v - reach),
            hi: hi.map(|v| v + reach),
        }
    }
    /// Does the box hold point `p` (boundary included)?
    #[inline]
    pub fn contains(&self, p: &[f64; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.lo[k] && p[k] <= self.hi[k])
    }
}

#[inline]
fn cell_key(c: [i64; 3]) -> u64 {
    // Large odd multipliers (Teschner et al. 2003 style spatial hash, 64 bit).
    (c[0] as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ (c[1] as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
        ^ (c[2] as u64).wrapping_mul(0x1656_67B1_9E37_79F9)
}

#[inline]
fn cell_of(p: &[f64; 3], inv: f64) -> [i64; 3] {
    [0, 1, 2].map(|k| (p[k] * inv).floor() as i64)
}

/// Most cells one face may be entered in; a face larger than this many cells (a mesh
/// with very uneven faces) widens the search to the whole face list for that face.
const MAX_CELLS_PER_FACE: i64 = 4096;

/// Candidate faces of every point: `out.of(i)` lists, ascending, the faces `f` whose box
/// `boxes[f]` holds `points[i]`, for the points with `active[i]`, and for which
/// `keep(i, f)` holds (the caller's exclusion rule). Inactive points get empty lists.
/// Lengths in metres; O(F + P) plus a sort of the entries.
pub fn candidates<K>(points: &[[f64; 3]], active: &[bool], boxes: &[Aabb], keep: K) -> Csr
where
    K: Fn(usize, usize) -> bool + Sync,
{
    let np = points.len();
    if boxes.is_empty() {
        return Csr {
            ptr: vec![0; np + 1],
            idx: Vec::new(),
        };
    }
    let mean_extent = boxes
        .iter()
        .map(|b| (0..3).map(|k| b.hi[k] - b.lo[k]).fold(0.0, f64::max))
        .sum::<f64>()
        / boxes.len() as f64;
    let cell = if mean_extent > 0.0 && mean_extent.is_finite() {
        mean_extent
    } else {
        1.0
    };
    let inv = 1.0 / cell;
    // (cell key, face) entries; faces too large for the grid go to `big`.
    let per_face: Vec<(Vec<(u64, u32)>, bool)> = boxes
        .par_iter()
        .enumerate()
        .map(|(f, b)| {
            // Cells per axis, counted in f64 (no overflow for far or non-finite boxes).
            let span: f64 = (0..3)
                .map(|k| (b.hi[k] * inv).floor() - (b.lo[k] * inv).floor() + 1.0)
                .product();
            if !(span.is_finite() && span >= 1.0 && span <= MAX_CELLS_PER_FACE as f64) {
                return (Vec::new(), true);
            }
            let (lo, hi) = (cell_of(&b.lo, inv), cell_of(&b.hi, inv));
            let n: i64 = (0..3).map(|k| hi[k] - lo[k] + 1).product();
            let mut v = Vec::with_capacity(n as usize);
            for i in lo[0]..=hi[0] {
                for j in lo[1]..=hi[1] {
                    for k in lo[2]..=hi[2] {
                        v.push((cell_key([i, j, k]), f as u32));
                    }
                }
            }
            (v, false)
        })
        .collect();
    let big: Vec<u32> = per_face
        .iter()
        .enumerate()
        .filter(|(_, (_, b))| *b)
        .map(|(f, _)| f as u32)
        .collect();
    let mut entries: Vec<(u64, u32)> = per_face.into_iter().flat_map(|(v, _)| v).collect();
    entries.par_sort_unstable();
    entries.dedup();
    let lists: Vec<Vec<u32>> = (0..np)
        .into_par_iter()
        .with_min_len(256)
        .map(|i| {
            if !active[i] {
                return Vec::new();
            }
            let p = &points[i];
            let key = cell_key(cell_of(p, inv));
            let start = entries.partition_point(|e| e.0 < key);
            let mut out: Vec<u32> = entries[start..]
                .iter()
                .take_while(|e| e.0 == key)
                .map(|e| e.1)
                .chain(big.iter().copied())
                .filter(|&f| boxes[f as usize].contains(p) && keep(i, f as usize))
                .collect();
            if !big.is_empty() {
                out.sort_unstable();
                out.dedup();
            }
            out
        })
        .collect();
    let mut ptr = Vec::with_capacity(np + 1);
    ptr.push(0u32);
    let mut total = 0u32;
    for l in &lists {
        total += l.len() as u32;
        ptr.push(total);
    }
    let mut idx = Vec::with_capacity(total as usize);
    for l in lists {
        idx.extend(l);
    }
    Csr { ptr, idx }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The grid finds exactly the (point, box) containments a brute-force double loop
    /// finds, in ascending order, on random triangles and points (pseudo-random, fixed seed).
    #[test]
    fn grid_matches_brute_force() {
        let mut seed: u64 = 12345;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut boxes = Vec::new();
        for _ in 0..300 {
            let c = [rnd(), rnd(), rnd()];
            let s = 0.05 + 0.05 * rnd();
            let tri = [
                c,
                [c[0] + s * rnd(), c[1] + s * rnd(), c[2]],
                [c[0], c[1] + s * rnd(), c[2] + s * rnd()],
            ];
            boxes.push(Aabb::of_triangle(&tri, 0.01));
        }
        // One huge face exercises the fallback list.
        boxes.push(Aabb {
            lo: [-10.0; 3],
            hi: [10.0; 3],
        });
        let pts: Vec<[f64; 3]> = (0..500).map(|_| [rnd(), rnd(), rnd()]).collect();
        let mut active = vec![true; pts.len()];
        active[3] = false;
        let keep = |i: usize, f: usize| (i + f) % 7 != 0;
        let got = candidates(&pts, &active, &boxes, keep);
        for (i, p) in pts.iter().enumerate() {
            let want: Vec<u32> = if active[i] {
                (0..boxes.len())
                    .filter(|&f| boxes[f].contains(p) && keep(i, f))
                    .map(|f| f as u32)
                    .collect()
            } else {
                Vec::new()
            };
            assert_eq!(got.of(i), &want[..], "point {i}");
        }
    }
}
