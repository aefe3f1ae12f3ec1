//! Reading a scene from TOML, with errors that carry the file and line.

use super::Scene;
use crate::error::{Error, Result};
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
    for p in &mut scene.plugins {
        if p.is_relative() {
            *p = base.join(&*p);
        }
    }
    Ok(scene)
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
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
    let snippet = line
        .and_then(|l| text.lines().nth(l - 1))
        .map(str::trim)
        .filter(|s| !s.is_empty());
    let mut message = e.message().trim().to_string();
    if let Some(s) = snippet {
        message.push_str(&format!(" (at `{s}`)"));
    }
    Error::Config {
        file: path.to_path_buf(),
        line,
        message,
    }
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
