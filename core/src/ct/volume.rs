//! Voxel volumes: flat storage with `x` fastest, dimensions and voxel size.
//!
//! A voxel `(i, j, k)` is the box `origin + [i, i+1] * h_x` (and likewise in `y`, `z`); its
//! centre is `origin + (i + 0.5) * h`. Lengths are metres.

use crate::error::{Error, Result};
use crate::mesh::Point;
use std::path::{Path, PathBuf};

/// A scalar voxel type the pipeline reads and filters (`u8`, `u16`, `f32`).
pub trait Voxel: Copy + Default + PartialOrd + Send + Sync + 'static {
    /// Type name as written in raw headers and messages.
    const NAME: &'static str;
    /// `true` for integer grey levels (Otsu uses one histogram bin per level).
    const INTEGER: bool;
    /// Bytes per sample.
    const BYTES: usize;
    /// The value as `f64` (grey units).
    fn to_f64(self) -> f64;
    /// The nearest representable value, clamped to the type's range (NaN maps to 0).
    fn from_f64(v: f64) -> Self;
    /// Wrap a volume of this type in [`VoxelData`].
    fn into_data(v: Volume<Self>) -> VoxelData;
}

impl Voxel for u8 {
    const NAME: &'static str = "u8";
    const INTEGER: bool = true;
    const BYTES: usize = 1;
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline]
    fn from_f64(v: f64) -> Self {
        v.round().clamp(0.0, 255.0) as u8
    }
    fn into_data(v: Volume<Self>) -> VoxelData {
        VoxelData::U8(v)
    }
}

impl Voxel for u16 {
    const NAME: &'static str = "u16";
    const INTEGER: bool = true;
    const BYTES: usize = 2;
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline]
    fn from_f64(v: f64) -> Self {
        v.round().clamp(0.0, 65535.0) as u16
    }
    fn into_data(v: Volume<Self>) -> VoxelData {
        VoxelData::U16(v)
    }
}

impl Voxel for f32 {
    const NAME: &'static str = "f32";
    const INTEGER: bool = false;
    const BYTES: usize = 4;
    #[inline]
    fn to_f64(self) -> f64 {
        self as f64
    }
    #[inline]
    fn from_f64(v: f64) -> Self {
        if v.is_nan() {
            0.0
        } else {
            v as f32
        }
    }
    fn into_data(v: Volume<Self>) -> VoxelData {
        VoxelData::F32(v)
    }
}

/// A 3D image: `data[x + nx * (y + ny * z)]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Volume<T> {
    /// Number of voxels along `x`, `y`, `z`.
    pub dims: [usize; 3],
    /// Voxel edge lengths along `x`, `y`, `z` \[m\].
    pub voxel_size: [f64; 3],
    /// Position of the outer corner of voxel `(0, 0, 0)` \[m\].
    pub origin: Point,
    /// Samples, `x` fastest, then `y`, then `z` (one slice per `z`).
    pub data: Vec<T>,
    /// The file or folder the data came from (named in error messages; empty if synthetic).
    pub source: PathBuf,
}

impl<T: Copy> Volume<T> {
    /// A volume of `dims` voxels of edge `voxel_size` \[m\], every sample `value`, origin 0.
    pub fn filled(dims: [usize; 3], voxel_size: [f64; 3], value: T) -> Self {
        Volume {
            dims,
            voxel_size,
            origin: [0.0; 3],
            data: vec![value; dims[0] * dims[1] * dims[2]],
            source: PathBuf::new(),
        }
    }

    /// Wrap `data` (x fastest); fails unless `data.len() == nx * ny * nz` and the voxel size
    /// \[m\] is finite and positive.
    pub fn from_data(
        dims: [usize; 3],
        voxel_size: [f64; 3],
        data: Vec<T>,
        source: impl Into<PathBuf>,
    ) -> Result<Self> {
        let source = source.into();
        check_voxel_size(&source, voxel_size)?;
        let n = dims[0] * dims[1] * dims[2];
        if data.len() != n {
            return Err(Error::mesh(
                &source,
                None,
                format!(
                    "{} samples, expected {} x {} x {} = {n}",
                    data.len(),
                    dims[0],
                    dims[1],
                    dims[2]
                ),
            ));
        }
        Ok(Volume {
            dims,
            voxel_size,
            origin: [0.0; 3],
            data,
            source,
        })
    }

    /// Number of voxels.
    #[inline]
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// `true` when the volume has no voxel.
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Flat index of voxel `(x, y, z)`.
    #[inline]
    pub fn index(&self, x: usize, y: usize, z: usize) -> usize {
        x + self.dims[0] * (y + self.dims[1] * z)
    }

    /// Sample at voxel `(x, y, z)` (panics if out of range: callers check bounds).
    #[inline]
    pub fn get(&self, x: usize, y: usize, z: usize) -> T {
        self.data[self.index(x, y, z)]
    }

    /// Voxels per slice (`nx * ny`).
    #[inline]
    pub fn slice_len(&self) -> usize {
        self.dims[0] * self.dims[1]
    }

    /// Samples of slice `z` (x fastest).
    pub fn slice(&self, z: usize) -> &[T] {
        let s = self.slice_len();
        &self.data[z * s..(z + 1) * s]
    }

    /// Volume of one voxel [m^3].
    pub fn voxel_volume(&self) -> f64 {
        self.voxel_size[0] * self.voxel_size[1] * self.voxel_size[2]
    }

    /// Centre of voxel `(x, y, z)` \[m\].
    pub fn voxel_centre(&self, x: usize, y: usize, z: usize) -> Point {
        let h = self.voxel_size;
        [
            self.origin[0] + (x as f64 + 0.5) * h[0],
            self.origin[1] + (y as f64 + 0.5) * h[1],
            self.origin[2] + (z as f64 + 0.5) * h[2],
        ]
    }

    /// The same geometry with every sample mapped by `f`.
    pub fn map<U: Copy + Send, F: Fn(T) -> U + Sync>(&self, f: F) -> Volume<U>
    where
        T: Sync,
    {
        use rayon::prelude::*;
        Volume {
            dims: self.dims,
            voxel_size: self.voxel_size,
            origin: self.origin,
            data: self.data.par_iter().map(|&v| f(v)).collect(),
            source: self.source.clone(),
        }
    }
}

impl<T: Voxel> Volume<T> {
    /// Smallest and largest sample (grey units); `(0, 0)` for an empty volume.
    pub fn range(&self) -> (f64, f64) {
        use rayon::prelude::*;
        let r = self
            .data
            .par_chunks(1 << 16)
            .map(|c| {
                c.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                        let v = v.to_f64();
                        (lo.min(v), hi.max(v))
                    })
            })
            .reduce(
                || (f64::INFINITY, f64::NEG_INFINITY),
                |a, b| (a.0.min(b.0), a.1.max(b.1)),
            );
        if r.0 > r.1 {
            (0.0, 0.0)
        } else {
            r
        }
    }
}

/// A volume as read from a file, in the type the file stores.
#[derive(Debug, Clone, PartialEq)]
pub enum VoxelData {
    /// 8-bit greyscale.
    U8(Volume<u8>),
    /// 16-bit greyscale.
    U16(Volume<u16>),
    /// 32-bit float.
    F32(Volume<f32>),
}

impl VoxelData {
    /// Dimensions in voxels.
    pub fn dims(&self) -> [usize; 3] {
        match self {
            VoxelData::U8(v) => v.dims,
            VoxelData::U16(v) => v.dims,
            VoxelData::F32(v) => v.dims,
        }
    }

    /// Type name (`u8`, `u16`, `f32`).
    pub fn type_name(&self) -> &'static str {
        match self {
            VoxelData::U8(_) => u8::NAME,
            VoxelData::U16(_) => u16::NAME,
            VoxelData::F32(_) => f32::NAME,
        }
    }

    /// Set the voxel size \[m\] of the contained volume.
    pub fn set_voxel_size(&mut self, h: [f64; 3]) {
        match self {
            VoxelData::U8(v) => v.voxel_size = h,
            VoxelData::U16(v) => v.voxel_size = h,
            VoxelData::F32(v) => v.voxel_size = h,
        }
    }
}

/// Check that every voxel edge \[m\] is finite and positive.
pub(crate) fn check_voxel_size(source: &Path, h: [f64; 3]) -> Result<()> {
    if h.iter().all(|v| v.is_finite() && *v > 0.0) {
        Ok(())
    } else {
        Err(Error::mesh(
            source,
            None,
            format!("voxel size {h:?} m: every edge must be a finite length > 0"),
        ))
    }
}

/// Metres per unit for a length unit name: `m`, `cm`, `mm`, `um` (or `µm`, `micron`), `nm`;
/// `None` for anything else.
pub fn length_unit(unit: &str) -> Option<f64> {
    match unit.trim() {
        "m" => Some(1.0),
        "cm" => Some(1e-2),
        "mm" => Some(1e-3),
        "um" | "µm" | "μm" | "micron" | "microns" => Some(1e-6),
        "nm" => Some(1e-9),
        _ => None,
    }
}

/// Parse a length such as `"3.3 um"`, `"0.01mm"` or `"2e-6 m"` into metres.
/// A bare number is rejected: the unit must be explicit.
pub fn parse_length(text: &str) -> std::result::Result<f64, String> {
    let t = text.trim();
    let split = t
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | '+' | 'e' | 'E')))
        .unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let value: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("`{text}`: expected a number followed by a unit (m, mm, um, nm)"))?;
    let factor = length_unit(unit).ok_or_else(|| {
        format!(
            "`{text}`: unknown or missing length unit `{}` (use m, mm, um or nm)",
            unit.trim()
        )
    })?;
    let v = value * factor;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("`{text}`: a voxel size must be > 0"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_parse_with_units() {
        assert!((parse_length("3.3 um").unwrap() - 3.3e-6).abs() < 1e-18);
        assert!((parse_length("0.01mm").unwrap() - 1e-5).abs() < 1e-18);
        assert!((parse_length("2e-6 m").unwrap() - 2e-6).abs() < 1e-18);
        assert!(parse_length("3.3").is_err());
        assert!(parse_length("3.3 furlong").is_err());
        assert!(parse_length("-1 mm").is_err());
    }

    #[test]
    fn from_data_checks_length() {
        assert!(Volume::from_data([2, 2, 2], [1.0; 3], vec![0u8; 7], "x").is_err());
        assert!(Volume::from_data([2, 2, 2], [0.0, 1.0, 1.0], vec![0u8; 8], "x").is_err());
        let v = Volume::from_data([2, 3, 4], [1.0; 3], (0..24u8).collect(), "x").unwrap();
        assert_eq!(v.get(1, 2, 3), 23);
        assert_eq!(v.slice(1), &[6, 7, 8, 9, 10, 11]);
    }
}
