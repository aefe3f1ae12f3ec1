//! Building the flat-array model from a scene and its mesh.

use super::tools::{RigidTool, ToolGeometry};
use super::{Csr, Model, NodeConstraint};
use crate::error::{Error, Result};
use crate::mesh::topology::{split_nodes, Facets, LOCAL_FACES};
use crate::mesh::{cross, dot, norm, sub, TetMesh};
use crate::scene::{Generator, NodeSelector, Region, Scene, ToolShape};
use nalgebra::Matrix3;

/// Facts about the built model for `fdem check` and the run log.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct BuildReport {
    /// Nodes in the mesh before splitting.
    pub mesh_nodes: usize,
    /// Nodes after FDEM splitting.
    pub nodes: usize,
    /// Tets.
    pub tets: usize,
    /// Cohesive interface elements.
    pub cies: usize,
    /// Interior facets in the mesh.
    pub interior_facets: usize,
    /// Outer surface triangles.
    pub surface_faces: usize,
    /// Volume [m^3].
    pub volume: f64,
    /// Mass \[kg\].
    pub mass: f64,
    /// Smallest tet height \[m\].
    pub min_height: f64,
    /// Distance between the contact points of the first two tools \[m\], if any.
    pub loading_distance: Option<f64>,
    /// Loading axis (from tool 0 into the grain).
    pub loading_axis: Option<[f64; 3]>,
    /// Warnings from reading and building.
    pub warnings: Vec<String>,
}

/// The grain's tet mesh: read from file, generated, or built from a CT scan or a surface
/// file (see [`super::grain_source`]); coordinates in metres.
///
/// A mesh file that cannot be read is an error of the config ([`Error::Config`] at the
/// `mesh` line, naming the path); one that cannot be parsed stays an [`Error::Mesh`] at
/// its own line, with the config line appended.
pub fn grain_mesh(scene: &Scene) -> Result<(TetMesh, Vec<String>)> {
    if let Some(path) = &scene.grain.mesh {
        let line = scene.line("[grain]", 0, Some("mesh"));
        let (mut mesh, mut notes) = crate::io::read_mesh(path, scene.grain.units.to_metres())
            .map_err(|e| {
                super::grain_source::mesh_error_in_config(
                    scene,
                    e,
                    line,
                    "grain.mesh",
                    "grain.mesh",
                )
            })?;
        if !scene.grain.refinement.is_empty() {
            let r =
                crate::mesh::sphere_refine::refine_sphere_mesh(&mut mesh, &scene.grain.refinement)
                    .map_err(|e| {
                        let m = match e {
                            Error::Model(m) => m,
                            other => other.to_string(),
                        };
                        scene.error_at(
                            scene.line("[grain]", 0, Some("refinement")),
                            format!("{m} (mesh {})", path.display()),
                        )
                    })?;
            notes.push(format!(
                "grain.refinement: {} of {} nodes moved towards {} point(s) on the sphere of radius {:.4e} m (mean boundary edge h = {:.4e} m); min dihedral {:.1} -> {:.1} deg, min radius ratio {:.2} -> {:.2}",
                r.moved,
                mesh.points.len(),
                scene.grain.refinement.len(),
                r.radius,
                r.h,
                r.before.min_dihedral_deg,
                r.after.min_dihedral_deg,
                r.before.min_radius_ratio,
                r.after.min_radius_ratio
            ));
        }
        return Ok((mesh, notes));
    }
    if let Some(ct) = &scene.grain.ct {
        return super::grain_source::ct_grain_mesh(scene, ct);
    }
    if let Some(s) = &scene.grain.surface {
        return super::grain_source::surface_grain_mesh(scene, s, scene.grain.units.to_metres());
    }
    match &scene.grain.generator {
        Some(Generator::Box { min, max, cells }) => {
            let f = scene.grain.units.to_metres();
            Ok((
                crate::mesh::structured::box_mesh(min.map(|v| v * f), max.map(|v| v * f), *cells),
                Vec::new(),
            ))
        }
        Some(g) => generated_mesh(scene, g),
        None => Err(Error::Model(
            "the grain has no mesh, generator, ct or surface".into(),
        )),
    }
}

/// Surface from a curved generator, meshed by the star-shaped mesher. A value the
/// generator or the mesher refuses is an error of the config at its key's line
/// ([`Scene::error_in`]); an SH file that cannot be read names the file and the config line.
fn generated_mesh(scene: &Scene, g: &Generator) -> Result<(TetMesh, Vec<String>)> {
    use crate::geometry as geo;
    let in_generator = |e: Error| match e {
        Error::Mesh { .. } | Error::Io { .. } => super::grain_source::mesh_error_in_config(
            scene,
            e,
            scene.line_of_path("grain.generator.path"),
            "grain.generator.path",
            "grain.generator.path",
        ),
        other => scene.error_in("grain.generator", other),
    };
    let (surface, opts) = match g {
        Generator::Sphere {
            diameter,
            surface_subdivisions,
            mesh,
        } => (geo::sphere_surface(*diameter, *surface_subdivisions), mesh),
        Generator::Ellipsoid {
            dimensions,
            surface_subdivisions,
            mesh,
        } => (
            geo::ellipsoid_surface(*dimensions, *surface_subdivisions),
            mesh,
        ),
        Generator::ShFile {
            path,
            surface_subdivisions,
            mesh,
        } => (geo::sh_file_surface(path, *surface_subdivisions), mesh),
        Generator::Synthetic {
            seed,
            spectrum,
            surface_subdivisions,
            mesh,
        } => (
            geo::synthetic_surface(*seed, &spectrum.unwrap_or_default(), *surface_subdivisions),
            mesh,
        ),
        Generator::Box { .. } => unreachable!("boxes are structured meshes"),
    };
    let surface = surface.map_err(in_generator)?;
    let centre = geo::surface_mass_properties(&surface).centre;
    let (mesh, q) = crate::mesh::mesher::mesh_star_surface(&surface, centre, opts)
        .map_err(|e| scene.error_in("grain.generator.mesh", e))?;
    let note = format!(
        "generated mesh: {} tets, min dihedral {:.1} deg, volume error {:.2} %",
        q.tets,
        q.min_dihedral_deg,
        100.0 * q.volume_error
    );
    Ok((mesh, vec![note]))
}

fn centroid(mesh: &TetMesh, t: usize) -> [f64; 3] {
    let mut c = [0.0; 3];
    for &v in &mesh.tets[t] {
        for (ck, pk) in c.iter_mut().zip(mesh.points[v]) {
            *ck += 0.25 * pk;
        }
    }
    c
}

fn inside_box(p: &[f64; 3], lo: &[f64; 3], hi: &[f64; 3]) -> bool {
    (0..3).all(|k| p[k] >= lo[k] && p[k] <= hi[k])
}

fn unit(v: [f64; 3]) -> [f64; 3] {
    let n = norm(&v);
    v.map(|c| c / n)
}

/// A scene value as the user would write it in TOML (inline), else its Debug form.
/// Floats are written short ([`Num`](crate::error::Num): `1e-300`, not 300 zeros).
fn as_toml<T: serde::Serialize + std::fmt::Debug>(x: &T) -> String {
    toml::Value::try_from(x)
        .map(|v| inline_toml(&v))
        .unwrap_or_else(|_| format!("{x:?}"))
}

fn inline_toml(v: &toml::Value) -> String {
    use toml::Value as V;
    match v {
        V::Float(f) if f.is_nan() => "nan".into(),
        V::Float(f) if f.is_infinite() => if *f > 0.0 { "inf" } else { "-inf" }.into(),
        V::Float(f) => {
            let s = crate::error::Num(*f).to_string();
            // A TOML float needs a point or an exponent.
            if s.contains(['.', 'e']) {
                s
            } else {
                s + ".0"
            }
        }
        V::Array(a) => format!(
            "[{}]",
            a.iter().map(inline_toml).collect::<Vec<_>>().join(", ")
        ),
        V::Table(t) => {
            if t.is_empty() {
                return "{}".into();
            }
            let items: Vec<String> = t
                .iter()
                .map(|(k, v)| {
                    let key = toml::Value::String(k.clone()).to_string();
                    let bare = !k.is_empty()
                        && k.chars()
                            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                    format!(
                        "{} = {}",
                        if bare { k.as_str() } else { &key },
                        inline_toml(v)
                    )
                })
                .collect();
            format!("{{ {} }}", items.join(", "))
        }
        other => other.to_string(),
    }
}

/// Membership of an element set given by name, or by tag when the name is a number.
fn element_set(mesh: &TetMesh, name: &str) -> std::result::Result<Vec<bool>, String> {
    let mut member = vec![false; mesh.tets.len()];
    if let Some(set) = mesh.element_sets.get(name) {
        for &t in set {
            if t < member.len() {
                member[t] = true;
            }
        }
    } else if let Ok(tag) = name.parse::<i64>() {
        for (t, &g) in mesh.tet_tags.iter().enumerate() {
            member[t] = g == tag;
        }
    } else {
        let known: Vec<_> = mesh.element_sets.keys().cloned().collect();
        return Err(format!(
            "cohesive.region: element set {name:?} is not in the mesh; its sets are {known:?} (or give a tet tag as a number)"
        ));
    }
    if !member.iter().any(|&m| m) {
        return Err(format!(
            "cohesive.region: element set {name:?} holds no tet"
        ));
    }
    Ok(member)
}

/// Which interior facets carry a CIE.
fn cracked_facets(
    mesh: &TetMesh,
    facets: &Facets,
    region: &Region,
) -> std::result::Result<Vec<bool>, String> {
    let n = facets.interior.len();
    let in_region: Box<dyn Fn(usize) -> bool> = match region {
        Region::All => return Ok(vec![true; n]),
        Region::None => return Ok(vec![false; n]),
        Region::Box { min, max } => {
            let (lo, hi) = (*min, *max);
            Box::new(move |t| inside_box(&centroid(mesh, t), &lo, &hi))
        }
        Region::Sphere { centre, radius } => {
            let (c, r) = (*centre, *radius);
            Box::new(move |t| norm(&sub(&centroid(mesh, t), &c)) <= r)
        }
        Region::ElementSet(name) => {
            let member = element_set(mesh, name)?;
            Box::new(move |t| member[t])
        }
        Region::Between { a, b } => {
            let (ma, mb) = (element_set(mesh, a)?, element_set(mesh, b)?);
            let cracked: Vec<bool> = facets
                .interior
                .iter()
                .map(|f| (ma[f.tet_a] && mb[f.tet_b]) || (mb[f.tet_a] && ma[f.tet_b]))
                .collect();
            return if cracked.iter().any(|&c| c) {
                Ok(cracked)
            } else {
                Err(format!(
                    "cohesive.region = {} selects no interior facet (of {n})",
                    as_toml(region)
                ))
            };
        }
    };
    let cracked: Vec<bool> = facets
        .interior
        .iter()
        .map(|f| in_region(f.tet_a) && in_region(f.tet_b))
        .collect();
    if !cracked.iter().any(|&c| c) {
        return Err(format!(
            "cohesive.region = {} selects no interior facet (of {n}): no interior facet has both tet centroids inside it",
            as_toml(region)
        ));
    }
    Ok(cracked)
}

/// Build the model. Rejects inverted or degenerate tets (naming them), regions and node
/// sets that select nothing, and tools that start inside the grain.
pub fn build_model(scene: &Scene, mesh: &TetMesh) -> Result<(Model, BuildReport)> {
    // The grain's mesh is unusable: an error of the config's grain source at its line.
    let grain_error = |m: String| {
        let (path, what) = match (&scene.grain.mesh, &scene.grain.generator) {
            (Some(p), _) => ("grain.mesh", format!(" (mesh {})", p.display())),
            (None, Some(_)) => ("grain.generator", String::new()),
            _ if scene.grain.ct.is_some() => ("grain.ct", String::new()),
            _ => ("grain.surface", String::new()),
        };
        scene.error_in(path, Error::Model(format!("{m}{what}")))
    };
    mesh.check_indices().map_err(grain_error)?;
    if mesh.tets.is_empty() {
        return Err(grain_error("the mesh has no tetrahedra".into()));
    }
    let (inverted, degenerate) = mesh.bad_tets(1e-10);
    if !degenerate.is_empty() {
        return Err(grain_error(format!(
            "{} zero-volume tet(s), ids (0-based) {:?}{}",
            degenerate.len(),
            &degenerate[..degenerate.len().min(20)],
            if degenerate.len() > 20 { " ..." } else { "" }
        )));
    }
    if !inverted.is_empty() {
        return Err(grain_error(format!(
            "{} inverted tet(s) (negative volume), ids (0-based) {:?}{}",
            inverted.len(),
            &inverted[..inverted.len().min(20)],
            if inverted.len() > 20 { " ..." } else { "" }
        )));
    }
    // Tets in Morton order (ids above are the input's; everything below uses the new
    // order, which `tet_input_id` maps back).
    let reordered;
    let (mesh, input_id) = if scene.grain.renumber {
        let order = crate::mesh::reorder::morton_order(mesh);
        let mut r = mesh.clone();
        r.permute_tets(&order);
        reordered = r;
        (&reordered, order)
    } else {
        (mesh, (0..mesh.tets.len()).collect())
    };
    let facets = Facets::of(mesh).map_err(grain_error)?;
    let cracked = cracked_facets(mesh, &facets, &scene.cohesive.region)
        .map_err(|m| scene.error_at(scene.line("[cohesive]", 0, Some("region")), m))?;
    let split = split_nodes(mesh, &facets, &cracked);
    let nn = split.origin.len();
    let rho = scene.material.density;

    let mut m = Model {
        x0: split.origin.iter().map(|&o| mesh.points[o]).collect(),
        node_origin: split.origin.iter().map(|&o| o as u32).collect(),
        tet_input_id: input_id.iter().map(|&e| e as u32).collect(),
        mass: vec![0.0; nn],
        ..Default::default()
    };
    m.x = m.x0.clone();
    m.v = vec![[0.0; 3]; nn];
    m.a = vec![[0.0; 3]; nn];
    m.f = vec![[0.0; 3]; nn];

    // Tets.
    let mut pairs = Vec::with_capacity(split.tets.len() * 4);
    for (t, tet) in split.tets.iter().enumerate() {
        let p: Vec<[f64; 3]> = tet.iter().map(|&v| m.x0[v]).collect();
        let e1 = sub(&p[1], &p[0]);
        let e2 = sub(&p[2], &p[0]);
        let e3 = sub(&p[3], &p[0]);
        let dm = Matrix3::new(
            e1[0], e2[0], e3[0], e1[1], e2[1], e3[1], e1[2], e2[2], e3[2],
        );
        let vol = dm.determinant() / 6.0;
        let inv = dm.try_inverse().ok_or_else(|| {
            grain_error(format!(
                "tet {} (0-based, input order) is singular",
                input_id[t]
            ))
        })?;
        let amax = LOCAL_FACES
            .iter()
            .map(|f| 0.5 * norm(&cross(&sub(&p[f[1]], &p[f[0]]), &sub(&p[f[2]], &p[f[0]]))))
            .fold(0.0, f64::max);
        m.tets.push(tet.map(|v| v as u32));
        m.tet_volume.push(vol);
        m.tet_dm_inv.push(inv);
        m.tet_height.push(3.0 * vol / amax);
        m.tet_tag.push(mesh.tet_tags.get(t).copied().unwrap_or(0));
        for (k, &v) in tet.iter().enumerate() {
            m.mass[v] += 0.25 * rho * vol;
            pairs.push((v as u32, (4 * t + k) as u32));
        }
    }
    m.node_tets = Csr::from_pairs(nn, &pairs);

    // CIEs.
    let mut pairs = Vec::new();
    for (fi, f) in facets.interior.iter().enumerate() {
        if !cracked[fi] {
            continue;
        }
        let ta = &mesh.tets[f.tet_a];
        let lf = LOCAL_FACES[f.face_a];
        let orig = [ta[lf[0]], ta[lf[1]], ta[lf[2]]];
        let a = orig.map(|o| split.copy_in_tet(mesh, f.tet_a, o));
        let b = orig.map(|o| split.copy_in_tet(mesh, f.tet_b, o));
        let c = m.cie_nodes.len();
        let nodes = [a[0], a[1], a[2], b[0], b[1], b[2]].map(|v| v as u32);
        for (k, &v) in nodes.iter().enumerate() {
            pairs.push((v, (6 * c + k) as u32));
        }
        m.cie_nodes.push(nodes);
        let p = orig.map(|o| mesh.points[o]);
        m.cie_area
            .push(0.5 * norm(&cross(&sub(&p[1], &p[0]), &sub(&p[2], &p[0]))));
        m.cie_tets.push([f.tet_a as u32, f.tet_b as u32]);
    }
    m.node_cies = Csr::from_pairs(nn, &pairs);

    // Outer surface.
    let e_mod = scene.material.solid.youngs_modulus();
    let mut area = vec![0.0; nn];
    let mut penalty = vec![0.0f64; nn];
    for &(t, f) in &facets.boundary {
        let tet = split.tets[t];
        let lf = LOCAL_FACES[f];
        let tri = [tet[lf[0]], tet[lf[1]], tet[lf[2]]];
        let p = tri.map(|v| m.x0[v]);
        let a = 0.5 * norm(&cross(&sub(&p[1], &p[0]), &sub(&p[2], &p[0])));
        for &v in &tri {
            area[v] += a / 3.0;
            penalty[v] = penalty[v].max(e_mod / m.tet_height[t]);
        }
        m.surface_faces.push(tri.map(|v| v as u32));
    }
    for v in 0..nn {
        if area[v] > 0.0 {
            m.surface_nodes.push(v as u32);
            m.surface_area.push(area[v]);
            m.surface_penalty.push(penalty[v]);
        }
    }

    let mut report = BuildReport {
        mesh_nodes: mesh.points.len(),
        nodes: nn,
        tets: m.tets.len(),
        cies: m.cie_nodes.len(),
        interior_facets: facets.interior.len(),
        surface_faces: m.surface_faces.len(),
        volume: m.volume(),
        mass: m.total_mass(),
        min_height: m.tet_height.iter().cloned().fold(f64::INFINITY, f64::min),
        ..Default::default()
    };

    place_tools(scene, &mut m, &mut report)?;
    add_constraints(scene, mesh, &mut m)?;
    Ok((m, report))
}

fn place_tools(scene: &Scene, m: &mut Model, report: &mut BuildReport) -> Result<()> {
    let c = m.mass_centre();
    let surf: Vec<[f64; 3]> = m.surface_nodes.iter().map(|&v| m.x0[v as usize]).collect();
    for (ti, tool) in scene.tools.iter().enumerate() {
        let geometry = match &tool.shape {
            ToolShape::Platen { point, normal } => {
                let n = unit(*normal);
                let p = match point {
                    Some(p) => *p,
                    None => {
                        let s = surf
                            .iter()
                            .map(|x| dot(x, &n))
                            .fold(f64::INFINITY, f64::min);
                        n.map(|k| k * s)
                    }
                };
                ToolGeometry::Platen {
                    point: p,
                    normal: n,
                }
            }
            ToolShape::Sphere {
                radius,
                centre,
                axis,
            } => {
                let centre = match (centre, axis) {
                    (Some(c), _) => *c,
                    (None, Some(a)) => {
                        let a = unit(*a);
                        let ext = surf
                            .iter()
                            .map(|x| dot(&sub(x, &c), &a))
                            .fold(f64::NEG_INFINITY, f64::max);
                        let mut cen = [0, 1, 2].map(|k| c[k] + a[k] * (ext + radius));
                        // Close the remaining gap (the extreme point may be off the axis).
                        let gap = surf
                            .iter()
                            .map(|x| norm(&sub(x, &cen)) - radius)
                            .fold(f64::INFINITY, f64::min);
                        for k in 0..3 {
                            cen[k] -= a[k] * gap;
                        }
                        cen
                    }
                    (None, None) => unreachable!("validated"),
                };
                ToolGeometry::Sphere {
                    centre,
                    radius: *radius,
                }
            }
        };
        let t = RigidTool {
            name: tool.name.clone(),
            geometry,
            motion: tool.motion.clone(),
            displacement: [0.0; 3],
            force: [0.0; 3],
        };
        // Penetration allowed at the start: round-off of an auto-placed tool.
        let tol = 1e-9 * report.min_height.max(1e-30);
        if let Some((i, g)) = surf
            .iter()
            .enumerate()
            .map(|(i, x)| (i, t.gap(x).0))
            .find(|&(_, g)| g < -tol)
        {
            let p = surf[i];
            return Err(scene.error_at(
                scene.line("[[tools]]", ti, Some("shape")),
                format!(
                    "tool `{}` starts inside the grain: surface node {} (mesh node {}) at [{:.4e}, {:.4e}, {:.4e}] m has gap {g:.3e} m; \
                     move the tool out or omit its position to place it touching the grain",
                    t.name,
                    m.surface_nodes[i],
                    m.node_origin[m.surface_nodes[i] as usize],
                    p[0],
                    p[1],
                    p[2]
                ),
            ));
        }
        m.tools.push(t);
    }
    if m.tools.len() >= 2 {
        let axis = loading_axis(&m.tools[0], &c);
        let s0 = contact_coordinate(&m.tools[0], &c, &axis, false);
        let s1 = contact_coordinate(&m.tools[1], &c, &axis, true);
        report.loading_axis = Some(axis);
        report.loading_distance = Some(s1 - s0);
    } else if let Some(t0) = m.tools.first() {
        report.loading_axis = Some(loading_axis(t0, &c));
    }
    Ok(())
}

/// Unit axis from tool 0 into the grain.
pub fn loading_axis(t0: &RigidTool, grain_centre: &[f64; 3]) -> [f64; 3] {
    match t0.geometry {
        ToolGeometry::Platen { normal, .. } => normal,
        ToolGeometry::Sphere { centre, .. } => unit(sub(grain_centre, &centre)),
    }
}

/// Coordinate along the line `c + s axis` of the tool's surface point facing the grain.
fn contact_coordinate(t: &RigidTool, c: &[f64; 3], axis: &[f64; 3], far_side: bool) -> f64 {
    match t.geometry {
        ToolGeometry::Platen { point, normal } => {
            let den = dot(axis, &normal);
            if den.abs() < 1e-12 {
                f64::NAN
            } else {
                dot(&sub(&point, c), &normal) / den
            }
        }
        ToolGeometry::Sphere { centre, radius } => {
            let s = dot(&sub(&centre, c), axis);
            if far_side {
                s - radius
            } else {
                s + radius
            }
        }
    }
}

fn add_constraints(scene: &Scene, mesh: &TetMesh, m: &mut Model) -> Result<()> {
    for (ci, c) in scene.constraints.iter().enumerate() {
        let line = scene.line("[[constraints]]", ci, Some("nodes"));
        let selected: Vec<u32> = match &c.nodes {
            NodeSelector::NodeSet(name) => {
                let set = mesh.node_sets.get(name).ok_or_else(|| {
                    scene.error_at(line, format!(
                        "constraint {ci} `{}`: node set {name:?} is not in the mesh; its sets are {:?}",
                        c.name,
                        mesh.node_sets.keys().collect::<Vec<_>>()
                    ))
                })?;
                let mut member = vec![false; mesh.points.len()];
                for &v in set {
                    if v < member.len() {
                        member[v] = true;
                    }
                }
                (0..m.n_nodes() as u32)
                    .filter(|&v| member[m.node_origin[v as usize] as usize])
                    .collect()
            }
            NodeSelector::Box { min, max } => (0..m.n_nodes() as u32)
                .filter(|&v| inside_box(&m.x0[v as usize], min, max))
                .collect(),
        };
        if selected.is_empty() {
            return Err(scene.error_at(
                line,
                format!(
                    "constraint {ci} `{}`: nodes = {} selects no node",
                    c.name,
                    as_toml(&c.nodes)
                ),
            ));
        }
        let motion = m.constraint_motions.len();
        m.constraint_motions.push(c.motion.clone());
        for v in selected {
            m.constraints.push(NodeConstraint {
                node: v,
                components: c.components,
                motion,
            });
        }
    }
    Ok(())
}
