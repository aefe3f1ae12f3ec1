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
    if r == 1 && rz == 0 {
        return median3x3(vol);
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

#[inline]
fn lo<T: PartialOrd + Copy>(a: T, b: T) -> T {
    if b < a {
        b
    } else {
        a
    }
}

#[inline]
fn hi<T: PartialOrd + Copy>(a: T, b: T) -> T {
    if b > a {
        b
    } else {
        a
    }
}

/// Median of three.
#[inline]
fn med3<T: PartialOrd + Copy>(a: T, b: T, c: T) -> T {
    hi(lo(a, b), lo(hi(a, b), c))
}

/// The 3x3 per-slice median by sorted columns: each column triple is sorted once, and the
/// median of nine is `med3(max of the minima, med of the medians, min of the maxima)`
/// over the three columns (the classic decomposition, exact for any values).
fn median3x3<T: Voxel>(vol: &Volume<T>) -> Volume<T> {
    let [nx, ny, _] = vol.dims;
    let s = nx * ny;
    let mut out = vol.clone();
    out.data
        .par_chunks_mut(s)
        .zip(vol.data.par_chunks(s))
        .for_each(|(o, sl)| {
            let mut cols: Vec<[T; 3]> = vec![[T::default(); 3]; nx];
            for y in 0..ny {
                let (ya, yc) = (y.saturating_sub(1), (y + 1).min(ny - 1));
                let (ra, rb, rc) = (
                    &sl[ya * nx..(ya + 1) * nx],
                    &sl[y * nx..(y + 1) * nx],
                    &sl[yc * nx..(yc + 1) * nx],
                );
                for x in 0..nx {
                    let (a, b, c) = (ra[x], rb[x], rc[x]);
                    let (l, h) = (lo(a, b), hi(a, b));
                    let m = lo(h, c);
                    cols[x] = [lo(l, m), hi(l, m), hi(h, c)];
                }
                let orow = &mut o[y * nx..(y + 1) * nx];
                for (x, v) in orow.iter_mut().enumerate() {
                    let (p, n) = (&cols[x.saturating_sub(1)], &cols[(x + 1).min(nx - 1)]);
                    let q = &cols[x];
                    let max_lo = hi(hi(p[0], q[0]), n[0]);
                    let med_mid = med3(p[1], q[1], n[1]);
                    let min_hi = lo(lo(p[2], q[2]), n[2]);
                    *v = med3(max_lo, med_mid, min_hi);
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
        // The sorted-column fast path agrees with selection on random data.
        let mut state = 12345u32;
        let mut rnd = Volume::filled([17, 9, 3], [1.0; 3], 0u8);
        for v in &mut rnd.data {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            *v = (state >> 24) as u8;
        }
        let fast = median_filter(&rnd, Median::Slice { radius: 1 });
        for z in 0..3 {
            for y in 0..9usize {
                for x in 0..17usize {
                    let mut w = Vec::new();
                    for dy in [-1i64, 0, 1] {
                        for dx in [-1i64, 0, 1] {
                            let xi = (x as i64 + dx).clamp(0, 16) as usize;
                            let yi = (y as i64 + dy).clamp(0, 8) as usize;
                            w.push(rnd.get(xi, yi, z));
                        }
                    }
                    w.sort();
                    assert_eq!(fast.get(x, y, z), w[4], "at {x} {y} {z}");
                }
            }
        }
        // A straight step stays where it was (each side keeps a 6/9 majority of its own value).
        for y in 0..5 {
            assert_eq!(f.get(2, y, 0), 10);
            assert_eq!(f.get(3, y, 0), 200);
        }
    }

    #[test]
    fn wider_and_3d_windows_match_brute_force() {
        let mut state = 777u32;
        let mut v = Volume::filled([9, 7, 5], [1.0; 3], 0u16);
        for x in &mut v.data {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            *x = (state >> 16) as u16;
        }
        let [nx, ny, nz] = v.dims;
        for (mode, r, rz) in [
            (Median::Slice { radius: 2 }, 2i64, 0i64),
            (Median::Volume { radius: 1 }, 1, 1),
        ] {
            let f = median_filter(&v, mode);
            for z in 0..nz {
                for y in 0..ny {
                    for x in 0..nx {
                        let mut w = Vec::new();
                        for dz in -rz..=rz {
                            for dy in -r..=r {
                                for dx in -r..=r {
                                    let c = |p: usize, d: i64, n: usize| {
                                        (p as i64 + d).clamp(0, n as i64 - 1) as usize
                                    };
                                    w.push(v.get(c(x, dx, nx), c(y, dy, ny), c(z, dz, nz)));
                                }
                            }
                        }
                        w.sort();
                        assert_eq!(f.get(x, y, z), w[w.len() / 2], "{mode:?} at {x} {y} {z}");
                    }
                }
            }
        }
    }
}
