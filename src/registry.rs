//! The laws and reference kinds an experiment file may name: the built-in ones plus a
//! downstream crate's own. The command line, plans, sweeps, summaries and replay all resolve
//! names through one [`Registry`], so a law added here works everywhere without other changes.
//!
//! ```
//! use skidlab::Registry;
//! let r = Registry::builtin();
//! assert_eq!(r.controller_names(), ["lyapunov", "dfl"]);
//! let spec = r.controller("dfl", &toml::Table::new()).unwrap();
//! assert_eq!(spec.name(), "dfl");
//! let e = r.controller("pid", &toml::Table::new()).unwrap_err();
//! assert_eq!(e.param, "controller");
//! assert!(e.message.contains("lyapunov, dfl"), "{e}");
//! ```

use crate::control::{Controller, Dfl, Lyapunov};
use crate::param::ParamError;
use crate::reference::{Circle, Fourier, Lissajous, ReferenceKind, ReferenceSpec};
use crate::sim::{spec_from_json, ControllerSpec, RunConfig};

/// One registered law, type-erased.
#[derive(Clone, Copy)]
struct ControllerEntry {
    name: &'static str,
    counters: &'static [&'static str],
    gain_keys: &'static [&'static str],
    from_gains: fn(&toml::Table) -> Result<ControllerSpec, ParamError>,
    from_json: fn(serde_json::Value) -> Result<ControllerSpec, ParamError>,
}

impl std::fmt::Debug for ControllerEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControllerEntry")
            .field("name", &self.name)
            .field("counters", &self.counters)
            .finish_non_exhaustive()
    }
}

fn from_gains<C: Controller>(gains: &toml::Table) -> Result<ControllerSpec, ParamError> {
    // Parse errors already name their key relative to `[gains]`; validation errors name a key
    // of the law's own table, or the law itself for a whole-law condition (DFL's Hurwitz test).
    let p = C::params_from_gains(gains)?;
    ControllerSpec::new::<C>(p).map_err(|e| {
        if e.param == C::NAME {
            e
        } else {
            e.prefixed(C::NAME)
        }
    })
}

/// One registered reference kind, type-erased.
#[derive(Clone, Copy)]
struct ReferenceEntry {
    kind: &'static str,
    /// `(name, parameters without `kind`)` → the named reference.
    from_table: fn(&str, &toml::Table) -> Result<ReferenceSpec, ParamError>,
    from_json: fn(&str, serde_json::Value) -> Result<ReferenceSpec, ParamError>,
}

impl std::fmt::Debug for ReferenceEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReferenceEntry")
            .field("kind", &self.kind)
            .finish_non_exhaustive()
    }
}

fn reference_from_table<R: ReferenceKind>(
    name: &str,
    table: &toml::Table,
) -> Result<ReferenceSpec, ParamError> {
    let r: R = toml::Value::Table(table.clone())
        .try_into()
        .map_err(|e: toml::de::Error| ParamError::new("", e.message().trim().to_string()))?;
    ReferenceSpec::new(name, r)
}

fn reference_from_json<R: ReferenceKind>(
    name: &str,
    v: serde_json::Value,
) -> Result<ReferenceSpec, ParamError> {
    let r: R = serde_json::from_value(v).map_err(|e| ParamError::new("params", e.to_string()))?;
    ReferenceSpec::new(name, r).map_err(|e| e.prefixed("params"))
}

/// The controllers and reference kinds (by name) a run can use.
#[derive(Clone, Debug)]
pub struct Registry {
    controllers: Vec<ControllerEntry>,
    references: Vec<ReferenceEntry>,
}

impl Default for Registry {
    fn default() -> Self {
        Registry::builtin()
    }
}

impl Registry {
    /// The paper's Lyapunov law and Caracciolo et al.'s DFL; the circle, Lissajous and Fourier
    /// reference kinds.
    pub fn builtin() -> Self {
        Registry {
            controllers: Vec::new(),
            references: Vec::new(),
        }
        .with_controller::<Lyapunov>()
        .with_controller::<Dfl>()
        .with_reference::<Circle>()
        .with_reference::<Lissajous>()
        .with_reference::<Fourier>()
    }

    /// This registry with reference kind `R` added.
    ///
    /// # Panics
    /// If a kind of that name is registered already (a mistake in the downstream binary).
    pub fn with_reference<R: ReferenceKind>(mut self) -> Self {
        assert!(
            self.reference_entry(R::KIND).is_none(),
            "reference kind {:?} is registered twice",
            R::KIND
        );
        self.references.push(ReferenceEntry {
            kind: R::KIND,
            from_table: reference_from_table::<R>,
            from_json: reference_from_json::<R>,
        });
        self
    }

    fn reference_entry(&self, kind: &str) -> Option<&ReferenceEntry> {
        self.references.iter().find(|e| e.kind == kind)
    }

    fn unknown_kind(&self, kind: &str) -> String {
        format!(
            "unknown reference kind '{kind}'; registered: {}",
            self.reference_kinds().join(", ")
        )
    }

    /// Registered reference kinds, in registration order.
    pub fn reference_kinds(&self) -> Vec<&'static str> {
        self.references.iter().map(|e| e.kind).collect()
    }

    /// Kind `kind` with its default parameters, named after the kind (`reference = "circle"`).
    pub fn default_reference(&self, kind: &str) -> Result<ReferenceSpec, ParamError> {
        let e = self
            .reference_entry(kind)
            .ok_or_else(|| ParamError::new("reference", self.unknown_kind(kind)))?;
        (e.from_table)(kind, &toml::Table::new())
    }

    /// A named reference from its table `[references.<name>]`: `kind = "..."` and the kind's
    /// parameters. Errors name the key within the table.
    pub fn reference(&self, name: &str, table: &toml::Table) -> Result<ReferenceSpec, ParamError> {
        let kind = match table.get("kind") {
            Some(toml::Value::String(k)) => k.as_str(),
            Some(_) => return Err(ParamError::new("kind", "needs a string")),
            None => {
                return Err(ParamError::new(
                    "kind",
                    format!("missing; one of {}", self.reference_kinds().join(", ")),
                ))
            }
        };
        let e = self
            .reference_entry(kind)
            .ok_or_else(|| ParamError::new("kind", self.unknown_kind(kind)))?;
        let mut params = table.clone();
        params.remove("kind");
        (e.from_table)(name, &params)
    }

    /// A reference as [`ReferenceSpec`] serialises it: `{"name", "kind", "params"}`.
    pub fn reference_from_json(&self, v: &serde_json::Value) -> Result<ReferenceSpec, ParamError> {
        let kind = v["kind"]
            .as_str()
            .ok_or_else(|| ParamError::new("kind", "needs the reference's kind"))?;
        let name = v["name"].as_str().unwrap_or(kind);
        // Schema 1 wrote the parameters beside `kind`, without `name` and `params`.
        let params = match v.get("params") {
            Some(p) => p.clone(),
            None => {
                let mut o = v.as_object().cloned().unwrap_or_default();
                o.remove("kind");
                serde_json::Value::Object(o)
            }
        };
        let e = self
            .reference_entry(kind)
            .ok_or_else(|| ParamError::new("kind", self.unknown_kind(kind)))?;
        (e.from_json)(name, params)
    }

    /// This registry with law `C` added.
    ///
    /// # Panics
    /// If a law of that name is registered already, or `C::NAME` is not `[a-z0-9_]+`, or it
    /// declares more than [`crate::control::MAX_COUNTERS`] counters: mistakes in the
    /// downstream binary, found the first time it starts.
    pub fn with_controller<C: Controller>(mut self) -> Self {
        let ok_name = !C::NAME.is_empty()
            && C::NAME
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_');
        assert!(ok_name, "controller name {:?} must be [a-z0-9_]+", C::NAME);
        assert!(
            C::COUNTERS.len() <= crate::control::MAX_COUNTERS,
            "{} declares {} counters, more than {}",
            C::NAME,
            C::COUNTERS.len(),
            crate::control::MAX_COUNTERS
        );
        assert!(
            self.entry(C::NAME).is_none(),
            "controller {:?} is registered twice",
            C::NAME
        );
        self.controllers.push(ControllerEntry {
            name: C::NAME,
            counters: C::COUNTERS,
            gain_keys: C::GAIN_KEYS,
            from_gains: from_gains::<C>,
            from_json: spec_from_json::<C>,
        });
        self
    }

    fn entry(&self, name: &str) -> Option<&ControllerEntry> {
        self.controllers.iter().find(|e| e.name == name)
    }

    /// Registered law names, in registration order.
    pub fn controller_names(&self) -> Vec<&'static str> {
        self.controllers.iter().map(|e| e.name).collect()
    }

    /// Every registered law with its default (published) parameters, in registration order.
    pub fn default_controllers(&self) -> Vec<ControllerSpec> {
        self.controllers
            .iter()
            .map(|e| {
                (e.from_gains)(&toml::Table::new())
                    .unwrap_or_else(|err| panic!("{}'s default parameters: {err}", e.name))
            })
            .collect()
    }

    /// The counters (record columns `<law>_<counter>`) of law `name`.
    pub fn counters(&self, name: &str) -> &'static [&'static str] {
        self.entry(name).map(|e| e.counters).unwrap_or(&[])
    }

    /// The error for a law `name` that is not registered: it lists the ones that are.
    pub fn unknown_controller(&self, name: &str) -> String {
        format!(
            "unknown controller '{name}'; registered: {}",
            self.controller_names().join(", ")
        )
    }

    /// Law `name` with its parameters from an experiment's whole `[gains]` table. The error of
    /// an unknown name lists the registered ones.
    pub fn controller(
        &self,
        name: &str,
        gains: &toml::Table,
    ) -> Result<ControllerSpec, ParamError> {
        let e = self
            .entry(name)
            .ok_or_else(|| ParamError::new("controller", self.unknown_controller(name)))?;
        (e.from_gains)(gains).map_err(|e| e.prefixed("gains"))
    }

    /// Law `name` with its parameters from an experiment's `[gains]`, the error as a
    /// [`ParamError`] whose key is relative to `[gains]`.
    pub fn controller_from_gains(
        &self,
        name: &str,
        gains: &toml::Table,
    ) -> Result<Option<ControllerSpec>, ParamError> {
        match self.entry(name) {
            None => Ok(None),
            Some(e) => (e.from_gains)(gains).map(Some),
        }
    }

    /// The law that reads key `key` of `[gains]`, if any.
    pub fn law_of_gain_key(&self, key: &str) -> Option<&'static str> {
        self.controllers
            .iter()
            .find(|e| e.name == key || e.gain_keys.contains(&key))
            .map(|e| e.name)
    }

    /// What `[gains]` may hold, for error messages: a table per registered law, and each law's
    /// own extra keys with the law that reads them (`a table per registered controller
    /// (lyapunov, dfl) and the laws' own keys lyapunov_poles (lyapunov), eta_min_mps (dfl)`).
    pub fn describe_gain_keys(&self) -> String {
        let laws: Vec<&str> = self.controllers.iter().map(|e| e.name).collect();
        let extra: Vec<String> = self
            .controllers
            .iter()
            .flat_map(|e| e.gain_keys.iter().map(move |k| format!("{k} ({})", e.name)))
            .collect();
        let tables = format!("a table per registered controller ({})", laws.join(", "));
        if extra.is_empty() {
            tables
        } else {
            format!("{tables} and the laws' own keys {}", extra.join(", "))
        }
    }

    /// A controller as [`ControllerSpec`] serialises it: `{"name": ..., "params": {...}}`.
    pub fn controller_from_json(
        &self,
        v: &serde_json::Value,
    ) -> Result<ControllerSpec, ParamError> {
        // Schema 1 (skidlab 0.1 before the registry) wrote `{"kind": law, law: {gains}, …}`.
        let (name, params) = match (v["name"].as_str(), v["kind"].as_str()) {
            (Some(n), _) => (n, v["params"].clone()),
            (None, Some(k)) => (k, v[k].clone()),
            (None, None) => return Err(ParamError::new("name", "needs the controller's name")),
        };
        let e = self
            .entry(name)
            .ok_or_else(|| ParamError::new("name", self.unknown_controller(name)))?;
        (e.from_json)(params)
    }

    /// A run's configuration as it serialises (`simulate --json` prints it under
    /// `parameters`), its law resolved through this registry.
    /// Errors name the key within `v`.
    pub fn run_config_from_json(&self, v: &serde_json::Value) -> Result<RunConfig, ParamError> {
        let mut cfg: RunConfig = serde_json::from_value(v.clone())
            // The object itself (serde names the field it missed): an empty key.
            .map_err(|e| ParamError::new("", e.to_string()))?;
        cfg.controller = self
            .controller_from_json(&v["controller"])
            .map_err(|e| e.prefixed("controller"))?;
        cfg.reference = self
            .reference_from_json(&v["reference"])
            .map_err(|e| e.prefixed("reference"))?;
        Ok(cfg)
    }
}
