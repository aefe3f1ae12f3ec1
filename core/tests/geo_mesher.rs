//! Built-in star-shaped tet mesher: validity, conformity, quality and volume.

use fdem_core::geometry::generators::ellipsoid_surface;
use fdem_core::geometry::measures::{surface_volume, tet_mass_properties};
use fdem_core::geometry::synthetic::{synthetic_grain, SyntheticSpectrum};
use fdem_core::mesh::mesher::{
    mesh_star_shaped, mesh_star_surface, MeshQuality, MesherOptions, RefinementPoint,
};
use fdem_core::mesh::topology::Facets;
use fdem_core::mesh::{SurfaceMesh, TetMesh};
use std::f64::consts::PI;

/// Independent checks of a mesh: every tet positive (TetMesh::bad_tets), conforming (each
/// facet shared by at most two tets and the boundary facets are exactly the surface
/// triangles), and the tet volume equals the volume enclosed by the boundary triangles (no
/// overlaps, no gaps: both are sums of exact signed volumes, equal to rounding).
fn check_valid(m: &TetMesh, q: &MeshQuality) {
    let (inv, degen) = m.bad_tets(1e-6);
    assert!(
        inv.is_empty() && degen.is_empty(),
        "inverted {inv:?} degenerate {degen:?}"
    );
    assert!(q.min_volume > 0.0);
    let f = Facets::of(m).expect("manifold");
    assert_eq!(
        f.boundary.len(),
        m.triangles.len(),
        "boundary facets are the surface triangles"
    );
    let surf = SurfaceMesh {
        points: m.points.clone(),
        triangles: m.triangles.clone(),
    };
    let vs = surface_volume(&surf);
    assert!(
        (m.volume() - vs).abs() < 1e-12 * vs,
        "{} vs {vs}",
        m.volume()
    );
    assert_eq!(q.tets, m.tets.len());
}

#[test]
fn one_mm_sphere() {
    let r = 0.5e-3;
    let (m, q) = mesh_star_shaped([0.0; 3], &|_u| r, &MesherOptions::new(0.075e-3)).unwrap();
    println!("sphere: {q:?}");
    check_valid(&m, &q);
    // The surface is the 1,280-triangle icosphere of radius 0.5 mm, whose enclosed volume is
    // 0.9913938 of the sphere's (computed independently): the mesh volume must match it, and
    // be within 1 % of pi d^3 / 6.
    assert_eq!(m.triangles.len(), 1280);
    let exact = PI * 1e-9 / 6.0;
    assert!((q.volume / exact - 0.991_393_842_6).abs() < 1e-9);
    assert!(q.volume_error.abs() < 0.01);
    assert!(
        (q.reference_volume / exact - 1.0).abs() < 1e-12,
        "quadrature of a constant radius"
    );
    // Documented quality: measured 36.7 degrees; the bound guards against regressions.
    assert!(q.min_dihedral_deg > 35.0, "{}", q.min_dihedral_deg);
    // Documented size: 7,760 tets for the default grading.
    assert!((5_000..10_000).contains(&q.tets), "{}", q.tets);
    // Mass centre at the centre (central symmetry of the layout), to rounding.
    let mp = tet_mass_properties(&m);
    assert!(mp.centre.iter().all(|c| c.abs() < 1e-15));
}

#[test]
fn ellipsoid_2_6_by_1_3_by_0_65_mm() {
    let (a, b, c) = (1.3e-3, 0.65e-3, 0.325e-3);
    let ell = move |u: &[f64; 3]| {
        1.0 / ((u[0] / a).powi(2) + (u[1] / b).powi(2) + (u[2] / c).powi(2)).sqrt()
    };
    let (m, q) = mesh_star_shaped([0.0; 3], &ell, &MesherOptions::new(0.075e-3)).unwrap();
    println!("ellipsoid: {q:?}");
    check_valid(&m, &q);
    // Reference volume: the product-rule quadrature converges to 4 pi abc / 3.
    let exact = 4.0 * PI * a * b * c / 3.0;
    assert!((q.reference_volume / exact - 1.0).abs() < 1e-8);
    assert!(q.volume_error.abs() < 0.01, "{}", q.volume_error);
    // Every surface node lies on the ellipsoid (nodes are placed on the radius function).
    for &i in &m.node_sets["surface"] {
        let p = m.points[i];
        let f = (p[0] / a).powi(2) + (p[1] / b).powi(2) + (p[2] / c).powi(2);
        assert!((f - 1.0).abs() < 1e-12);
    }
    // Documented quality: measured 15.1 degrees (brief's aim: 10); regression guard 12.5.
    assert!(q.min_dihedral_deg > 12.5, "{}", q.min_dihedral_deg);
}

#[test]
fn five_synthetic_grains() {
    let spec = SyntheticSpectrum::default();
    for seed in 1..=5u64 {
        let g = synthetic_grain(seed, &spec).unwrap();
        let f = |u: &[f64; 3]| g.radius(u);
        // h = 0.045 mm puts 5,120 triangles on the surface; at 1,280 the polygonal surface
        // misses about 1 % of the volume of these rough grains.
        let (m, q) = mesh_star_shaped(g.centre, &f, &MesherOptions::new(0.045e-3)).unwrap();
        println!("grain {seed}: tets {} min dihedral {:.2} deg, min radius ratio {:.3}, volume error {:.5}", q.tets, q.min_dihedral_deg, q.min_radius_ratio, q.volume_error);
        check_valid(&m, &q);
        // Reference volume from the mesher's quadrature agrees with the SH volume (exact rule).
        assert!((q.reference_volume / g.volume() - 1.0).abs() < 1e-10);
        assert!(q.volume_error.abs() < 0.01);
        // Measured 17.0-20.2 degrees over seeds 1-5; regression guard 15.
        assert!(q.min_dihedral_deg > 15.0);
    }
}

#[test]
fn mesh_from_a_surface_mesh() {
    let s = ellipsoid_surface([1.2e-3, 1.0e-3, 0.8e-3], 4).unwrap();
    let (m, q) = mesh_star_surface(&s, [0.0; 3], &MesherOptions::new(0.06e-3)).unwrap();
    check_valid(&m, &q);
    // Reference is the enclosed volume of the input surface; the resampled surface is within 1 %.
    assert!((q.reference_volume - surface_volume(&s)).abs() < 1e-15);
    assert!(q.volume_error.abs() < 0.01, "{}", q.volume_error);
}

#[test]
fn contact_pole_refinement_moves_nodes_to_the_poles() {
    let r = 0.5e-3;
    let h = 0.075e-3;
    let mut o = MesherOptions::new(h);
    let (plain, _) = mesh_star_shaped([0.0; 3], &|_u| r, &o).unwrap();
    o.refinement = vec![
        RefinementPoint {
            point: [0.0, 0.0, r],
            size: h / 3.0,
            radius: 0.1e-3,
        },
        RefinementPoint {
            point: [0.0, 0.0, -r],
            size: h / 3.0,
            radius: 0.1e-3,
        },
    ];
    let (m, q) = mesh_star_shaped([0.0; 3], &|_u| r, &o).unwrap();
    println!("refined: {q:?}");
    check_valid(&m, &q);
    assert_eq!(
        m.tets.len(),
        plain.tets.len(),
        "r-refinement keeps the topology"
    );
    // Mean surface edge within 0.05 mm of each pole: about h/3 (accept below h/2), against
    // about h without refinement.
    let mean_edge = |mesh: &TetMesh, pole: [f64; 3]| {
        let (mut sum, mut n) = (0.0, 0);
        for t in &mesh.triangles {
            for e in 0..3 {
                let (p, q) = (mesh.points[t[e]], mesh.points[t[(e + 1) % 3]]);
                let mid = [
                    (p[0] + q[0]) / 2.0 - pole[0],
                    (p[1] + q[1]) / 2.0 - pole[1],
                    (p[2] + q[2]) / 2.0 - pole[2],
                ];
                if fdem_core::mesh::norm(&mid) < 0.05e-3 {
                    sum += fdem_core::mesh::norm(&fdem_core::mesh::sub(&p, &q));
                    n += 1;
                }
            }
        }
        assert!(n > 0);
        sum / n as f64
    };
    for pole in [[0.0, 0.0, r], [0.0, 0.0, -r]] {
        let fine = mean_edge(&m, pole);
        let coarse = mean_edge(&plain, pole);
        println!("edge at pole: {fine:e} (plain {coarse:e})");
        assert!(fine < 0.5 * h && coarse > 0.7 * h);
    }
    // Measured 18.6 degrees; regression guard 17.
    assert!(q.min_dihedral_deg > 17.0);
}

#[test]
fn options_from_toml() {
    // Only `h` is required; the rest default (documented values), unknown fields are refused.
    let o: MesherOptions = toml::from_str("h = 7.5e-5").unwrap();
    assert_eq!(o, MesherOptions::new(7.5e-5));
    assert_eq!((o.grading, o.stretch), (1.5, 0.75));
    let e = toml::from_str::<MesherOptions>("h = 7.5e-5\ngradin = 2.0")
        .unwrap_err()
        .to_string();
    assert!(e.contains("gradin"), "{e}");
}

#[test]
fn bad_input_is_an_error() {
    let r = |_u: &[f64; 3]| 0.5e-3;
    for h in [0.0, -1.0, f64::NAN] {
        assert!(mesh_star_shaped([0.0; 3], &r, &MesherOptions::new(h)).is_err());
    }
    // An element size needing more than 7 icosphere levels is refused, not silently capped.
    let e = mesh_star_shaped([0.0; 3], &r, &MesherOptions::new(1e-7)).unwrap_err();
    assert!(e.to_string().contains("too small"), "{e}");
    let mut o = MesherOptions::new(0.1e-3);
    o.grading = 0.5;
    assert!(mesh_star_shaped([0.0; 3], &r, &o)
        .unwrap_err()
        .to_string()
        .contains("grading"));
    // A radius that vanishes in some direction is not star-shaped.
    let bad = |u: &[f64; 3]| 0.5e-3 * u[0];
    let e = mesh_star_shaped([0.0; 3], &bad, &MesherOptions::new(0.1e-3)).unwrap_err();
    assert!(e.to_string().contains("star-shaped"), "{e}");
    let mut o = MesherOptions::new(0.1e-3);
    o.refinement = vec![RefinementPoint {
        point: [0.5e-3, 0.0, 0.0],
        size: 0.01e-3,
        radius: 0.1e-3,
    }];
    assert!(mesh_star_shaped([0.0; 3], &r, &o)
        .unwrap_err()
        .to_string()
        .contains("refinement[0].size"));
}
