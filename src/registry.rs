//! The laws (and, in time, references) an experiment file may name: the built-in ones plus a
//! downstream crate's own. The command line, plans, sweeps, summaries and replay all resolve
//! names through one [`Registry`], so a law added here works everywhere without other changes.
//!
//! ```
//! use skidlab::Registry;
//! let r = Registry::builtin();
//! assert_eq!(r.controller_names(), ["lyapunov", "dfl"]);
//! let spec = r.controller("dfl", &toml::Table::new()).unwrap();
//! assert_eq!(spec.name(), "dfl");
//! assert!(r.controller("pid", &toml::Table::new()).unwrap_err().contains("lyapunov, dfl"));
//! ```

use crate::control::{Controller, Dfl, Lyapunov};
use crate::sim::{spec_from_json, ControllerSpec, RunConfig};
use crate::ParamError;

/// One registered law, type-erased.
#[derive(Clone, Copy)]
struct ControllerEntry {
    name: &'static str,
    counters: &'static [&'static str],
    gain_keys: &'static [&'static str],
    from_gains: fn(&toml::Table) -> Result<ControllerSpec, ParamError>,
    from_json: fn(serde_json::Value) -> Result<ControllerSpec, String>,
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

/// The controllers (by name) a run can use.
#[derive(Clone, Debug)]
pub struct Registry {
    controllers: Vec<ControllerEntry>,
}

impl Default for Registry {
    fn default() -> Self {
        Registry::builtin()
    }
}

impl Registry {
    /// The paper's Lyapunov law and Caracciolo et al.'s DFL.
    pub fn builtin() -> Self {
        Registry {
            controllers: Vec::new(),
        }
        .with_controller::<Lyapunov>()
        .with_controller::<Dfl>()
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

    fn unknown(&self, name: &str) -> String {
        format!(
            "unknown controller '{name}'; registered: {}",
            self.controller_names().join(", ")
        )
    }

    /// Law `name` with its parameters from an experiment's whole `[gains]` table. The error of
    /// an unknown name lists the registered ones.
    pub fn controller(&self, name: &str, gains: &toml::Table) -> Result<ControllerSpec, String> {
        let e = self.entry(name).ok_or_else(|| self.unknown(name))?;
        (e.from_gains)(gains).map_err(|e| format!("gains.{e}"))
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

    /// Every key `[gains]` may hold, for error messages.
    pub fn gain_keys(&self) -> Vec<&'static str> {
        self.controllers
            .iter()
            .flat_map(|e| std::iter::once(e.name).chain(e.gain_keys.iter().copied()))
            .collect()
    }

    /// A controller as [`ControllerSpec`] serialises it: `{"name": ..., "params": {...}}`.
    pub fn controller_from_json(&self, v: &serde_json::Value) -> Result<ControllerSpec, String> {
        let name = v["name"]
            .as_str()
            .ok_or("key `name`: needs the controller's name")?;
        let e = self.entry(name).ok_or_else(|| self.unknown(name))?;
        (e.from_json)(v["params"].clone()).map_err(|err| format!("key `params`: {err}"))
    }

    /// A run's configuration as it serialises (`simulate --json` prints it under
    /// `parameters`), its law resolved through this registry.
    pub fn run_config_from_json(&self, v: &serde_json::Value) -> Result<RunConfig, String> {
        let mut cfg: RunConfig = serde_json::from_value(v.clone()).map_err(|e| e.to_string())?;
        cfg.controller = self
            .controller_from_json(&v["controller"])
            .map_err(|e| format!("controller: {e}"))?;
        Ok(cfg)
    }
}
