//! The fixed-step schemes, `euler` and `symplectic` (docs/model.md §4), on one body.

use super::api::{Advance, Integrator, System};
use super::compact::{Compact, Ended};
use super::kernel::{self, Coefficients, Outcome, Rows, Shape, muscles};
use super::long::Long;
use super::scheme::Scheme;
use crate::cancel::poll_interval;
use crate::control::ControlLaw;
use crate::error::{Field, ParamError, check};
use crate::laws::drive::Clock;
use crate::ledger::{Ledger, Tally};
use crate::model::{Model, State, first_non_finite};

/// Forward Euler or semi-implicit Euler with the stick rule of docs/model.md §4.
///
/// One step: evaluate every force at the start of the step — spring, damper, muscle (clamped into
/// `[0, d]`), drive, then friction from the table (for `rigid`, once for the head–tail pair on the
/// average of their forces); form `ẋ' = ẋ + h ẍ`; stop every node that was sliding and whose
/// velocity would be zero or reversed (only when `γ > 0`: without friction there is nothing to
/// stop it, and the table gives `G = 0`); then form `x'`. The step itself is the crate's one
/// fixed-step kernel (`src/kernel.rs`), which the batched engine runs on eight bodies at once.
///
/// Time is kept as `t0 + n·dt` from the integer step count, so long runs do not drift.
///
/// The ledger integrates each power with the step's average velocity `(ẋ + ẋ')/2` (the
/// trapezoid rule); the velocity removed by the stick rule is the stiction impulse and is
/// charged to friction. What is left unbalanced is then only the integrator's own error. Each
/// node and segment keeps its own running sum, and the [`Tally`]'s ledger is their total, brought
/// up to date whenever [`Integrator::advance`] returns; a `FixedStep` therefore integrates one run
/// (one tally) from its first `advance` on.
#[derive(Debug, Clone)]
pub struct FixedStep {
    scheme: Scheme,
    dt: f64,
    origin: Option<f64>,
    n: u64,
    /// The controller's law, read once per [`Integrator::advance`].
    law: ControlLaw,
    shape: Shape,
    coefficients: Coefficients<f64>,
    /// The tally's ledger and movements when this integrator first advanced it.
    base: Option<(Ledger, Vec<u64>)>,
    /// The state and running counts at the current step (`x`, `v` lent by the state while
    /// advancing), and the next step's, written by the kernel.
    now: Rows<f64>,
    next: Rows<f64>,
    /// Clamped muscle tension of each segment, for controllers the kernel does not know.
    u: Vec<f64>,
    /// Drive force on each node at the start of the step.
    drive: Vec<f64>,
    /// The drives' phasors, kept at the step count (set with the origin).
    clock: Option<Clock>,
    /// The body with its nodes in vector lanes, where the shape and the CPU allow
    /// (`src/compact.rs`); the generic kernel otherwise.
    compact: Option<Compact>,
    /// A body the compact path does not take, with its nodes vectorised across registers
    /// (`src/long.rs`), where the shape and the CPU allow.
    long: Option<Long>,
}

impl FixedStep {
    /// A fixed-step integrator for `model` with step `dt`, finite and `> 0`.
    pub fn new(scheme: Scheme, model: &Model, dt: f64) -> Result<Self, ParamError> {
        check(
            scheme.is_fixed_step(),
            Field::Scheme,
            scheme,
            "a fixed-step integrator is euler or symplectic",
        )?;
        check(
            dt.is_finite() && dt > 0.0,
            Field::Dt,
            dt,
            "must be finite and > 0",
        )?;
        let shape = Shape::of(model);
        let compact = Compact::new(&shape);
        let long = if compact.is_none() {
            Long::new(&shape)
        } else {
            None
        };
        Ok(FixedStep {
            scheme,
            dt,
            origin: None,
            n: 0,
            law: ControlLaw::General,
            coefficients: Coefficients::of(model, dt, None),
            base: None,
            now: Rows::zeros(&shape, ()),
            next: Rows::zeros(&shape, ()),
            u: vec![0.0; shape.segments()],
            drive: vec![0.0; shape.n],
            clock: None,
            compact,
            long,
            shape,
        })
    }

    /// The time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// One pass of the kernel from `now` into `next` at time `t`, the controller's memory being
    /// `memory`.
    fn pass(&mut self, sys: System<'_>, t: f64, memory: &[f64]) -> Outcome<f64> {
        let model = sys.model;
        if self.law == ControlLaw::General {
            sys.controller
                .tensions(model, t, &self.now.x, &self.now.v, memory, &mut self.u);
            model.clamp_tensions(&mut self.u);
        }
        if !model.drives().is_empty() {
            for (i, f) in self.drive.iter_mut().enumerate() {
                if self.shape.driven[i] {
                    *f = 0.0;
                }
            }
            // The drives at this step (`laws::drive`: exact every 256 steps, turned between).
            let clock = self.clock.as_mut().expect("set by advance");
            for (nodes, p) in self.shape.drive_nodes.iter().zip(clock.at(self.n)) {
                for &i in nodes {
                    self.drive[i] += p.cos;
                }
            }
        }
        let euler = self.scheme == Scheme::Euler;
        match (euler, self.law) {
            (true, ControlLaw::Passive) => self.kernel::<true, { muscles::NONE }>(),
            (false, ControlLaw::Passive) => self.kernel::<false, { muscles::NONE }>(),
            (true, ControlLaw::StrainRateFeedback { .. }) => {
                self.kernel::<true, { muscles::FEEDBACK }>()
            }
            (false, ControlLaw::StrainRateFeedback { .. }) => {
                self.kernel::<false, { muscles::FEEDBACK }>()
            }
            (true, ControlLaw::General) => self.kernel::<true, { muscles::GIVEN }>(),
            (false, ControlLaw::General) => self.kernel::<false, { muscles::GIVEN }>(),
        }
    }

    #[inline(always)]
    fn kernel<const EULER: bool, const MUSCLES: u8>(&mut self) -> Outcome<f64> {
        let (shape, k) = (&self.shape, &self.coefficients);
        let (u, drive, now) = (&self.u, &self.drive, &self.now);
        // The paper's body has 11 nodes: with the count known at compile time the compiler
        // unrolls the pass (same operations, same bits).
        match shape.n {
            11 => kernel::step::<f64, EULER, MUSCLES>(shape, 11, k, u, drive, now, &mut self.next),
            n => kernel::step::<f64, EULER, MUSCLES>(shape, n, k, u, drive, now, &mut self.next),
        }
    }

    /// Whether the current state is at rest. A node the friction table sees that is sliding
    /// settles it at once; otherwise a pass of the kernel is made and its step thrown away.
    fn at_rest_now(&mut self, sys: System<'_>, t: f64, memory: &[f64]) -> bool {
        let shape = &self.shape;
        let sliding = (0..shape.n).any(|i| {
            let seen = !(shape.pinned[i] || (shape.rigid && i == shape.n - 1));
            let v = self.now.v[i];
            seen && v != 0.0
        });
        !sliding && self.pass(sys, t, memory).at_rest
    }

    /// Advances on the compact or the long-body path, if this body and controller have one.
    fn advance_compact(
        &mut self,
        origin: f64,
        target: u64,
        stop_at_rest: bool,
        tally: &mut Tally,
    ) -> Option<Advance> {
        let euler = self.scheme == Scheme::Euler;
        let (k, rows, n) = (&self.coefficients, &mut self.now, &mut self.n);
        let clock = self.clock.as_mut().expect("set by advance");
        // One arm per scheme and controller law, for whichever path the body has.
        macro_rules! on_path {
            ($euler:literal, $muscles:expr) => {
                if let Some(compact) = &self.compact {
                    compact.run::<$euler, { $muscles }>(
                        k,
                        rows,
                        origin,
                        n,
                        target,
                        stop_at_rest,
                        tally,
                        clock,
                    )
                } else {
                    self.long.as_ref()?.run::<$euler, { $muscles }>(
                        k,
                        rows,
                        origin,
                        n,
                        target,
                        stop_at_rest,
                        tally,
                        clock,
                    )
                }
            };
        }
        if self.compact.is_none() && self.long.is_none() {
            return None;
        }
        let ended = match (euler, self.law) {
            (true, ControlLaw::Passive) => on_path!(true, muscles::NONE),
            (false, ControlLaw::Passive) => on_path!(false, muscles::NONE),
            (true, ControlLaw::StrainRateFeedback { .. }) => on_path!(true, muscles::FEEDBACK),
            (false, ControlLaw::StrainRateFeedback { .. }) => on_path!(false, muscles::FEEDBACK),
            (_, ControlLaw::General) => return None,
        };
        Some(match ended {
            Ended::Reached => Advance::Reached,
            Ended::AtRest => Advance::AtRest,
            Ended::Diverged(d) => Advance::Diverged(d),
        })
    }

    /// [`advance_compact`](Self::advance_compact) in pieces of a few thousand steps when a
    /// cancel token is given, looking at it between them. Each piece ends with the rest test of
    /// the state it reached, which the next piece's first step repeats: the same results.
    fn advance_compact_polling(
        &mut self,
        system: System<'_>,
        origin: f64,
        target: u64,
        stop_at_rest: bool,
        tally: &mut Tally,
    ) -> Option<Advance> {
        if system.cancel.is_none() {
            return self.advance_compact(origin, target, stop_at_rest, tally);
        }
        if self.compact.is_none() && self.long.is_none() {
            return None;
        }
        let every = poll_interval(self.shape.n);
        loop {
            if system.cancelled() {
                return Some(Advance::Cancelled);
            }
            let piece = target.min(self.n.saturating_add(every));
            let outcome = self.advance_compact(origin, piece, stop_at_rest, tally)?;
            if piece == target || outcome != Advance::Reached {
                return Some(outcome);
            }
        }
    }

    /// Brings `tally` up to date with the running counts.
    fn report(&self, tally: &mut Tally) {
        let (ledger, movements) = self.base.as_ref().expect("set by advance");
        tally.ledger = self.now.ledger.ledger(*ledger, self.dt);
        for ((total, &base), &count) in tally
            .movements
            .iter_mut()
            .zip(movements)
            .zip(&self.now.movements)
        {
            *total = base + count as u64;
        }
    }
}

impl Integrator for FixedStep {
    fn scheme(&self) -> Scheme {
        self.scheme
    }

    fn advance(
        &mut self,
        system: System<'_>,
        state: &mut State,
        tally: &mut Tally,
        t_target: f64,
        stop_at_rest: bool,
    ) -> Advance {
        let origin = *self.origin.get_or_insert(state.t);
        let dt = self.dt;
        self.clock
            .get_or_insert_with(|| Clock::new(system.model, origin, dt));
        let target = ((t_target - origin) / self.dt).round().max(0.0) as u64;
        self.law = system.controller.law();
        let beta = match self.law {
            ControlLaw::StrainRateFeedback { beta } => Some(beta),
            _ => None,
        };
        self.coefficients = Coefficients::of(system.model, self.dt, beta);
        self.base
            .get_or_insert_with(|| (tally.ledger, tally.movements.clone()));
        // The state lends its vectors to the kernel's rows while the steps are taken.
        std::mem::swap(&mut state.x, &mut self.now.x);
        std::mem::swap(&mut state.v, &mut self.now.v);
        if let Some(outcome) =
            self.advance_compact_polling(system, origin, target, stop_at_rest, tally)
        {
            state.t = origin + self.n as f64 * self.dt;
            std::mem::swap(&mut state.x, &mut self.now.x);
            std::mem::swap(&mut state.v, &mut self.now.v);
            self.report(tally);
            return outcome;
        }
        let every = poll_interval(self.shape.n);
        let mut until_poll = every;
        let outcome = loop {
            if system.cancel.is_some() {
                until_poll -= 1;
                if until_poll == 0 {
                    until_poll = every;
                    if system.cancelled() {
                        break Advance::Cancelled;
                    }
                }
            }
            if self.n >= target {
                let at_rest = self.at_rest_now(system, state.t, &state.memory);
                tally.note_rest(state.t, at_rest);
                break if stop_at_rest && at_rest {
                    Advance::AtRest
                } else {
                    Advance::Reached
                };
            }
            let out = self.pass(system, state.t, &state.memory);
            tally.note_rest(state.t, out.at_rest);
            if stop_at_rest && out.at_rest {
                break Advance::AtRest;
            }
            if !out.probe.is_finite()
                && let Some(d) = first_non_finite(
                    origin + (self.n + 1) as f64 * self.dt,
                    &self.next.x,
                    &self.next.v,
                )
            {
                break Advance::Diverged(d);
            }
            // The step is taken: the controller's memory follows it, once (`control.rs`).
            if !state.memory.is_empty() {
                system.controller.advance(
                    system.model,
                    state.t,
                    self.dt,
                    &self.now.x,
                    &self.now.v,
                    &mut state.memory,
                );
            }
            std::mem::swap(&mut self.now, &mut self.next);
            self.n += 1;
            state.t = origin + self.n as f64 * self.dt;
            tally.steps += 1;
        };
        std::mem::swap(&mut state.x, &mut self.now.x);
        std::mem::swap(&mut state.v, &mut self.now.v);
        self.report(tally);
        outcome
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{
        BodyParams, Controller, Drive, FrictionParams, ModelParams, NoRecord, Passive,
        PositiveFeedback, RunResult, RunSettings, Simulation, Topology,
    };

    /// Runs `model` from a compressed head, on the compact path if `compact`, else on the
    /// generic kernel.
    fn run_with(
        model: &Model,
        controller: &dyn Controller,
        scheme: Scheme,
        compact: bool,
    ) -> (RunResult, bool) {
        let n = model.nodes();
        let mut x = vec![0.0; n];
        x[n - 1] = -1.3;
        x[n / 2] = 0.4;
        let mut v = vec![0.0; n];
        v[1] = 0.7;
        let initial = State::fitted(model, x, v).unwrap();
        let settings = RunSettings {
            scheme,
            dt: 1e-3,
            t_end: 12.0,
            record_every: 37,
            stop_at_rest: true,
            ..RunSettings::default()
        };
        run_from(model, controller, initial, settings, compact)
    }

    /// Runs `model` from `initial` on the compact (or long) path if `compact`, else on the
    /// generic kernel; also says whether the integrator had a compact path to take.
    fn run_from(
        model: &Model,
        controller: &dyn Controller,
        initial: State,
        settings: RunSettings,
        compact: bool,
    ) -> (RunResult, bool) {
        let mut sim = Simulation::new(model, controller, initial, settings).unwrap();
        let mut integrator = FixedStep::new(settings.scheme, model, settings.dt).unwrap();
        let had = integrator.compact.is_some();
        if !compact {
            integrator.compact = None;
            integrator.long = None;
        }
        sim.replace_integrator(Box::new(integrator));
        (sim.run(&mut NoRecord), had)
    }

    /// The drives of the comparison below: two, overlapping on the last node, with their own
    /// frequencies and phases.
    fn drives(n: usize) -> Vec<Drive> {
        vec![
            Drive {
                nodes: vec![0, n - 1],
                amplitude: 0.6,
                omega: 1.1,
                phase: 0.3,
            },
            Drive {
                nodes: vec![n - 1],
                amplitude: 0.25,
                omega: 3.7,
                phase: -1.0,
            },
        ]
    }

    #[test]
    fn compact_path_gives_the_generic_kernels_bits() {
        let feedback = PositiveFeedback::new(0.2).unwrap();
        let controllers: [&dyn Controller; 2] = [&Passive, &feedback];
        let mut compared = 0;
        // Every padding of one to four registers of both widths (four lanes on AVX2, eight on
        // AVX-512), and beyond.
        let sizes = [2, 3, 4, 5, 7, 8, 9, 11, 12, 13, 15, 16, 17, 21, 24, 25, 32];
        // Pinned and driven bodies on a few sizes (one, two, three and four registers).
        let layouts = |n: usize| -> Vec<(Vec<usize>, Vec<Drive>)> {
            let mut l = vec![(vec![], vec![])];
            if [3, 11, 13, 16, 17, 32].contains(&n) {
                l.push((vec![n / 2], vec![]));
                l.push((vec![], drives(n)));
                l.push((vec![0, n / 2], drives(n)));
                l.push((vec![n - 1], drives(n)));
                // One drive (the compact path's loop with its phasor in registers): on both
                // ends, and on the tail beside a pinned node.
                l.push((vec![], drives(n)[..1].to_vec()));
                l.push((vec![n / 2], drives(n)[1..].to_vec()));
            }
            l
        };
        // Which bodies this CPU's compact path takes (`Compact::new`'s rule, restated).
        let probe = Shape::of(
            &Model::new(ModelParams {
                body: BodyParams {
                    nodes: 3,
                    topology: Topology::Ring,
                    pinned: vec![],
                },
                ..ModelParams::default()
            })
            .unwrap(),
        );
        let registers = Compact::new(&probe).map(|c| c.registers());
        let takes = |n: usize, topology: Topology| match registers {
            Some("AVX-512") => n <= 32 && matches!(topology, Topology::Ring | Topology::Open),
            Some(_) => n <= super::super::compact::MAX_NODES_AVX2,
            None => false,
        };
        let mut expected = 0;
        for n in sizes {
            for topology in [
                Topology::Ring,
                Topology::Open,
                Topology::Rigid,
                Topology::RingPassiveLink,
            ] {
                if n < topology.min_nodes() {
                    continue;
                }
                for (pinned, drives) in layouts(n) {
                    for (gamma, zeta) in [(0.9, 0.0), (0.5, 0.3), (0.0, 0.1)] {
                        let model = Model::new(ModelParams {
                            body: BodyParams {
                                nodes: n,
                                topology,
                                pinned: pinned.clone(),
                            },
                            friction: FrictionParams {
                                gamma,
                                gamma_fb: 0.4,
                                gamma_ks: 0.1,
                            },
                            zeta,
                            muscle_limit: 0.3,
                            drives: drives.clone(),
                        })
                        .unwrap();
                        for controller in controllers {
                            for scheme in Scheme::FIXED_STEP {
                                let (fast, had) = run_with(&model, controller, scheme, true);
                                let (slow, _) = run_with(&model, controller, scheme, false);
                                assert_eq!(
                                    format!("{fast:?}"),
                                    format!("{slow:?}"),
                                    "n = {n}, {topology}, pinned {pinned:?}, {} drives, γ = {gamma}, \
                                 ζ = {zeta}, {scheme}",
                                    drives.len()
                                );
                                compared += usize::from(had);
                                if takes(n, topology) {
                                    expected += 1;
                                }
                            }
                        }
                    }
                }
            }
        }
        match registers {
            None => eprintln!(
                "neither AVX-512 nor AVX2 is available on this CPU: the compact path was not compared"
            ),
            Some(r) => eprintln!(
                "compact path ({r} registers) compared with the generic kernel: {compared} runs"
            ),
        }
        // Every one the rule says, and no other (`run_with` says whether the fast run took it).
        assert_eq!(compared, expected);
    }

    /// A run that diverges (unsaturated feedback at a high gain) ends on both paths at the same
    /// step with the same last finite state and ledger: the compact loop adds its ledger terms
    /// a block of steps at a time, and the diverging step's must not be among them.
    #[test]
    fn compact_path_diverges_as_the_generic_kernel() {
        let feedback = PositiveFeedback::new(8.0).unwrap();
        for (n, drives) in [(11, vec![]), (11, drives(11)[..1].to_vec()), (7, drives(7))] {
            let model = Model::new(ModelParams {
                body: BodyParams {
                    nodes: n,
                    topology: Topology::Ring,
                    pinned: vec![],
                },
                friction: FrictionParams {
                    gamma: 0.0,
                    gamma_fb: 0.4,
                    gamma_ks: 0.1,
                },
                zeta: 0.01,
                drives,
                ..ModelParams::default()
            })
            .unwrap();
            for scheme in Scheme::FIXED_STEP {
                let run = |compact: bool| {
                    let mut x = vec![0.0; n];
                    x[n - 1] = -1.3;
                    let initial = State::fitted(&model, x, vec![0.0; n]).unwrap();
                    let settings = RunSettings {
                        scheme,
                        dt: 1e-3,
                        t_end: 1e4,
                        record_every: 1001,
                        ..RunSettings::default()
                    };
                    run_from(&model, &feedback, initial, settings, compact)
                };
                let ((fast, had), (slow, _)) = (run(true), run(false));
                assert!(slow.divergence().is_some(), "{scheme}: {slow:?}");
                assert_eq!(
                    format!("{fast:?}"),
                    format!("{slow:?}"),
                    "n = {n}, {scheme}"
                );
                if Compact::new(&Shape::of(&model)).is_some() {
                    assert!(had, "n = {n}: the compact path was not taken");
                }
            }
        }
    }

    /// A model for the long-body comparisons.
    #[allow(clippy::too_many_arguments)]
    fn long_model(
        n: usize,
        topology: Topology,
        pinned: Vec<usize>,
        drives: Vec<Drive>,
        gamma: f64,
        gamma_fb: f64,
        zeta: f64,
        limit: f64,
    ) -> Model {
        Model::new(ModelParams {
            body: BodyParams {
                nodes: n,
                topology,
                pinned,
            },
            friction: FrictionParams {
                gamma,
                gamma_fb,
                gamma_ks: 0.1,
            },
            zeta,
            muscle_limit: limit,
            drives,
        })
        .unwrap()
    }

    /// Runs `model` from `x`, `v` (pinned velocities zeroed, the rigid head given the tail's)
    /// on the long-body path and on the generic kernel, and says whether the first took it.
    fn long_against_generic(
        model: &Model,
        controller: &dyn Controller,
        scheme: Scheme,
        mut x: Vec<f64>,
        v: Vec<f64>,
        t_end: f64,
        stop_at_rest: bool,
    ) -> (String, String, bool) {
        // Pinned nodes start at their rest position; `fitted` fixes up the velocities.
        for (xi, &pinned) in x.iter_mut().zip(model.pinned_mask()) {
            if pinned {
                *xi = 0.0;
            }
        }
        let initial = State::fitted(model, x, v).unwrap();
        let settings = RunSettings {
            scheme,
            dt: 1e-3,
            t_end,
            record_every: 37,
            stop_at_rest,
            ..RunSettings::default()
        };
        let go = |fast: bool| {
            let mut sim = Simulation::new(model, controller, initial.clone(), settings).unwrap();
            let mut integrator = FixedStep::new(scheme, model, settings.dt).unwrap();
            let had = integrator.long.is_some();
            if !fast {
                integrator.compact = None;
                integrator.long = None;
            }
            sim.replace_integrator(Box::new(integrator));
            (format!("{:?}", sim.run(&mut NoRecord)), had)
        };
        let ((fast, had), (slow, _)) = (go(true), go(false));
        (fast, slow, had)
    }

    #[test]
    fn long_path_gives_the_generic_kernels_bits() {
        let feedback = PositiveFeedback::new(0.3).unwrap();
        let controllers: [&dyn Controller; 2] = [&Passive, &feedback];
        let (mut compared, mut expected) = (0, 0);
        for n in [11, 17, 24, 32, 33, 40, 51, 64, 65, 101, 203] {
            for topology in Topology::ALL {
                // Pinned and driven bodies: an interior node, the tail (and with it the rigid
                // head), drives on both ends and the middle.
                let layouts: Vec<(Vec<usize>, Vec<Drive>)> = vec![
                    (vec![], vec![]),
                    (vec![n / 2], drives(n)),
                    (vec![0, 7], vec![]),
                    (
                        vec![],
                        vec![Drive {
                            nodes: vec![1, n / 2, n - 2],
                            amplitude: 0.4,
                            omega: 2.0,
                            phase: 0.1,
                        }],
                    ),
                ];
                for (pinned, drives) in layouts {
                    for (gamma, zeta, limit) in [(0.9, 0.0, 0.3), (0.5, 0.3, 0.05), (0.0, 0.1, 0.3)]
                    {
                        let model = long_model(
                            n,
                            topology,
                            pinned.clone(),
                            drives.clone(),
                            gamma,
                            0.4,
                            zeta,
                            limit,
                        );
                        let mut x = vec![0.0; n];
                        x[n - 1] = -1.3;
                        x[n / 2] = 0.4;
                        x[n / 3] = -0.2;
                        let mut v = vec![0.0; n];
                        v[1] = 0.7;
                        v[n - 3] = -0.4;
                        for controller in controllers {
                            for scheme in Scheme::FIXED_STEP {
                                let (fast, slow, had) = long_against_generic(
                                    &model,
                                    controller,
                                    scheme,
                                    x.clone(),
                                    v.clone(),
                                    6.0,
                                    true,
                                );
                                assert_eq!(
                                    fast,
                                    slow,
                                    "n = {n}, {topology}, pinned {pinned:?}, {} drives, γ = {gamma}, \
                                     ζ = {zeta}, {scheme}",
                                    drives.len()
                                );
                                compared += usize::from(had);
                                // Every body of 17 nodes or more that the compact path does
                                // not take (on AVX-512, it takes ring and open bodies of up to
                                // 32 nodes).
                                expected += usize::from(
                                    Compact::new(&Shape::of(&model)).is_none()
                                        && n >= super::super::long::MIN_NODES,
                                );
                            }
                        }
                    }
                }
            }
        }
        // The path runs on every CPU (AVX-512 registers or the portable arrays).
        eprintln!("long-body path compared with the generic kernel: {compared} runs");
        assert_eq!(compared, expected);
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]

        /// Random long bodies of every topology: friction, damping, feedback and its clamp,
        /// pinned nodes, drives, both schemes, with and without stopping at rest.
        #[test]
        fn random_long_bodies_match_the_generic_kernel(
            n in 33usize..=300,
            topology in proptest::sample::select(Topology::ALL.to_vec()),
            gamma in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.05..1.5f64],
            gamma_fb in 0.2..1.2f64,
            zeta in 0.0..1.5f64,
            limit in proptest::prop_oneof![proptest::strategy::Just(f64::INFINITY), 0.0..1.0f64],
            beta in proptest::option::of(0.0..0.8f64),
            pins in proptest::collection::vec(0.0..1.0f64, 0..4),
            drive in proptest::option::of((0.0..1.5f64, 0.1..4.0f64, -3.0..3.0f64, 0.0..1.0f64)),
            scheme in proptest::sample::select(Scheme::FIXED_STEP.to_vec()),
            stop_at_rest in proptest::bool::ANY,
            seed in 0u64..1000,
        ) {
            let at = |f: f64| ((f * n as f64) as usize).min(n - 1);
            let mut pinned: Vec<usize> = pins.iter().map(|&f| at(f)).collect();
            pinned.sort_unstable();
            pinned.dedup();
            let nodes = |mut v: Vec<usize>| {
                v.dedup();
                v
            };
            let drives = match drive {
                Some((amplitude, omega, phase, place)) => vec![
                    Drive { nodes: nodes(vec![0, at(place)]), amplitude, omega, phase },
                    Drive {
                        nodes: nodes(vec![at(place), n - 1]),
                        amplitude: 0.5 * amplitude,
                        omega: 1.7 * omega,
                        phase: -phase,
                    },
                ],
                None => vec![],
            };
            let model = long_model(n, topology, pinned, drives, gamma, gamma_fb, zeta, limit);
            // A pseudo-random start (a fixed LCG from the seed).
            let mut r = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let mut next = || {
                r = r.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (r >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            };
            let x: Vec<f64> = (0..n).map(|_| next()).collect();
            let v: Vec<f64> = (0..n).map(|_| if next() > 0.2 { next() } else { 0.0 }).collect();
            let feedback;
            let controller: &dyn Controller = match beta {
                Some(b) => {
                    feedback = PositiveFeedback::new(b).unwrap();
                    &feedback
                }
                None => &Passive,
            };
            let (fast, slow, _) =
                long_against_generic(&model, controller, scheme, x, v, 4.0, stop_at_rest);
            proptest::prop_assert_eq!(fast, slow);
        }
    }
}
