//! Grains from scans: `[grain.ct]` (a CT image) and `[grain.surface]` (a surface file),
//! through the SH fit ([`crate::geometry::radial`]) to a tet mesh (built-in star-shaped
//! mesher or Gmsh), and the inspection files of `fdem ct`.

use crate::ct::{self, CtGrain, CtOptions, CtScan, GrainSelection, Median, SurfaceOptions};
use crate::error::{Error, Result};
use crate::geometry::radial::{default_quadrature, fit_surface_sh, SurfaceShFit};
use crate::geometry::surface_mass_properties;
use crate::mesh::mesher::{mesh_star_shaped, MesherOptions};
use crate::mesh::{Point, SurfaceMesh, TetMesh};
use crate::scene::{CtSource, MesherKind, Pick, Scene, ShFit, SurfaceSource, ThresholdSpec};
use std::path::{Path, PathBuf};

/// The `crate::ct` options of a `[grain.ct]` table.
pub fn ct_options(spec: &CtSource) -> CtOptions {
    CtOptions {
        median: match (spec.median_radius, spec.median_3d) {
            (0, _) => Median::None,
            (r, false) => Median::Slice { radius: r },
            (r, true) => Median::Volume { radius: r },
        },
        threshold: match spec.threshold {
            ThresholdSpec::Otsu => ct::Threshold::Otsu,
            ThresholdSpec::Value(v) => ct::Threshold::Value(v),
        },
        selection: match spec.pick {
            Pick::Largest => GrainSelection::Largest,
            Pick::All => GrainSelection::All {
                min_voxels: spec.min_voxels,
            },
            Pick::AtVoxel(v) => GrainSelection::AtVoxel(v),
        },
        fill_voids: spec.fill_voids,
        surface: SurfaceOptions {
            sigma: spec.surface_blur,
            step: spec.surface_step,
            preserve_volume: true,
        },
    }
}

/// Read the image of a `[grain.ct]` table: a folder of TIFF slices or a multi-page TIFF,
/// or a raw volume through its `.toml` header; voxel size \[m\] from the table.
pub fn read_ct_image(spec: &CtSource) -> Result<ct::VoxelData> {
    let ext = spec
        .path
        .extension()
        .map(|e| e.to_string_lossy().to_lowercase())
        .unwrap_or_default();
    if ext == "toml" {
        ct::read_raw(&spec.path, spec.voxel)
    } else {
        ct::read_tiff_stack(&spec.path, spec.voxel)
    }
}

/// Largest median radius of the 3D median \[voxels\]: it reads (2 r + 1)^3 voxels per
/// voxel, 9,261 at 10, which already takes minutes on a 400^3 scan.
pub const MAX_MEDIAN_RADIUS_3D: usize = 10;
/// Largest median radius of the per-slice median \[voxels\]: (2 r + 1)^2 per voxel,
/// 10,201 at 50.
pub const MAX_MEDIAN_RADIUS: usize = 50;
/// Largest surface blur \[voxels\]: the kernel spans 6 sigma + 1 voxels per axis.
pub const MAX_SURFACE_BLUR: f64 = 20.0;
/// Largest surface step \[voxels\]: coarser contours keep little of a grain.
pub const MAX_SURFACE_STEP: usize = 16;

/// The filter and surface settings of a `[grain.ct]` table within their ranges; else the
/// key that is out of range and the message (its value and the range).
pub fn check_ct_options(spec: &CtSource) -> std::result::Result<(), (&'static str, String)> {
    let (max, kind) = if spec.median_3d {
        (MAX_MEDIAN_RADIUS_3D, "the 3D median")
    } else {
        (MAX_MEDIAN_RADIUS, "the per-slice median")
    };
    if spec.median_radius > max {
        return Err((
            "median_radius",
            format!(
                "median_radius = {}: at most {max} voxels for {kind}",
                spec.median_radius
            ),
        ));
    }
    if !(spec.surface_blur.is_finite() && (0.0..=MAX_SURFACE_BLUR).contains(&spec.surface_blur)) {
        return Err((
            "surface_blur",
            format!(
                "surface_blur = {}: must be a number of voxels from 0 (no blur) to {MAX_SURFACE_BLUR}",
                crate::error::Num(spec.surface_blur)
            ),
        ));
    }
    if !(1..=MAX_SURFACE_STEP).contains(&spec.surface_step) {
        return Err((
            "surface_step",
            format!(
                "surface_step = {}: must be from 1 (every voxel) to {MAX_SURFACE_STEP}",
                spec.surface_step
            ),
        ));
    }
    Ok(())
}

/// [`check_ct_options`] of the `[grain.ct]` table of `scene`, the error pointing at the
/// key's line in the config.
pub fn check_ct_options_in(scene: &Scene, spec: &CtSource) -> Result<()> {
    check_ct_options(spec).map_err(|(key, m)| in_config(scene, "ct", key, Error::Model(m)))
}

/// Read, filter, segment and extract the grains of a `[grain.ct]` table.
pub fn process_ct(spec: &CtSource) -> Result<CtScan> {
    check_ct_options(spec).map_err(|(_, m)| Error::Model(m))?;
    let data = read_ct_image(spec)?;
    ct::process_data(&data, &ct_options(spec))
}

/// Mass centre \[m\] of the solid enclosed by a closed surface.
pub fn surface_centre(surface: &SurfaceMesh) -> Point {
    surface_mass_properties(surface).centre
}

/// SH fit of a closed surface about its mass centre, checked against `fit.max_error`
/// (see [`SurfaceShFit::check`]); `what` names the surface in messages.
pub fn fit_and_check(surface: &SurfaceMesh, fit: &ShFit, what: &str) -> Result<SurfaceShFit> {
    let f = fit_about_centre(surface, fit)?;
    f.check(fit.max_error, what)?;
    Ok(f)
}

/// SH fit of a closed surface about its mass centre, not checked.
pub fn fit_about_centre(surface: &SurfaceMesh, fit: &ShFit) -> Result<SurfaceShFit> {
    if !(fit.max_error.is_finite() && fit.max_error > 0.0) {
        return Err(Error::Model(format!(
            "sh_fit.max_error = {}: must be a finite fraction > 0",
            crate::error::Num(fit.max_error)
        )));
    }
    fit_surface_sh(
        surface,
        surface_centre(surface),
        fit.degree,
        default_quadrature(fit.degree),
    )
}

/// Tet mesh \[m\] of a fitted SH grain: the built-in mesher on the SH radius function, or
/// Gmsh on the SH surface sampled at `subdivisions`.
pub fn mesh_fitted(
    fit: &SurfaceShFit,
    subdivisions: u32,
    kind: MesherKind,
    opts: &MesherOptions,
) -> Result<(TetMesh, String)> {
    let sh = &fit.sh;
    match kind {
        MesherKind::Builtin => {
            let rmin = sh.min_radius(subdivisions.clamp(4, 6));
            if rmin <= 0.0 {
                return Err(Error::Model(format!(
                    "the degree-{} SH fit has radius {rmin:e} m <= 0 in some direction",
                    sh.degree
                )));
            }
            let radius = |u: &Point| sh.radius(u);
            let (m, q) = mesh_star_shaped(sh.centre, &radius, opts)?;
            Ok((
                m,
                format!(
                    "SH-fitted grain (degree {}, fit error RMS {:.2} %, max {:.2} % of the mean \
                     radius {:.4e} m) meshed by the built-in mesher: {} tets, min dihedral {:.1} \
                     deg, volume error {:.2} %",
                    sh.degree,
                    100.0 * fit.rms_rel(),
                    100.0 * fit.max_rel(),
                    fit.mean_radius,
                    q.tets,
                    q.min_dihedral_deg,
                    100.0 * q.volume_error
                ),
            ))
        }
        MesherKind::Gmsh => {
            let max = crate::geometry::generators::MAX_SUBDIVISIONS;
            if subdivisions > max {
                return Err(Error::Model(format!(
                    "surface_subdivisions = {subdivisions}: at most {max}"
                )));
            }
            let s = sh.surface_mesh(subdivisions);
            let m = crate::mesh::gmsh_run::mesh_with_gmsh(
                &s,
                opts.h,
                &crate::mesh::gmsh_run::find_gmsh()?,
            )?;
            let note = format!(
                "SH-fitted grain (degree {}, fit error RMS {:.2} %, max {:.2} %) meshed by \
                 gmsh: {} tets",
                sh.degree,
                100.0 * fit.rms_rel(),
                100.0 * fit.max_rel(),
                m.tets.len()
            );
            Ok((m, note))
        }
    }
}

/// Tet mesh \[m\] of the body enclosed by a closed surface without an SH fit: Gmsh, or the
/// built-in mesher casting rays from the mass centre (the surface must be star-shaped about
/// it: folds deeper than 1 % of the mean radius are rejected).
pub fn mesh_raw_surface(
    surface: &SurfaceMesh,
    kind: MesherKind,
    opts: &MesherOptions,
    what: &str,
) -> Result<(TetMesh, String)> {
    match kind {
        MesherKind::Gmsh => {
            let m = crate::mesh::gmsh_run::mesh_with_gmsh(
                surface,
                opts.h,
                &crate::mesh::gmsh_run::find_gmsh()?,
            )?;
            let n = m.tets.len();
            Ok((m, format!("surface meshed by gmsh: {n} tets")))
        }
        MesherKind::Builtin => {
            let centre = surface_centre(surface);
            // Degree 0 is enough to count folds; the limit is 1 % of the mean radius.
            let probe = fit_surface_sh(surface, centre, 0, 48)?;
            probe.check_folds(0.01, what)?;
            let index = crate::geometry::RadialIndex::new(surface, centre);
            let radius = |u: &Point| index.radius(u);
            let (m, q) = mesh_star_shaped(centre, &radius, opts)?;
            Ok((
                m,
                format!(
                    "surface meshed by the built-in mesher: {} tets, min dihedral {:.1} deg, \
                     volume error {:.2} %",
                    q.tets,
                    q.min_dihedral_deg,
                    100.0 * q.volume_error
                ),
            ))
        }
    }
}

/// Append meshes into one (each keeps its tets; tags become `tag`, element sets
/// `grain_<tag>`, boundary triangles and the `surface` node set are merged).
pub fn merge_meshes(parts: Vec<(i64, TetMesh)>) -> TetMesh {
    let mut out = TetMesh::default();
    for (tag, m) in parts {
        let off = out.points.len();
        let toff = out.tets.len();
        out.points.extend(m.points);
        out.tets.extend(m.tets.iter().map(|t| t.map(|v| v + off)));
        out.tet_tags.extend(std::iter::repeat_n(tag, m.tets.len()));
        out.triangles
            .extend(m.triangles.iter().map(|t| t.map(|v| v + off)));
        out.triangle_tags
            .extend(std::iter::repeat_n(tag, m.triangles.len()));
        for (k, v) in m.node_sets {
            out.node_sets
                .entry(k)
                .or_default()
                .extend(v.iter().map(|i| i + off));
        }
        out.element_sets
            .insert(format!("grain_{tag}"), (toff..out.tets.len()).collect());
    }
    out
}

/// Line of `key` in the grain's `table` (`[grain.ct]` or `[grain.surface]`), else of the
/// inline `ct = {..}` / `surface = {..}` under `[grain]`.
fn line(scene: &Scene, table: &str, key: Option<&str>) -> Option<usize> {
    scene
        .line(&format!("[grain.{table}]"), 0, key)
        .or_else(|| scene.line("[grain]", 0, Some(table)))
}

/// A mesh-file error in the config's context: an I/O error becomes a config error at
/// `line` ("`field`: cannot read PATH: ..."), a parse error keeps its file and location
/// with " (`owner` of CONFIG:LINE)" appended; other errors pass unchanged.
pub(super) fn mesh_error_in_config(
    scene: &Scene,
    e: Error,
    line: Option<usize>,
    field: &str,
    owner: &str,
) -> Error {
    match e {
        Error::Io { path, source } => scene.error_at(
            line,
            format!("{field}: cannot read {}: {source}", path.display()),
        ),
        Error::Mesh {
            path,
            location,
            message,
        } => {
            let at = scene
                .source
                .as_ref()
                .map(|s| {
                    let l = line.map(|l| format!(":{l}")).unwrap_or_default();
                    format!(" ({owner} of {}{l})", s.path.display())
                })
                .unwrap_or_default();
            Error::Mesh {
                path,
                location,
                message: format!("{message}{at}"),
            }
        }
        other => other,
    }
}

/// Put a scan error into the config's context: I/O errors become config errors at the
/// `path` line; mesh-file errors keep their file and location with the config line
/// appended; model errors (fit, selection) become config errors at `key`'s line.
fn in_config(scene: &Scene, table: &str, key: &str, e: Error) -> Error {
    match e {
        Error::Model(m) | Error::Other(m) => {
            scene.error_at(line(scene, table, Some(key)), format!("grain.{table}: {m}"))
        }
        other => mesh_error_in_config(
            scene,
            other,
            line(scene, table, Some("path")),
            &format!("grain.{table}.path"),
            &format!("grain.{table}"),
        ),
    }
}

/// The mesh of a `[grain.ct]` grain (every picked component, tagged by label) with notes and
/// warnings (border cuts, fit errors, mesh quality).
pub fn ct_grain_mesh(scene: &Scene, spec: &CtSource) -> Result<(TetMesh, Vec<String>)> {
    check_ct_options_in(scene, spec)?;
    let scan = process_ct(spec).map_err(|e| in_config(scene, "ct", "pick", e))?;
    let mut notes = scan.warnings.clone();
    let mut parts = Vec::new();
    for g in &scan.grains {
        let what = format!("{}: grain {}", spec.path.display(), g.label);
        let fit = fit_and_check(&g.surface, &spec.sh_fit, &what)
            .map_err(|e| in_config(scene, "ct", "sh_fit", e))?;
        let (m, note) = mesh_fitted(&fit, spec.surface_subdivisions, spec.mesher, &spec.mesh)
            .map_err(|e| in_config(scene, "ct", "mesh", e))?;
        notes.push(format!("{what}: {} voxels; {note}", g.voxels));
        parts.push((g.label as i64, m));
    }
    Ok((merge_meshes(parts), notes))
}

/// The mesh of a `[grain.surface]` grain, with notes.
pub fn surface_grain_mesh(
    scene: &Scene,
    spec: &SurfaceSource,
    scale: f64,
) -> Result<(TetMesh, Vec<String>)> {
    let s = crate::io::read_surface(&spec.path, scale)
        .map_err(|e| in_config(scene, "surface", "path", e))?;
    let r = crate::io::surface_report(&s);
    if !r.is_watertight() {
        return Err(in_config(
            scene,
            "surface",
            "path",
            Error::Model(format!(
                "{} is not a closed surface: {} open, {} non-manifold, {} misoriented edges, \
                 {} degenerate triangles",
                spec.path.display(),
                r.open_edges.len(),
                r.nonmanifold_edges.len(),
                r.misoriented_edges.len(),
                r.degenerate_triangles.len()
            )),
        ));
    }
    let what = spec.path.display().to_string();
    let (m, note) = match &spec.sh_fit {
        Some(fit) => {
            let f = fit_and_check(&s, fit, &what)
                .map_err(|e| in_config(scene, "surface", "sh_fit", e))?;
            mesh_fitted(&f, spec.surface_subdivisions, spec.mesher, &spec.mesh)
        }
        None => mesh_raw_surface(&s, spec.mesher, &spec.mesh, &what),
    }
    .map_err(|e| in_config(scene, "surface", "mesh", e))?;
    Ok((m, vec![format!("{what}: {note}")]))
}

/// Per-grain report of `fdem ct` (SI units).
#[derive(Debug, Clone, serde::Serialize)]
pub struct CtGrainReport {
    /// The voxel and surface measures of the grain.
    #[serde(flatten)]
    pub grain: ct::GrainReport,
    /// Warning when the grain touches the image border (its surface is cut).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub border_warning: Option<String>,
    /// SH fit degree.
    pub sh_degree: usize,
    /// Degree-0 (mean) radius of the fit \[m\].
    pub sh_mean_radius_m: Option<f64>,
    /// Per-degree descriptors `D_n` \[m\].
    pub sh_descriptors_m: Vec<f64>,
    /// RMS radial fit error \[m\].
    pub fit_rms_m: Option<f64>,
    /// RMS radial fit error relative to the mean radius.
    pub fit_rms_rel: Option<f64>,
    /// Largest radial fit error \[m\].
    pub fit_max_m: Option<f64>,
    /// Largest radial fit error relative to the mean radius.
    pub fit_max_rel: Option<f64>,
    /// Rays cast for the fit.
    pub fit_directions: usize,
    /// Rays crossing the surface more than once.
    pub folded_directions: usize,
    /// Deepest fold relative to the mean radius.
    pub fold_rel: Option<f64>,
    /// Why the fit is rejected (not star-shaped, error above `max_error`), if it is.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fit_rejected: Option<String>,
}

/// One grain of a scan with its SH fit (or why there is none).
#[derive(Debug, Clone)]
pub struct FittedCtGrain {
    /// The grain.
    pub grain: CtGrain,
    /// Its fit, if the fit ran.
    pub fit: Option<SurfaceShFit>,
    /// The fit's rejection or failure, if any.
    pub rejected: Option<String>,
}

/// Fit every grain of `scan` (failures are recorded, not returned).
pub fn fit_ct_grains(scan: &CtScan, fit: &ShFit, source: &Path) -> Vec<FittedCtGrain> {
    scan.grains
        .iter()
        .map(|g| {
            let what = format!("{}: grain {}", source.display(), g.label);
            match fit_about_centre(&g.surface, fit) {
                Ok(f) => {
                    let rejected = f.check(fit.max_error, &what).err().map(|e| e.to_string());
                    FittedCtGrain {
                        grain: g.clone(),
                        fit: Some(f),
                        rejected,
                    }
                }
                Err(e) => FittedCtGrain {
                    grain: g.clone(),
                    fit: None,
                    rejected: Some(format!("{what}: {e}")),
                },
            }
        })
        .collect()
}

/// Write what `fdem ct` shows into `dir`: everything of [`ct::write_intermediates`]
/// (filtered and label slices as TIFF, `grain_LLL.stl`, `grains.json`) plus, per grain,
/// `grain_LLL.sh` (SH coefficients, the coefficient-file format of `geometry::sh`),
/// `grain_LLL_sh.stl` (the fitted surface at `subdivisions`) and `grain_LLL.json`
/// ([`CtGrainReport`]). Returns the paths written.
pub fn write_ct_outputs(
    scan: &CtScan,
    fitted: &[FittedCtGrain],
    fit: &ShFit,
    subdivisions: u32,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    let mut out = ct::write_intermediates(scan, dir)?;
    for f in fitted {
        let g = &f.grain;
        let stem = format!("grain_{:03}", g.label);
        if let Some(fit) = &f.fit {
            let p = dir.join(format!("{stem}.sh"));
            fit.sh.write(&p)?;
            out.push(p);
            let p = dir.join(format!("{stem}_sh.stl"));
            crate::io::write_stl(&p, &fit.sh.surface_mesh(subdivisions.min(6)))?;
            out.push(p);
        }
        let border_warning = scan
            .warnings
            .iter()
            .find(|w| g.touches_border && w.contains(&format!("grain {} ", g.label)))
            .cloned();
        let r = CtGrainReport {
            grain: g.report(),
            border_warning,
            sh_degree: fit.degree,
            sh_mean_radius_m: f.fit.as_ref().map(|x| x.mean_radius),
            sh_descriptors_m: f
                .fit
                .as_ref()
                .map(|x| x.sh.descriptors())
                .unwrap_or_default(),
            fit_rms_m: f.fit.as_ref().map(|x| x.rms),
            fit_rms_rel: f.fit.as_ref().map(|x| x.rms_rel()),
            fit_max_m: f.fit.as_ref().map(|x| x.max_abs),
            fit_max_rel: f.fit.as_ref().map(|x| x.max_rel()),
            fit_directions: f.fit.as_ref().map(|x| x.directions).unwrap_or(0),
            folded_directions: f.fit.as_ref().map(|x| x.folded_directions).unwrap_or(0),
            fold_rel: f.fit.as_ref().map(|x| x.fold_rel()),
            fit_rejected: f.rejected.clone(),
        };
        let json = serde_json::to_string_pretty(&r)
            .map_err(|e| Error::Other(format!("{stem}.json: {e}")))?;
        let p = dir.join(format!("{stem}.json"));
        crate::io::atomic_write(&p, json.as_bytes())?;
        out.push(p);
    }
    Ok(out)
}
