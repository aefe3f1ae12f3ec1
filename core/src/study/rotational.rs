//! Rotational point loading (PHYSICS.md section 10.3): one grain loaded diametrically along
//! many directions by two spherical caps.
//!
//! **Directions.** `n` directions from the golden (Fibonacci) spiral on the hemisphere
//! `z' > 0` of the grain's principal frame ([`crate::geometry::report::hemisphere_spiral`]):
//! equal-area bands in `z'`, azimuth stepped by the golden angle, so each direction stands
//! for an equal share `2 pi / n` sr of the hemisphere. A diameter and its negative are the
//! same, so a hemisphere covers every diameter once. The three principal axes (long,
//! intermediate, short) are added when asked.
//!
//! **Contact vertices and rotation.** For each direction `u` the two surface vertices
//! nearest the line through the mass centre along `u` (one on each side) are the contact
//! points ([`crate::geometry::report::contact_vertices`]); their chord is the loaded
//! diameter, of length `d`. The grain is moved so that its mass centre is at the origin
//! and rotated (a proper rotation, so tets stay positively oriented) so that the chord is
//! parallel to `+z`, the end on the `+u` side on top. Tool 0 of the base scene becomes a
//! cap of radius `cap_radius` above the top vertex, tool 1 a cap below the bottom vertex,
//! each on the vertical line through its vertex and moved out until it touches the grain
//! without penetrating any surface vertex; their motions are those of the base scene
//! (they should move along z). `breakage.loading_distance` is set to `d`.
//!
//! **Duplicates.** On a coarse surface several directions (typically near the short axis)
//! can pick the same pair of contact vertices, and so give identical cases. With
//! `dedupe_contacts` (the default) only one direction per vertex pair is kept: a principal
//! axis if the group has one, else the first spiral direction; the others are listed as
//! [`DuplicateDirection`]s (in `fdem study --check` and in the report).

use crate::error::{Error, Result};
use crate::geometry::report::shape_report;
use crate::mesh::{Point, TetMesh};
use serde::{Deserialize, Serialize};

/// The `[rotational]` table of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotationalSpec {
    /// Spiral directions on the hemisphere (default 30).
    #[serde(default = "default_directions")]
    pub directions: usize,
    /// Also load along the three principal axes (default true).
    #[serde(default = "yes")]
    pub principal_axes: bool,
    /// Radius of the two spherical caps \[m\] (default 0.2e-3).
    #[serde(default = "default_cap")]
    pub cap_radius: f64,
    /// Add one case between flat platens along the short principal axis (PHYSICS.md
    /// section 10.4), labelled `platens-S` (default false).
    #[serde(default)]
    pub platens_short_axis: bool,
    /// Hold the grain's nodes at the two contact vertices laterally (x and y prescribed
    /// fixed, z free) in the cap cases (default true). A grain free between two caps
    /// squirts out sideways when the surface normals at the contact points lean more
    /// than the friction angle from the axis; holding the two contact points (no slip
    /// there, the load still goes through contact) keeps every direction a loading test.
    /// The reactions do no work (the held components do not move), so the energy ledger
    /// is unchanged. `false`: caps and friction only.
    #[serde(default = "yes")]
    pub hold_contacts: bool,
    /// Keep one direction per pair of contact vertices (default true; see the module doc).
    #[serde(default = "yes")]
    pub dedupe_contacts: bool,
}

fn default_directions() -> usize {
    30
}
fn yes() -> bool {
    true
}
fn default_cap() -> f64 {
    0.2e-3
}

impl Default for RotationalSpec {
    fn default() -> Self {
        RotationalSpec {
            directions: default_directions(),
            principal_axes: true,
            cap_radius: default_cap(),
            platens_short_axis: false,
            hold_contacts: true,
            dedupe_contacts: true,
        }
    }
}

/// One loading direction of a grain, ready to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RotationalCase {
    /// `spiral-<i>` or `principal-L`, `-I`, `-S`.
    pub label: String,
    /// Unit loading direction in the frame of the unrotated grain.
    pub direction: Point,
    /// Rotation applied to the grain (row-major), after moving its mass centre to the origin.
    pub rotation: [[f64; 3]; 3],
    /// Mass centre of the unrotated grain \[m\].
    pub centre: Point,
    /// Contact vertex positions after the rotation, top (+z end) then bottom \[m\].
    pub contacts: [Point; 2],
    /// Distance d between the two contact vertices \[m\].
    pub distance: f64,
    /// Curvedness of the top and bottom contact vertices [1/m].
    pub curvedness: [f64; 2],
    /// Combined curvedness k_com = sqrt((kC_1^2 + kC_2^2)/2) [1/m].
    pub k_com: f64,
    /// Cap radius \[m\]; 0 for the platen case.
    pub cap_radius: f64,
    /// Tools 0 and 1 are flat platens (normals -z and +z, touching) instead of caps.
    #[serde(default)]
    pub platens: bool,
    /// The contact vertices are held laterally ([`RotationalSpec::hold_contacts`]).
    #[serde(default)]
    pub hold_contacts: bool,
    /// Centres of the caps (tool 0 on top, tool 1 below) \[m\].
    pub cap_centres: [Point; 2],
}

/// The proper rotation (row-major) taking the unit vector `u` onto `+z` when `u_z >= 0`
/// and `-u` onto `+z` otherwise (a diameter has no sign; this keeps `1 + cos` >= 1 so the
/// formula is well conditioned). Rodrigues' form `R = I + [v]x + [v]x^2 / (1 + c)` with
/// `v = w x z`, `c = w . z`, `w = ±u`. `u` must be a unit vector.
pub fn rotation_onto_z(u: &Point) -> [[f64; 3]; 3] {
    let w = if u[2] >= 0.0 { *u } else { u.map(|x| -x) };
    // v = w x z = (w_y, -w_x, 0); c = w_z.
    let (vx, vy, c) = (w[1], -w[0], w[2]);
    let k = 1.0 / (1.0 + c);
    // [v]x = [[0, -vz, vy], [vz, 0, -vx], [-vy, vx, 0]] with vz = 0.
    [
        [1.0 - k * vy * vy, k * vx * vy, vy],
        [k * vx * vy, 1.0 - k * vx * vx, -vx],
        [-vy, vx, 1.0 - k * (vx * vx + vy * vy)],
    ]
}

/// `r p` for a row-major 3x3 `r`.
pub fn apply(r: &[[f64; 3]; 3], p: &Point) -> Point {
    [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2])
}

/// The mesh with every point mapped to `r (p - centre)` \[m\]; tags and sets are kept.
pub fn rotate_mesh(mesh: &TetMesh, r: &[[f64; 3]; 3], centre: &Point) -> TetMesh {
    let mut m = mesh.clone();
    for p in &mut m.points {
        *p = apply(r, &[p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]]);
    }
    m
}

/// Centre of a sphere of `radius` \[m\] on the vertical line through `vertex`, above it
/// (`up`) or below it, placed as close as possible without any of `points` inside it:
/// `vertex ± (radius + e) z` with the smallest `e >= 0` found by raising `e` to the exit
/// root of the quadratic `|x - c(e)|^2 = radius^2` of any point still inside, until no
/// point is (each raise is exact; `e` only grows, so the loop ends).
pub fn cap_centre(points: &[Point], vertex: &Point, radius: f64, up: bool) -> Point {
    let s = if up { 1.0 } else { -1.0 };
    let r2 = radius * radius;
    let mut e = 0.0f64;
    for _ in 0..=points.len() {
        let mut moved = false;
        for x in points {
            // Coordinates relative to vertex + s (radius + e) z, the vertical one outward.
            let w = [
                x[0] - vertex[0],
                x[1] - vertex[1],
                s * (x[2] - vertex[2]) - radius,
            ];
            let dz = w[2] - e;
            let d2 = w[0] * w[0] + w[1] * w[1] + dz * dz;
            // Relative slack: round-off of a point exactly on the sphere is not inside.
            if d2 < r2 * (1.0 - 1e-12) {
                let disc = (r2 - w[0] * w[0] - w[1] * w[1]).max(0.0);
                e = e.max(w[2] + disc.sqrt());
                moved = true;
            }
        }
        if !moved {
            break;
        }
    }
    [vertex[0], vertex[1], vertex[2] + s * (radius + e)]
}

pub use crate::mesh::topology::boundary_surface;

/// A direction left out because it loads the same pair of contact vertices as another.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DuplicateDirection {
    /// The direction left out, e.g. `spiral-1`.
    pub label: String,
    /// The direction kept for the same vertex pair, e.g. `principal-S`.
    pub same_as: String,
}

/// The loading directions of `mesh` for `spec` ([`rotational_plan`] without the list of
/// directions left out as duplicates).
pub fn rotational_cases(mesh: &TetMesh, spec: &RotationalSpec) -> Result<Vec<RotationalCase>> {
    Ok(rotational_plan(mesh, spec)?.0)
}

/// The loading directions of `mesh` for `spec`, each with its rotation, contact points,
/// curvatures and cap centres, and the directions left out as duplicates (with
/// `spec.dedupe_contacts`). Errors: a spec that is out of range, a surface on which a
/// direction finds no contact vertex on one side.
pub fn rotational_plan(
    mesh: &TetMesh,
    spec: &RotationalSpec,
) -> Result<(Vec<RotationalCase>, Vec<DuplicateDirection>)> {
    if !(spec.cap_radius.is_finite() && spec.cap_radius > 0.0) {
        return Err(Error::Other(format!(
            "rotational.cap_radius = {}: must be a finite number > 0 [m]",
            crate::error::Num(spec.cap_radius)
        )));
    }
    crate::geometry::report::check_directions(
        spec.directions,
        crate::geometry::report::MAX_STUDY_DIRECTIONS,
        "rotational.directions",
    )?;
    if spec.directions == 0 && !spec.principal_axes {
        return Err(Error::Other(
            "rotational: directions = 0 and principal_axes = false leave no direction".into(),
        ));
    }
    let surface = boundary_surface(mesh)?;
    let report = shape_report(&surface, spec.directions);
    let kc = &report.vertex_curvedness;
    let c = report.centre;
    let mut out = Vec::new();
    let wanted: Vec<_> = report
        .directions
        .iter()
        .filter(|d| spec.principal_axes || !d.label.starts_with("principal"))
        .collect();
    // The kept direction of each unordered vertex pair: a principal axis if any, else the first.
    let pair = |d: &crate::geometry::report::LoadingDirection| {
        (d.vertex_a.min(d.vertex_b), d.vertex_a.max(d.vertex_b))
    };
    let mut keeper: std::collections::BTreeMap<(usize, usize), usize> = Default::default();
    for (k, d) in wanted.iter().enumerate() {
        let e = keeper.entry(pair(d)).or_insert(k);
        if !wanted[*e].label.starts_with("principal") && d.label.starts_with("principal") {
            *e = k;
        }
    }
    let mut duplicates = Vec::new();
    for (k, dir) in wanted.iter().enumerate() {
        let kept = keeper[&pair(dir)];
        if spec.dedupe_contacts && kept != k {
            duplicates.push(DuplicateDirection {
                label: dir.label.clone(),
                same_as: wanted[kept].label.clone(),
            });
            continue;
        }
        let (pa, pb) = (surface.points[dir.vertex_a], surface.points[dir.vertex_b]);
        let chord = [pa[0] - pb[0], pa[1] - pb[1], pa[2] - pb[2]];
        let len = (chord[0] * chord[0] + chord[1] * chord[1] + chord[2] * chord[2]).sqrt();
        if len <= 0.0 {
            return Err(Error::Model(format!(
                "rotational direction {}: the two contact vertices coincide",
                dir.label
            )));
        }
        let r = rotation_onto_z(&chord.map(|x| x / len));
        let rotated: Vec<Point> = surface
            .points
            .iter()
            .map(|p| apply(&r, &[p[0] - c[0], p[1] - c[1], p[2] - c[2]]))
            .collect();
        let (ra, rb) = (rotated[dir.vertex_a], rotated[dir.vertex_b]);
        let (top, bottom, k_top, k_bottom) = if ra[2] >= rb[2] {
            (ra, rb, kc[dir.vertex_a], kc[dir.vertex_b])
        } else {
            (rb, ra, kc[dir.vertex_b], kc[dir.vertex_a])
        };
        out.push(RotationalCase {
            label: dir.label.clone(),
            direction: dir.direction,
            rotation: r,
            centre: c,
            contacts: [top, bottom],
            distance: dir.distance,
            curvedness: [k_top, k_bottom],
            k_com: dir.k_com,
            cap_radius: spec.cap_radius,
            platens: false,
            hold_contacts: spec.hold_contacts,
            cap_centres: [
                cap_centre(&rotated, &top, spec.cap_radius, true),
                cap_centre(&rotated, &bottom, spec.cap_radius, false),
            ],
        });
    }
    if spec.platens_short_axis {
        let u = report.principal_axes[2];
        let r = rotation_onto_z(&u);
        let rotated: Vec<Point> = surface
            .points
            .iter()
            .map(|p| apply(&r, &[p[0] - c[0], p[1] - c[1], p[2] - c[2]]))
            .collect();
        // The platens touch the extreme vertices along z.
        let (mut top, mut bottom) = (0, 0);
        for (i, p) in rotated.iter().enumerate() {
            if p[2] > rotated[top][2] {
                top = i;
            }
            if p[2] < rotated[bottom][2] {
                bottom = i;
            }
        }
        let (kt, kb) = (kc[top], kc[bottom]);
        out.push(RotationalCase {
            label: "platens-S".into(),
            direction: u,
            rotation: r,
            centre: c,
            contacts: [rotated[top], rotated[bottom]],
            distance: rotated[top][2] - rotated[bottom][2],
            curvedness: [kt, kb],
            k_com: ((kt * kt + kb * kb) / 2.0).sqrt(),
            cap_radius: 0.0,
            platens: true,
            hold_contacts: false,
            cap_centres: [rotated[top], rotated[bottom]],
        });
    }
    Ok((out, duplicates))
}
