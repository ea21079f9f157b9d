//! Running a simulation: the settings, the driver ([`Simulation`], [`run`]), the result, and
//! the observers that see its samples (`observe.rs`).

mod observe;

pub use observe::{NoRecord, Observer, Trajectory};

use crate::cancel::Cancel;
use crate::control::Controller;
use crate::error::{Divergence, Field, ParamError, check};
use crate::integrators::{Advance, Integrator, Scheme, System};
use crate::ledger::{EnergyReport, Tally};
use crate::model::{Model, State};

/// How to run: scheme, time step, duration, recording and stopping.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct RunSettings {
    /// Integration scheme. Default [`Scheme::Symplectic`].
    pub scheme: Scheme,
    /// Time step `h`, in units of `t_c`. Default `1e-3` (the paper's).
    pub dt: f64,
    /// Duration, in units of `t_c`. Default 40.
    pub t_end: f64,
    /// Record a sample every this many steps (samples are `dt × record_every` apart). Default 10.
    pub record_every: u64,
    /// End the run as soon as the body is at rest (docs/model.md §5). Default `false`.
    pub stop_at_rest: bool,
    /// `exact` only: stop with [`Termination::TooManyEvents`] after this many events. Default
    /// 10⁷.
    pub max_events: u64,
}

impl Default for RunSettings {
    fn default() -> Self {
        RunSettings {
            scheme: Scheme::Symplectic,
            dt: 1e-3,
            t_end: 40.0,
            record_every: 10,
            stop_at_rest: false,
            max_events: crate::integrators::DEFAULT_MAX_EVENTS,
        }
    }
}

impl RunSettings {
    /// Checks `dt > 0`, `t_end > 0` (both finite), `dt ≤ t_end` (a run of at least one step),
    /// `record_every ≥ 1` and a sample interval `dt × record_every` no longer than the run
    /// (`record_every ≤ t_end / dt`), `max_events ≥ 1`, and at most 10¹² steps.
    pub fn validate(&self) -> Result<(), ParamError> {
        check(
            self.dt.is_finite() && self.dt > 0.0,
            Field::Dt,
            self.dt,
            "must be finite and > 0",
        )?;
        check(
            self.t_end.is_finite() && self.t_end > 0.0,
            Field::TEnd,
            self.t_end,
            "must be finite and > 0",
        )?;
        check(
            self.dt <= self.t_end,
            Field::Dt,
            self.dt,
            &format!(
                "must lie in (0, run.t_end = {}]: a run takes at least one step",
                self.t_end
            ),
        )?;
        check(
            self.steps() >= 1,
            Field::Dt,
            self.dt,
            &format!(
                "run.t_end / run.dt must be at least 1 step (run.t_end = {})",
                self.t_end
            ),
        )?;
        check(
            self.record_every >= 1,
            Field::RecordEvery,
            self.record_every,
            "must be >= 1",
        )?;
        check(
            self.max_events >= 1,
            Field::MaxEvents,
            self.max_events,
            "must be >= 1",
        )?;
        let steps = self.t_end / self.dt;
        check(
            steps <= 1e12,
            Field::Dt,
            self.dt,
            &format!("t_end / dt = {steps:.3e} steps is more than 1e12; use a larger dt"),
        )?;
        // In steps, so that a stride of exactly the whole run is allowed whatever the rounding
        // of `dt × record_every`.
        let total = self.steps();
        check(
            self.record_every <= total,
            Field::RecordEvery,
            self.record_every,
            &format!(
                "must lie in [1, {total}]: the sample interval run.dt × run.record_every = {:e} \
                 is longer than run.t_end = {}",
                self.sample_interval(),
                self.t_end
            ),
        )
    }

    /// Number of fixed steps of a full run: `t_end / dt`, rounded up unless it is a whole number
    /// to within rounding.
    pub fn steps(&self) -> u64 {
        let ratio = self.t_end / self.dt;
        let nearest = ratio.round();
        if (ratio - nearest).abs() <= 1e-9 * nearest.max(1.0) {
            nearest as u64
        } else {
            ratio.ceil() as u64
        }
    }

    /// Time between recorded samples, `dt × record_every`.
    pub fn sample_interval(&self) -> f64 {
        self.dt * self.record_every as f64
    }
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
#[non_exhaustive]
pub enum Termination {
    /// It reached `t_end`.
    Completed,
    /// The body came to rest and `stop_at_rest` was set.
    AtRest,
    /// The state stopped being finite.
    Diverged(Divergence),
    /// The exact integrator met more than `max_events` events, or chattered (docs/model.md §4).
    TooManyEvents {
        /// Time reached.
        t: f64,
        /// Events located.
        events: u64,
    },
    /// The run's [`Cancel`] token was set; the state is the one reached, the ledger and counts
    /// are those so far.
    Cancelled,
}

/// What a run produced: the final state and every count of docs/model.md §3 and §5.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct RunResult {
    /// How the run ended.
    pub termination: Termination,
    /// The final (last finite) state.
    pub state: State,
    /// Steps taken.
    pub steps: u64,
    /// Events located (event-driven integrators; 0 for fixed-step ones).
    pub events: u64,
    /// Sliding episodes of each node.
    pub movements_per_node: Vec<u64>,
    /// Since when the body has been at rest, if it is at rest at the end.
    pub rest_time: Option<f64>,
    /// Mean displacement at the end minus mean displacement at the start.
    pub centre_of_mass_displacement: f64,
    /// The closed energy ledger.
    pub energy: EnergyReport,
}

impl RunResult {
    /// The result of a run that ended as `termination` before its first step.
    pub(crate) fn unstarted(model: &Model, initial: &State, termination: Termination) -> Self {
        let tally = Tally::open(model, initial);
        RunResult {
            termination,
            steps: 0,
            events: 0,
            rest_time: None,
            centre_of_mass_displacement: 0.0,
            energy: tally.ledger.report(model, initial),
            movements_per_node: tally.movements,
            state: initial.clone(),
        }
    }

    /// Movements of all nodes together.
    pub fn movements(&self) -> u64 {
        self.movements_per_node.iter().sum()
    }
    /// The divergence, if the run diverged.
    pub fn divergence(&self) -> Option<&Divergence> {
        match &self.termination {
            Termination::Diverged(d) => Some(d),
            _ => None,
        }
    }
}

/// A model or controller that a [`Simulation`] borrows or owns.
enum Held<'a, T: ?Sized> {
    Borrowed(&'a T),
    Owned(Box<T>),
}

impl<T: ?Sized> std::ops::Deref for Held<'_, T> {
    type Target = T;
    fn deref(&self) -> &T {
        match self {
            Held::Borrowed(t) => t,
            Held::Owned(t) => t,
        }
    }
}

/// A run in progress: a model, its controller, an integrator and the state they advance.
///
/// [`run`] drives one to the end; front ends that show a run as it goes (the web explorer, the
/// Python bindings) call [`Simulation::advance_to`] themselves. [`Simulation::new`] borrows the
/// model and controller; [`Simulation::owning`] takes them, giving a `Simulation<'static>` that
/// is `Send`, so that a Python object, a web server's job or a struct of yours can hold one.
pub struct Simulation<'a> {
    model: Held<'a, Model>,
    controller: Held<'a, dyn Controller + 'a>,
    integrator: Box<dyn Integrator>,
    cancel: Option<Cancel>,
    state: State,
    initial_com: f64,
    tally: Tally,
    settings: RunSettings,
    termination: Option<Termination>,
    u: Vec<f64>,
    /// Time of the last sample handed to an observer by [`Simulation::run`].
    last_sample: Option<f64>,
}

impl<'a> Simulation<'a> {
    /// A run of `model` under `controller` from `initial` (see [`State::new`]) with `settings`,
    /// borrowing both.
    pub fn new(
        model: &'a Model,
        controller: &'a dyn Controller,
        initial: State,
        settings: RunSettings,
    ) -> Result<Self, ParamError> {
        Self::build(
            Held::Borrowed(model),
            Held::Borrowed(controller),
            initial,
            settings,
        )
    }

    fn build(
        model: Held<'a, Model>,
        controller: Held<'a, dyn Controller + 'a>,
        initial: State,
        settings: RunSettings,
    ) -> Result<Self, ParamError> {
        settings.validate()?;
        check_state(&model, &initial)?;
        let initial = with_memory(&model, &*controller, initial)?;
        let integrator =
            settings
                .scheme
                .integrator(&model, &*controller, settings.dt, settings.max_events)?;
        Ok(Simulation {
            initial_com: initial.centre_of_mass(),
            tally: Tally::open(&model, &initial),
            u: vec![0.0; model.segments().len()],
            model,
            controller,
            integrator,
            cancel: None,
            state: initial,
            settings,
            termination: None,
            last_sample: None,
        })
    }
}

impl Simulation<'static> {
    /// A run that owns its model and controller (and so can be kept anywhere, and sent to
    /// another thread); otherwise as [`Simulation::new`].
    pub fn owning(
        model: Model,
        controller: Box<dyn Controller>,
        initial: State,
        settings: RunSettings,
    ) -> Result<Self, ParamError> {
        Self::build(
            Held::Owned(Box::new(model)),
            Held::Owned(controller),
            initial,
            settings,
        )
    }
}

/// `initial` with the controller's memory: its own if it has one (of the right length), else
/// the controller's initial memory.
pub(crate) fn with_memory(
    model: &Model,
    controller: &dyn Controller,
    mut initial: State,
) -> Result<State, ParamError> {
    let len = controller.memory_len(model);
    if initial.memory.is_empty() && len > 0 {
        initial.memory = vec![0.0; len];
        controller.initial_memory(model, &mut initial.memory);
    }
    check(
        initial.memory.len() == len,
        Field::Other("initial.memory"),
        format!("a list of {}", initial.memory.len()),
        &format!("the controller remembers {len} numbers (or give none to start from its own)"),
    )?;
    Ok(initial)
}

/// Checks that `initial` has one position and one velocity per node of `model`.
pub(crate) fn check_state(model: &Model, initial: &State) -> Result<(), ParamError> {
    check(
        initial.x.len() == model.nodes(),
        Field::InitialX(None),
        format!("a list of {}", initial.x.len()),
        &format!("must list {} values, one per node", model.nodes()),
    )?;
    check(
        initial.v.len() == model.nodes(),
        Field::InitialV(None),
        format!("a list of {}", initial.v.len()),
        &format!("must list {} values, one per node", model.nodes()),
    )
}

impl Simulation<'_> {
    /// Replaces the integrator made from `settings.scheme` by one of the caller's (built for
    /// this simulation's model). Only before the first [`advance_to`](Self::advance_to): an
    /// integrator keeps running sums of the run it integrates.
    pub fn with_integrator(mut self, integrator: Box<dyn Integrator>) -> Self {
        self.integrator = integrator;
        self
    }

    /// Lets `cancel` stop the run from another thread: the run then ends with
    /// [`Termination::Cancelled`], keeping the state reached and the ledger so far.
    pub fn with_cancel(mut self, cancel: Cancel) -> Self {
        self.cancel = Some(cancel);
        self
    }

    /// Swaps in another integrator (tests that pit two paths against each other).
    #[cfg(test)]
    pub(crate) fn replace_integrator(&mut self, integrator: Box<dyn Integrator>) {
        self.integrator = integrator;
    }

    /// The model being run.
    pub fn model(&self) -> &Model {
        &self.model
    }
    /// The controller acting on it.
    pub fn controller(&self) -> &dyn Controller {
        &*self.controller
    }
    /// The integrator advancing it.
    pub fn integrator(&self) -> &dyn Integrator {
        &*self.integrator
    }
    /// The current state.
    pub fn state(&self) -> &State {
        &self.state
    }
    /// The running counts.
    pub fn tally(&self) -> &Tally {
        &self.tally
    }
    /// The settings.
    pub fn settings(&self) -> &RunSettings {
        &self.settings
    }
    /// The time the run ends at, `steps × dt` (the duration `t_end` on the step grid).
    pub fn t_end(&self) -> f64 {
        self.settings.steps() as f64 * self.settings.dt
    }
    /// How the run ended, if it has.
    pub fn termination(&self) -> Option<&Termination> {
        self.termination.as_ref()
    }
    /// Whether the run has ended (reached `t_end`, stopped at rest, diverged or was cancelled).
    pub fn is_finished(&self) -> bool {
        self.termination.is_some()
    }
    /// The energy ledger closed at the current state.
    pub fn energy(&self) -> EnergyReport {
        self.tally.ledger.report(&self.model, &self.state)
    }

    /// The clamped tensions at the current state.
    pub fn tensions(&mut self) -> &[f64] {
        let s = &self.state;
        self.controller
            .tensions(&self.model, s.t, &s.x, &s.v, &s.memory, &mut self.u);
        self.model.clamp_tensions(&mut self.u);
        &self.u
    }

    /// Advances to `t` (at most `t_end`); returns how the run stands (`None`: not ended yet).
    pub fn advance_to(&mut self, t: f64) -> &Option<Termination> {
        if self.termination.is_some() {
            return &self.termination;
        }
        let t_end = self.t_end();
        let target = t.min(t_end);
        let system = System {
            model: &self.model,
            controller: &*self.controller,
            cancel: self.cancel.as_ref(),
        };
        let outcome = self.integrator.advance(
            system,
            &mut self.state,
            &mut self.tally,
            target,
            self.settings.stop_at_rest,
        );
        self.termination = match outcome {
            Advance::AtRest => Some(Termination::AtRest),
            Advance::Diverged(d) => Some(Termination::Diverged(d)),
            Advance::TooManyEvents { t, events } => Some(Termination::TooManyEvents { t, events }),
            Advance::Cancelled => Some(Termination::Cancelled),
            Advance::Reached if target >= t_end => Some(Termination::Completed),
            Advance::Reached => None,
        };
        &self.termination
    }

    /// Runs to the end, handing a sample to `observer` at `t = 0`, every `record_every` steps,
    /// and at the end (the last finite state, if the run diverged; the state reached, if it was
    /// cancelled).
    pub fn run(mut self, observer: &mut dyn Observer) -> RunResult {
        self.sample(observer);
        let total = self.settings.steps();
        let stride = self.settings.record_every;
        let mut n = 0;
        while !self.is_finished() {
            n = (n + stride).min(total);
            self.advance_to(n as f64 * self.settings.dt);
            // A diverged or cancelled run keeps the last state it reached, which may be the
            // last sample already.
            let ended_early = matches!(
                self.termination,
                Some(Termination::Diverged(_) | Termination::Cancelled)
            );
            if !(ended_early && self.last_sample == Some(self.state.t)) {
                self.sample(observer);
            }
        }
        self.finish()
    }

    fn sample(&mut self, observer: &mut dyn Observer) {
        self.tensions();
        observer.record(self.state.t, &self.state.x, &self.state.v, &self.u);
        self.last_sample = Some(self.state.t);
    }

    /// Ends the run where it stands and closes the ledger.
    pub fn finish(self) -> RunResult {
        let energy = self.energy();
        RunResult {
            termination: self.termination.unwrap_or(Termination::Completed),
            centre_of_mass_displacement: self.state.centre_of_mass() - self.initial_com,
            steps: self.tally.steps,
            events: self.tally.events,
            movements_per_node: self.tally.movements,
            rest_time: self.tally.rest_since,
            energy,
            state: self.state,
        }
    }
}

/// Runs `model` under `controller` from `initial` with `settings`, handing samples to `observer`.
///
/// ```
/// use larvamech::{run, Model, ModelParams, Passive, RunSettings, State, Trajectory};
/// let model = Model::new(ModelParams::default())?;
/// let mut x = vec![0.0; 11];
/// x[10] = -2.0; // head segment compressed
/// let initial = State::new(&model, x, vec![0.0; 11])?;
/// let settings = RunSettings { stop_at_rest: true, ..RunSettings::default() };
/// let mut trajectory = Trajectory::new(&model);
/// let result = run(&model, &Passive, initial, settings, &mut trajectory)?;
/// assert!(result.energy.balance_error < 1e-4);
/// # Ok::<(), larvamech::ParamError>(())
/// ```
pub fn run(
    model: &Model,
    controller: &dyn Controller,
    initial: State,
    settings: RunSettings,
    observer: &mut dyn Observer,
) -> Result<RunResult, ParamError> {
    Ok(Simulation::new(model, controller, initial, settings)?.run(observer))
}

/// [`run`], stopping early with [`Termination::Cancelled`] once `cancel` is set (from another
/// thread: a Ctrl-C handler, say).
pub fn run_cancellable(
    model: &Model,
    controller: &dyn Controller,
    initial: State,
    settings: RunSettings,
    observer: &mut dyn Observer,
    cancel: &Cancel,
) -> Result<RunResult, ParamError> {
    Ok(Simulation::new(model, controller, initial, settings)?
        .with_cancel(cancel.clone())
        .run(observer))
}
