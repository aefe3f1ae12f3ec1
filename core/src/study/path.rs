//! Dotted paths into a TOML value tree: `grain.generator.mesh.h`, `tools.0.shape.radius`.
//!
//! A segment that is a non-negative integer indexes an array (`tools.0` is the first
//! `[[tools]]` table); any other segment is a table key. Setting a value creates missing
//! intermediate *tables* (so a default that the base scene does not spell out, such as
//! `solver.bulk_viscosity.linear`, can be varied) but never array elements; whether the
//! final key is a field of the scene is decided by the scene's own deserialization, which
//! rejects unknown fields.

use toml::{Table, Value};

/// Split a dotted path into its segments; an empty path or an empty segment is an error
/// message naming the path.
pub fn segments(path: &str) -> Result<Vec<&str>, String> {
    if path.trim().is_empty() {
        return Err("the parameter path is empty".into());
    }
    let segs: Vec<&str> = path.split('.').collect();
    if let Some(i) = segs.iter().position(|s| s.trim().is_empty()) {
        return Err(format!(
            "parameter path `{path}`: segment {} is empty",
            i + 1
        ));
    }
    Ok(segs)
}

/// The value at `path` in `root`, if every segment exists.
pub fn get<'a>(root: &'a Table, path: &str) -> Option<&'a Value> {
    let segs = segments(path).ok()?;
    let mut cur: Option<&Value> = root.get(segs[0]);
    for s in &segs[1..] {
        cur = match cur? {
            Value::Table(t) => t.get(*s),
            Value::Array(a) => a.get(s.parse::<usize>().ok()?),
            _ => None,
        };
    }
    cur
}

/// Set `path` in `root` to `value`. Errors (a message naming the path and the failing
/// segment): an index into something that is not an array, an index past the end of an
/// array, a key into a value that is neither a table nor an array.
pub fn set(root: &mut Table, path: &str, value: Value) -> Result<(), String> {
    let segs = segments(path)?;
    let mut cur: &mut Value = {
        let first = segs[0];
        if segs.len() == 1 {
            root.insert(first.to_string(), value);
            return Ok(());
        }
        root.entry(first.to_string())
            .or_insert_with(|| Value::Table(Table::new()))
    };
    for (k, s) in segs.iter().enumerate().skip(1) {
        let last = k + 1 == segs.len();
        let so_far = segs[..k].join(".");
        cur = match cur {
            Value::Table(t) => {
                if last {
                    t.insert(s.to_string(), value);
                    return Ok(());
                }
                t.entry(s.to_string())
                    .or_insert_with(|| Value::Table(Table::new()))
            }
            Value::Array(a) => {
                let i: usize = s.parse().map_err(|_| {
                    format!(
                        "parameter path `{path}`: `{so_far}` is an array, so `{s}` must be an index 0..{}",
                        a.len()
                    )
                })?;
                let n = a.len();
                let slot = a.get_mut(i).ok_or_else(|| {
                    format!(
                        "parameter path `{path}`: index {i} is past the end of `{so_far}` ({n} element{})",
                        if n == 1 { "" } else { "s" }
                    )
                })?;
                if last {
                    *slot = value;
                    return Ok(());
                }
                slot
            }
            other => {
                return Err(format!(
                    "parameter path `{path}`: `{so_far}` is the value {other}, not a table, so it has no `{s}`"
                ))
            }
        };
    }
    unreachable!("the loop returns at the last segment")
}
