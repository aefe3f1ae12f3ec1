//! Grain surfaces in metres: sphere, ellipsoid and SH grains, all icospheres mapped so that
//! vertex `i` lies along (a map of) icosphere direction `i` about the centre, keeping the
//! antipodal pairs of [`super::icosphere::antipodes`].

use super::icosphere::icosphere;
use super::sh::ShSurface;
use super::synthetic::{synthetic_grain, SyntheticSpectrum};
use crate::error::{Error, Num, Result};
use crate::mesh::SurfaceMesh;
use std::path::Path;

fn check_len(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::Model(format!(
            "`{field}` = {}: must be a finite length > 0 [m]",
            Num(v)
        )))
    }
}

/// Largest accepted subdivision level (1,310,720 triangles).
pub const MAX_SUBDIVISIONS: u32 = 8;

fn check_level(subdivisions: u32) -> Result<()> {
    if subdivisions <= MAX_SUBDIVISIONS {
        Ok(())
    } else {
        Err(Error::Model(format!(
            "`surface_subdivisions` = {subdivisions}: at most {MAX_SUBDIVISIONS} (20*4^k triangles)"
        )))
    }
}

/// Sphere of diameter `diameter` \[m\] about the origin, `20*4^subdivisions` triangles.
pub fn sphere_surface(diameter: f64, subdivisions: u32) -> Result<SurfaceMesh> {
    check_len("diameter", diameter)?;
    check_level(subdivisions)?;
    let mut m = icosphere(subdivisions);
    let r = diameter / 2.0;
    for p in &mut m.points {
        for c in p.iter_mut() {
            *c *= r;
        }
    }
    Ok(m)
}

/// Ellipsoid with principal dimensions (full lengths) `dims` \[m\] along x, y, z about the
/// origin: the icosphere under the linear map `diag(dims/2)`, so every vertex lies exactly on
/// the ellipsoid and antipodal vertices stay antipodal.
pub fn ellipsoid_surface(dims: [f64; 3], subdivisions: u32) -> Result<SurfaceMesh> {
    for (f, v) in ["dimensions[0]", "dimensions[1]", "dimensions[2]"]
        .iter()
        .zip(dims)
    {
        check_len(f, v)?;
    }
    check_level(subdivisions)?;
    let mut m = icosphere(subdivisions);
    for p in &mut m.points {
        for k in 0..3 {
            p[k] *= dims[k] / 2.0;
        }
    }
    Ok(m)
}

/// SH grain from a coefficient file (format in [`super::sh`]).
pub fn sh_file_surface(path: &Path, subdivisions: u32) -> Result<SurfaceMesh> {
    check_level(subdivisions)?;
    let sh = ShSurface::read(path)?;
    let rmin = sh.min_radius(subdivisions.max(4));
    if rmin <= 0.0 {
        return Err(Error::mesh(
            path,
            None,
            format!("the SH surface is not star-shaped about its centre: radius {rmin:e} m <= 0 in some direction"),
        ));
    }
    Ok(sh.surface_mesh(subdivisions))
}

/// Synthetic SH grain from a seed and a spectrum (see [`super::synthetic`]).
pub fn synthetic_surface(
    seed: u64,
    spec: &SyntheticSpectrum,
    subdivisions: u32,
) -> Result<SurfaceMesh> {
    check_level(subdivisions)?;
    Ok(synthetic_grain(seed, spec)?.surface_mesh(subdivisions))
}
