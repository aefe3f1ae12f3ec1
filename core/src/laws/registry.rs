//! One registry of laws by name, for built-ins and run-time plugins alike.
//!
//! typetag cannot see implementations inside a shared library opened at run time, so the
//! config never asks typetag first: [`deserialize_law`] reads the table, looks its `type`
//! up here, and hands the table to that entry's [`Builder`]. Built-in entries build through
//! typetag (so the law serializes back with its name); plugin entries build through the
//! plugin interface. Either way the law is validated before the config is accepted.

use super::{
    BreakageCriterion, CohesiveLaw, ContactLaw, ExtrinsicLaw, InitiationCriterion, MixedModeRule,
    SolidLaw,
};
use crate::error::ParamError;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::sync::Arc;

/// Which seam a law fills.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LawKind {
    /// [`SolidLaw`]
    Solid,
    /// [`CohesiveLaw`]
    Cohesive,
    /// [`InitiationCriterion`]
    Initiation,
    /// [`MixedModeRule`]
    MixedMode,
    /// [`ContactLaw`]
    Contact,
    /// [`BreakageCriterion`]
    Breakage,
    /// [`ExtrinsicLaw`]
    Extrinsic,
}

impl LawKind {
    /// Human name, e.g. "cohesive law".
    pub fn label(self) -> &'static str {
        match self {
            LawKind::Solid => "solid law",
            LawKind::Cohesive => "cohesive law",
            LawKind::Initiation => "initiation criterion",
            LawKind::MixedMode => "mixed-mode rule",
            LawKind::Contact => "contact law",
            LawKind::Breakage => "breakage criterion",
            LawKind::Extrinsic => "extrinsic cohesive law",
        }
    }
}

/// Documentation of one parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamDoc {
    /// Key in the config.
    pub name: &'static str,
    /// SI unit, or "-" for dimensionless.
    pub unit: &'static str,
    /// One line of explanation.
    pub doc: &'static str,
}

/// What `fdem plugins` prints about a law.
#[derive(Debug, Clone, Serialize)]
pub struct LawInfo {
    /// Seam.
    pub kind: LawKind,
    /// Name used in `type = "..."`.
    pub name: String,
    /// One line.
    pub summary: String,
    /// Parameters: (name, unit, default as TOML, doc).
    pub params: Vec<(String, String, String, String)>,
    /// "built-in" or the shared library it came from.
    pub origin: String,
}

/// Builds a law from its config table (the `type` key still present).
pub type Builder<T> = Arc<dyn Fn(toml::Value) -> Result<Box<T>, String> + Send + Sync>;

/// The laws of one seam.
pub struct Table<T: ?Sized> {
    entries: BTreeMap<String, (LawInfo, Builder<T>)>,
}

impl<T: ?Sized> Default for Table<T> {
    fn default() -> Self {
        Table {
            entries: BTreeMap::new(),
        }
    }
}

impl<T: ?Sized> Table<T> {
    /// Names, sorted.
    pub fn names(&self) -> Vec<&str> {
        self.entries.keys().map(|s| s.as_str()).collect()
    }
    /// Info of every law, sorted by name.
    pub fn infos(&self) -> impl Iterator<Item = &LawInfo> {
        self.entries.values().map(|(i, _)| i)
    }
}

/// A trait-object type the registry can hold.
pub trait Registered: 'static {
    /// The seam.
    const KIND: LawKind;
    /// This seam's table.
    fn table(reg: &Registry) -> &Table<Self>;
    /// This seam's table, mutably.
    fn table_mut(reg: &mut Registry) -> &mut Table<Self>;
    /// Validate a built law.
    fn check(law: &Self) -> Result<(), ParamError>;
}

macro_rules! registered {
    ($t:ty, $kind:expr, $field:ident) => {
        impl Registered for $t {
            const KIND: LawKind = $kind;
            fn table(reg: &Registry) -> &Table<Self> {
                &reg.$field
            }
            fn table_mut(reg: &mut Registry) -> &mut Table<Self> {
                &mut reg.$field
            }
            fn check(law: &Self) -> Result<(), ParamError> {
                law.validate()
            }
        }
    };
}

registered!(dyn SolidLaw, LawKind::Solid, solid);
registered!(dyn CohesiveLaw, LawKind::Cohesive, cohesive);
registered!(dyn InitiationCriterion, LawKind::Initiation, initiation);
registered!(dyn MixedModeRule, LawKind::MixedMode, mixed_mode);
registered!(dyn ContactLaw, LawKind::Contact, contact);
registered!(dyn BreakageCriterion, LawKind::Breakage, breakage);
registered!(dyn ExtrinsicLaw, LawKind::Extrinsic, extrinsic);

/// A built-in law: its name, summary and parameter docs; `Default` gives the reference
/// parameters (PHYSICS.md section 9), which are also the defaults of omitted keys.
pub trait BuiltinLaw: Default + Serialize {
    /// Name used in `type = "..."`, identical to its typetag name.
    const NAME: &'static str;
    /// One line.
    const SUMMARY: &'static str;
    /// Every parameter.
    const PARAMS: &'static [ParamDoc];
}

/// Every law known to this process, by seam and name.
#[derive(Default)]
pub struct Registry {
    solid: Table<dyn SolidLaw>,
    cohesive: Table<dyn CohesiveLaw>,
    initiation: Table<dyn InitiationCriterion>,
    mixed_mode: Table<dyn MixedModeRule>,
    contact: Table<dyn ContactLaw>,
    breakage: Table<dyn BreakageCriterion>,
    extrinsic: Table<dyn ExtrinsicLaw>,
}

thread_local! {
    static CURRENT: RefCell<Option<Arc<Registry>>> = const { RefCell::new(None) };
}

impl Registry {
    /// An empty registry (the `fdem-plugins` crate fills it with the built-ins).
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a law; refuses a name already present in that seam.
    pub fn add<T: ?Sized + Registered>(
        &mut self,
        info: LawInfo,
        build: Builder<T>,
    ) -> Result<(), String> {
        let table = T::table_mut(self);
        if let Some((old, _)) = table.entries.get(&info.name) {
            return Err(format!(
                "{} `{}` from {} is already defined by {}",
                T::KIND.label(),
                info.name,
                info.origin,
                old.origin
            ));
        }
        table.entries.insert(info.name.clone(), (info, build));
        Ok(())
    }

    /// Add a built-in law `L`, built through typetag as `Box<T>`.
    pub fn add_builtin<T, L>(&mut self)
    where
        T: ?Sized + Registered + 'static,
        Box<T>: DeserializeOwned,
        L: BuiltinLaw,
    {
        let defaults = toml::Value::try_from(L::default())
            .ok()
            .and_then(|v| v.as_table().cloned())
            .unwrap_or_default();
        let params = L::PARAMS
            .iter()
            .map(|p| {
                let d = defaults
                    .get(p.name)
                    .map(|v| v.to_string())
                    .unwrap_or_else(|| "(required)".into());
                (p.name.to_string(), p.unit.to_string(), d, p.doc.to_string())
            })
            .collect();
        let info = LawInfo {
            kind: T::KIND,
            name: L::NAME.to_string(),
            summary: L::SUMMARY.to_string(),
            params,
            origin: "built-in".into(),
        };
        let build: Builder<T> = Arc::new(|v: toml::Value| {
            Box::<T>::deserialize(v.clone())
                .map_err(|e| name_the_key::<T>(&v, first_line(e.message()).to_string()))
        });
        self.add::<T>(info, build)
            .expect("built-in law names are unique");
    }

    /// Names of the laws of seam `T`.
    pub fn names<T: ?Sized + Registered>(&self) -> Vec<&str> {
        T::table(self).names()
    }

    /// Info on every law of every seam.
    pub fn all_infos(&self) -> Vec<&LawInfo> {
        let mut v: Vec<&LawInfo> = Vec::new();
        v.extend(self.solid.infos());
        v.extend(self.cohesive.infos());
        v.extend(self.initiation.infos());
        v.extend(self.mixed_mode.infos());
        v.extend(self.contact.infos());
        v.extend(self.breakage.infos());
        v.extend(self.extrinsic.infos());
        v
    }

    /// Build and validate a law of seam `T` from its config table.
    pub fn build<T: ?Sized + Registered>(&self, value: toml::Value) -> Result<Box<T>, String> {
        let label = T::KIND.label();
        let known = || T::table(self).names().join(", ");
        let table = value.as_table().ok_or_else(|| {
            format!(
                "a {label} must be a table with a `type` key; known: {}",
                known()
            )
        })?;
        let name = match table.get("type") {
            Some(toml::Value::String(s)) => s.clone(),
            Some(other) => {
                return Err(format!(
                    "`type` of a {label} must be a string, found {other}; known: {}",
                    known()
                ))
            }
            None => {
                return Err(format!(
                    "missing `type` (the {label}'s name); known: {}",
                    known()
                ))
            }
        };
        let Some((_, builder)) = T::table(self).entries.get(&name) else {
            return Err(format!("unknown {label} `{name}`; known: {}", known()));
        };
        let law = builder(value).map_err(|e| format!("{label} `{name}`: {e}"))?;
        T::check(&law).map_err(|e| format!("{label} `{name}`: {e}"))?;
        Ok(law)
    }

    /// Run `f` with `self` as the registry that [`deserialize_law`] consults.
    pub fn with_current<R>(self: &Arc<Self>, f: impl FnOnce() -> R) -> R {
        let prev = CURRENT.with(|c| c.replace(Some(self.clone())));
        let out = f();
        CURRENT.with(|c| *c.borrow_mut() = prev);
        out
    }
}

/// The first line of a toml error message, without the key context toml appends to
/// some ("\n\nin `key`"), which a table read in a different order does not get.
fn first_line(message: &str) -> &str {
    message.lines().next().unwrap_or("").trim()
}

/// serde's type errors from deserializing a `toml::Value` name no key ("invalid type:
/// string \"x\", expected f64", "invalid type: boolean `true`, ..."): find the key whose
/// value alone reproduces `message` and prefix it as "`key` = value: ". Other messages
/// that name something in backquotes (unknown or missing fields, nested laws) are
/// returned as they are. Runs on the error path only.
fn name_the_key<T>(value: &toml::Value, message: String) -> String
where
    T: ?Sized + 'static,
    Box<T>: DeserializeOwned,
{
    let keyless = !message.contains('`')
        || ["invalid type", "invalid value", "invalid length"]
            .iter()
            .any(|p| message.starts_with(p));
    let (Some(table), true) = (value.as_table(), keyless) else {
        return message;
    };
    let Some(ty) = table.get("type") else {
        return message;
    };
    for (key, v) in table.iter().filter(|(k, _)| k.as_str() != "type") {
        let mut one = toml::Table::new();
        one.insert("type".into(), ty.clone());
        one.insert(key.clone(), v.clone());
        if let Err(e) = Box::<T>::deserialize(toml::Value::Table(one)) {
            if first_line(e.message()) == message {
                return format!("`{key}` = {v}: {message}");
            }
        }
    }
    message
}

/// serde `deserialize_with` for a `Box<dyn Law>` field: resolves the table's `type`
/// through the current registry (see [`Registry::with_current`]).
pub fn deserialize_law<'de, D, T>(d: D) -> Result<Box<T>, D::Error>
where
    D: Deserializer<'de>,
    T: ?Sized + Registered,
{
    let value = toml::Value::deserialize(d)?;
    let reg = CURRENT.with(|c| c.borrow().clone()).ok_or_else(|| {
        serde::de::Error::custom(
            "no law registry is active (internal error: parse configs through fdem_core::scene)",
        )
    })?;
    reg.build::<T>(value).map_err(serde::de::Error::custom)
}
