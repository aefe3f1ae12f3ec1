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
    let plugins = crate::laws::dynamic::load_plugins(&pre.plugins, dir, &mut registry)?;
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
