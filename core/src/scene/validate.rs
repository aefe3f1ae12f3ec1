//! Checks across fields that serde alone cannot express; every error names the field,
//! the value and, where it can be found, the line.

use super::load::{line_of_header, line_of_key};
use super::{Generator, Motion, Scene, ToolShape};
use crate::error::{Error, Num, Result};
use std::path::Path;

struct Ctx<'a> {
    text: &'a str,
    path: &'a Path,
}

impl Ctx<'_> {
    fn err(&self, line: Option<usize>, message: String) -> Error {
        Error::Config {
            file: self.path.to_path_buf(),
            line,
            message,
        }
    }
    fn key(&self, key: &str, from: Option<usize>) -> Option<usize> {
        line_of_key(self.text, key, from.unwrap_or(1)).or(from)
    }
    /// Line of a dotted path, else of the nearest enclosing table the text spells.
    fn path(&self, path: &str) -> Option<usize> {
        super::load::line_of_path(self.text, path)
    }
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|c| c.is_finite())
}

fn check_motion(ctx: &Ctx, m: &Motion, what: &str, at: Option<usize>) -> Result<()> {
    match m {
        Motion::Fixed => Ok(()),
        Motion::Ramp {
            velocity,
            ramp_time,
        } => {
            if !finite3(velocity) || velocity.iter().all(|&c| c == 0.0) {
                return Err(ctx.err(
                    ctx.key("motion", at),
                    format!(
                        "{what}: motion velocity = {velocity:?} must be finite and non-zero (use type = \"fixed\" for no motion)"
                    ),
                ));
            }
            if !(ramp_time.is_finite() && *ramp_time >= 0.0) {
                return Err(ctx.err(
                    ctx.key("motion", at),
                    format!(
                        "{what}: motion ramp_time = {} must be finite and >= 0",
                        Num(*ramp_time)
                    ),
                ));
            }
            Ok(())
        }
        Motion::Displacement { times, values } => {
            let bad = |msg: String| Err(ctx.err(ctx.key("motion", at), format!("{what}: {msg}")));
            if times.is_empty() || times.len() != values.len() {
                return bad(format!(
                    "motion needs as many times as values and at least one, got {} times and {} values",
                    times.len(),
                    values.len()
                ));
            }
            if times.iter().any(|t| !t.is_finite()) || values.iter().any(|v| !finite3(v)) {
                return bad("motion times and values must be finite".into());
            }
            if times[0] < 0.0 || times.windows(2).any(|w| w[1] <= w[0]) {
                return bad(format!(
                    "motion times {times:?} must start at >= 0 and increase strictly"
                ));
            }
            Ok(())
        }
    }
}

/// Validate a parsed scene.
pub(super) fn check(s: &Scene, text: &str, path: &Path) -> Result<()> {
    let ctx = Ctx { text, path };
    let grain_line = line_of_header(text, "[grain]", 0);
    let sources: Vec<&str> = [
        ("mesh", s.grain.mesh.is_some()),
        ("generator", s.grain.generator.is_some()),
        ("ct", s.grain.ct.is_some()),
        ("surface", s.grain.surface.is_some()),
    ]
    .iter()
    .filter(|(_, set)| *set)
    .map(|(k, _)| *k)
    .collect();
    if !s.grain.refinement.is_empty() && s.grain.mesh.is_none() {
        return Err(ctx.err(
            line_of_key(text, "refinement", grain_line.unwrap_or(1)).or(grain_line),
            "grain.refinement moves the nodes of a mesh file (`grain.mesh`); a generated, CT or \
             surface grain is refined by its mesher's `mesh.refinement`"
                .into(),
        ));
    }
    match sources.len() {
        0 => {
            return Err(ctx.err(
                grain_line,
                "[grain] needs one of `mesh = \"file\"`, a `generator` table, a `ct` table \
                 (a CT scan) or a `surface` table (a surface file)"
                    .into(),
            ))
        }
        1 => {}
        _ => {
            return Err(ctx.err(
                grain_line,
                format!(
                    "[grain] has {}: choose one",
                    sources
                        .iter()
                        .map(|k| format!("`{k}`"))
                        .collect::<Vec<_>>()
                        .join(" and ")
                ),
            ))
        }
    }
    if let Some(Generator::Box { min, max, cells }) = &s.grain.generator {
        if !finite3(min) || !finite3(max) || (0..3).any(|k| max[k] <= min[k]) {
            return Err(ctx.err(
                ctx.key("generator", grain_line),
                format!(
                    "grain.generator box: max = {max:?} must exceed min = {min:?} on every axis"
                ),
            ));
        }
        if cells.contains(&0) {
            return Err(ctx.err(
                ctx.key("generator", grain_line),
                format!("grain.generator box: cells = {cells:?} must all be >= 1"),
            ));
        }
        // A cell's volume [m^3] in f64 (its six tets share it).
        let f = s.grain.units.to_metres();
        let cell_volume: f64 = (0..3)
            .map(|k| (max[k] * f - min[k] * f) / cells[k] as f64)
            .product();
        if !(cell_volume.is_normal() && cell_volume.is_finite()) {
            return Err(ctx.err(
                ctx.key("generator", grain_line),
                format!(
                    "grain.generator box: min = {min:?}, max = {max:?} and cells = {cells:?} give cells of volume {} m^3, not a finite number > 0 in floating point",
                    Num(cell_volume)
                ),
            ));
        }
        // Six tets per cell: ten million cells are 60 million tets, beyond any machine
        // this code runs on; a mistyped count is refused before it is allocated.
        const MAX_BOX_CELLS: usize = 10_000_000;
        let total = cells.iter().try_fold(1usize, |n, &c| n.checked_mul(c));
        if total.is_none_or(|n| n > MAX_BOX_CELLS) {
            return Err(ctx.err(
                ctx.key("generator", grain_line),
                format!(
                    "grain.generator box: cells = {cells:?} make {} cells, more than the {MAX_BOX_CELLS} allowed",
                    total.map_or("over 2^64".to_string(), |n| n.to_string())
                ),
            ));
        }
    }
    check_insertion(&ctx, s)?; // extrinsic: insertion mode and its settings
    if s.cohesive.insertion == super::Insertion::Intrinsic
        && s.cohesive.region != super::Region::None
        && s.cohesive.law.is_none()
    {
        return Err(ctx.err(
            line_of_header(text, "[cohesive]", 0),
            format!(
                "cohesive.region = {:?} needs a cohesive `law` table (e.g. [cohesive.law] type = \"bilinear\")",
                s.cohesive.region
            ),
        ));
    }
    if let super::Region::Sphere { radius, .. } = s.cohesive.region {
        if !(radius.is_finite() && radius > 0.0) {
            return Err(ctx.err(
                ctx.key("region", None),
                format!(
                    "cohesive.region sphere radius = {} must be > 0",
                    Num(radius)
                ),
            ));
        }
    }
    let mut names = std::collections::BTreeSet::new();
    for (i, t) in s.tools.iter().enumerate() {
        let at = line_of_header(text, "[[tools]]", i);
        if t.name.trim().is_empty() || !names.insert(t.name.clone()) {
            return Err(ctx.err(
                ctx.key("name", at),
                format!(
                    "tools[{i}].name = {:?} must be non-empty and unique",
                    t.name
                ),
            ));
        }
        let what = format!("tool `{}`", t.name);
        match &t.shape {
            ToolShape::Platen { point, normal } => {
                let n2: f64 = normal.iter().map(|c| c * c).sum();
                if !finite3(normal) || n2 == 0.0 {
                    return Err(ctx.err(
                        ctx.key("shape", at),
                        format!("{what}: platen normal = {normal:?} must be finite and non-zero"),
                    ));
                }
                if let Some(p) = point {
                    if !finite3(p) {
                        return Err(ctx.err(
                            ctx.key("shape", at),
                            format!("{what}: platen point = {p:?} must be finite"),
                        ));
                    }
                }
            }
            ToolShape::Sphere {
                radius,
                centre,
                axis,
            } => {
                if !(radius.is_finite() && *radius > 0.0) {
                    return Err(ctx.err(
                        ctx.key("shape", at),
                        format!("{what}: sphere radius = {radius} must be a finite number > 0"),
                    ));
                }
                match (centre, axis) {
                    (Some(c), _) if !finite3(c) => {
                        return Err(ctx.err(
                            ctx.key("shape", at),
                            format!("{what}: sphere centre = {c:?} must be finite"),
                        ))
                    }
                    (None, None) => {
                        return Err(ctx.err(
                            ctx.key("shape", at),
                            format!("{what}: a sphere needs `centre` or `axis`"),
                        ))
                    }
                    (None, Some(a)) if !finite3(a) || a.iter().all(|&c| c == 0.0) => {
                        return Err(ctx.err(
                            ctx.key("shape", at),
                            format!("{what}: sphere axis = {a:?} must be finite and non-zero"),
                        ))
                    }
                    _ => {}
                }
            }
        }
        check_motion(&ctx, &t.motion, &what, at)?;
    }
    if !s.tools.is_empty() && s.contact.is_none() {
        return Err(ctx.err(
            line_of_header(text, "[[tools]]", 0),
            "tools need a contact law: add [contact.law] with e.g. type = \"penalty_coulomb\""
                .into(),
        ));
    }
    // ---- fragment contact settings (fcontact)
    if let Some(m) = s.contact.as_ref().and_then(|c| c.search_margin) {
        if !(m.is_finite() && m > 0.0) {
            let at = line_of_header(text, "[contact]", 0);
            return Err(ctx.err(
                ctx.key("search_margin", at),
                format!(
                    "contact.search_margin = {} must be a finite length > 0 [m]",
                    Num(m)
                ),
            ));
        }
    }
    for (i, c) in s.constraints.iter().enumerate() {
        let at = line_of_header(text, "[[constraints]]", i);
        let what = format!("constraint {i} `{}`", c.name);
        check_motion(&ctx, &c.motion, &what, at)?;
        if !c.components.iter().any(|&b| b) {
            return Err(ctx.err(
                ctx.key("components", at),
                format!(
                    "{what}: components = {:?} selects no component",
                    c.components
                ),
            ));
        }
    }
    let solver_line = line_of_header(text, "[solver]", 0);
    if let Err(e) = crate::solver::check_threads(s.solver.threads, "solver.threads") {
        return Err(ctx.err(ctx.key("threads", solver_line), e.to_string()));
    }
    let e = &s.solver.end;
    if e.travel.is_none() && e.time.is_none() && e.steps.is_none() && !e.breakage {
        return Err(ctx.err(
            line_of_header(text, "[solver.end]", 0).or(solver_line),
            "solver.end needs at least one of travel, time, steps or breakage = true".into(),
        ));
    }
    // `end = { travel = ... }` is one line, `[solver.end]` a table of its own.
    for (key, v) in [("travel", e.travel), ("time", e.time)] {
        if let Some(v) = v {
            if !(v.is_finite() && v > 0.0) {
                return Err(ctx.err(
                    ctx.path(&format!("solver.end.{key}")).or(solver_line),
                    format!("solver.end.{key} = {} must be a finite number > 0", Num(v)),
                ));
            }
        }
    }
    if e.steps == Some(0) {
        return Err(ctx.err(
            ctx.path("solver.end.steps").or(solver_line),
            "solver.end.steps = 0 must be >= 1".into(),
        ));
    }
    if e.breakage && s.breakage.criteria.is_empty() {
        return Err(ctx.err(
            ctx.path("solver.end.breakage").or(solver_line),
            "solver.end.breakage = true needs at least one [[breakage.criteria]]".into(),
        ));
    }
    if let Some(dt) = s.solver.time_step {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ctx.err(
                ctx.key("time_step", solver_line),
                format!("solver.time_step = {} must be a finite number > 0", Num(dt)),
            ));
        }
    }
    if let Some(f) = s.solver.time_step_factor {
        if !(f.is_finite() && f > 0.0) {
            return Err(ctx.err(
                ctx.key("time_step_factor", solver_line),
                format!(
                    "solver.time_step_factor = {} must be a finite number > 0",
                    Num(f)
                ),
            ));
        }
        if s.solver.time_step.is_some() || s.solver.mass_scaling.is_some() {
            return Err(ctx.err(
                ctx.key("time_step_factor", solver_line),
                format!(
                    "solver.time_step_factor = {} cannot be combined with {}",
                    Num(f),
                    if s.solver.time_step.is_some() {
                        "solver.time_step (give one of them)"
                    } else {
                        "solver.mass_scaling (it sets the step itself)"
                    }
                ),
            ));
        }
    }
    if let Some(bv) = &s.solver.bulk_viscosity {
        for (key, v) in [("linear", bv.linear), ("quadratic", bv.quadratic)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ctx.err(
                    ctx.key(key, solver_line),
                    format!(
                        "solver.bulk_viscosity.{key} = {} must be a finite number >= 0",
                        Num(v)
                    ),
                ));
            }
        }
    }
    if let Some(ms) = &s.solver.mass_scaling {
        let at = line_of_header(text, "[solver.mass_scaling]", 0).or(solver_line);
        match (ms.target_time_step, ms.factor) {
            (Some(dt), None) if dt.is_finite() && dt > 0.0 => {}
            (None, Some(f)) if f.is_finite() && f > 1.0 => {}
            (Some(dt), None) => {
                return Err(ctx.err(
                    ctx.key("target_time_step", at),
                    format!(
                        "solver.mass_scaling.target_time_step = {} must be a finite number > 0 [s]",
                        Num(dt)
                    ),
                ))
            }
            (None, Some(f)) => {
                return Err(ctx.err(
                    ctx.key("factor", at),
                    format!(
                        "solver.mass_scaling.factor = {} must be a finite number > 1",
                        Num(f)
                    ),
                ))
            }
            _ => {
                return Err(ctx.err(
                    ctx.key("mass_scaling", at),
                    "solver.mass_scaling needs exactly one of target_time_step [s] or factor"
                        .into(),
                ))
            }
        }
    }
    let mp = s.solver.max_penetration;
    if !(mp.is_finite() && mp > 0.0) {
        return Err(ctx.err(
            ctx.key("max_penetration", solver_line),
            format!("solver.max_penetration = {} must be a finite number > 0 (a fraction of the element height)", Num(mp)),
        ));
    }
    if !finite3(&s.solver.gravity) {
        return Err(ctx.err(
            ctx.key("gravity", solver_line),
            format!("solver.gravity = {:?} must be finite", s.solver.gravity),
        ));
    }
    if let Some(d) = s.breakage.loading_distance {
        if !(d.is_finite() && d > 0.0) {
            return Err(ctx.err(
                ctx.key("loading_distance", None),
                format!(
                    "breakage.loading_distance = {} must be a finite number > 0",
                    Num(d)
                ),
            ));
        }
    }
    let out_line = line_of_header(text, "[output]", 0);
    for (key, v) in [
        ("history_every", s.output.history_every),
        ("snapshot_every", s.output.snapshot_every),
        ("checkpoint_every", s.output.checkpoint_every),
    ] {
        if v == Some(0) {
            return Err(ctx.err(
                ctx.key(key, out_line),
                format!("output.{key} = 0: the interval must be at least 1 step (omit it for the default)"),
            ));
        }
    }
    // fragments (issue 4)
    if let Err((key, message)) = s.fragments.check() {
        let at = line_of_header(text, "[fragments]", 0);
        let line = if key.starts_with("f_") || key == "pattern" {
            let table =
                line_of_header(text, "[fragments.pattern]", 0).or_else(|| ctx.key("pattern", at));
            ctx.key(key, table)
        } else {
            ctx.key(key, at)
        };
        return Err(ctx.err(line, message));
    }
    if let Some(m) = s.output.checkpoint_minutes {
        if !(m.is_finite() && m > 0.0) {
            return Err(ctx.err(
                ctx.key("checkpoint_minutes", out_line),
                format!("output.checkpoint_minutes = {} must be a finite number > 0 (omit it for no timed checkpoints)", Num(m)),
            ));
        }
    }
    Ok(())
}

/// extrinsic: `cohesive.insertion` and `[cohesive.extrinsic]` (solver::extrinsic).
fn check_insertion(ctx: &Ctx, s: &Scene) -> Result<()> {
    let c = &s.cohesive;
    let text = ctx.text;
    let cohesive_line = line_of_header(text, "[cohesive]", 0);
    let ext_line = line_of_header(text, "[cohesive.extrinsic]", 0).or(cohesive_line);
    match c.insertion {
        super::Insertion::Intrinsic => {
            if c.extrinsic.is_some() {
                return Err(ctx.err(
                    ext_line,
                    "[cohesive.extrinsic] is only used with cohesive.insertion = \"extrinsic\" (cohesive.insertion is \"intrinsic\", the default)".into(),
                ));
            }
            Ok(())
        }
        super::Insertion::Extrinsic => {
            let at = ctx.key("insertion", cohesive_line);
            if c.region == super::Region::None {
                return Err(ctx.err(
                    at,
                    "cohesive.insertion = \"extrinsic\" needs facets that may crack: cohesive.region = \"none\" gives none (use \"all\" or a region)".into(),
                ));
            }
            if c.law.is_some() {
                return Err(ctx.err(
                    line_of_header(text, "[cohesive.law]", 0).or(at),
                    "cohesive.law is the intrinsic law; with cohesive.insertion = \"extrinsic\" give the law as [cohesive.extrinsic] law = { type = \"linear_softening\", ... } instead".into(),
                ));
            }
            let Some(e) = &c.extrinsic else {
                return Err(ctx.err(
                    at,
                    "cohesive.insertion = \"extrinsic\" needs a [cohesive.extrinsic] table with a law, e.g. law = { type = \"linear_softening\", g_nc = 100.0 }".into(),
                ));
            };
            if e.check_every == 0 {
                return Err(ctx.err(
                    ctx.key("check_every", ext_line),
                    "cohesive.extrinsic.check_every = 0 must be >= 1 (steps between insertion checks)".into(),
                ));
            }
            if s.solver.mass_scaling.is_some() {
                return Err(ctx.err(
                    line_of_header(text, "[solver.mass_scaling]", 0).or(at),
                    "solver.mass_scaling is not supported with cohesive.insertion = \"extrinsic\" (the mass-scaled step would ignore the extrinsic law's compression penalty)".into(),
                ));
            }
            Ok(())
        }
    }
}
