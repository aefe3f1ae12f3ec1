//! Median filtering: per slice (2D, the usual choice for CT slices) or in 3D.
//!
//! The window is the square (2D) or cube (3D) of half-width `radius` voxels; at the image
//! border the nearest edge voxel is repeated. A median removes isolated outliers (impulse
//! noise, ring specks) while keeping edges where they are.

use super::volume::{Volume, Voxel};
use rayon::prelude::*;
use std::cmp::Ordering;

/// Which median filter to apply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Median {
    /// No filtering.
    None,
    /// `(2r+1) x (2r+1)` window in every slice, slices independent.
    Slice { radius: usize },
    /// `(2r+1)^3` window.
    Volume { radius: usize },
}

#[inline]
fn cmp<T: PartialOrd>(a: &T, b: &T) -> Ordering {
    a.partial_cmp(b).unwrap_or(Ordering::Equal)
}

/// Clamped neighbour index table: `idx[o][i] = clamp(i + o - r, 0, n - 1)`.
fn clamped(n: usize, r: usize) -> Vec<Vec<usize>> {
    (0..=2 * r)
        .map(|o| {
            (0..n)
                .map(|i| (i + o).saturating_sub(r).min(n - 1))
                .collect()
        })
        .collect()
}

/// Median-filter `vol` (grey units unchanged). Slices are processed in parallel.
pub fn median_filter<T: Voxel>(vol: &Volume<T>, mode: Median) -> Volume<T> {
    let (r, rz) = match mode {
        Median::None => return vol.clone(),
        Median::Slice { radius } => (radius, 0),
        Median::Volume { radius } => (radius, radius),
    };
    if r == 0 || vol.is_empty() {
        return vol.clone();
    }
    let [nx, ny, nz] = vol.dims;
    let xs = clamped(nx, r);
    let ys = clamped(ny, r);
    let zs = clamped(nz, rz);
    let win = (2 * r + 1) * (2 * r + 1) * (2 * rz + 1);
    let mid = win / 2;
    let mut out = vol.clone();
    let s = nx * ny;
    out.data
        .par_chunks_mut(s)
        .enumerate()
        .for_each(|(z, slice_out)| {
            let mut buf: Vec<T> = Vec::with_capacity(win);
            for y in 0..ny {
                for x in 0..nx {
                    buf.clear();
                    for zi in &zs {
                        let base_z = zi[z] * s;
                        for yi in &ys {
                            let base = base_z + yi[y] * nx;
                            for xi in &xs {
                                buf.push(vol.data[base + xi[x]]);
                            }
                        }
                    }
                    let (_, m, _) = buf.select_nth_unstable_by(mid, cmp);
                    slice_out[x + nx * y] = *m;
                }
            }
        });
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removes_an_isolated_spike_and_keeps_a_step() {
        // 5x5x1 image: left half 10, right half 200, one spike of 255 in the left half.
        let mut v = Volume::filled([6, 5, 1], [1.0; 3], 10u8);
        for y in 0..5 {
            for x in 3..6 {
                let i = v.index(x, y, 0);
                v.data[i] = 200;
            }
        }
        let i = v.index(1, 2, 0);
        v.data[i] = 255;
        let f = median_filter(&v, Median::Slice { radius: 1 });
        // The spike is one of nine values: the median is the background.
        assert_eq!(f.get(1, 2, 0), 10);
        // A straight step stays where it was (each side keeps a 6/9 majority of its own value).
        for y in 0..5 {
            assert_eq!(f.get(2, y, 0), 10);
            assert_eq!(f.get(3, y, 0), 200);
        }
    }
}
