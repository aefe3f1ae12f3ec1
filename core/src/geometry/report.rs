//! Shape report of a closed grain surface: mass properties, principal frame, curvatures,
//! vertex-antipodal diameters and loading directions (PHYSICS.md sections 8 and 10.3).

use super::curvature::vertex_curvatures;
use super::icosphere::{antipodes_about, normalize};
use super::measures::{principal_frame, surface_mass_properties};
use crate::mesh::{cross, dot, norm, sub, Point, SurfaceMesh};
use serde::{Deserialize, Serialize};

/// Minimum, maximum and vertex average of a per-vertex quantity.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Average over vertices (unweighted).
    pub mean: f64,
}

impl Stats {
    fn of(v: &[f64]) -> Stats {
        if v.is_empty() {
            return Stats {
                min: 0.0,
                max: 0.0,
                mean: 0.0,
            };
        }
        Stats {
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            mean: v.iter().sum::<f64>() / v.len() as f64,
        }
    }
}

/// A diameter through the mass centre ending at two vertices.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Diameter {
    /// First vertex (the smaller id of the pair).
    pub vertex_a: usize,
    /// Its antipodal partner.
    pub vertex_b: usize,
    /// Distance between the two vertices \[m\].
    pub length: f64,
    /// Combined curvedness `sqrt((kC_a^2 + kC_b^2)/2)` [1/m].
    pub k_com: f64,
}

/// A loading direction mapped to its two contact vertices.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LoadingDirection {
    /// `"spiral-<i>"` for the spiral directions, `"principal-L"`, `"-I"`, `"-S"` for the axes.
    pub label: String,
    /// Unit direction (world frame).
    pub direction: Point,
    /// Contact vertex on the `+direction` side: the vertex nearest the line through the
    /// mass centre along `direction`.
    pub vertex_a: usize,
    /// Contact vertex on the `-direction` side.
    pub vertex_b: usize,
    /// Distance between the two contact vertices \[m\] (the `d` of `sigma_f = F/d^2`).
    pub distance: f64,
    /// Combined curvedness of the two contact vertices [1/m].
    pub k_com: f64,
}

/// Everything `fdem shape` reports about one closed surface. Lengths in m, curvatures in
/// 1/m, volume in m^3, inertia per unit density in m^5.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShapeReport {
    /// Number of vertices.
    pub vertices: usize,
    /// Number of triangles.
    pub triangles: usize,
    /// Enclosed volume [m^3].
    pub volume: f64,
    /// Surface area [m^2].
    pub surface_area: f64,
    /// Diameter of the sphere of equal volume \[m\].
    pub equivalent_diameter: f64,
    /// Mass centre \[m\].
    pub centre: Point,
    /// Inertia tensor about the centre per unit density [m^5].
    pub inertia: [[f64; 3]; 3],
    /// Principal axes (unit, long, intermediate, short).
    pub principal_axes: [Point; 3],
    /// Principal dimensions L >= I >= S: vertex extents along the axes \[m\].
    pub principal_dimensions: [f64; 3],
    /// Elongation I/L.
    pub elongation: f64,
    /// Flatness S/I.
    pub flatness: f64,
    /// Mean curvature statistics [1/m].
    pub mean_curvature: Stats,
    /// Gaussian curvature statistics [1/m^2].
    pub gaussian_curvature: Stats,
    /// Curvedness statistics [1/m].
    pub curvedness: Stats,
    /// `Σ K_g A / (4π)`: 1 for a closed genus-0 surface.
    pub gauss_bonnet: f64,
    /// Per-vertex curvedness [1/m].
    pub vertex_curvedness: Vec<f64>,
    /// Every vertex-antipodal diameter through the mass centre, each pair once.
    pub diameters: Vec<Diameter>,
    /// Spiral loading directions followed by the three principal axes.
    pub directions: Vec<LoadingDirection>,
}

/// The most loading directions a shape report takes: a spiral of a million directions is
/// already 0.2 degrees apart, and the cap keeps a mistyped count from exhausting memory
/// (see [`check_directions`]).
pub const MAX_DIRECTIONS: usize = 1_000_000;

/// The most directions of a rotational study, where each is a whole case (a folder and a
/// run): ten thousand are 1.2 degrees apart.
pub const MAX_STUDY_DIRECTIONS: usize = 10_000;

/// `Ok` for a direction count of at most `max`; else the error naming `what` (the field
/// or the flag) and the value.
pub fn check_directions(n: usize, max: usize, what: &str) -> crate::error::Result<()> {
    if n > max {
        return Err(crate::error::Error::Other(format!(
            "{what} = {n}: at most {max} directions"
        )));
    }
    Ok(())
}

/// `n` directions on the hemisphere `z' > 0` of the frame `axes` (z' along `axes[2]`) from
/// the golden (Fibonacci) spiral: equal-area bands in `z'`, azimuth stepped by the golden
/// angle. A diameter and its opposite are the same, so a hemisphere covers all of them.
pub fn hemisphere_spiral(n: usize, axes: &[Point; 3]) -> Vec<Point> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            let (x, y) = (r * phi.cos(), r * phi.sin());
            normalize(&[
                x * axes[0][0] + y * axes[1][0] + z * axes[2][0],
                x * axes[0][1] + y * axes[1][1] + z * axes[2][1],
                x * axes[0][2] + y * axes[1][2] + z * axes[2][2],
            ])
        })
        .collect()
}

/// The two vertices nearest the line through `centre` along the unit `dir`, one with a
/// positive and one with a negative projection on `dir` (ties: the farther from the centre).
/// Returns `None` if one side has no vertex.
pub fn contact_vertices(points: &[Point], centre: &Point, dir: &Point) -> Option<(usize, usize)> {
    let mut best = [(f64::INFINITY, 0.0, usize::MAX); 2];
    for (i, p) in points.iter().enumerate() {
        let d = sub(p, centre);
        let s = dot(&d, dir);
        let perp = norm(&[d[0] - s * dir[0], d[1] - s * dir[1], d[2] - s * dir[2]]);
        let side = if s > 0.0 {
            0
        } else if s < 0.0 {
            1
        } else {
            continue;
        };
        let b = &mut best[side];
        if perp < b.0 || (perp == b.0 && s.abs() > b.1) {
            *b = (perp, s.abs(), i);
        }
    }
    if best[0].2 == usize::MAX || best[1].2 == usize::MAX {
        None
    } else {
        Some((best[0].2, best[1].2))
    }
}

fn combined(kc: &[f64], a: usize, b: usize) -> f64 {
    ((kc[a] * kc[a] + kc[b] * kc[b]) / 2.0).sqrt()
}

/// Shape report of a closed, outward-oriented surface with `n_directions` spiral loading
/// directions (plus the three principal axes). Diameters pair each vertex with the vertex
/// whose direction from the mass centre is most nearly opposite.
pub fn shape_report(surface: &SurfaceMesh, n_directions: usize) -> ShapeReport {
    let props = surface_mass_properties(surface);
    let frame = principal_frame(&props, &surface.points);
    let curv = vertex_curvatures(surface);
    let kc = &curv.curvedness;
    let c = props.centre;
    let pts = &surface.points;
    let area: f64 = surface
        .triangles
        .iter()
        .map(|t| {
            0.5 * norm(&cross(
                &sub(&pts[t[1]], &pts[t[0]]),
                &sub(&pts[t[2]], &pts[t[0]]),
            ))
        })
        .sum();
    let partner = antipodes_about(surface, &c);
    let mut diameters = Vec::new();
    for (i, &j) in partner.iter().enumerate() {
        // Keep mutual pairs once; a one-sided match (irregular scans) is kept from its lower id.
        if j == usize::MAX || j == i || (partner[j] == i && j < i) {
            continue;
        }
        diameters.push(Diameter {
            vertex_a: i,
            vertex_b: j,
            length: norm(&sub(&pts[i], &pts[j])),
            k_com: combined(kc, i, j),
        });
    }
    let mut dirs: Vec<(String, Point)> = hemisphere_spiral(n_directions, &frame.axes)
        .into_iter()
        .enumerate()
        .map(|(i, d)| (format!("spiral-{i}"), d))
        .collect();
    for (k, name) in ["L", "I", "S"].iter().enumerate() {
        dirs.push((format!("principal-{name}"), frame.axes[k]));
    }
    let directions = dirs
        .into_iter()
        .filter_map(|(label, d)| {
            let (a, b) = contact_vertices(pts, &c, &d)?;
            Some(LoadingDirection {
                label,
                direction: d,
                vertex_a: a,
                vertex_b: b,
                distance: norm(&sub(&pts[a], &pts[b])),
                k_com: combined(kc, a, b),
            })
        })
        .collect();
    let gb: f64 = curv
        .gaussian
        .iter()
        .zip(&curv.area)
        .map(|(g, a)| g * a)
        .sum();
    let dims = frame.dimensions;
    ShapeReport {
        vertices: pts.len(),
        triangles: surface.triangles.len(),
        volume: props.volume,
        surface_area: area,
        equivalent_diameter: (6.0 * props.volume.max(0.0) / std::f64::consts::PI).cbrt(),
        centre: c,
        inertia: props.inertia,
        principal_axes: frame.axes,
        principal_dimensions: dims,
        elongation: if dims[0] > 0.0 {
            dims[1] / dims[0]
        } else {
            0.0
        },
        flatness: if dims[1] > 0.0 {
            dims[2] / dims[1]
        } else {
            0.0
        },
        mean_curvature: Stats::of(&curv.mean),
        gaussian_curvature: Stats::of(&curv.gaussian),
        curvedness: Stats::of(kc),
        gauss_bonnet: gb / (4.0 * std::f64::consts::PI),
        vertex_curvedness: kc.clone(),
        diameters,
        directions,
    }
}
