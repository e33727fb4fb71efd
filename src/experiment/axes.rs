//! Study axes: what can be varied, how each value changes a run, and the random distributions.
//!
//! Axes are applied in the order of [`AxisName`]'s declaration (not the file's order), so a run
//! is the same whatever order the file lists its axes in.

use super::gain_axes::GainAxis;
use crate::reference::ReferenceSpec;
use crate::sim::RunConfig;
use rand::RngExt;
use rand_distr::{Distribution as _, Normal};
use serde::Serialize;

macro_rules! axis_names {
    ($( $(#[$doc:meta])* $variant:ident = $name:literal, stream $stream:literal; )*) => {
        /// Every axis an experiment can vary: the model's, then the laws' gains.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
        pub enum AxisName {
            $( $(#[$doc])* $variant, )*
            /// A number of `[gains]`, `gains.<law>.<key>…` (see [`super::gain_axes`]): applied
            /// last, by rebuilding the run's law if the gain is its own.
            Gain(GainAxis),
        }

        impl AxisName {
            /// Every model axis in application order (gain axes, named by the registry's laws,
            /// come after them, by key).
            pub const ALL: &'static [AxisName] = &[$(AxisName::$variant),*];
            /// The key in `[axes]`, also the name of its output column (but for a gain axis,
            /// whose column is [`GainAxis::column`]).
            pub fn key(self) -> &'static str {
                match self { $(AxisName::$variant => $name,)* AxisName::Gain(g) => g.key() }
            }
            /// The model axis with key `s` (gain axes: [`GainAxis::parse`]).
            pub fn from_key(s: &str) -> Option<AxisName> {
                match s { $($name => Some(AxisName::$variant),)* _ => None }
            }
            /// The axis's random-stream id: a random axis's draws come from the stream keyed by
            /// this number (see [`crate::experiment::Plan`]). Written out per axis, never derived
            /// from the declaration order, so that a new axis anywhere in the list changes no
            /// other axis's draws. An id, once given, is never changed or reused.
            pub const fn stream_id(self) -> u64 {
                match self { $(AxisName::$variant => $stream,)* AxisName::Gain(g) => g.stream_id() }
            }
        }
    };
}

axis_names! {
    /// Multiplier of the σ vector (`[loop] noise_sigma`, default the paper's). Applied first.
    NoiseScale = "noise_scale", stream 1;
    /// σ of X, m (overrides the scaled vector's component).
    SigmaX = "sigma_x_m", stream 2;
    /// σ of Y, m.
    SigmaY = "sigma_y_m", stream 3;
    /// σ of θ, rad.
    SigmaTheta = "sigma_theta_rad", stream 4;
    /// σ of Ẋ, m/s.
    SigmaXdot = "sigma_xdot_mps", stream 5;
    /// σ of Ẏ, m/s.
    SigmaYdot = "sigma_ydot_mps", stream 6;
    /// σ of θ̇, rad/s.
    SigmaThetadot = "sigma_thetadot_radps", stream 7;
    /// Zero-order-hold period, s (grid or choice only: must be a multiple of the step).
    HoldS = "hold_s", stream 8;
    /// Control delay, s (grid or choice only).
    DelayS = "delay_s", stream 9;
    /// Controller's (nominal) d0, m.
    D0 = "d0_m", stream 10;
    /// Plant d0, m (only matters when the reduced model is the plant).
    PlantD0 = "plant_d0_m", stream 11;
    /// Plant mass = nominal mass × (1 + mass_error).
    MassError = "mass_error", stream 12;
    /// Plant mass = nominal mass + mass_error_kg.
    MassErrorKg = "mass_error_kg", stream 13;
    /// Plant inertia = nominal inertia × (1 + inertia_error).
    InertiaError = "inertia_error", stream 14;
    /// Rolling-resistance coefficient fr of plant and nominal model alike.
    RollingFriction = "rolling_friction", stream 15;
    /// Lateral friction coefficient μ of plant and nominal model alike.
    LateralFriction = "lateral_friction", stream 16;
    /// fr of the plant only.
    PlantRollingFriction = "plant_rolling_friction", stream 17;
    /// μ of the plant only.
    PlantLateralFriction = "plant_lateral_friction", stream 18;
    /// fr of the controllers' nominal model only.
    NominalRollingFriction = "nominal_rolling_friction", stream 19;
    /// μ of the controllers' nominal model only.
    NominalLateralFriction = "nominal_lateral_friction", stream 20;
    /// Per-side torque limit, N·m; `inf` means none.
    TorqueLimit = "torque_limit_nm", stream 21;
    /// Offset added to the initial X, m.
    X0Offset = "x0_offset_m", stream 22;
    /// Offset added to the initial Y, m.
    Y0Offset = "y0_offset_m", stream 23;
    /// Offset added to the initial θ, rad.
    Theta0Offset = "theta0_offset_rad", stream 24;
    /// Reference trajectory by name: a built-in kind ("circle", "lissajous", "fourier", with
    /// the paper's parameters) or a `[references.<name>]` of the file (grid or choice).
    Reference = "reference", stream 25;
}

/// One value of an axis.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(untagged)]
pub enum AxisValue {
    Num(f64),
    Str(String),
}

impl std::fmt::Display for AxisValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AxisValue::Num(v) => write!(f, "{}", crate::text::shortest(*v)),
            AxisValue::Str(s) => write!(f, "{s}"),
        }
    }
}

/// A random axis's distribution, sampled once per sample (grid point × replicate).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub enum Distribution {
    Uniform(f64, f64),
    Normal(f64, f64),
    LogUniform(f64, f64),
    Choice(Vec<AxisValue>),
}

impl Distribution {
    /// One draw.
    pub fn sample(&self, rng: &mut rand::rngs::ChaCha8Rng) -> AxisValue {
        match self {
            Distribution::Uniform(a, b) => AxisValue::Num(a + (b - a) * rng.random::<f64>()),
            Distribution::Normal(m, s) => {
                AxisValue::Num(Normal::new(*m, *s).expect("validated sd").sample(rng))
            }
            Distribution::LogUniform(a, b) => {
                AxisValue::Num((a.ln() + (b.ln() - a.ln()) * rng.random::<f64>()).exp())
            }
            Distribution::Choice(v) => v[rng.random_range(0..v.len())].clone(),
        }
    }

    /// The value at unit coordinate `u` ∈ (0, 1): the quantile function (inverse CDF), which
    /// maps a design's points ([`crate::design`]) to the distribution.
    pub fn quantile(&self, u: f64) -> AxisValue {
        match self {
            Distribution::Uniform(a, b) => AxisValue::Num(a + (b - a) * u),
            Distribution::Normal(m, s) => AxisValue::Num(m + s * crate::stats::normal_quantile(u)),
            Distribution::LogUniform(a, b) => {
                AxisValue::Num((a.ln() + (b.ln() - a.ln()) * u).exp())
            }
            Distribution::Choice(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)].clone(),
        }
    }

    /// The value at standard normal coordinate `z`: `μ + σz` for a normal axis (exact, no round
    /// trip through Φ), the quantile of Φ(z) otherwise (what subset simulation's chains move).
    pub fn from_standard_normal(&self, z: f64) -> AxisValue {
        match self {
            Distribution::Normal(m, s) => AxisValue::Num(m + s * z),
            _ => self.quantile(crate::stats::normal_cdf(z)),
        }
    }

    /// Values whose validity bounds the distribution's (its support's ends, or every choice).
    pub fn extremes(&self) -> Vec<AxisValue> {
        match self {
            Distribution::Uniform(a, b) | Distribution::LogUniform(a, b) => {
                vec![AxisValue::Num(*a), AxisValue::Num(*b)]
            }
            Distribution::Normal(m, _) => vec![AxisValue::Num(*m)],
            Distribution::Choice(v) => v.clone(),
        }
    }

    /// Short description for `plan`.
    pub fn describe(&self) -> String {
        match self {
            Distribution::Uniform(a, b) => format!("uniform [{a}, {b}]"),
            Distribution::Normal(m, s) => format!("normal (mean {m}, sd {s})"),
            Distribution::LogUniform(a, b) => format!("log-uniform [{a}, {b}]"),
            Distribution::Choice(v) => format!(
                "choice of {}",
                v.iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
}

impl AxisName {
    /// Whether the axis takes strings (else numbers).
    pub fn is_text(self) -> bool {
        self == AxisName::Reference
    }

    /// Whether continuous random distributions make sense (hold and delay must be multiples of
    /// the step; references are names).
    pub fn allows_continuous(self) -> bool {
        !matches!(
            self,
            AxisName::HoldS | AxisName::DelayS | AxisName::Reference
        )
    }

    /// The run parameters this axis writes, by name. Two axes that write the same parameter
    /// would silently give rows that disagree with themselves (one value applied, both
    /// recorded), so a plan refuses them. `noise_scale` writes the scale, which multiplies the
    /// σ vector; a per-component `sigma_*` axis overrides that component on purpose (documented
    /// layering, recorded as effective values), so they do not conflict.
    pub fn writes(self) -> &'static [&'static str] {
        use AxisName::*;
        match self {
            NoiseScale => &["noise_scale"],
            SigmaX => &["noise_sigma[0]"],
            SigmaY => &["noise_sigma[1]"],
            SigmaTheta => &["noise_sigma[2]"],
            SigmaXdot => &["noise_sigma[3]"],
            SigmaYdot => &["noise_sigma[4]"],
            SigmaThetadot => &["noise_sigma[5]"],
            HoldS => &["hold_s"],
            DelayS => &["delay_s"],
            D0 => &["nominal.d0_m"],
            PlantD0 => &["plant.d0_m"],
            MassError | MassErrorKg => &["plant.mass_kg"],
            InertiaError => &["plant.inertia_kgm2"],
            RollingFriction => &["plant.rolling_friction", "nominal.rolling_friction"],
            LateralFriction => &["plant.lateral_friction", "nominal.lateral_friction"],
            PlantRollingFriction => &["plant.rolling_friction"],
            PlantLateralFriction => &["plant.lateral_friction"],
            NominalRollingFriction => &["nominal.rolling_friction"],
            NominalLateralFriction => &["nominal.lateral_friction"],
            TorqueLimit => &["plant.torque_limit_nm"],
            X0Offset => &["initial_state[0]"],
            Y0Offset => &["initial_state[1]"],
            Theta0Offset => &["initial_state[2]"],
            Reference => &["reference"],
            // Gains write into their law; two that set one number: `GainAxis::overlaps`.
            Gain(_) => &[],
        }
    }

    /// Whether varying this axis changes anything on `plant_model`: the reduced plant
    /// (η̇ = u) has no mass, inertia, friction or torque limit, and the full plant no d0 (the
    /// control point is the controllers' `d0_m`). An axis that cannot change a run would fill
    /// a table with identical cells that look like a finding.
    pub fn affects(self, plant_model: crate::sim::PlantModel) -> bool {
        use AxisName::*;
        match plant_model {
            crate::sim::PlantModel::Full => self != PlantD0,
            crate::sim::PlantModel::Reduced => !matches!(
                self,
                MassError
                    | MassErrorKg
                    | InertiaError
                    | PlantRollingFriction
                    | PlantLateralFriction
                    | TorqueLimit
            ),
        }
    }

    /// Apply `value` to `cfg`; `unit_sigma` is the σ vector `noise_scale` multiplies, and
    /// `noise_scale` records the effective scale; `references` are the names a `reference`
    /// value may take. Errors say what was wrong with the value. A gain axis is not applied
    /// here: it rebuilds the run's law, which the plan does ([`super::gain_axes::GainSet`]).
    pub fn apply(
        self,
        value: &AxisValue,
        cfg: &mut RunConfig,
        unit_sigma: &[f64; 6],
        noise_scale: &mut f64,
        references: &[ReferenceSpec],
    ) -> Result<(), String> {
        use AxisName::*;
        if self.is_text() {
            let AxisValue::Str(s) = value else {
                return Err(format!("expects a name, got {value}"));
            };
            cfg.reference = crate::reference::find_named(references, s)?.clone();
            return Ok(());
        }
        let AxisValue::Num(v) = *value else {
            return Err(format!("expects a number, got \"{value}\""));
        };
        match self {
            Gain(g) => {
                return Err(format!(
                    "{} changes the law; the plan applies it with the law's other gains",
                    g.key()
                ))
            }
            NoiseScale => {
                *noise_scale = v;
                cfg.sampling.noise_sigma = unit_sigma.map(|s| s * v);
            }
            SigmaX => cfg.sampling.noise_sigma[0] = v,
            SigmaY => cfg.sampling.noise_sigma[1] = v,
            SigmaTheta => cfg.sampling.noise_sigma[2] = v,
            SigmaXdot => cfg.sampling.noise_sigma[3] = v,
            SigmaYdot => cfg.sampling.noise_sigma[4] = v,
            SigmaThetadot => cfg.sampling.noise_sigma[5] = v,
            HoldS => cfg.sampling.hold_s = v,
            DelayS => cfg.sampling.delay_s = v,
            D0 => cfg.nominal.d0_m = v,
            PlantD0 => cfg.plant.d0_m = v,
            MassError => cfg.plant.mass_kg = cfg.nominal.mass_kg * (1.0 + v),
            MassErrorKg => cfg.plant.mass_kg = cfg.nominal.mass_kg + v,
            InertiaError => cfg.plant.inertia_kgm2 = cfg.nominal.inertia_kgm2 * (1.0 + v),
            RollingFriction => {
                cfg.plant.rolling_friction = v;
                cfg.nominal.rolling_friction = v;
            }
            LateralFriction => {
                cfg.plant.lateral_friction = v;
                cfg.nominal.lateral_friction = v;
            }
            PlantRollingFriction => cfg.plant.rolling_friction = v,
            PlantLateralFriction => cfg.plant.lateral_friction = v,
            NominalRollingFriction => cfg.nominal.rolling_friction = v,
            NominalLateralFriction => cfg.nominal.lateral_friction = v,
            TorqueLimit => {
                cfg.plant.torque_limit_nm = if v == f64::INFINITY { None } else { Some(v) }
            }
            X0Offset => cfg.initial_state[0] += v,
            Y0Offset => cfg.initial_state[1] += v,
            Theta0Offset => cfg.initial_state[2] += v,
            Reference => unreachable!("text axis handled above"),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Random-axis stream ids are part of what a seed means: pinned here, so that changing one,
    /// reusing one, or deriving them from the declaration order again fails this test. (These
    /// equal the ids of 0.2.0, which were the declaration index + 1.)
    #[test]
    fn random_axis_stream_ids_are_pinned() {
        let pinned: [(&str, u64); 25] = [
            ("noise_scale", 1),
            ("sigma_x_m", 2),
            ("sigma_y_m", 3),
            ("sigma_theta_rad", 4),
            ("sigma_xdot_mps", 5),
            ("sigma_ydot_mps", 6),
            ("sigma_thetadot_radps", 7),
            ("hold_s", 8),
            ("delay_s", 9),
            ("d0_m", 10),
            ("plant_d0_m", 11),
            ("mass_error", 12),
            ("mass_error_kg", 13),
            ("inertia_error", 14),
            ("rolling_friction", 15),
            ("lateral_friction", 16),
            ("plant_rolling_friction", 17),
            ("plant_lateral_friction", 18),
            ("nominal_rolling_friction", 19),
            ("nominal_lateral_friction", 20),
            ("torque_limit_nm", 21),
            ("x0_offset_m", 22),
            ("y0_offset_m", 23),
            ("theta0_offset_rad", 24),
            ("reference", 25),
        ];
        assert_eq!(
            pinned.len(),
            AxisName::ALL.len(),
            "a new axis needs a new, unused id here"
        );
        let mut seen = std::collections::BTreeSet::new();
        for (key, id) in pinned {
            let axis = AxisName::from_key(key).unwrap();
            assert_eq!(axis.stream_id(), id, "{key}'s stream id changed");
            assert!(seen.insert(id), "stream id {id} used twice");
        }
    }
    #[test]
    fn keys_round_trip_and_are_unique() {
        let mut seen = std::collections::HashSet::new();
        for a in AxisName::ALL {
            assert_eq!(AxisName::from_key(a.key()), Some(*a));
            assert!(seen.insert(a.key()));
        }
        assert_eq!(AxisName::from_key("mass"), None);
    }

    #[test]
    fn samples_lie_in_their_support() {
        let mut rng = crate::seeds::stream(1, crate::seeds::Purpose::AxisSampling);
        for _ in 0..1000 {
            let AxisValue::Num(u) = Distribution::Uniform(-0.2, 0.2).sample(&mut rng) else {
                panic!()
            };
            assert!((-0.2..0.2).contains(&u));
            let AxisValue::Num(l) = Distribution::LogUniform(0.01, 1.0).sample(&mut rng) else {
                panic!()
            };
            assert!((0.01..=1.0).contains(&l));
        }
    }
}
