//! Reading a scene from TOML, with errors that carry the file and line.

use super::Scene;
use crate::error::{Error, Result};
use crate::laws::dynamic::PluginInfo;
use crate::laws::Registry;
use serde::de::DeserializeOwned;
use std::path::Path;
use std::sync::Arc;

/// Read, parse and validate the scene in `path`, resolving law names through `registry`.
/// Relative paths inside the scene (mesh, plugins) are resolved against the config's folder.
pub fn load(path: &Path, registry: &Arc<Registry>) -> Result<Scene> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Config {
        file: path.to_path_buf(),
        line: None,
        message: format!("cannot read the config file: {e}"),
    })?;
    load_str(&text, path, registry)
}

/// Parse and validate scene text; `path` names it in errors and anchors relative paths.
pub fn load_str(text: &str, path: &Path, registry: &Arc<Registry>) -> Result<Scene> {
    let mut scene: Scene = parse_with_registry(text, path, registry)?;
    super::validate::check(&scene, text, path)?;
    let base = path.parent().unwrap_or(Path::new(""));
    if let Some(m) = &scene.grain.mesh {
        if m.is_relative() {
            scene.grain.mesh = Some(base.join(m));
        }
    }
    if let Some(super::Generator::ShFile { path: p, .. }) = &mut scene.grain.generator {
        if p.is_relative() {
            *p = base.join(&*p);
        }
    }
    for p in [
        scene.grain.ct.as_mut().map(|c| &mut c.path),
        scene.grain.surface.as_mut().map(|c| &mut c.path),
    ]
    .into_iter()
    .flatten()
    {
        if p.is_relative() {
            *p = base.join(&*p);
        }
    }
    scene.source = Some(super::Source {
        path: path.to_path_buf(),
        text: text.to_string(),
    });
    Ok(scene)
}

/// A scene, the registry its laws were resolved in, and the plugins loaded for it (keep
/// them for the whole run: their libraries must stay loaded).
pub struct Loaded {
    /// The scene.
    pub scene: Scene,
    /// Built-ins plus the scene's plugin laws.
    pub registry: Arc<Registry>,
    /// The loaded plugins (poll their error slots during a run).
    pub plugins: Vec<PluginInfo>,
}

/// Read the scene in `path`, first loading the shared libraries its `plugins = [...]`
/// key names into `registry`, so that their laws resolve like built-ins.
pub fn load_with_plugins(path: &Path, mut registry: Registry) -> Result<Loaded> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Config {
        file: path.to_path_buf(),
        line: None,
        message: format!("cannot read the config file: {e}"),
    })?;
    #[derive(serde::Deserialize)]
    struct PluginsOnly {
        #[serde(default)]
        plugins: Vec<String>,
    }
    let table: toml::Table = toml::from_str(&text).map_err(|e| toml_error(path, &text, &e))?;
    let pre: PluginsOnly = toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| Error::Config {
            file: path.to_path_buf(),
            line: super::load::line_of_key(&text, "plugins", 1),
            message: format!("`plugins` must be a list of library paths: {}", e.message()),
        })?;
    let dir = path.parent().unwrap_or(Path::new(""));
    let plugins = crate::laws::dynamic::load_plugins(&pre.plugins, dir, &mut registry).map_err(
        |e| match e {
            // Point at the config's `plugins` line too.
            Error::Plugin { library, message } => {
                let line = line_of_key(&text, "plugins", 1)
                    .map(|l| format!(":{l}"))
                    .unwrap_or_default();
                Error::Plugin {
                    library,
                    message: format!("{message} (plugins of {}{line})", path.display()),
                }
            }
            other => other,
        },
    )?;
    let registry = Arc::new(registry);
    let scene = load_str(&text, path, &registry)?;
    Ok(Loaded {
        scene,
        registry,
        plugins,
    })
}

/// Deserialize `text` as `T` with `registry` active for law tables.
pub fn parse_with_registry<T: DeserializeOwned>(
    text: &str,
    path: &Path,
    registry: &Arc<Registry>,
) -> Result<T> {
    registry
        .with_current(|| toml::from_str::<T>(text))
        .map_err(|e| toml_error(path, text, &e))
}

fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> Error {
    let line_at = |byte: usize| line_at(text.as_bytes(), byte);
    // An entry of a list of laws (`[[breakage.criteria]]`): toml's span is that of the
    // list (its first header), the entry's index is in the message.
    let (entry, raw) = split_entry(e.message().trim());
    // The root table (empty span at 0, or the whole file: a missing top-level table or
    // key) names no line.
    let whole =
        |s: &std::ops::Range<usize>| s.start == 0 && (s.end == 0 || s.end >= text.trim_end().len());
    let line = e.span().filter(|s| !whole(s)).map(|s| {
        let mut first = line_at(s.start);
        let mut end = line_at(s.end.saturating_sub(1));
        if let Some(i) = entry {
            // `[[name]]` entries, or the entries of an inline array on lines of their own.
            if let Some(l) =
                nth_entry_header(text, first, i).or_else(|| inline_entry_line(text, s.start, i))
            {
                (first, end) = (l, l);
            }
        }
        let last = table_end(text, first).max(end);
        // A whole table (a law) was rejected: point at the line the message is about.
        if last > first {
            line_named_in(raw, text, first, last).unwrap_or(first)
        } else {
            first
        }
    });
    let snippet = line
        .and_then(|l| text.lines().nth(l - 1))
        .map(str::trim)
        .filter(|s| !s.is_empty());
    let mut message = plain_types(raw);
    // serde's type errors name no key: name the one on the line, with its table.
    if ["invalid type", "invalid value", "invalid length"]
        .iter()
        .any(|p| message.starts_with(p))
    {
        if let Some(key) = line.and_then(|l| dotted_key(text, l)) {
            message = format!("{key}: {message}");
        }
    } else if let Some(l) = line {
        // A law names its own key (`` `g_nc` = -5: ``): give its whole path.
        message = with_key_path(&message, text, l, entry);
    }
    if let Some(s) = snippet {
        message.push_str(&format!(" (at `{s}`)"));
    }
    Error::Config {
        file: path.to_path_buf(),
        line,
        message,
    }
}

/// The message of entry `i` (0-based) of a list of laws, for [`toml_error`] to find the
/// entry's own line (toml's span is that of the whole list).
pub(super) fn entry_error(i: usize, message: &str) -> String {
    format!("entry #{i}: {}", message.trim())
}

/// The entry index [`entry_error`] put in front of `message`, and the message without it.
fn split_entry(message: &str) -> (Option<usize>, &str) {
    message
        .strip_prefix("entry #")
        .and_then(|rest| rest.split_once(": "))
        .and_then(|(i, rest)| Some((Some(i.parse().ok()?), rest)))
        .unwrap_or((None, message))
}

/// When line `first` is the header `[[name]]` of an array of tables, the line of the
/// header of its entry `i` (0-based, counted from the first `[[name]]` in the file).
fn nth_entry_header(text: &str, first: usize, i: usize) -> Option<usize> {
    let lines: Vec<&str> = text.lines().collect();
    let (name, true) = header_name(lines.get(first.checked_sub(1)?)?)? else {
        return None;
    };
    lines
        .iter()
        .enumerate()
        .filter(|(_, l)| header_name(l) == Some((name, true)))
        .nth(i)
        .map(|(n, _)| n + 1)
}

/// The name in a table header line, `[name]` or `[[name]]` (then `true`), with any
/// comment after it; `None` for other lines.
fn header_name(line: &str) -> Option<(&str, bool)> {
    let t = line.trim();
    if let Some(rest) = t.strip_prefix("[[") {
        return Some((rest.split_once("]]")?.0.trim(), true));
    }
    let rest = t.strip_prefix('[')?;
    Some((rest.split_once(']')?.0.trim(), false))
}

/// The path of the table header `name` (`array`: `[[name]]`) met in a scan from the top
/// of a text: `name`, or `name[i]` for the i-th `[[name]]` so far (`seen` counts them).
fn header_path<'a>(
    name: &'a str,
    array: bool,
    seen: &mut std::collections::HashMap<&'a str, usize>,
) -> String {
    if !array {
        return name.to_string();
    }
    let n = seen.entry(name).or_insert(0);
    *n += 1;
    format!("{name}[{}]", *n - 1)
}

/// The table a line belongs to, as a dotted path: the nearest header above it, with the
/// entry index of an array of tables (`tools[1]` for the second `[[tools]]`); `None`
/// above the first header (the root table).
fn table_path(lines: &[&str], line: usize) -> Option<String> {
    let (at, (name, array)) = lines[..line.saturating_sub(1).min(lines.len())]
        .iter()
        .enumerate()
        .rev()
        .find_map(|(n, l)| Some((n, header_name(l)?)))?;
    if !array {
        return Some(name.to_string());
    }
    let i = lines[..at]
        .iter()
        .filter(|l| header_name(l) == Some((name, true)))
        .count();
    Some(format!("{name}[{i}]"))
}

/// The 1-based line of byte `byte` of `b` (bytes, not str: a span inside a multi-byte
/// character must not panic).
fn line_at(b: &[u8], byte: usize) -> usize {
    b[..byte.min(b.len())]
        .iter()
        .filter(|&&c| c == b'\n')
        .count()
        + 1
}

/// Where the line holding byte `i` of `b` ends: its newline, or the end of `b`.
fn line_end(b: &[u8], i: usize) -> usize {
    b[i..]
        .iter()
        .position(|&x| x == b'\n')
        .map_or(b.len(), |n| i + n)
}

/// The end (exclusive) of the TOML string whose opening quote is `b[i]`: after its closing
/// quote(s), or at the end of its line when a one-line string is not closed there.
fn string_end(b: &[u8], i: usize) -> usize {
    let c = b[i];
    let triple = b[i..].starts_with(&[c, c, c]);
    let mut j = i + if triple { 3 } else { 1 };
    while j < b.len() {
        if c == b'"' && b[j] == b'\\' {
            // An escape. A backslash at a line's end escapes the newline (the line-ending
            // backslash of a `"""` string); in a one-line string it is not valid TOML: stop
            // at the line's end, as below.
            if !triple && b.get(j + 1) == Some(&b'\n') {
                return j + 1;
            }
            j += 2;
            continue;
        }
        if b[j] == b'\n' && !triple {
            return j; // an unterminated string: stop at its line's end
        }
        if triple && b[j..].starts_with(&[c, c, c]) {
            return j + 3;
        }
        if !triple && b[j] == c {
            return j + 1;
        }
        j += 1;
    }
    b.len()
}

/// When byte `start` of `text` opens an inline array (`criteria = [{ .. }, { .. }]`, the
/// span toml gives for an error in one of its entries), the 1-based line where its entry
/// `i` (0-based) starts; strings and comments are skipped.
fn inline_entry_line(text: &str, start: usize, i: usize) -> Option<usize> {
    let b = text.as_bytes();
    if b.get(start) != Some(&b'[') {
        return None;
    }
    let (mut depth, mut entry, mut k) = (0usize, 0usize, start);
    let mut awaiting = false; // after the `[` or a `,` of the outer array: an entry is next
    while k < b.len() {
        let c = b[k];
        if depth == 1 && awaiting && !c.is_ascii_whitespace() && c != b'#' && c != b']' {
            if entry == i {
                return Some(line_at(b, k));
            }
            awaiting = false;
        }
        match c {
            b'"' | b'\'' => {
                k = string_end(b, k);
                continue;
            }
            b'#' => {
                k = line_end(b, k);
                continue;
            }
            b'[' | b'{' => {
                depth += 1;
                if depth == 1 {
                    awaiting = true;
                }
            }
            b']' | b'}' => {
                depth -= 1;
                if depth == 0 {
                    return None;
                }
            }
            b',' if depth == 1 => {
                entry += 1;
                awaiting = true;
            }
            _ => {}
        }
        k += 1;
    }
    None
}

/// Every key assignment of a TOML text as (1-based line of its `=`, dotted path): the
/// table of its header (`[[tools]]` entries as `tools[0]`, `tools[1]`, ...), the keys of
/// the inline tables and arrays around it (an entry of an inline array as `refinement[0]`)
/// and the key as written (a dotted key as it is), e.g. `cohesive.law.initiation.n_max`
/// for `initiation = { type = "max_nominal_stress", n_max = 0 }` under `[cohesive.law]`.
/// Values may span lines (arrays, inline tables); strings and comments are skipped. A
/// quoted key gives no path. Only for locating lines in messages: text the parser refused
/// may give a partial list.
pub(crate) fn assignments(text: &str) -> Vec<(usize, String)> {
    enum Level {
        Table(Option<String>),
        Array(Option<String>, usize),
    }
    // The parts of the path of the tables and arrays around a key: the header's table,
    // then each open inline table's key and each open array's key with its entry.
    fn enclosing(table: &Option<String>, stack: &[Level]) -> Vec<String> {
        let mut parts: Vec<String> = table.iter().cloned().collect();
        parts.extend(stack.iter().filter_map(|lv| match lv {
            Level::Table(t) => t.clone(),
            Level::Array(a, n) => a.as_ref().map(|a| format!("{a}[{n}]")),
        }));
        parts
    }
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut line = 1;
    let mut table: Option<String> = None;
    let mut arrays = Default::default();
    let mut stack: Vec<Level> = Vec::new();
    let mut key = String::new(); // text since the last `{`, `,` or line start
    let mut quoted = false; // the key has a quoted part
    let mut assigned: Option<Option<String>> = None; // the key whose value is being read
    let mut at_line_start = true;
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'\n' {
            line += 1;
            if stack.is_empty() {
                assigned = None;
            }
            key.clear();
            quoted = false;
            at_line_start = true;
            i += 1;
            continue;
        }
        if at_line_start && stack.is_empty() && assigned.is_none() && c == b'[' {
            // A table header: the rest of the line.
            let end = line_end(b, i);
            let h = &text[i..end];
            table = header_name(h).map(|(name, array)| header_path(name, array, &mut arrays));
            i = end;
            continue;
        }
        if !c.is_ascii_whitespace() {
            at_line_start = false;
        }
        match c {
            b'"' | b'\'' => {
                let j = string_end(b, i);
                // Every newline inside a multi-line string is a line, also one escaped by
                // a line-ending backslash.
                line += b[i..j].iter().filter(|&&x| x == b'\n').count();
                if assigned.is_none() {
                    quoted = true;
                }
                i = j;
                continue;
            }
            b'#' => {
                i = line_end(b, i);
                continue;
            }
            b'=' if assigned.is_none() => {
                let k = key.trim();
                let path = (!quoted && !k.is_empty()).then(|| {
                    let mut parts = enclosing(&table, &stack);
                    parts.push(k.split('.').map(str::trim).collect::<Vec<_>>().join("."));
                    parts.join(".")
                });
                if let Some(p) = &path {
                    out.push((line, p.clone()));
                }
                assigned = Some(path.map(|_| k.to_string()));
                key.clear();
                quoted = false;
            }
            b'{' => {
                // An entry of an inline array is a path of its own (`refinement[1]`).
                if let (None, Some(Level::Array(Some(_), _))) = (&assigned, stack.last()) {
                    out.push((line, enclosing(&table, &stack).join(".")));
                }
                stack.push(Level::Table(assigned.take().flatten()));
                key.clear();
                quoted = false;
            }
            b'[' => stack.push(Level::Array(assigned.take().flatten(), 0)),
            b'}' | b']' => {
                stack.pop();
                if let Some(Level::Array(..)) = stack.last() {
                    assigned = None;
                }
            }
            b',' => {
                match stack.last_mut() {
                    Some(Level::Array(_, n)) => *n += 1,
                    _ => assigned = None,
                }
                key.clear();
                quoted = false;
            }
            _ if assigned.is_none() => key.push(c as char),
            _ => {}
        }
        i += 1;
    }
    out
}

/// The dotted paths of the assignments of `key` on line `line` ([`assignments`]); a
/// dotted key matches by its last part.
fn key_paths(text: &str, line: usize, key: &str) -> Vec<String> {
    assignments(text)
        .into_iter()
        .filter(|(l, p)| *l == line && p.rsplit('.').next() == Some(key))
        .map(|(_, p)| p)
        .collect()
}

/// 1-based line of the dotted `path` (as [`assignments`] spells it, e.g.
/// `grain.generator.mesh.refinement[1].size` or `tools[0]`): of its assignment or table
/// header, else of the nearest enclosing path that the text spells (`...refinement[1]`,
/// then `...refinement`, ...); `None` when not even the first part is found.
pub(crate) fn line_of_path(text: &str, path: &str) -> Option<usize> {
    let all = assignments(text);
    let lines: Vec<&str> = text.lines().collect();
    let header_line = |p: &str| {
        let mut seen = Default::default();
        lines.iter().enumerate().find_map(|(n, l)| {
            let (name, array) = header_name(l)?;
            (header_path(name, array, &mut seen) == p).then_some(n + 1)
        })
    };
    let mut p = path;
    loop {
        if let Some(l) = all.iter().find(|(_, q)| q == p).map(|(l, _)| *l) {
            return Some(l);
        }
        if let Some(l) = header_line(p) {
            return Some(l);
        }
        // The enclosing path: drop a trailing `[i]`, else the last `.part`.
        p = match p.strip_suffix(']').and_then(|q| q.rsplit_once('[')) {
            Some((q, _)) => q,
            None => p.rsplit_once('.')?.0,
        };
    }
}

/// Where in `message` the last key named as `` `key` = `` sits: the byte range of the
/// key between its backquotes.
pub(crate) fn last_named_key(message: &str) -> Option<std::ops::Range<usize>> {
    let end = message.rfind("` = ")?;
    let start = message[..end].rfind('`')? + 1;
    Some(start..end)
}

/// `message` with the last law key it names as `` `key` = `` given its whole path on
/// line `line` ([`key_paths`]; `` `cohesive.law.g_nc` = -5 `` for `` `g_nc` = -5 ``). For
/// entry `entry` of a list of laws, only a path through that entry is taken. Unchanged
/// when the key is not assigned on that line.
fn with_key_path(message: &str, text: &str, line: usize, entry: Option<usize>) -> String {
    let Some(k) = last_named_key(message) else {
        return message.to_string();
    };
    let key = &message[k.clone()];
    let last = key.rsplit('.').next().unwrap_or(key);
    let paths = key_paths(text, line, last);
    let path = paths
        .iter()
        .find(|p| p.ends_with(key) && entry.is_none_or(|i| p.contains(&format!("[{i}]"))));
    match path {
        Some(p) => format!("{}{p}{}", &message[..k.start], &message[k.end..]),
        None => message.to_string(),
    }
}

/// serde's Rust type names in "expected ..." replaced by what a config author writes.
fn plain_types(message: &str) -> String {
    let mut m = message.to_string();
    for (rust, plain) in [
        ("expected f64", "expected a number"),
        ("expected usize", "expected an integer >= 0"),
        ("expected u64", "expected an integer >= 0"),
        ("expected u32", "expected an integer >= 0"),
        ("expected i64", "expected an integer"),
    ] {
        m = m.replace(rust, plain);
    }
    m
}

/// `table.key` for a `key = value` line `line` (1-based), the table taken from the
/// nearest header above it (the second `[[tools]]` gives `tools[1]`); `None` for other
/// lines.
fn dotted_key(text: &str, line: usize) -> Option<String> {
    let lines: Vec<&str> = text.lines().collect();
    let (key, _) = lines.get(line.checked_sub(1)?)?.split_once('=')?;
    let key = key.trim();
    let bare = |k: &str| {
        !k.is_empty()
            && k.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
    };
    if !bare(key) {
        return None;
    }
    Some(match table_path(&lines, line) {
        Some(t) if !t.is_empty() => format!("{t}.{key}"),
        _ => key.to_string(),
    })
}

/// When line `first` is a table header `[name]` or `[[name]]`, the last line of that
/// table and its sub-tables `[name.sub]`; else `first`.
fn table_end(text: &str, first: usize) -> usize {
    let lines: Vec<&str> = text.lines().collect();
    let Some(header) = lines.get(first.wrapping_sub(1)).map(|l| l.trim()) else {
        return first;
    };
    if !header.starts_with('[') {
        return first;
    }
    let name = header.trim_matches(|c| c == '[' || c == ']').trim();
    let sub = format!("{name}.");
    let mut last = first;
    for (i, l) in lines.iter().enumerate().skip(first) {
        let t = l.trim();
        if t.starts_with('[') {
            let n = t.trim_matches(|c| c == '[' || c == ']').trim();
            if !n.starts_with(&sub) {
                break;
            }
        }
        last = i + 1;
    }
    last
}

/// The line, within `first..=last`, that the message is about: of the names the message
/// puts in backquotes (before any list of alternatives), the last one that is assigned
/// there as a key (`key =` at a line start or inside an inline table; for a dotted name
/// like `initiation.n_max`, its last part) or given as a quoted value (a law name).
/// Messages go from the outer law to the inner one, so the last name is the most precise.
fn line_named_in(message: &str, text: &str, first: usize, last: usize) -> Option<usize> {
    let lines: Vec<&str> = text.lines().collect();
    let own = [", expected", "; known:"]
        .iter()
        .filter_map(|cut| message.find(cut))
        .fold(message.len(), usize::min);
    let is_key = |line: &str, key: &str| {
        line.match_indices(key).any(|(i, _)| {
            let before = line[..i].trim_end();
            let after = line[i + key.len()..].trim_start();
            (before.is_empty() || before.ends_with('{') || before.ends_with(','))
                && after.starts_with('=')
        })
    };
    let names: Vec<&str> = message[..own]
        .split('`')
        .skip(1)
        .step_by(2)
        .filter(|k| !k.is_empty())
        .collect();
    names.iter().rev().find_map(|k| {
        let key = k.rsplit('.').next().unwrap_or(k);
        let quoted = format!("\"{k}\"");
        (first..=last.min(lines.len()))
            .find(|&l| is_key(lines[l - 1], key) || lines[l - 1].contains(&quoted))
    })
}

/// 1-based line of the first `key = ...` assignment in `text` at or after line `from`.
pub(crate) fn line_of_key(text: &str, key: &str, from: usize) -> Option<usize> {
    text.lines()
        .enumerate()
        .skip(from.saturating_sub(1))
        .find(|(_, l)| {
            let t = l.trim_start();
            t.strip_prefix(key)
                .map(|rest| rest.trim_start().starts_with('='))
                .unwrap_or(false)
        })
        .map(|(i, _)| i + 1)
}

/// 1-based line of the `n`-th (0-based) occurrence of a table header like `[[tools]]`.
pub(crate) fn line_of_header(text: &str, header: &str, n: usize) -> Option<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| l.trim() == header)
        .nth(n)
        .map(|(i, _)| i + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = r#"title = "a = [b] { c }" # x = 1
[grain]
generator = { type = "sphere", diameter = 1e-3, mesh = { h = 75e-6, refinement = [
  { point = [0, 0, 0.5e-3], size = 25e-6 },
  { point = [0, 0, -0.5e-3], size = 2e-5 }, # size = 3
] } }
[cohesive.law]
initiation = { type = "max_nominal_stress", n_max = 0 }
doc = """
fake = 1
"""
[[breakage.criteria]]
type = "stress"
[[breakage.criteria]]
residual_fraction = 2.0
note = """one \
  two \\
  three \
"""
after = 1
"#;

    #[test]
    fn assignments_carry_their_whole_path_and_line() {
        let a = assignments(TEXT);
        let at = |p: &str| a.iter().find(|(_, q)| q == p).map(|(l, _)| *l);
        assert_eq!(at("title"), Some(1));
        assert_eq!(at("grain.generator.diameter"), Some(3));
        assert_eq!(at("grain.generator.mesh.h"), Some(3));
        assert_eq!(at("grain.generator.mesh.refinement[0].size"), Some(4));
        assert_eq!(at("grain.generator.mesh.refinement[1].size"), Some(5));
        assert_eq!(at("cohesive.law.initiation.n_max"), Some(8));
        assert_eq!(at("breakage.criteria[0].type"), Some(13));
        assert_eq!(at("breakage.criteria[1].residual_fraction"), Some(15));
        // Below a `"""` string with line-ending backslashes (an escaped backslash `\\`
        // at a line's end is not one): each escaped newline is still a line.
        assert_eq!(at("breakage.criteria[1].note"), Some(16));
        assert_eq!(at("breakage.criteria[1].after"), Some(20));
        // Nothing inside strings or comments.
        assert_eq!(at("x"), None);
        assert_eq!(at("cohesive.law.fake"), None);
        assert!(a.iter().all(|(_, p)| !p.ends_with(".c")), "{a:?}");
        assert_eq!(at("grain.generator.mesh.refinement[1]"), Some(5));
        assert_eq!(a.len(), 21, "{a:?}");
    }

    #[test]
    fn line_of_path_falls_back_to_the_enclosing_path() {
        assert_eq!(
            line_of_path(TEXT, "grain.generator.mesh.refinement[1].size"),
            Some(5)
        );
        assert_eq!(
            line_of_path(TEXT, "grain.generator.mesh.refinement[1].radius"),
            Some(5)
        );
        assert_eq!(line_of_path(TEXT, "grain.generator.mesh.grading"), Some(3));
        assert_eq!(line_of_path(TEXT, "breakage.criteria[1]"), Some(14));
        assert_eq!(
            line_of_path(TEXT, "breakage.criteria[1].min_force"),
            Some(14)
        );
        assert_eq!(line_of_path(TEXT, "cohesive.law.g_nc"), Some(7));
        assert_eq!(line_of_path(TEXT, "solver.threads"), None);
    }

    #[test]
    fn inline_entries_are_found_at_their_own_lines() {
        let text = "x = 1\ncriteria = [ # { not = 1 },\n  { a = \"],{\" },\n  [1, 2], \"s\",\n  { b = [{}] }, ]\n";
        let start = text.find('[').unwrap();
        let at = |i| inline_entry_line(text, start, i);
        assert_eq!(
            (at(0), at(1), at(2), at(3), at(4)),
            (Some(3), Some(4), Some(4), Some(5), None)
        );
        // Not an inline array: no line.
        assert_eq!(inline_entry_line(text, 0, 0), None);
    }

    #[test]
    fn entry_marker_round_trips() {
        assert_eq!(
            split_entry(&entry_error(3, "breakage criterion `stress`: x")),
            (Some(3), "breakage criterion `stress`: x")
        );
        assert_eq!(split_entry("entry #x: y"), (None, "entry #x: y"));
    }
}
