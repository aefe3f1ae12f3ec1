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
    // Bytes, not str: a span inside a multi-byte character must not panic.
    let line_at = |byte: usize| {
        let b = text.as_bytes();
        b[..byte.min(b.len())]
            .iter()
            .filter(|&&c| c == b'\n')
            .count()
            + 1
    };
    // The root table (empty span at 0, or the whole file: a missing top-level table or
    // key) names no line.
    let whole =
        |s: &std::ops::Range<usize>| s.start == 0 && (s.end == 0 || s.end >= text.trim_end().len());
    let line = e.span().filter(|s| !whole(s)).map(|s| {
        let first = line_at(s.start);
        let last = table_end(text, first).max(line_at(s.end.saturating_sub(1)));
        // A whole table (a law) was rejected: point at the line the message is about.
        if last > first {
            line_named_in(e.message(), text, first, last).unwrap_or(first)
        } else {
            first
        }
    });
    let snippet = line
        .and_then(|l| text.lines().nth(l - 1))
        .map(str::trim)
        .filter(|s| !s.is_empty());
    let mut message = plain_types(e.message().trim());
    // serde's type errors name no key: name the one on the line, with its table.
    if ["invalid type", "invalid value", "invalid length"]
        .iter()
        .any(|p| message.starts_with(p))
    {
        if let Some(key) = line.and_then(|l| dotted_key(text, l)) {
            message = format!("{key}: {message}");
        }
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
/// nearest header above it (`[[tools]]` gives `tools`); `None` for other lines.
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
    let table = lines[..line - 1]
        .iter()
        .rev()
        .map(|l| l.trim())
        .find(|l| l.starts_with('['))
        .map(|h| h.trim_matches(|c| c == '[' || c == ']').trim());
    Some(match table {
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
