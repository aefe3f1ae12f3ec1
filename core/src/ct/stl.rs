//! Binary STL export of a triangle surface.

use crate::error::Result;
use crate::io::atomic_write_with;
use crate::mesh::SurfaceMesh;
use std::path::Path;

/// Write `s` as binary STL at `path`, coordinates multiplied by `scale` (1 keeps metres;
/// 1e3 writes millimetres, which most STL viewers assume). Facet normals are computed from
/// the vertex order (counter-clockwise seen from outside).
pub fn write_stl(s: &SurfaceMesh, path: &Path, scale: f64) -> Result<()> {
    atomic_write_with(path, |w| {
        let mut header = [0u8; 80];
        let text = format!("fdem CT surface, coordinates x {scale:e} m");
        let n = text.len().min(80);
        header[..n].copy_from_slice(&text.as_bytes()[..n]);
        w.write_all(&header)?;
        let count = u32::try_from(s.triangles.len()).map_err(|_| {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "more than 2^32 triangles")
        })?;
        w.write_all(&count.to_le_bytes())?;
        let mut rec = [0u8; 50];
        for t in &s.triangles {
            let p = t.map(|i| s.points[i].map(|c| c * scale));
            let nrm = crate::mesh::cross(
                &crate::mesh::sub(&p[1], &p[0]),
                &crate::mesh::sub(&p[2], &p[0]),
            );
            let l = crate::mesh::norm(&nrm);
            let nrm = if l > 0.0 {
                nrm.map(|c| c / l)
            } else {
                [0.0; 3]
            };
            let vals = [nrm, p[0], p[1], p[2]];
            for (k, v) in vals.iter().flatten().enumerate() {
                rec[4 * k..4 * k + 4].copy_from_slice(&(*v as f32).to_le_bytes());
            }
            w.write_all(&rec)?;
        }
        Ok(())
    })
}
