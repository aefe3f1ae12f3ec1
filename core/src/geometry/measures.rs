//! Volume, mass centre, inertia tensor and principal frame of closed surfaces and tet meshes.
//!
//! A closed, outward-oriented surface is split into signed tets `(0, a, b, c)`; by the
//! divergence theorem their sums give the exact moments of the enclosed polyhedron. The
//! second moment of a tet with vertices `x_i` and volume `V` is
//! `∫ x xᵀ dV = V/20 (Σ x_i x_iᵀ + s sᵀ)`, `s = Σ x_i`.

use crate::mesh::{tet_volume, Point, SurfaceMesh, TetMesh};
use nalgebra::{Matrix3, SymmetricEigen, Vector3};
use serde::{Deserialize, Serialize};

/// Mass properties per unit density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MassProperties {
    /// Volume [m^3].
    pub volume: f64,
    /// Centre of mass (centroid) \[m\].
    pub centre: Point,
    /// Inertia tensor about the centre per unit density [m^5]; multiply by the density
    /// [kg/m^3] for kg m^2.
    pub inertia: [[f64; 3]; 3],
}

/// Accumulates volume, first and second moments of signed tets.
#[derive(Default)]
struct Moments {
    v: f64,
    first: [f64; 3],
    second: [[f64; 3]; 3],
}

impl Moments {
    #[inline]
    fn add(&mut self, x: [&Point; 4]) {
        let v = tet_volume(x[0], x[1], x[2], x[3]);
        let mut s = [0.0; 3];
        for p in x {
            for k in 0..3 {
                s[k] += p[k];
            }
        }
        self.v += v;
        for k in 0..3 {
            self.first[k] += v * s[k] / 4.0;
        }
        for j in 0..3 {
            for k in 0..3 {
                let mut acc = s[j] * s[k];
                for p in x {
                    acc += p[j] * p[k];
                }
                self.second[j][k] += v / 20.0 * acc;
            }
        }
    }

    fn finish(self) -> MassProperties {
        let v = self.v;
        let c = if v != 0.0 {
            [self.first[0] / v, self.first[1] / v, self.first[2] / v]
        } else {
            [0.0; 3]
        };
        // Second moment about the centre, then I = tr(C) 1 - C.
        let mut cc = [[0.0; 3]; 3];
        for j in 0..3 {
            for k in 0..3 {
                cc[j][k] = self.second[j][k] - v * c[j] * c[k];
            }
        }
        let tr = cc[0][0] + cc[1][1] + cc[2][2];
        let mut inertia = [[0.0; 3]; 3];
        for j in 0..3 {
            for k in 0..3 {
                inertia[j][k] = if j == k { tr } else { 0.0 } - cc[j][k];
            }
        }
        MassProperties {
            volume: v,
            centre: c,
            inertia,
        }
    }
}

/// Mass properties of the solid enclosed by a closed surface with outward (CCW) triangles.
pub fn surface_mass_properties(surface: &SurfaceMesh) -> MassProperties {
    let o = [0.0; 3];
    let mut m = Moments::default();
    for t in &surface.triangles {
        let p = &surface.points;
        m.add([&o, &p[t[0]], &p[t[1]], &p[t[2]]]);
    }
    m.finish()
}

/// Volume enclosed by a closed outward-oriented surface [m^3].
pub fn surface_volume(surface: &SurfaceMesh) -> f64 {
    let o = [0.0; 3];
    surface
        .triangles
        .iter()
        .map(|t| {
            tet_volume(
                &o,
                &surface.points[t[0]],
                &surface.points[t[1]],
                &surface.points[t[2]],
            )
        })
        .sum()
}

/// Mass properties of a tet mesh (sum over its positively oriented tets).
pub fn tet_mass_properties(mesh: &TetMesh) -> MassProperties {
    let mut m = Moments::default();
    for t in &mesh.tets {
        let p = &mesh.points;
        m.add([&p[t[0]], &p[t[1]], &p[t[2]], &p[t[3]]]);
    }
    m.finish()
}

/// Principal frame of a body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PrincipalFrame {
    /// Unit principal axes, ordered by decreasing extent (long, intermediate, short).
    pub axes: [Point; 3],
    /// Principal dimensions L >= I >= S \[m\]: extents of the vertices along `axes`.
    pub dimensions: [f64; 3],
    /// Principal moments of inertia per unit density about `axes` [m^5].
    pub moments: [f64; 3],
}

/// Principal axes from the inertia tensor and the extents of `points` along them
/// (max minus min of the projections), sorted so that `dimensions[0] >= [1] >= [2]`.
pub fn principal_frame(props: &MassProperties, points: &[Point]) -> PrincipalFrame {
    let m = Matrix3::from_fn(|i, j| props.inertia[i][j]);
    let eig = SymmetricEigen::new(m);
    let mut cols: Vec<(Point, f64, f64)> = (0..3)
        .map(|k| {
            let v: Vector3<f64> = eig.eigenvectors.column(k).into_owned();
            let a = [v[0], v[1], v[2]];
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for p in points {
                let s = a[0] * p[0] + a[1] * p[1] + a[2] * p[2];
                lo = lo.min(s);
                hi = hi.max(s);
            }
            let ext = if points.is_empty() { 0.0 } else { hi - lo };
            (a, ext, eig.eigenvalues[k])
        })
        .collect();
    cols.sort_by(|x, y| y.1.total_cmp(&x.1));
    PrincipalFrame {
        axes: [cols[0].0, cols[1].0, cols[2].0],
        dimensions: [cols[0].1, cols[1].1, cols[2].1],
        moments: [cols[0].2, cols[1].2, cols[2].2],
    }
}
