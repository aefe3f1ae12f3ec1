//! From X-ray CT images to a grain surface.
//!
//! The path, each step a function of its own so callers can stop, inspect or replace any:
//!
//! 1. read voxels: [`read_tiff_stack`] (a folder of slices or one multi-page TIFF, 8/16-bit
//!    greyscale) or [`read_raw`] (raw samples described by a TOML header); the caller gives
//!    the voxel size \[m\] (see [`parse_length`]);
//! 2. [`median_filter`] per slice (or in 3D) against impulse noise;
//! 3. [`binarise`] at a given threshold or [`otsu_threshold`];
//! 4. [`label_components`] (6-connectivity, linear time) and [`select_grains`]: the largest
//!    component, the one holding a given voxel, or every component as its own grain;
//! 5. per grain ([`extract_grain`]): its mask cropped to the bounding box, internal voids
//!    filled ([`fill_voids`], optional), voxel measures ([`voxel_moments`]) and the surface
//!    ([`mask_surface`]: marching tetrahedra on a lightly blurred indicator, closed,
//!    manifold, outward-oriented, in metres).
//!
//! [`process`] runs the whole path; [`write_intermediates`] writes what `fdem ct` shows for
//! inspection (filtered slices, label slices, STL surfaces, a JSON report). Surfaces are
//! checked with [`crate::io::surface_report`] and written with [`crate::io::write_stl`].
//!
//! **Seam for the shape description.** A [`CtGrain`] is the hand-off to shape fitting
//! (spherical harmonics, meshing): `surface` is a closed outward triangle surface \[m\] and
//! `moments.centroid` the mass centre \[m\] about which a radial function is fitted;
//! `moments` also gives the volume and inertia to check a fit against.

mod blur;
mod filter;
mod label;
mod measure;
mod raw;
mod surface;
pub mod synthetic;
mod threshold;
mod tiff_io;
mod volume;

pub use blur::{gaussian_blur, gaussian_kernel};
pub use filter::{median_filter, Median};
pub use label::{fill_voids, label_components, label_value, Component, Labels};
pub use measure::{surface_moments, voxel_moments, Moments};
pub use raw::{parse_raw_header, read_raw, write_raw, RawHeader, RawSample};
pub use surface::{contour_volume, marching_tetrahedra, mask_surface, SurfaceOptions};
pub use threshold::{binarise, otsu_threshold, resolve_threshold, Threshold};
pub use tiff_io::{
    list_slices, read_tiff_folder, read_tiff_multipage, read_tiff_stack, write_tiff_multipage,
    write_tiff_slices, TiffSample,
};
pub use volume::{length_unit, parse_length, Volume, Voxel, VoxelData};

use crate::error::{Error, Result};
use crate::mesh::{Point, SurfaceMesh};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Which components become grains.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GrainSelection {
    /// The component with the most voxels.
    Largest,
    /// The component holding voxel `(x, y, z)` (0-based indices).
    AtVoxel([usize; 3]),
    /// Every component of at least `min_voxels` voxels, each its own grain.
    All {
        /// Smaller components (noise specks) are skipped.
        min_voxels: u64,
    },
}

/// Options of the whole path.
#[derive(Debug, Clone, PartialEq)]
pub struct CtOptions {
    /// Median filter before thresholding.
    pub median: Median,
    /// Grey threshold (foreground is `value >= threshold`).
    pub threshold: Threshold,
    /// Which components become grains.
    pub selection: GrainSelection,
    /// Fill internal voids (pores not connected to the outside) of each grain.
    pub fill_voids: bool,
    /// Surface extraction.
    pub surface: SurfaceOptions,
}

impl Default for CtOptions {
    fn default() -> Self {
        CtOptions {
            median: Median::Slice { radius: 1 },
            threshold: Threshold::Otsu,
            selection: GrainSelection::Largest,
            fill_voids: true,
            surface: SurfaceOptions::default(),
        }
    }
}

/// One grain extracted from a scan: the hand-off to shape fitting and meshing.
#[derive(Debug, Clone)]
pub struct CtGrain {
    /// Its label in [`CtScan::labels`].
    pub label: u32,
    /// Voxels of the grain, filled voids included.
    pub voxels: u64,
    /// Voxels added by void filling.
    pub voids_filled: u64,
    /// Voxel-based volume, centroid and second moments [m^3, m, m^2].
    pub moments: Moments,
    /// Bounding box in voxel indices (inclusive) of the image.
    pub bbox_voxels: ([usize; 3], [usize; 3]),
    /// Bounding box \[m\]: outer faces of the extreme voxels.
    pub bbox: (Point, Point),
    /// The grain reaches a face of the image: its surface is cut there (closed by a cap).
    pub touches_border: bool,
    /// Closed, manifold, outward-oriented surface \[m\].
    pub surface: SurfaceMesh,
}

impl CtGrain {
    /// Voxel volume [m^3].
    pub fn voxel_volume(&self) -> f64 {
        self.moments.volume
    }

    /// Mass centre from the voxels \[m\].
    pub fn centroid(&self) -> Point {
        self.moments.centroid
    }

    /// Moments of the solid enclosed by the surface [m^3, m, m^2].
    pub fn surface_moments(&self) -> Moments {
        surface_moments(&self.surface)
    }

    /// A serialisable summary (SI units).
    pub fn report(&self) -> GrainReport {
        let s = self.surface_moments();
        GrainReport {
            label: self.label,
            voxels: self.voxels,
            voids_filled: self.voids_filled,
            voxel_volume_m3: self.moments.volume,
            surface_volume_m3: s.volume,
            centroid_m: self.moments.centroid,
            principal_dimensions_m: self.moments.principal_dimensions().0,
            bbox_min_voxel: self.bbox_voxels.0,
            bbox_max_voxel: self.bbox_voxels.1,
            bbox_min_m: self.bbox.0,
            bbox_max_m: self.bbox.1,
            touches_border: self.touches_border,
            surface_vertices: self.surface.points.len(),
            surface_triangles: self.surface.triangles.len(),
        }
    }
}

/// Summary of one grain, as written to `grains.json`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GrainReport {
    /// Label in the label image.
    pub label: u32,
    /// Voxel count (voids filled included).
    pub voxels: u64,
    /// Voxels added by void filling.
    pub voids_filled: u64,
    /// Voxel volume [m^3].
    pub voxel_volume_m3: f64,
    /// Volume enclosed by the surface [m^3].
    pub surface_volume_m3: f64,
    /// Mass centre \[m\].
    pub centroid_m: Point,
    /// Equivalent-ellipsoid axis lengths, longest first \[m\].
    pub principal_dimensions_m: [f64; 3],
    /// Bounding box, smallest voxel index.
    pub bbox_min_voxel: [usize; 3],
    /// Bounding box, largest voxel index (inclusive).
    pub bbox_max_voxel: [usize; 3],
    /// Bounding box lower corner \[m\].
    pub bbox_min_m: Point,
    /// Bounding box upper corner \[m\].
    pub bbox_max_m: Point,
    /// The grain is cut by the image border.
    pub touches_border: bool,
    /// Surface vertex count.
    pub surface_vertices: usize,
    /// Surface triangle count.
    pub surface_triangles: usize,
}

/// The result of [`process`].
#[derive(Debug, Clone)]
pub struct CtScan {
    /// The median-filtered image, in the type it was read in.
    pub filtered: VoxelData,
    /// The grey threshold used (foreground is `value >= threshold`).
    pub threshold: f64,
    /// All components of the binarised image.
    pub labels: Labels,
    /// The selected grains.
    pub grains: Vec<CtGrain>,
    /// Warnings for the user (also logged), e.g. grains cut by the image border.
    pub warnings: Vec<String>,
    /// Wall-clock time of each stage \[s\].
    pub timings: Vec<(&'static str, f64)>,
}

/// The labels of the components chosen by `sel`.
///
/// Fails, naming the image, when a given voxel is outside the image or in the background, or
/// when no component has `min_voxels` voxels.
pub fn select_grains(labels: &Labels, sel: &GrainSelection) -> Result<Vec<u32>> {
    if labels.is_empty() {
        return Err(Error::mesh(
            &labels.source,
            None,
            "no component in the binarised image",
        ));
    }
    match *sel {
        GrainSelection::Largest => Ok(vec![1]),
        GrainSelection::AtVoxel(v) => {
            let d = labels.dims;
            if (0..3).any(|k| v[k] >= d[k]) {
                return Err(Error::mesh(
                    &labels.source,
                    None,
                    format!(
                        "grain voxel {v:?} lies outside the image of {} x {} x {} voxels",
                        d[0], d[1], d[2]
                    ),
                ));
            }
            labels.label_at(v).map(|l| vec![l]).ok_or_else(|| {
                Error::mesh(
                    &labels.source,
                    None,
                    format!(
                        "no component at voxel {v:?}: it is background after thresholding \
                         (expected a voxel inside the grain)"
                    ),
                )
            })
        }
        GrainSelection::All { min_voxels } => {
            let ls: Vec<u32> = labels
                .components
                .iter()
                .filter(|c| c.voxels >= min_voxels)
                .map(|c| c.label)
                .collect();
            if ls.is_empty() {
                return Err(Error::mesh(
                    &labels.source,
                    None,
                    format!(
                        "no component has {min_voxels} voxels or more (the largest has {})",
                        labels.components[0].voxels
                    ),
                ));
            }
            Ok(ls)
        }
    }
}

/// Build grain `label`: crop its mask, optionally fill its voids, measure it and extract its
/// surface \[m\].
pub fn extract_grain(
    labels: &Labels,
    label: u32,
    fill: bool,
    surface: &SurfaceOptions,
) -> Result<CtGrain> {
    let c = labels.component(label).ok_or_else(|| {
        Error::mesh(
            &labels.source,
            None,
            format!(
                "no component with label {label} (there are {})",
                labels.len()
            ),
        )
    })?;
    let mut mask = labels
        .mask(label, 1)
        .ok_or_else(|| Error::Other(format!("label {label} has no mask")))?;
    let voids_filled = if fill { fill_voids(&mut mask) } else { 0 };
    let moments = voxel_moments(&mask);
    let h = labels.voxel_size;
    let o = labels.origin;
    let bbox = (
        std::array::from_fn(|k| o[k] + c.bbox_min[k] as f64 * h[k]),
        std::array::from_fn(|k| o[k] + (c.bbox_max[k] + 1) as f64 * h[k]),
    );
    Ok(CtGrain {
        label,
        voxels: c.voxels + voids_filled,
        voids_filled,
        moments,
        bbox_voxels: (c.bbox_min, c.bbox_max),
        bbox,
        touches_border: c.touches_border,
        surface: mask_surface(&mask, surface),
    })
}

/// The whole path on one image: filter, threshold, label, select, extract each grain.
pub fn process<T: Voxel>(vol: &Volume<T>, opts: &CtOptions) -> Result<CtScan> {
    let mut timings = Vec::new();
    let mut clock = Instant::now();
    let mut lap = |name: &'static str, timings: &mut Vec<(&'static str, f64)>| {
        timings.push((name, clock.elapsed().as_secs_f64()));
        clock = Instant::now();
    };
    let filtered = median_filter(vol, opts.median);
    lap("median filter", &mut timings);
    let threshold = resolve_threshold(&filtered, opts.threshold)?;
    let (mask, _) = binarise(&filtered, threshold)?;
    lap("threshold", &mut timings);
    let labels = label_components(&mask);
    drop(mask);
    lap("label", &mut timings);
    let chosen = select_grains(&labels, &opts.selection)?;
    use rayon::prelude::*;
    let grains: Vec<CtGrain> = chosen
        .par_iter()
        .map(|&l| extract_grain(&labels, l, opts.fill_voids, &opts.surface))
        .collect::<Result<_>>()?;
    lap("grains and surfaces", &mut timings);
    let mut warnings = Vec::new();
    for g in grains.iter().filter(|g| g.touches_border) {
        let w = format!(
            "{}: grain {} touches the image border (voxels {:?} to {:?} of {:?}): its surface \
             is cut there and closed by a flat cap",
            vol.source.display(),
            g.label,
            g.bbox_voxels.0,
            g.bbox_voxels.1,
            vol.dims
        );
        log::warn!("{w}");
        warnings.push(w);
    }
    Ok(CtScan {
        filtered: T::into_data(filtered),
        threshold,
        labels,
        grains,
        warnings,
        timings,
    })
}

/// [`process`] on an image of any stored type.
pub fn process_data(data: &VoxelData, opts: &CtOptions) -> Result<CtScan> {
    match data {
        VoxelData::U8(v) => process(v, opts),
        VoxelData::U16(v) => process(v, opts),
        VoxelData::F32(v) => process(v, opts),
    }
}

/// Write the intermediate results of `scan` into `dir`: `filtered/filtered_NNNN.tif`
/// (the filtered slices), `labels/labels_NNNN.tif` (16-bit label slices, 0 = background),
/// `grain_LLL.stl` per grain (binary STL in metres) and `grains.json` (one
/// [`GrainReport`] per grain). Returns the paths written.
pub fn write_intermediates(scan: &CtScan, dir: &Path) -> Result<Vec<PathBuf>> {
    let mut out = match &scan.filtered {
        VoxelData::U8(v) => write_tiff_slices(v, &dir.join("filtered"), "filtered")?,
        VoxelData::U16(v) => write_tiff_slices(v, &dir.join("filtered"), "filtered")?,
        VoxelData::F32(v) => write_tiff_slices(v, &dir.join("filtered"), "filtered")?,
    };
    out.extend(write_tiff_slices(
        &scan.labels.to_u16(),
        &dir.join("labels"),
        "labels",
    )?);
    for g in &scan.grains {
        let p = dir.join(format!("grain_{:03}.stl", g.label));
        crate::io::write_stl(&p, &g.surface)?;
        out.push(p);
    }
    let reports: Vec<GrainReport> = scan.grains.iter().map(|g| g.report()).collect();
    let json = serde_json::to_string_pretty(&serde_json::json!({
        "threshold": scan.threshold,
        "components": scan.labels.len(),
        "warnings": scan.warnings,
        "grains": reports,
    }))
    .map_err(|e| Error::Other(format!("grains.json: {e}")))?;
    let p = dir.join("grains.json");
    crate::io::atomic_write(&p, json.as_bytes())?;
    out.push(p);
    Ok(out)
}
