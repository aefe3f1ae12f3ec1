//! Structured tet meshes of boxes: every hexahedral cell split into 6 tets around its
//! main diagonal (Kuhn subdivision), which tiles conformingly across cells.

use super::TetMesh;

/// A box `[lo, hi]` with `n` cells per axis, `6 n_x n_y n_z` positive tets.
pub fn box_mesh(lo: [f64; 3], hi: [f64; 3], n: [usize; 3]) -> TetMesh {
    let [nx, ny, nz] = n;
    let id = |i: usize, j: usize, k: usize| i + (nx + 1) * (j + (ny + 1) * k);
    let mut points = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                points.push([
                    lo[0] + (hi[0] - lo[0]) * i as f64 / nx as f64,
                    lo[1] + (hi[1] - lo[1]) * j as f64 / ny as f64,
                    lo[2] + (hi[2] - lo[2]) * k as f64 / nz as f64,
                ]);
            }
        }
    }
    // Kuhn: the 6 monotone lattice paths from corner 000 to 111.
    const PATHS: [[usize; 3]; 6] = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let mut tets = Vec::with_capacity(6 * nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                for path in PATHS {
                    let mut c = [i, j, k];
                    let mut t = [id(c[0], c[1], c[2]); 4];
                    for (s, &axis) in path.iter().enumerate() {
                        c[axis] += 1;
                        t[s + 1] = id(c[0], c[1], c[2]);
                    }
                    tets.push(t);
                }
            }
        }
    }
    let mut mesh = TetMesh {
        points,
        tets,
        ..Default::default()
    };
    mesh.reorient();
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::topology::Facets;

    /// Volumes are exact (round-off) and the mesh is conforming: the boundary of a
    /// 2x3x4 box has 2 (2*3 + 3*4 + 2*4) * 2 = 104 triangles.
    #[test]
    fn box_is_conforming_and_positive() {
        let m = box_mesh([0.0; 3], [2.0, 3.0, 4.0], [2, 3, 4]);
        assert_eq!(m.tets.len(), 6 * 24);
        assert!((0..m.tets.len()).all(|i| m.volume_of(i) > 0.0));
        assert!((m.volume() - 24.0).abs() < 1e-12);
        let f = Facets::of(&m).unwrap();
        assert_eq!(f.boundary.len(), 2 * (2 * 3 + 3 * 4 + 2 * 4) * 2);
    }
}
