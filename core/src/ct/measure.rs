//! Volume, centroid and second moments of a grain, from its voxels or its closed surface,
//! and the principal dimensions of the equivalent ellipsoid.

use super::volume::Volume;
use crate::mesh::{Point, SurfaceMesh};
use rayon::prelude::*;

/// Zeroth, first and second moments of a solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moments {
    /// Volume [m^3].
    pub volume: f64,
    /// Centroid (the mass centre at uniform density) \[m\].
    pub centroid: Point,
    /// `(1/V) ∫ (x - c)(x - c)^T dV` [m^2].
    pub covariance: [[f64; 3]; 3],
}

impl Moments {
    /// Full axis lengths \[m\] of the solid ellipsoid with the same second moments, longest
    /// first, and the unit axis directions (`axes[i]` goes with `lengths[i]`).
    ///
    /// A solid ellipsoid of semi-axes `a_i` has covariance eigenvalues `a_i^2 / 5`, so the
    /// lengths are `2 sqrt(5 λ_i)`: exact for an ellipsoid, a standard size measure otherwise.
    pub fn principal_dimensions(&self) -> ([f64; 3], [[f64; 3]; 3]) {
        let c = nalgebra::Matrix3::from_fn(|i, j| self.covariance[i][j]);
        let eig = c.symmetric_eigen();
        let mut idx = [0usize, 1, 2];
        idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let lengths = idx.map(|i| 2.0 * (5.0 * eig.eigenvalues[i].max(0.0)).sqrt());
        let axes = idx.map(|i| {
            let v = eig.eigenvectors.column(i);
            [v[0], v[1], v[2]]
        });
        (lengths, axes)
    }

    /// Inertia tensor about the centroid [kg m^2] at uniform `density` [kg/m^3]:
    /// `ρ V (tr(C) I - C)`.
    pub fn inertia(&self, density: f64) -> [[f64; 3]; 3] {
        let c = &self.covariance;
        let tr = c[0][0] + c[1][1] + c[2][2];
        let m = density * self.volume;
        std::array::from_fn(|i| {
            std::array::from_fn(|j| m * (if i == j { tr } else { 0.0 } - c[i][j]))
        })
    }
}

/// Raw sums `[V, ∫x, ∫y, ∫z, ∫xx, ∫yy, ∫zz, ∫xy, ∫xz, ∫yz]` to moments.
fn from_sums(s: [f64; 10], shift: Point) -> Moments {
    let v = s[0];
    if v == 0.0 {
        return Moments {
            volume: 0.0,
            centroid: shift,
            covariance: [[0.0; 3]; 3],
        };
    }
    let c = [s[1] / v, s[2] / v, s[3] / v];
    let m = [[s[4], s[7], s[8]], [s[7], s[5], s[9]], [s[8], s[9], s[6]]];
    let covariance = std::array::from_fn(|i| std::array::from_fn(|j| m[i][j] / v - c[i] * c[j]));
    Moments {
        volume: v,
        centroid: [c[0] + shift[0], c[1] + shift[1], c[2] + shift[2]],
        covariance,
    }
}

fn add(a: [f64; 10], b: [f64; 10]) -> [f64; 10] {
    std::array::from_fn(|i| a[i] + b[i])
}

/// Moments of the solid enclosed by a closed, outward-oriented surface \[m\], by the divergence
/// theorem: a signed tet from a reference point to each triangle. The volume is negative if
/// the triangles face inward.
pub fn surface_moments(s: &SurfaceMesh) -> Moments {
    // Reference point: the mean vertex, to keep the sums well conditioned.
    let n = s.points.len().max(1) as f64;
    let mut o = [0.0; 3];
    for p in &s.points {
        for k in 0..3 {
            o[k] += p[k] / n;
        }
    }
    let sums = s
        .triangles
        .par_iter()
        .fold(
            || [0.0f64; 10],
            |mut acc, t| {
                let [a, b, c] = t.map(|i| crate::mesh::sub(&s.points[i], &o));
                let v = crate::mesh::dot(&a, &crate::mesh::cross(&b, &c)) / 6.0;
                let sm = [a[0] + b[0] + c[0], a[1] + b[1] + c[1], a[2] + b[2] + c[2]];
                acc[0] += v;
                for k in 0..3 {
                    acc[1 + k] += v * sm[k] / 4.0;
                }
                // ∫ x_i x_j over the tet (0, a, b, c) = V/20 (Σ p_i p_j + s_i s_j).
                let q =
                    |i: usize, j: usize| a[i] * a[j] + b[i] * b[j] + c[i] * c[j] + sm[i] * sm[j];
                acc[4] += v / 20.0 * q(0, 0);
                acc[5] += v / 20.0 * q(1, 1);
                acc[6] += v / 20.0 * q(2, 2);
                acc[7] += v / 20.0 * q(0, 1);
                acc[8] += v / 20.0 * q(0, 2);
                acc[9] += v / 20.0 * q(1, 2);
                acc
            },
        )
        .reduce(|| [0.0; 10], add);
    from_sums(sums, o)
}

/// Moments of the `true` voxels of `mask` \[m\], each voxel a uniform box (its own second
/// moment `h^2 / 12` per axis included).
pub fn voxel_moments(mask: &Volume<bool>) -> Moments {
    let [nx, ny, _] = mask.dims;
    let h = mask.voxel_size;
    let dv = mask.voxel_volume();
    if mask.is_empty() {
        return from_sums([0.0; 10], mask.origin);
    }
    // Sums in voxel-centre coordinates relative to the mask origin, scaled at the end.
    let sums = mask
        .data
        .par_chunks(nx * ny)
        .enumerate()
        .fold(
            || [0.0f64; 10],
            |mut acc, (z, sl)| {
                for y in 0..ny {
                    for (x, &b) in sl[y * nx..(y + 1) * nx].iter().enumerate() {
                        if b {
                            let p = [
                                (x as f64 + 0.5) * h[0],
                                (y as f64 + 0.5) * h[1],
                                (z as f64 + 0.5) * h[2],
                            ];
                            acc[0] += 1.0;
                            acc[1] += p[0];
                            acc[2] += p[1];
                            acc[3] += p[2];
                            acc[4] += p[0] * p[0];
                            acc[5] += p[1] * p[1];
                            acc[6] += p[2] * p[2];
                            acc[7] += p[0] * p[1];
                            acc[8] += p[0] * p[2];
                            acc[9] += p[1] * p[2];
                        }
                    }
                }
                acc
            },
        )
        .reduce(|| [0.0; 10], add);
    let count = sums[0];
    let mut s: [f64; 10] = std::array::from_fn(|i| sums[i] * dv);
    for k in 0..3 {
        s[4 + k] += count * dv * h[k] * h[k] / 12.0;
    }
    from_sums(s, mask.origin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_moments_from_voxels_and_from_a_surface_agree_with_closed_forms() {
        // 4 x 2 x 1 voxels of 1 mm: a box 4 x 2 x 1 mm, covariance diag(L^2 / 12).
        let mut m = Volume::filled([4, 2, 1], [1e-3; 3], true);
        m.origin = [1.0, 0.0, 0.0];
        let mo = voxel_moments(&m);
        assert!((mo.volume - 8e-9).abs() < 1e-20);
        assert!((mo.centroid[0] - 1.002).abs() < 1e-12);
        for (k, l) in [4e-3, 2e-3, 1e-3].iter().enumerate() {
            assert!((mo.covariance[k][k] - l * l / 12.0).abs() < 1e-15);
        }
        // The unit cube as 12 outward triangles.
        let p = (0..8)
            .map(|c| [(c & 1) as f64, (c >> 1 & 1) as f64, (c >> 2 & 1) as f64])
            .collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        let s = SurfaceMesh {
            points: p,
            triangles: t,
        };
        assert!(crate::io::surface_report(&s).is_watertight());
        let ms = surface_moments(&s);
        assert!((ms.volume - 1.0).abs() < 1e-12);
        assert!(ms.centroid.iter().all(|c| (c - 0.5).abs() < 1e-12));
        assert!((ms.covariance[0][0] - 1.0 / 12.0).abs() < 1e-12);
        assert!(ms.covariance[0][1].abs() < 1e-12);
        let mut open = s.clone();
        open.triangles.pop();
        assert!(!crate::io::surface_report(&open).is_watertight());
    }
}
