//! Optional per-step time series of a run, for plots. The loop reports each step to an
//! [`Observer`]; the default observer records nothing and costs nothing.

/// One integration step as the loop saw it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TraceSample {
    /// Time, s.
    pub t: f64,
    /// True kinematics (X, Y, θ, Ẋ, Ẏ, θ̇).
    pub state: [f64; 6],
    /// Reference position ξr(t), m.
    pub reference: [f64; 2],
    /// Control point ξ(t), m.
    pub control_point: [f64; 2],
    /// The last measurement the controller read (true state plus noise).
    pub measurement: [f64; 6],
    /// Input applied over the coming step: τ (N·m) on the full plant, u on the reduced plant.
    pub input: [f64; 2],
    /// ξ − ξr, m.
    pub error: [f64; 2],
}

/// Sees every step of a run. Opt-in: the no-op `()` observer is what sweeps use.
pub trait Observer {
    /// Called once per integration step, before the step is taken, and once at the end.
    #[inline(always)]
    fn on_step(&mut self, _sample: &TraceSample) {}
    /// Whether `on_step` does anything (lets the loop skip building samples).
    const ACTIVE: bool = true;
}

impl Observer for () {
    const ACTIVE: bool = false;
}

/// Records every step.
#[derive(Clone, Debug, Default)]
pub struct Trace {
    pub samples: Vec<TraceSample>,
}

impl Observer for Trace {
    fn on_step(&mut self, sample: &TraceSample) {
        self.samples.push(*sample);
    }
}
