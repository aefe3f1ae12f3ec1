//! Synthetic scans of known shapes, for tests and benchmarks without a scanner.
//!
//! A shape is given by a level function `g(x)` (negative inside) with a Lipschitz bound `L`
//! (`|g(x) - g(y)| <= L |x - y|`). A voxel whose centre has `|g| > L * half diagonal` lies
//! wholly on one side; the others get the partial-volume grey level, the inside fraction
//! estimated on `n^3` sub-samples. Noise is seeded and reproducible (independent of the
//! number of threads).

use super::volume::{Volume, Voxel};
use crate::mesh::Point;
use rayon::prelude::*;

/// Grey image of a shape: `grey_out + (grey_in - grey_out) * inside fraction` per voxel.
/// `dims` voxels of edge `h` \[m\], origin 0; `g` and `lipschitz` as in the module doc.
pub fn phantom<G: Fn(Point) -> f64 + Sync>(
    dims: [usize; 3],
    h: f64,
    g: G,
    lipschitz: f64,
    subsamples: usize,
    grey_out: f32,
    grey_in: f32,
) -> Volume<f32> {
    let n = subsamples.max(1);
    let half_diag = 0.5 * h * 3f64.sqrt();
    let mut v = Volume::filled(dims, [h; 3], grey_out);
    let [nx, ny, _] = dims;
    v.data
        .par_chunks_mut(nx * ny)
        .enumerate()
        .for_each(|(z, sl)| {
            for y in 0..ny {
                for x in 0..nx {
                    let c = [
                        (x as f64 + 0.5) * h,
                        (y as f64 + 0.5) * h,
                        (z as f64 + 0.5) * h,
                    ];
                    let gc = g(c);
                    let frac = if gc > lipschitz * half_diag {
                        0.0
                    } else if gc < -lipschitz * half_diag {
                        1.0
                    } else {
                        let mut inside = 0usize;
                        for k in 0..n {
                            for j in 0..n {
                                for i in 0..n {
                                    let p = [
                                        (x as f64 + (i as f64 + 0.5) / n as f64) * h,
                                        (y as f64 + (j as f64 + 0.5) / n as f64) * h,
                                        (z as f64 + (k as f64 + 0.5) / n as f64) * h,
                                    ];
                                    if g(p) < 0.0 {
                                        inside += 1;
                                    }
                                }
                            }
                        }
                        inside as f64 / (n * n * n) as f64
                    };
                    sl[x + nx * y] = grey_out + (grey_in - grey_out) * frac as f32;
                }
            }
        });
    v
}

/// Level function and Lipschitz bound of the ellipsoid with centre `c` \[m\], semi-axes `a`
/// \[m\] along the unit directions `axes[0..3]` (orthonormal rows):
/// `g(x) = |(axes (x - c)) / a| - 1`, `L = 1 / min(a)`.
pub fn ellipsoid(
    c: Point,
    a: [f64; 3],
    axes: [[f64; 3]; 3],
) -> (impl Fn(Point) -> f64 + Sync, f64) {
    let g = move |p: Point| {
        let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let q: [f64; 3] = std::array::from_fn(|i| {
            (axes[i][0] * d[0] + axes[i][1] * d[1] + axes[i][2] * d[2]) / a[i]
        });
        (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt() - 1.0
    };
    (g, 1.0 / a[0].min(a[1]).min(a[2]))
}

/// SplitMix64: a small, well-mixed, seedable generator.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    fn uniform(&mut self) -> f64 {
        ((self.next() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

fn slice_rng(seed: u64, z: usize) -> SplitMix {
    let mut r = SplitMix(seed ^ (z as u64).wrapping_mul(0xD1B5_4A32_D192_ED03));
    r.next();
    r
}

/// Add Gaussian noise of standard deviation `sigma` (grey units), seeded.
pub fn add_gaussian_noise(v: &mut Volume<f32>, sigma: f64, seed: u64) {
    let s = v.slice_len().max(1);
    v.data.par_chunks_mut(s).enumerate().for_each(|(z, sl)| {
        let mut r = slice_rng(seed, z);
        for x in sl {
            *x += (sigma * r.normal()) as f32;
        }
    });
}

/// Replace a fraction `p` of the voxels by `low` or `high` (half each): salt-and-pepper
/// impulse noise, the kind a median filter removes. Seeded.
pub fn add_impulse_noise(v: &mut Volume<f32>, p: f64, low: f32, high: f32, seed: u64) {
    let s = v.slice_len().max(1);
    v.data.par_chunks_mut(s).enumerate().for_each(|(z, sl)| {
        let mut r = slice_rng(seed ^ 0x5EED, z);
        for x in sl {
            let u = r.uniform();
            if u < 0.5 * p {
                *x = low;
            } else if u < p {
                *x = high;
            }
        }
    });
}

/// Round and clamp to an integer grey type (`u8`, `u16`).
pub fn quantise<T: Voxel>(v: &Volume<f32>) -> Volume<T> {
    v.map(|x| T::from_f64(x as f64))
}
