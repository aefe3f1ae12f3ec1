//! Surface generators: sizes in metres, and errors for bad input.

use fdem_core::geometry::generators::{
    ellipsoid_surface, sh_file_surface, sphere_surface, synthetic_surface,
};
use fdem_core::geometry::synthetic::SyntheticSpectrum;
use fdem_core::mesh::norm;

#[test]
fn sizes_in_metres() {
    let s = sphere_surface(1e-3, 2).unwrap();
    assert_eq!(s.triangles.len(), 320);
    assert!(s.points.iter().all(|p| (norm(p) - 0.5e-3).abs() < 1e-18));
    let e = ellipsoid_surface([2.6e-3, 1.3e-3, 0.65e-3], 3).unwrap();
    // Every vertex on x²/a² + y²/b² + z²/c² = 1 (rounding).
    for p in &e.points {
        let f = (p[0] / 1.3e-3).powi(2) + (p[1] / 0.65e-3).powi(2) + (p[2] / 0.325e-3).powi(2);
        assert!((f - 1.0).abs() < 1e-14);
    }
    let g = synthetic_surface(5, &SyntheticSpectrum::default(), 3).unwrap();
    assert_eq!(g.triangles.len(), 1280);
    // Radii of a 1 mm equivalent-diameter grain with elongation and flatness 0.8 lie between
    // a fifth and a full millimetre.
    assert!(g.points.iter().all(|p| (0.2e-3..1e-3).contains(&norm(p))));
}

#[test]
fn bad_input_errors_name_the_problem() {
    assert!(sphere_surface(-1.0, 2)
        .unwrap_err()
        .to_string()
        .contains("diameter"));
    assert!(ellipsoid_surface([1.0, f64::NAN, 1.0], 2)
        .unwrap_err()
        .to_string()
        .contains("dimensions[1]"));
    let spec = SyntheticSpectrum {
        elongation: 0.0,
        ..Default::default()
    };
    assert!(synthetic_surface(1, &spec, 2)
        .unwrap_err()
        .to_string()
        .contains("elongation"));
    let missing = std::path::Path::new("/nonexistent/fdem/grain.sh");
    assert!(sh_file_surface(missing, 2)
        .unwrap_err()
        .to_string()
        .contains("grain.sh"));
    // A file whose radius changes sign (a dominant degree-1 term) is not star-shaped.
    let dir = std::env::temp_dir().join(format!("fdem-geo-gen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.sh");
    std::fs::write(&p, "# units: mm\n0 0 1.0 0\n1 0 3.0 0\n").unwrap();
    let e = sh_file_surface(&p, 2).unwrap_err().to_string();
    assert!(e.contains("star-shaped") && e.contains("bad.sh"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
