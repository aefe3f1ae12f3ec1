//! Scan -> grain -> mesh from one config: `[grain.ct]` and `[grain.surface]` grains through
//! the SH fit and the meshers, `fdem ct` and `fdem shape` on them, the optional Gmsh path,
//! and the bad-input messages (each names the file, the field and the value; none panics).

mod common;

use common::registry;
use fdem_core::ct::{synthetic, write_tiff_slices, Volume};
use fdem_core::geometry::ellipsoid_surface;
use fdem_core::mesh::gmsh_run::{find_gmsh, find_gmsh_in, NOT_INSTALLED};
use fdem_core::mesh::{tet_volume, TetMesh};
use fdem_core::model::{build_model, grain_mesh};
use fdem_core::scene::load_str;
use std::f64::consts::PI;
use std::path::Path;
use std::process::Command;

const H: f64 = 10e-6;
/// Semi-axes of the scanned ellipsoid [m]: 30, 25 and 20 voxels.
const A: [f64; 3] = [0.3e-3, 0.25e-3, 0.2e-3];
const DIMS: [usize; 3] = [72, 62, 52];

fn exact_volume() -> f64 {
    4.0 / 3.0 * PI * A[0] * A[1] * A[2]
}

/// A u8 scan of the ellipsoid centred in the image (or shifted by `shift` voxels along x),
/// partial-volume grey levels, blur, Gaussian and impulse noise.
fn ellipsoid_scan(shift: f64) -> Volume<u8> {
    let c = [
        (0.5 * DIMS[0] as f64 + shift) * H,
        0.5 * DIMS[1] as f64 * H,
        0.5 * DIMS[2] as f64 * H,
    ];
    let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let (g, l) = synthetic::ellipsoid(c, A, id);
    let mut v = synthetic::phantom(DIMS, H, g, l, 3, 40.0, 200.0);
    fdem_core::ct::gaussian_blur(&mut v, [0.6; 3]);
    synthetic::add_gaussian_noise(&mut v, 6.0, 3);
    synthetic::add_impulse_noise(&mut v, 0.01, 0.0, 255.0, 4);
    synthetic::quantise(&v)
}

const MATERIAL: &str = r#"
[material]
density = 2650.0
[material.solid]
type = "linear_elastic"
youngs_modulus = 94.4e9
poisson_ratio = 0.118

[contact.law]
type = "penalty_coulomb"
friction = 0.5

[[tools]]
name = "top"
shape = { type = "platen", normal = [0, 0, -1] }
motion = { type = "ramp", velocity = [0, 0, -0.2], ramp_time = 1e-6 }

[[tools]]
name = "bottom"
shape = { type = "platen", normal = [0, 0, 1] }

[solver]
end = { travel = 1e-6 }
"#;

fn ct_config(extra: &str) -> String {
    format!(
        "[grain.ct]\npath = \"slices\"\nvoxel = \"10 um\"\nsh_fit = {{ degree = 8 }}\n{extra}\
         mesh = {{ h = 0.03e-3 }}\n{MATERIAL}"
    )
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn mesh_of(cfg: &Path) -> fdem_core::Result<(TetMesh, Vec<String>)> {
    let text = std::fs::read_to_string(cfg).unwrap();
    let scene = load_str(&text, cfg, &registry())?;
    grain_mesh(&scene)
}

fn min_tet_volume(m: &TetMesh) -> f64 {
    m.tets
        .iter()
        .map(|t| {
            tet_volume(
                &m.points[t[0]],
                &m.points[t[1]],
                &m.points[t[2]],
                &m.points[t[3]],
            )
        })
        .fold(f64::INFINITY, f64::min)
}

fn fdem(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_fdem"))
        .args(args)
        .output()
        .unwrap()
}

/// The whole path from one config: TIFF slices -> median -> Otsu -> label -> surface -> SH
/// fit (degree 8) -> built-in mesher -> a model ready to run; `fdem shape` and `fdem ct` on
/// the same config.
#[test]
fn scan_to_grain_to_mesh_from_one_config() {
    let dir = tempfile::tempdir().unwrap();
    write_tiff_slices(&ellipsoid_scan(0.0), &dir.path().join("slices"), "scan").unwrap();
    let cfg = write(dir.path(), "grain.toml", &ct_config(""));
    let (mesh, notes) = mesh_of(&cfg).unwrap_or_else(|e| panic!("{e}"));
    assert!(min_tet_volume(&mesh) > 0.0, "a non-positive tet");
    // Volume: voxelisation and fit (the .sh file's volume is checked within 1 % below) plus
    // the mesher's polyhedral loss at h / R_min = 0.15 (-0.86 % on the sphere of the
    // mesh::mesher table at the same ratio): within 2 % of the exact ellipsoid.
    let e = mesh.volume() / exact_volume() - 1.0;
    assert!(e.abs() < 0.02, "mesh volume error {e}");
    // The note reports the fit error (a smooth ellipsoid: degree 8 fits it to < 1 %).
    assert!(
        notes.iter().any(|n| n.contains("fit error RMS")),
        "{notes:?}"
    );
    let text = std::fs::read_to_string(&cfg).unwrap();
    let scene = load_str(&text, &cfg, &registry()).unwrap();
    let (model, report) = build_model(&scene, &mesh).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(report.tets, mesh.tets.len());
    assert!(model.surface_faces.len() > 100);

    // `fdem shape` on the config: principal dimensions of the meshed grain within 2 % of
    // 0.6, 0.5, 0.4 mm (mesh surface nodes lie on the fit; the fit within 1 %).
    let rep = dir.path().join("shape.json");
    let o = fdem(&[
        "shape",
        cfg.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j: serde_json::Value = serde_json::from_slice(&std::fs::read(&rep).unwrap()).unwrap();
    let pd: Vec<f64> = j["principal_dimensions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for k in 0..3 {
        assert!((pd[k] / (2.0 * A[k]) - 1.0).abs() < 0.02, "{pd:?}");
    }

    // `fdem ct` on the config: every intermediate file, readable.
    let out = dir.path().join("ct");
    let o = fdem(&["ct", cfg.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "grain_001.stl",
        "grain_001_sh.stl",
        "grain_001.sh",
        "grain_001.json",
        "grains.json",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    assert_eq!(
        std::fs::read_dir(out.join("filtered")).unwrap().count(),
        DIMS[2]
    );
    assert_eq!(
        std::fs::read_dir(out.join("labels")).unwrap().count(),
        DIMS[2]
    );
    let sh = fdem_core::geometry::ShSurface::read(&out.join("grain_001.sh")).unwrap();
    assert_eq!(sh.degree, 8);
    // The coefficient file holds the fit: its volume is the ellipsoid's within 1 %.
    assert!((sh.volume() / exact_volume() - 1.0).abs() < 0.01);
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("grain_001.json")).unwrap()).unwrap();
    assert_eq!(j["touches_border"], false);
    assert!(j["fit_max_rel"].as_f64().unwrap() < 0.02, "{j}");
    let vv = j["voxel_volume_m3"].as_f64().unwrap();
    assert!((vv / exact_volume() - 1.0).abs() < 0.01);
    assert_eq!(j["bbox_min_voxel"].as_array().unwrap().len(), 3);
}

/// `[grain.surface]`: an STL in mm, meshed raw (built-in mesher by ray casting) and after an
/// SH fit; both within 1.5 % of the exact volume (the level-4 surface loses 0.3 %, the
/// mesher below 1 %).
#[test]
fn surface_file_with_and_without_sh_fit() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = ellipsoid_surface([2.6, 1.3, 0.65], 4).unwrap();
    for p in &mut s.points {
        p[0] += 5.0; // off the origin: the fit is about the mass centre
    }
    fdem_core::io::write_stl(&dir.path().join("scan.stl"), &s).unwrap();
    let exact = 4.0 / 3.0 * PI * 1.3e-3 * 0.65e-3 * 0.325e-3;
    for fit in ["", "sh_fit = { degree = 12 }\n"] {
        let cfg = write(
            dir.path(),
            "s.toml",
            &format!(
                "[grain]\nunits = \"mm\"\n[grain.surface]\npath = \"scan.stl\"\n{fit}\
                 mesh = {{ h = 0.1e-3 }}\n{MATERIAL}"
            ),
        );
        let (m, notes) = mesh_of(&cfg).unwrap_or_else(|e| panic!("{fit}: {e}"));
        assert!(min_tet_volume(&m) > 0.0);
        let e = m.volume() / exact - 1.0;
        assert!(e.abs() < 0.015, "{fit}: volume error {e}, {notes:?}");
    }
}

/// The Gmsh path: where Gmsh is found it meshes the surface (every tet positive, volume
/// within 1 % of the enclosed volume: Gmsh keeps the boundary triangles); where it is not,
/// the config fails with the clear message. An empty environment always gives the message.
#[test]
fn gmsh_meshes_or_says_it_is_not_installed() {
    let e = find_gmsh_in(None, Some("".into()), None)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with(NOT_INSTALLED), "{e}");
    assert!(
        e.contains("pip install gmsh") && e.contains("mesher = \"builtin\""),
        "{e}"
    );

    let dir = tempfile::tempdir().unwrap();
    let s = ellipsoid_surface([2.6, 1.3, 0.65], 3).unwrap();
    fdem_core::io::write_stl(&dir.path().join("scan.stl"), &s).unwrap();
    let cfg = write(
        dir.path(),
        "g.toml",
        &format!(
            "[grain]\nunits = \"mm\"\n[grain.surface]\npath = \"scan.stl\"\nmesher = \"gmsh\"\n\
             mesh = {{ h = 0.15e-3 }}\n{MATERIAL}"
        ),
    );
    let r = mesh_of(&cfg);
    match find_gmsh() {
        Ok(g) => {
            let (m, _) = r.unwrap_or_else(|e| panic!("gmsh {g:?} found but failed: {e}"));
            assert!(m.tets.len() > 100);
            assert!(min_tet_volume(&m) > 0.0);
            let mut sm = s.clone();
            for p in &mut sm.points {
                *p = p.map(|x| x * 1e-3);
            }
            let enclosed = fdem_core::geometry::surface_volume(&sm);
            assert!((m.volume() / enclosed - 1.0).abs() < 0.01);
            eprintln!("gmsh path exercised with {g:?}: {} tets", m.tets.len());
        }
        Err(_) => {
            let e = r.unwrap_err().to_string();
            assert!(e.contains(NOT_INSTALLED), "{e}");
            assert!(e.contains("g.toml"), "names the config: {e}");
            eprintln!("gmsh not installed: asserted the message");
        }
    }
}

/// Bad input from a config: each case gives an error (or warning) naming the file, field or
/// value; nothing panics.
#[test]
fn bad_ct_input_is_reported_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_tiff_slices(&ellipsoid_scan(0.0), &d.join("slices"), "scan").unwrap();
    let check = |name: &str, text: String, needles: &[&str]| {
        let cfg = write(d, name, &text);
        let e = match mesh_of(&cfg) {
            Ok(_) => panic!("{name}: accepted"),
            Err(e) => e.to_string(),
        };
        for n in needles {
            assert!(e.contains(n), "{name}: `{n}` not in: {e}");
        }
    };
    check(
        "voxel.toml",
        ct_config("").replace("\"10 um\"", "-1.0"),
        &["voxel.toml", "grain.ct.voxel", "-1"],
    );
    check(
        "thr.toml",
        ct_config("threshold = \"mean\"\n"),
        &["thr.toml", "grain.ct.threshold", "mean", "otsu"],
    );
    check(
        "pick.toml",
        ct_config("pick = \"smallest\"\n"),
        &["grain.ct.pick", "smallest"],
    );
    check(
        "everything.toml",
        ct_config("threshold = 1\n"),
        &["threshold 1 selects", "slices"],
    );
    check(
        "nothing.toml",
        ct_config("threshold = 250\n"),
        &["threshold 250 selects", "slices"],
    );
    check(
        "at.toml",
        ct_config("pick = [1, 1, 1]\n"),
        &["no component at voxel [1, 1, 1]", "grain.ct of", "at.toml"],
    );
    check(
        "outside.toml",
        ct_config("pick = [500, 1, 1]\n"),
        &["[500, 1, 1]", "outside the image"],
    );
    check(
        "nopath.toml",
        ct_config("").replace("\"slices\"", "\"none\""),
        &["none"],
    );
    check(
        "degree.toml",
        ct_config("").replace("degree = 8", "degree = 99"),
        &["degree.toml", "sh_fit.degree = 99"],
    );
    // Filter and surface settings out of range are refused before they are allocated
    // (a median radius of 10^6 or a blur of 1e308 voxels panicked or exhausted memory).
    check(
        "median.toml",
        ct_config("median_radius = 1000000\n"),
        &[
            "median.toml:5",
            "grain.ct: median_radius = 1000000",
            "at most 50 voxels for the per-slice median",
        ],
    );
    check(
        "median3d.toml",
        ct_config("median_radius = 11\nmedian_3d = true\n"),
        &["median_radius = 11", "at most 10 voxels for the 3D median"],
    );
    check(
        "blur.toml",
        ct_config("surface_blur = 1e308\n"),
        &["blur.toml:5", "surface_blur", "from 0 (no blur) to 20"],
    );
    check(
        "blur_nan.toml",
        ct_config("surface_blur = nan\n"),
        &["surface_blur = NaN"],
    );
    check(
        "step.toml",
        ct_config("surface_step = 0\n"),
        &["surface_step = 0", "from 1 (every voxel) to 16"],
    );
    check(
        "two.toml",
        ct_config("").replace("[grain.ct]", "[grain]\nmesh = \"x.msh\"\n[grain.ct]"),
        &["two.toml", "`mesh` and `ct`", "choose one"],
    );
    // A missing slice in the middle of the stack.
    std::fs::create_dir_all(d.join("gap")).unwrap();
    for e in std::fs::read_dir(d.join("slices")).unwrap() {
        let p = e.unwrap().path();
        std::fs::copy(&p, d.join("gap").join(p.file_name().unwrap())).unwrap();
    }
    std::fs::remove_file(d.join("gap/scan_0010.tif")).unwrap();
    check(
        "gap.toml",
        ct_config("").replace("\"slices\"", "\"gap\""),
        &["missing slice 10", "scan_0009.tif", "scan_0011.tif"],
    );
    // A grain cut by the image border: accepted with a warning naming the grain.
    write_tiff_slices(&ellipsoid_scan(10.0), &d.join("cut"), "cut").unwrap();
    let cfg = write(
        d,
        "cut.toml",
        &ct_config("").replace("\"slices\"", "\"cut\""),
    );
    let (_, notes) = mesh_of(&cfg).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        notes.iter().any(|n| n.contains("touches the image border")),
        "{notes:?}"
    );
}

/// A folded scan surface (a mushroom: ball, stem and cap) with an SH fit is rejected as not
/// star-shaped, naming the file, the fold and the limit; without the fit the built-in
/// mesher rejects it too.
#[test]
fn non_star_shaped_surface_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let n = 60;
    let s = n as f64 * H;
    let c = [0.4 * s, 0.5 * s, 0.5 * s];
    let g = move |p: [f64; 3]| {
        let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let ball = r - 0.2 * s;
        let cap = (r - 0.4 * s).max(0.3 * s - r).max(0.22 * s - d[0]);
        let stem = ((d[1] * d[1] + d[2] * d[2]).sqrt() - 0.06 * s)
            .max(-d[0])
            .max(d[0] - 0.35 * s);
        ball.min(cap).min(stem)
    };
    let v: Volume<u8> = synthetic::quantise(&synthetic::phantom([n; 3], H, g, 1.0, 2, 40.0, 200.0));
    let scan = fdem_core::ct::process(&v, &Default::default()).unwrap();
    fdem_core::io::write_stl(&dir.path().join("mushroom.stl"), &scan.grains[0].surface).unwrap();
    for fit in ["sh_fit = { degree = 8 }\n", ""] {
        let cfg = write(
            dir.path(),
            "m.toml",
            &format!("[grain.surface]\npath = \"mushroom.stl\"\n{fit}mesh = {{ h = 0.05e-3 }}\n{MATERIAL}"),
        );
        let e = mesh_of(&cfg).unwrap_err().to_string();
        for needle in [
            "m.toml",
            "mushroom.stl",
            "not star-shaped about its mass centre",
            "rays cross",
        ] {
            assert!(e.contains(needle), "{fit}: `{needle}` not in {e}");
        }
    }
}

/// `pick = "all"`: a scan holding two separate spheres (radii 0.12 and 0.09 mm, 10 um
/// voxels, noise) becomes one mesh of two bodies, each grain its own element set
/// `grain_<label>`, and each body's volume within 2 % of its sphere. Tolerance: at
/// R / voxel = 9-12 and a degree-8 fit, voxelisation plus fit error is below 1 % (the
/// ellipsoid above), and the mesher's polyhedral loss at h / R = 0.13-0.17 is about
/// 0.9 % (the scan-to-mesh test above, at h / R_min = 0.15); a swapped or merged grain
/// would be off by a factor 2.4. (At h / R = 0.25 the loss is 3.7 %: measured.)
#[test]
fn pick_all_gives_one_body_per_grain() {
    let dir = tempfile::tempdir().unwrap();
    let r = [0.12e-3, 0.09e-3];
    let c = [[0.18e-3, 0.2e-3, 0.2e-3], [0.5e-3, 0.2e-3, 0.2e-3]];
    let id = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let (g0, l0) = synthetic::ellipsoid(c[0], [r[0]; 3], id);
    let (g1, l1) = synthetic::ellipsoid(c[1], [r[1]; 3], id);
    let g = move |p: [f64; 3]| g0(p).min(g1(p));
    let mut v = synthetic::phantom([70, 40, 40], H, g, l0.max(l1), 3, 40.0, 200.0);
    synthetic::add_gaussian_noise(&mut v, 6.0, 5);
    let q: Volume<u8> = synthetic::quantise(&v);
    write_tiff_slices(&q, &dir.path().join("slices"), "scan").unwrap();
    let cfg = write(
        dir.path(),
        "grains.toml",
        &format!(
            "[grain.ct]\npath = \"slices\"\nvoxel = \"10 um\"\npick = \"all\"\n\
             sh_fit = {{ degree = 8 }}\nmesh = {{ h = 0.015e-3 }}\n{MATERIAL}"
        ),
    );
    let (mesh, _) = mesh_of(&cfg).unwrap_or_else(|e| panic!("{e}"));
    let sets: Vec<(&String, &Vec<usize>)> = mesh
        .element_sets
        .iter()
        .filter(|(k, _)| k.starts_with("grain_"))
        .collect();
    assert_eq!(sets.len(), 2, "{:?}", mesh.element_sets.keys());
    let mut vols: Vec<(f64, f64)> = sets
        .iter()
        .map(|(_, tets)| {
            let mut vol = 0.0;
            let mut cx = 0.0;
            for &t in tets.iter() {
                let p = mesh.tets[t].map(|i| mesh.points[i]);
                let vt = tet_volume(&p[0], &p[1], &p[2], &p[3]);
                vol += vt;
                cx += vt * (p[0][0] + p[1][0] + p[2][0] + p[3][0]) / 4.0;
            }
            (cx / vol, vol)
        })
        .collect();
    vols.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (k, (cx, vol)) in vols.iter().enumerate() {
        let exact = 4.0 / 3.0 * PI * r[k].powi(3);
        let e = vol / exact - 1.0;
        assert!(e.abs() < 0.02, "grain {k} (x = {cx:e}): volume error {e}");
        assert!(
            (cx - c[k][0]).abs() < H,
            "grain {k} centre x {cx:e} vs {:e}",
            c[k][0]
        );
    }
    assert!(min_tet_volume(&mesh) > 0.0);
}
