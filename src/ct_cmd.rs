//! `fdem ct`: run the CT path of a scan and write every intermediate result for inspection.

use fdem_core::mesh::mesher::MesherOptions;
use fdem_core::model::grain_source::{
    check_ct_options_in, fit_ct_grains, process_ct, write_ct_outputs, MAX_MEDIAN_RADIUS,
};
use fdem_core::scene::{CtSource, MesherKind, Pick, ShFit, ThresholdSpec};
use fdem_core::{Error, Result};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Image options of `fdem ct` given on the command line (for an image, not a config).
#[derive(Debug, Default, Clone)]
pub struct CtArgs {
    /// Voxel edge, a length with its unit ("3.3 um") or metres.
    pub voxel: Option<String>,
    /// "otsu" or a grey value.
    pub threshold: Option<String>,
    /// "largest", "all" or "i,j,k".
    pub pick: Option<String>,
    /// Median half-width [voxels].
    pub median: Option<usize>,
    /// SH fit degree.
    pub sh_degree: Option<usize>,
    /// Largest accepted relative fit error.
    pub max_error: Option<f64>,
}

fn usage(m: String) -> Error {
    Error::Config {
        file: PathBuf::from("<command line>"),
        line: None,
        message: m,
    }
}

fn is_scene(path: &Path) -> bool {
    path.extension().is_some_and(|e| e == "toml")
        && std::fs::read_to_string(path)
            .ok()
            .and_then(|t| t.parse::<toml::Table>().ok())
            .is_some_and(|t| t.contains_key("grain"))
}

fn from_args(input: &Path, a: &CtArgs) -> Result<CtSource> {
    let voxel = a.voxel.as_deref().ok_or_else(|| {
        usage(format!(
            "{}: an image needs --voxel (e.g. --voxel \"3.3 um\")",
            input.display()
        ))
    })?;
    let h = match voxel.trim().parse::<f64>() {
        Ok(v) => v,
        Err(_) => fdem_core::ct::parse_length(voxel)
            .map_err(|e| usage(format!("--voxel {voxel:?}: {e}")))?,
    };
    if !(h.is_finite() && h > 0.0) {
        return Err(usage(format!("--voxel {voxel:?}: must be a length > 0")));
    }
    let threshold = match a.threshold.as_deref() {
        None | Some("otsu") => ThresholdSpec::Otsu,
        Some(t) => {
            ThresholdSpec::Value(t.parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(
                || {
                    usage(format!(
                        "--threshold {t:?}: expected \"otsu\" or a grey value"
                    ))
                },
            )?)
        }
    };
    let pick = match a.pick.as_deref() {
        None | Some("largest") => Pick::Largest,
        Some("all") => Pick::All,
        Some(p) => {
            let v: Vec<usize> = p
                .split(',')
                .map(|x| x.trim().parse::<usize>())
                .collect::<std::result::Result<_, _>>()
                .map_err(|_| usage(format!("--pick {p:?}: expected largest, all or i,j,k")))?;
            let v: [usize; 3] = v
                .try_into()
                .map_err(|_| usage(format!("--pick {p:?}: expected three indices i,j,k")))?;
            Pick::AtVoxel(v)
        }
    };
    let median = a.median.unwrap_or(1);
    if median > MAX_MEDIAN_RADIUS {
        return Err(usage(format!(
            "--median {median}: at most {MAX_MEDIAN_RADIUS} voxels (the per-slice median)"
        )));
    }
    Ok(CtSource {
        path: input.to_path_buf(),
        voxel: [h; 3],
        median_radius: median,
        median_3d: false,
        threshold,
        pick,
        min_voxels: 1000,
        fill_voids: true,
        surface_blur: 1.0,
        surface_step: 1,
        sh_fit: ShFit {
            degree: a.sh_degree.unwrap_or(15),
            max_error: a.max_error.unwrap_or(0.1),
        },
        surface_subdivisions: 4,
        mesher: MesherKind::Builtin,
        mesh: MesherOptions::new(1.0),
    })
}

/// `fdem ct INPUT --out DIR`: INPUT is a config whose grain is `[grain.ct]`, or an image
/// (folder of TIFF slices, multi-page TIFF, raw `.toml` header) with the options in `args`.
/// Exit code 2 when a grain's SH fit is rejected (after writing everything).
pub fn ct(input: &Path, out: &Path, args: &CtArgs) -> Result<ExitCode> {
    let spec = if is_scene(input) {
        let given = args.voxel.is_some()
            || args.threshold.is_some()
            || args.pick.is_some()
            || args.median.is_some()
            || args.sh_degree.is_some()
            || args.max_error.is_some();
        if given {
            return Err(usage(format!(
                "{} is a config: its [grain.ct] table sets the options; drop the command-line ones",
                input.display()
            )));
        }
        let scene =
            fdem_core::scene::load_with_plugins(input, fdem_plugins::builtin_registry())?.scene;
        if let Some(spec) = &scene.grain.ct {
            check_ct_options_in(&scene, spec)?;
        }
        scene.grain.ct.clone().ok_or_else(|| {
            scene.error_at(
                scene.line("[grain]", 0, None),
                "`fdem ct` needs a grain given as `ct = { path = ..., voxel = ... }`".into(),
            )
        })?
    } else {
        from_args(input, args)?
    };
    let scan = process_ct(&spec)?;
    let fitted = fit_ct_grains(&scan, &spec.sh_fit, &spec.path);
    let written = write_ct_outputs(&scan, &fitted, &spec.sh_fit, spec.surface_subdivisions, out)?;
    println!("scan                 {}", spec.path.display());
    println!(
        "image                {:?} voxels of {:?} m, threshold {}",
        scan.labels.dims, spec.voxel, scan.threshold
    );
    println!("components           {}", scan.labels.len());
    for (name, t) in &scan.timings {
        println!("  {name:<20} {t:.3} s");
    }
    let mut rejected = Vec::new();
    for f in &fitted {
        let g = &f.grain;
        println!(
            "grain {:<3}            {} voxels, volume {:.6e} m^3, bbox voxels {:?}..{:?}",
            g.label,
            g.voxels,
            g.voxel_volume(),
            g.bbox_voxels.0,
            g.bbox_voxels.1
        );
        if let Some(fit) = &f.fit {
            println!(
                "  SH degree {:<2}       mean radius {:.6e} m, fit error RMS {:.3} %, max {:.3} %, \
                 {} of {} rays folded",
                fit.sh.degree,
                fit.mean_radius,
                100.0 * fit.rms_rel(),
                100.0 * fit.max_rel(),
                fit.folded_directions,
                fit.directions
            );
        }
        if let Some(r) = &f.rejected {
            eprintln!("error: {r}");
            rejected.push(r.clone());
        }
    }
    for w in &scan.warnings {
        eprintln!("warning: {w}");
    }
    println!("wrote {} files to {}", written.len(), out.display());
    Ok(if rejected.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(2)
    })
}
