//! The exact event-driven integrator, `scheme = "exact"` (docs/model.md §4).
//!
//! # Why it is exact
//!
//! Between events the model is linear (docs/model.md §4): every node is pinned, stuck (held by static
//! friction, `ẋ = 0`) or sliding (a constant kinetic friction), and every muscle is off, linear in
//! the strain rate (`u = -β ṡ`) or saturated (`u = d`). With the mode of every node and muscle
//! fixed, the state `z = (x, ẋ, 1, cos(ωt+φ), sin(ωt+φ), …)` obeys `ż = A z` — the constant
//! forces ride on the constant state `1`, each sinusoidal drive on two oscillator states — and its
//! solution is `z(t0 + τ) = exp(τA) z(t0)`.
//!
//! The action of the matrix exponential is computed as Al-Mohy and Higham do it
//! (*Computing the action of the matrix exponential*, SIAM J. Sci. Comput. 2011): over a span `h`
//! with `h‖A‖∞ ≤ θ = 2`, the Taylor series `Σ (τA)^k z / k!` is summed until its terms fall below
//! the unit roundoff, which gives `exp(τA) z` to rounding error for every `τ ∈ [0, h]`. The
//! truncated series is a polynomial in `σ = τ/h` with vector coefficients `w_k = (hA)^k z / k!`,
//! so every quantity of the span is a polynomial in `σ` known in closed form:
//!
//! * the state at any time of the span (dense output: samples land on any requested time);
//! * every event function — a sliding node's velocity, a stuck node's distance to the edges of its
//!   static band `[-γ, γ_fb γ]`, a muscle's raw command against `0` and `d` — whose first root in
//!   the span is located without ever stepping over one (see [`first_root`]);
//! * the powers of the energy ledger (docs/model.md §3), integrated exactly: friction and saturated
//!   muscles do work linear in the displacement, the dampers, linear muscles and drives a product
//!   of two polynomials, integrated coefficient by coefficient.
//!
//! # Events
//!
//! At an event the state is continuous; only modes change. They are resolved together, so that
//! simultaneous events (a rigid translation stopping every node at once, a node sticking as its
//! neighbour breaks away) are one event time: every event function of the current modes that sits
//! on its boundary is asked which way it heads — the sign of its leading non-vanishing time
//! derivative under the current modes — and a function heading out of its region switches its
//! component to the neighbouring mode (a sliding node reaching `ẋ = 0` is set to exactly zero and
//! consults the friction table; a stuck node at an edge of its band breaks away across it; a
//! muscle crosses into off, linear or saturated). This repeats until no function heads out, which
//! is how a grazing contact, or a breakaway with `γ_ks = 1` (zero initial acceleration), is told
//! apart from a crossing.
//!
//! A run that produces more than `max_events` events, or a thousand events without time
//! advancing (chattering), stops with [`Advance::TooManyEvents`] rather than hang.

use super::api::{Advance, Integrator, System};
use super::scheme::Scheme;
use crate::control::{ControlLaw, Controller};
use crate::error::{Field, ParamError, check};
use crate::laws::{self, Band};
use crate::ledger::Tally;
use crate::model::{Drive, Model, State, first_non_finite};
#[cfg(target_arch = "x86_64")]
use pulp::x86::V3;

/// The event limit of [`Exact::new`] (that of the default run settings).
pub(crate) const DEFAULT_MAX_EVENTS: u64 = 10_000_000;
/// `h‖A‖∞` of a span: the Taylor terms then shrink like `2^k / k!`, so about 25 terms reach the
/// unit roundoff and rounding is amplified by at most `e² ≈ 7`.
const THETA: f64 = 2.0;
/// The most Taylor terms of one span; a span whose series has not converged by then is halved.
const MAX_TERMS: usize = 48;
/// Terms used to tell which way an event function heads at an event.
const PROBE_TERMS: usize = 6;
/// Relative size below which a Taylor term no longer changes the sum.
const TRUNCATION: f64 = 1e-17;
/// Event functions within this many roundoffs (of their magnitude) of zero are on their boundary.
const TOL_ULPS: f64 = 64.0 * f64::EPSILON;
/// The next span is this many times the time to the last event (or the last span).
const SPAN_GROWTH: f64 = 2.0;
/// After an event the next span is at least [`Exact::max_span`] over this. Events come in
/// clusters: a cluster's short gaps make short spans, and the span after the cluster's last
/// event would otherwise take several doublings, each a span of its own, to grow back. A span
/// costs its setup (series, event search, state, ledger) more than its length in terms (a
/// span twice as long takes two or three terms more), so a floor well above the shortest gaps
/// is cheapest: Fig. 6 (697 events, `examples/exact_fig6`) takes 16.3 M instructions with the
/// floor at 1/64 of the longest span (1 244 spans), 14.0 M at 1/8, 13.8 M at 1/7, 13.7 M at 1/6
/// (813 spans), 13.8 M at 1/5, 13.9 M at 1/4, 16.1 M at 1/2 and 18.0 M at 1 (every span the
/// longest, 699 spans).
const SPAN_FLOOR: f64 = 6.0;
/// Segments whose ledger integrals are computed together, one per lane.
const LANES: usize = 4;
/// Groups of [`LANES`] segments whose ledger integrals are computed in one pass, which shares
/// each power of `σ` and the loop between them.
const QUADS: usize = 3;
/// Events at one instant, in a row, after which the run is declared chattering.
const MAX_STALLED: u32 = 1000;
/// The relative margin by which [`Exact::first_event`]'s bounds from `speeds` exceed the sums
/// they bound, for the rounding of both (at most `2·MAX_TERMS + 4` roundings of `2⁻⁵³` each).
const BOUND_MARGIN: f64 = 1.0 + 1e-12;
/// The absolute margin of the same bounds, for roundings among subnormal numbers (each off by
/// at most `2⁻¹⁰⁷⁴`), which a relative margin does not cover.
const BOUND_FLOOR: f64 = 1e-300;
/// `k(k - 1)` as a number for every power `k` of a span's series, for [`first_root`]'s bound on
/// the second derivative (exact: the products are small integers).
const CURVATURE: [f64; MAX_TERMS + 1] = {
    let mut weights = [0.0; MAX_TERMS + 1];
    let mut k = 2;
    while k <= MAX_TERMS {
        weights[k] = (k * (k - 1)) as f64;
        k += 1;
    }
    weights
};
/// Iterations of the safe root search on one event function before it settles for a
/// conservative event (never reached in practice: convergence is quadratic).
const MAX_ROOT_ITERATIONS: usize = 400;

/// What a node is doing between events.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NodeMode {
    /// Held at rest by the model (docs/model.md §2, pinned).
    Pinned,
    /// At rest, held by static friction.
    Stuck,
    /// Sliding forward, `ẋ > 0`: kinetic friction `-γ_fb γ_ks γ`.
    Forward,
    /// Sliding backward, `ẋ < 0`: kinetic friction `+γ_ks γ`.
    Backward,
    /// No friction at all (`γ = 0`): the node moves freely and never sticks.
    Free,
}

impl NodeMode {
    fn sliding(self) -> bool {
        matches!(self, NodeMode::Forward | NodeMode::Backward)
    }
    fn moving(self) -> bool {
        matches!(
            self,
            NodeMode::Forward | NodeMode::Backward | NodeMode::Free
        )
    }
}

/// What a muscle's clamp is doing between events (docs/model.md §2, `u = clamp(-β ṡ, 0, d)`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum MuscleMode {
    /// Raw command `≤ 0`: `u = 0`.
    Off,
    /// Raw command in `(0, d)`: `u = -β ṡ`.
    Linear,
    /// Raw command `≥ d`: `u = d`.
    Saturated,
}

impl MuscleMode {
    /// The series' `linear` and `saturated` lane masks of a muscle in this mode.
    fn masks(self) -> (u64, u64) {
        (
            mask(self == MuscleMode::Linear),
            mask(self == MuscleMode::Saturated),
        )
    }
}

/// The sign of a node's velocity function in `mode` (`0` for a stuck node, which has its two
/// band functions instead), `None` for a node without event functions.
fn velocity_sign(mode: NodeMode) -> Option<f64> {
    match mode {
        NodeMode::Forward => Some(1.0),
        NodeMode::Backward => Some(-1.0),
        NodeMode::Stuck => Some(0.0),
        NodeMode::Pinned | NodeMode::Free => None,
    }
}

/// A lane mask of the series: all ones where `b`, zero elsewhere.
fn mask(b: bool) -> u64 {
    if b { u64::MAX } else { 0 }
}

/// An event function of the current modes, positive inside its mode's region.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum EventFn {
    /// `±ẋ_i` of a sliding node (`+` forward).
    Velocity(usize),
    /// `γ_fb γ - F_i` of a stuck node: reaching 0 breaks it away forward.
    BandHigh(usize),
    /// `F_i + γ` of a stuck node: reaching 0 breaks it away backward.
    BandLow(usize),
    /// `-c_j` of a muscle that is off (`c_j = -β ṡ_j`, the raw command).
    MuscleOn(usize),
    /// `c_j` of a linear muscle: reaching 0 switches it off.
    MuscleOff(usize),
    /// `d - c_j` of a linear muscle: reaching 0 saturates it.
    MuscleSaturate(usize),
    /// `c_j - d` of a saturated muscle: reaching 0 makes it linear again.
    MuscleRelease(usize),
}

/// The roundoff of each kind of event function's value ([`Exact::tolerances`]).
#[derive(Debug, Clone, Copy)]
struct Tolerances {
    velocity: f64,
    band: f64,
    muscle: f64,
    muscle_limit: f64,
}

/// Which tolerance of [`Tolerances`] an event function takes ([`Exact::scan`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Velocity,
    Band,
    Muscle,
    MuscleLimit,
}

impl Tolerances {
    #[inline(always)]
    fn by(&self, kind: Kind) -> f64 {
        match kind {
            Kind::Velocity => self.velocity,
            Kind::Band => self.band,
            Kind::Muscle => self.muscle,
            Kind::MuscleLimit => self.muscle_limit,
        }
    }
}

/// The exact event-driven integrator (module docs; docs/model.md §4 `exact`).
///
/// Built for one model and a piecewise-linear controller ([`ControlLaw::Passive`] or
/// [`ControlLaw::StrainRateFeedback`]). It lands on any target time: the run's samples every
/// `dt × record_every` are points of the closed-form solution, not steps.
#[derive(Debug, Clone)]
pub struct Exact {
    n: usize,
    segments: usize,
    /// Length of the augmented state: `x`, `ẋ`, the constant `1`, two oscillator states per drive.
    dim: usize,
    two_zeta: f64,
    /// The feedback gain, 0 without feedback.
    beta: f64,
    /// The muscle limit `d`.
    limit: f64,
    /// Whether muscles can ever pull (feedback with `β > 0` and `d > 0`).
    muscles: bool,
    /// Kinetic friction while sliding forward (negative) and backward (positive).
    kinetic_forward: f64,
    kinetic_backward: f64,
    /// The static band `[-γ, γ_fb γ]`.
    band_low: f64,
    band_high: f64,
    /// The friction table's numbers (`crate::laws`).
    band: Band<f64>,
    friction: bool,
    pair: Option<(usize, usize)>,
    /// Whether each segment has a muscle (not the `ring-passive-link` link): a segment without
    /// one stays [`MuscleMode::Off`] and has no muscle events.
    has_muscle: Vec<bool>,
    pinned: Vec<bool>,
    /// The model's drives (each rides on two oscillator states of the augmented state).
    drives: Vec<Drive>,
    /// A bound on `‖A‖∞` of the dynamics, for the span length ([`Exact::max_span`]).
    norm: f64,
    /// A bound on `‖A w‖∞ / ‖w‖∞` for a `w` whose constant state is zero (every Taylor term
    /// past the first), under any modes: `norm`'s row sums with every muscle gain and drive
    /// amplitude included ([`Exact::settle_from_two_terms`]).
    growth: f64,
    max_events: u64,

    node: Vec<NodeMode>,
    muscle: Vec<MuscleMode>,
    /// Whether the current sliding episode of each node has been counted as a movement.
    counted: Vec<bool>,
    /// The nodes switched since the last [`Exact::count_movements`] (repeats allowed), which
    /// are the only ones whose count can change; `None` after [`Exact::classify`], whose modes
    /// all need looking at.
    moved: Option<Vec<usize>>,
    initialised: bool,
    stalled: u32,
    /// Whether the last [`Exact::resolve`] skipped its confirming round (see there).
    unconfirmed: bool,
    /// Whether [`Exact::advance`] takes every confirming round in its resolutions (the old
    /// method, for a test: the runs are the same bits).
    always_confirm: bool,
    /// Length of the next span (adapted to the spacing of events, at most `θ / ‖A‖∞`).
    span: f64,

    // Scratch, sized once.
    /// Taylor terms `w_k`, `(MAX_TERMS + 1) × dim`, row-major.
    w: Vec<f64>,
    /// Non-friction force on each node of each term, `(MAX_TERMS + 1) × n`.
    f: Vec<f64>,
    terms: usize,
    /// The span `h` the current terms were computed for.
    span_of_terms: f64,
    /// `Σ_{k≥1} max_i |ẋ_i|` and `Σ_{k≥1} max_i |F_i|` of the current terms: how far any
    /// velocity or force can move over the span.
    tails: (f64, f64),
    /// Per node, at least `Σ_{k≥1} |ẋ_i|` of the current terms (some terms counted twice, where
    /// [`quads::term`]'s chunks overlap), when `speeds_valid`: how far that one velocity can
    /// move over the span ([`Exact::first_event`]).
    speeds: Vec<f64>,
    /// `max(max_i |x_i|, max_i |ẋ_i|, …)` of each current term past the first (as the
    /// convergence test of [`Exact::series`] measures them) and the scale that test compares
    /// them with, for [`Exact::terms_within`].
    sizes: Vec<f64>,
    scale_of_terms: f64,
    speeds_valid: bool,
    /// Kinetic friction of each node under the current modes, and whether it moves as a mask
    /// (all ones or zeros; filled by [`Exact::series`]).
    kinetic_of_node: Vec<f64>,
    moving: Vec<u64>,
    /// Masks of the segments whose muscle is linear, or saturated (filled by
    /// [`Exact::series`]).
    linear: Vec<u64>,
    saturated: Vec<u64>,
    /// `T_{i-1}` of each node and the last one's `T_i` ([`Exact::force_of`]).
    tensions: Vec<f64>,
    /// AVX2, where the CPU has it, for the Taylor terms ([`Exact::series`]).
    #[cfg(target_arch = "x86_64")]
    v3: Option<V3>,
    z: Vec<f64>,
    coeffs: Vec<f64>,
    coeffs2: Vec<f64>,
    /// `σ^m / m` for the ledger's integrals.
    powers: Vec<f64>,
    /// Each node's displacement over the span up to the point of [`Exact::evaluate_at`], for
    /// the ledger.
    change: Vec<f64>,
    /// Strain-rate Taylor coefficients of up to [`QUADS`] × [`LANES`] segments, for the ledger.
    rates: Vec<[[f64; LANES]; QUADS]>,
    /// Whether `node_fns` and `muscle_fns` are those of the current modes.
    events_valid: bool,
    /// Whether `kinetic_of_node`, `moving`, `linear` and `saturated` are those of the current
    /// modes (cleared where every mode is set anew; [`Exact::switch`] updates the entries of
    /// what it switches).
    masks_valid: bool,
    /// The event functions of a round of [`Exact::resolve`] that head out.
    list: Vec<EventFn>,
    /// The components with event functions under the current modes, in order, for the scans
    /// that look at every one of them ([`Exact::scan`]): each sliding node with the sign of its
    /// velocity function (`0` for a stuck node, which has its two band functions), each muscle
    /// that can pull with its mode.
    node_fns: Vec<(usize, f64)>,
    muscle_fns: Vec<(usize, MuscleMode)>,
    /// Where each node's and muscle's entry is in `node_fns` and `muscle_fns` (`usize::MAX`
    /// where it has none), so that [`Exact::switch`] updates the entries of what it switches
    /// instead of listing every component again.
    node_slot: Vec<usize>,
    muscle_slot: Vec<usize>,
    /// Components already switched in this round of [`Exact::resolve`] (nodes, then muscles).
    touched: Vec<bool>,
}

impl Exact {
    /// An exact integrator for `model` under `controller`; refused for controllers whose law is
    /// not piecewise linear ([`ControlLaw::General`]).
    pub fn new(model: &Model, controller: &dyn Controller) -> Result<Self, ParamError> {
        Self::with_max_events(model, controller, DEFAULT_MAX_EVENTS)
    }

    /// As [`Exact::new`], stopping a run after `max_events` events.
    pub fn with_max_events(
        model: &Model,
        controller: &dyn Controller,
        max_events: u64,
    ) -> Result<Self, ParamError> {
        let beta = match controller.law() {
            ControlLaw::Passive => 0.0,
            ControlLaw::StrainRateFeedback { beta } => beta,
            ControlLaw::General => {
                return Err(ParamError::new(
                    Field::Scheme,
                    "exact",
                    "the exact scheme needs a piecewise-linear controller (passive or positive feedback); use euler or symplectic for this one",
                ));
            }
        };
        check(
            max_events >= 1,
            Field::MaxEvents,
            max_events,
            "must be >= 1",
        )?;
        let n = model.nodes();
        let segments = model.segments().len();
        let drives = model.drives().to_vec();
        let dim = 2 * n + 1 + 2 * drives.len();
        let fr = model.friction();
        let band = *fr.band();
        let (band_low, band_high) = (band.neg_backward_static, band.forward_static);
        let limit = model.muscle_limit();
        let muscles = beta > 0.0 && limit > 0.0;
        let two_zeta = 2.0 * model.zeta();
        let omega_max = drives.iter().map(|d| d.omega.abs()).fold(0.0, f64::max);
        // Row sums of A: a node has at most two segments, each pulling with unit stiffness, 2ζ
        // damping and β feedback on both its nodes' velocities.
        let norm = 1f64
            .max(4.0 * (1.0 + two_zeta) + if muscles { 4.0 * beta } else { 0.0 })
            .max(omega_max);
        // A node's force takes two tensions, each at most 2|x| + 2(2ζ + β)|ẋ| on a term whose
        // constant state is zero, plus every drive on it.
        let drive_sum: f64 = drives
            .iter()
            .map(|d| d.amplitude.abs() * d.nodes.len() as f64)
            .sum();
        let growth = 1f64
            .max(4.0 * (1.0 + two_zeta + beta.abs()) + drive_sum)
            .max(omega_max);
        Ok(Exact {
            n,
            growth,
            segments,
            dim,
            two_zeta,
            beta,
            limit,
            muscles,
            kinetic_forward: fr.kinetic(true),
            kinetic_backward: fr.kinetic(false),
            band_low,
            band_high,
            band,
            friction: fr.is_active(),
            pair: model.rigid_pair(),
            has_muscle: (0..segments)
                .map(|j| model.topology().has_muscle(j, n))
                .collect(),
            pinned: model.pinned_mask().to_vec(),
            drives,
            norm,
            max_events,
            node: vec![NodeMode::Stuck; n],
            muscle: vec![MuscleMode::Off; segments],
            counted: vec![false; n],
            moved: None,
            initialised: false,
            stalled: 0,
            unconfirmed: false,
            always_confirm: false,
            span: f64::INFINITY,
            w: vec![0.0; (MAX_TERMS + 1) * dim],
            f: vec![0.0; (MAX_TERMS + 1) * n],
            terms: 0,
            span_of_terms: 0.0,
            tails: (0.0, 0.0),
            speeds: vec![0.0; n],
            sizes: vec![0.0; MAX_TERMS + 1],
            scale_of_terms: 1.0,
            speeds_valid: false,
            kinetic_of_node: vec![0.0; n],
            moving: vec![0; n],
            linear: vec![0; segments],
            saturated: vec![0; segments],
            tensions: vec![0.0; n + 1],
            #[cfg(target_arch = "x86_64")]
            v3: V3::try_new(),
            z: vec![0.0; dim],
            coeffs: vec![0.0; MAX_TERMS + 1],
            coeffs2: vec![0.0; MAX_TERMS + 1],
            powers: vec![0.0; 2 * MAX_TERMS + 3],
            change: vec![0.0; n],
            rates: vec![[[0.0; LANES]; QUADS]; MAX_TERMS + 1],
            events_valid: false,
            masks_valid: false,
            list: Vec::with_capacity(2 * n + 2 * segments),
            node_fns: Vec::with_capacity(n),
            muscle_fns: Vec::with_capacity(segments),
            node_slot: vec![usize::MAX; n],
            muscle_slot: vec![usize::MAX; segments],
            touched: vec![false; n + segments],
        })
    }

    fn idx_const(&self) -> usize {
        2 * self.n
    }

    /// The longest span whose Taylor series converges fast: `θ / ‖A‖∞`.
    fn max_span(&self) -> f64 {
        THETA / self.norm
    }

    /// Non-friction force on every node of the augmented vector `w` (spring, damper, muscle,
    /// drive), as in `FixedStep` (docs/model.md §2), into `f`, with the segments' muscle modes
    /// as the masks `linear` and `saturated` (all ones where the muscle is in that mode;
    /// [`Exact::series`] fills them) and `tensions` (`n + 1`) as scratch.
    ///
    /// Segment `j` joins node `j` (its tail) to node `j + 1` (its head), the link `N - 1` node
    /// `N - 1` to node 0. Node `i`'s force is `(0 - T_{i-1}) + T_i`, with `T_{-1}` and `T_{N-1}`
    /// the link's tension on a ring and `+0` on a chain: the same floating-point number, signed
    /// zeros included, as the scatter over the segments that `FixedStep` does (`0 + T_0` on a
    /// chain's first node is `(0 - 0) + T_0`; `0 - T` is never `-0`, so adding `+0` to a
    /// chain's last node keeps it; on a ring's first node `(0 + T_0) - T_link` and
    /// `(0 - T_link) + T_0` are one rounding of the same difference, and `+0` when it vanishes).
    /// Written as loops over whole slices with selects, not a `match` per segment, so that they
    /// vectorise across nodes (under [`Exact::series`]'s AVX2 dispatch).
    #[inline(always)]
    fn force_of(
        &self,
        w: &[f64],
        f: &mut [f64],
        linear: &[u64],
        saturated: &[u64],
        tensions: &mut [f64],
    ) {
        let (n, segments) = (self.n, self.segments);
        let (x, v, c) = (&w[..n], &w[n..2 * n], w[2 * n]);
        let (neg_beta, two_zeta, saturation) = (-self.beta, self.two_zeta, self.limit * c);
        // Segments `0 … N-2` join neighbours; a ring's link `N - 1` closes it (no other count).
        let inner = n - 1;
        debug_assert!(segments == inner || segments == n);
        let link = if segments == n {
            segment_tension(
                self.muscle[inner],
                x[0] - x[inner],
                v[0] - v[inner],
                neg_beta,
                two_zeta,
                saturation,
            )
        } else {
            0.0
        };
        let tensions = &mut tensions[..n + 1];
        tensions[0] = link;
        tensions[n] = link;
        #[cfg(target_arch = "x86_64")]
        if let Some(s) = self.v3
            && inner >= 4
        {
            quads::tensions::<true>(
                s,
                (x, v),
                (linear, saturated),
                (neg_beta, two_zeta, saturation),
                &mut tensions[1..n],
            );
            quads::forces(s, tensions, &mut f[..n]);
            self.add_drives(w, f);
            return;
        }
        {
            let (tails_x, heads_x) = (&x[..inner], &x[1..]);
            let (tails_v, heads_v) = (&v[..inner], &v[1..]);
            let (linear, saturated) = (&linear[..inner], &saturated[..inner]);
            let out = &mut tensions[1..n];
            for j in 0..inner {
                let strain = heads_x[j] - tails_x[j];
                let rate = heads_v[j] - tails_v[j];
                // The three muscle modes of `segment_tension`, as selects by bit masks (at
                // most one is all ones; neither gives `+0`), which vectorise where branches
                // do not.
                let u = f64::from_bits(
                    (laws::feedback_command(neg_beta, rate).to_bits() & linear[j])
                        | (saturation.to_bits() & saturated[j]),
                );
                out[j] = laws::segment(strain, rate, two_zeta).0 + u;
            }
        }
        let f = &mut f[..n];
        let (behind, ahead) = (&tensions[..n], &tensions[1..]);
        for i in 0..n {
            f[i] = (0.0 - behind[i]) + ahead[i];
        }
        self.add_drives(w, f);
    }

    /// Each drive's force `F cos(ωt + φ)` (on the oscillator state of `w`) onto its nodes.
    #[inline(always)]
    fn add_drives(&self, w: &[f64], f: &mut [f64]) {
        let n = self.n;
        for (d, drive) in self.drives.iter().enumerate() {
            let force = drive.amplitude * w[2 * n + 1 + 2 * d];
            for &i in &drive.nodes {
                f[i] += force;
            }
        }
    }

    /// [`max_abs`], four lanes at a time under AVX2 (the same number: the largest of a set does
    /// not depend on the order it is taken in).
    #[inline(always)]
    fn max_abs_of(&self, xs: &[f64]) -> f64 {
        #[cfg(target_arch = "x86_64")]
        if let Some(s) = self.v3
            && xs.len() >= 4
        {
            return quads::max_abs(s, xs);
        }
        max_abs(xs)
    }

    /// Kinetic friction of a node in `mode`, per unit of the constant state.
    fn kinetic(&self, mode: NodeMode) -> f64 {
        match mode {
            NodeMode::Forward => self.kinetic_forward,
            NodeMode::Backward => self.kinetic_backward,
            _ => 0.0,
        }
    }

    /// The force the friction table compares with the band: the node's own, or for the rigid
    /// pair the average of head and tail (docs/model.md §1).
    fn table_force(&self, f: &[f64], i: usize) -> f64 {
        match self.pair {
            Some((p, q)) if i == p || i == q => 0.5 * (f[p] + f[q]),
            _ => f[i],
        }
    }

    /// Loads `w_0` from the state.
    fn load(&mut self, state: &State) {
        let n = self.n;
        self.w[..n].copy_from_slice(&state.x);
        self.w[n..2 * n].copy_from_slice(&state.v);
        self.w[2 * n] = 1.0;
        for (d, drive) in self.drives.iter().enumerate() {
            let (s, c) = (drive.omega * state.t + drive.phase).sin_cos();
            self.w[2 * n + 1 + 2 * d] = c;
            self.w[2 * n + 2 + 2 * d] = s;
        }
    }

    /// Taylor terms `w_k = (hA)^k w_0 / k!` for `k < limit`, stopping early once they no longer
    /// change the sum; returns whether the series converged.
    ///
    /// Under AVX2 where the CPU has it ([`Exact::series_in`]'s loops vectorise across nodes);
    /// the instructions differ, the operations and so the bits do not (no fused multiply–add).
    fn series(&mut self, h: f64, limit: usize) -> bool {
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = self.v3 {
            return v3.vectorize(Series(self, h, limit));
        }
        self.series_in(h, limit)
    }

    /// [`Exact::series`], compiled inside the vectorised function.
    ///
    /// `w_k = (A w_{k-1}) · (h/k)`: a moving node's position term is its velocity term, its
    /// velocity term its force plus its kinetic friction on the constant state (for the rigid
    /// pair, the pair's average force), a node that does not move has none, and each drive's
    /// oscillator turns by `ω`.
    #[inline(always)]
    fn series_in(&mut self, h: f64, limit: usize) -> bool {
        let (dim, n) = (self.dim, self.n);
        let mut w = std::mem::take(&mut self.w);
        let mut f = std::mem::take(&mut self.f);
        let mut kinetic = std::mem::take(&mut self.kinetic_of_node);
        let mut moving = std::mem::take(&mut self.moving);
        let mut linear = std::mem::take(&mut self.linear);
        let mut saturated = std::mem::take(&mut self.saturated);
        let mut tensions = std::mem::take(&mut self.tensions);
        let mut speeds = std::mem::take(&mut self.speeds);
        let mut sizes = std::mem::take(&mut self.sizes);
        self.speeds_valid = false;
        if !self.masks_valid {
            // Between changes of modes (most calls), the masks are those of the last call.
            for ((k, m), &mode) in kinetic.iter_mut().zip(moving.iter_mut()).zip(&self.node) {
                *m = mask(mode.moving());
                *k = self.kinetic(mode);
            }
            for ((l, s), &mode) in linear
                .iter_mut()
                .zip(saturated.iter_mut())
                .zip(&self.muscle)
            {
                (*l, *s) = mode.masks();
            }
            self.masks_valid = true;
        }
        let pair = self
            .pair
            .filter(|&(p, _)| self.node[p].moving())
            .map(|(p, q)| (p, q, self.kinetic(self.node[p])));
        self.force_of(&w[..dim], &mut f[..n], &linear, &saturated, &mut tensions);
        let scale = self.max_abs_of(&w[..dim]).max(1.0);
        let mut converged = false;
        let mut k = 1;
        let mut previous = f64::INFINITY;
        let (mut tail_v, mut tail_f) = (0.0, 0.0);
        let (moving_of, kinetic_of) = (&moving[..n], &kinetic[..n]);
        // A body without drives or rigid pair (most): every term in one call, each term's
        // work in one call of [`quads::term`].
        #[cfg(target_arch = "x86_64")]
        let fused = match self.v3 {
            Some(s) if n >= 5 && pair.is_none() && self.drives.is_empty() => {
                let link = (self.segments == n).then(|| self.muscle[n - 1]);
                let (terms, tails, done) = quads::series(
                    s,
                    (&mut w[..limit * dim], &mut f[..limit * n], dim),
                    (kinetic_of, moving_of),
                    (&linear, &saturated),
                    (h, -self.beta, self.two_zeta, self.limit),
                    (&mut tensions, link),
                    (scale, &mut speeds, &mut sizes),
                );
                (k, (tail_v, tail_f), converged) = (terms, tails, done);
                self.speeds_valid = true;
                true
            }
            _ => false,
        };
        #[cfg(not(target_arch = "x86_64"))]
        let fused = false;
        while !fused && k < limit {
            let (done, rest) = w.split_at_mut(k * dim);
            let (prev, next) = (&done[(k - 1) * dim..], &mut rest[..dim]);
            let (fd, fr) = f.split_at_mut(k * n);
            let fp = &fd[(k - 1) * n..k * n];
            // `k < MAX_TERMS`: through `u32`, one conversion instruction, the same number.
            let factor = h / f64::from(k as u32);
            let c = prev[2 * n];
            let pv = &prev[n..2 * n];
            let (nx, nv) = next[..2 * n].split_at_mut(n);
            #[cfg(target_arch = "x86_64")]
            let done = match self.v3 {
                Some(s) if n >= 4 => {
                    quads::terms(s, (pv, fp), (kinetic_of, moving_of), (c, factor), (nx, nv));
                    true
                }
                _ => false,
            };
            #[cfg(not(target_arch = "x86_64"))]
            let done = false;
            if !done {
                for i in 0..n {
                    // A node that does not move has no terms (`+0`): a select by a bit mask,
                    // which vectorises where a branch does not.
                    let (a, b) = (pv[i] * factor, (fp[i] + kinetic_of[i] * c) * factor);
                    nx[i] = f64::from_bits(a.to_bits() & moving_of[i]);
                    nv[i] = f64::from_bits(b.to_bits() & moving_of[i]);
                }
            }
            // A pair at rest has no terms (both its nodes do not move, above).
            if let Some((p, q, g)) = pair {
                let a = 0.5 * (fp[p] + fp[q]) + g * c;
                next[n + p] = a * factor;
                next[n + q] = a * factor;
            }
            next[2 * n] = 0.0 * factor;
            for (d, drive) in self.drives.iter().enumerate() {
                let omega = drive.omega;
                let (ci, si) = (2 * n + 1 + 2 * d, 2 * n + 2 + 2 * d);
                next[ci] = (-omega * prev[si]) * factor;
                next[si] = (omega * prev[ci]) * factor;
            }
            let speed = self.max_abs_of(&next[n..2 * n]);
            let mut size = larger(self.max_abs_of(&next[..n]), speed);
            // The constant state's terms past the first are `+0`, which changes no maximum:
            // only the drives' oscillator states are left to look at.
            if !self.drives.is_empty() {
                size = larger(size, max_abs(&next[2 * n + 1..]));
            }
            self.force_of(next, &mut fr[..n], &linear, &saturated, &mut tensions);
            sizes[k] = size;
            tail_v += speed;
            tail_f += self.max_abs_of(&fr[..n]);
            k += 1;
            if size + previous <= TRUNCATION * scale {
                converged = true;
                break;
            }
            previous = size;
        }
        self.terms = k;
        self.tails = (tail_v, tail_f);
        self.span_of_terms = h;
        self.scale_of_terms = scale;
        self.sizes = sizes;
        self.w = w;
        self.f = f;
        self.kinetic_of_node = kinetic;
        self.moving = moving;
        self.linear = linear;
        self.saturated = saturated;
        self.tensions = tensions;
        self.speeds = speeds;
        converged || limit < MAX_TERMS
    }

    /// The polynomial coefficients of event function `e` over the current terms into `out`.
    ///
    /// Each kind is one loop down a column of the terms (a strided read), with everything that
    /// does not depend on the term hoisted out of it: it is called for every function that may
    /// have a root in a span. The constant state's column (`w_k[c0]`, `1` then `+0`) is read,
    /// not assumed, so that every coefficient is the same number as an evaluation of the
    /// function on the term would give.
    fn event_coefficients(&self, e: EventFn, out: &mut [f64]) {
        let (n, dim) = (self.n, self.dim);
        let c0 = self.idx_const();
        let terms = self.terms;
        let out = &mut out[..terms];
        let w = &self.w[..terms * dim];
        match e {
            EventFn::Velocity(i) => {
                let sign = if self.node[i] == NodeMode::Backward {
                    -1.0
                } else {
                    1.0
                };
                for (o, wk) in out.iter_mut().zip(w.chunks_exact(dim)) {
                    *o = sign * wk[n + i] + 0.0;
                }
            }
            EventFn::BandHigh(i) | EventFn::BandLow(i) => {
                let (sign, edge) = if matches!(e, EventFn::BandHigh(_)) {
                    (-1.0, self.band_high)
                } else {
                    (1.0, -self.band_low)
                };
                let f = &self.f[..terms * n];
                let rows = out
                    .iter_mut()
                    .zip(w.chunks_exact(dim).zip(f.chunks_exact(n)));
                match self.pair {
                    Some((p, q)) if i == p || i == q => {
                        for (o, (wk, fk)) in rows {
                            *o = sign * (0.5 * (fk[p] + fk[q])) + edge * wk[c0];
                        }
                    }
                    _ => {
                        for (o, (wk, fk)) in rows {
                            *o = sign * fk[i] + edge * wk[c0];
                        }
                    }
                }
            }
            EventFn::MuscleOn(j)
            | EventFn::MuscleOff(j)
            | EventFn::MuscleSaturate(j)
            | EventFn::MuscleRelease(j) => {
                let h = if j + 1 == n { 0 } else { j + 1 };
                let (sign, edge) = match e {
                    EventFn::MuscleOn(_) => (-1.0, 0.0),
                    EventFn::MuscleOff(_) => (1.0, 0.0),
                    EventFn::MuscleSaturate(_) => (-1.0, self.limit),
                    _ => (1.0, -self.limit),
                };
                let neg_beta = -self.beta;
                let rows = out.iter_mut().zip(w.chunks_exact(dim));
                if edge != 0.0 {
                    for (o, wk) in rows {
                        let command = laws::feedback_command(neg_beta, wk[n + h] - wk[n + j]);
                        *o = sign * command + edge * wk[c0];
                    }
                } else {
                    for (o, wk) in rows {
                        let command = laws::feedback_command(neg_beta, wk[n + h] - wk[n + j]);
                        *o = sign * command + 0.0;
                    }
                }
            }
        }
    }

    /// The roundoffs of every kind of event function, from the magnitudes involved.
    fn tolerances(&self, scale_v: f64, scale_f: f64) -> Tolerances {
        // A velocity's Taylor coefficients past the first are the span times forces, so they
        // carry the forces' rounding: at a breakaway with γ_ks = 1 the acceleration is a
        // difference of two equal forces, zero to within the band function's tolerance.
        let velocity = scale_v + self.span_of_terms * scale_f;
        Tolerances {
            velocity: TOL_ULPS * velocity,
            band: TOL_ULPS * scale_f,
            muscle: TOL_ULPS * (2.0 * self.beta * velocity),
            muscle_limit: TOL_ULPS * (2.0 * self.beta * velocity + self.limit),
        }
    }

    /// Magnitudes of velocities and forces over the current terms, for tolerances.
    fn scales(&self) -> (f64, f64) {
        self.scales_with(self.tails.0)
    }

    /// [`Exact::scales`] with `tail_v` for `Σ_{k≥1} max_i |ẋ_i|` of the terms.
    fn scales_with(&self, tail_v: f64) -> (f64, f64) {
        self.scales_of(self.first_sizes(), tail_v)
    }

    /// `max_i |ẋ_i|` and `max_i |x_i|` of the first term (the state), for [`Exact::scales_of`].
    fn first_sizes(&self) -> (f64, f64) {
        let n = self.n;
        let w = &self.w[..self.dim];
        (max_abs(&w[n..2 * n]), max_abs(&w[..n]))
    }

    /// [`Exact::scales_with`] from the first term's [`Exact::first_sizes`].
    fn scales_of(&self, (first_v, scale_x): (f64, f64), tail_v: f64) -> (f64, f64) {
        // Σ_k max_i |ẋ_i| over the terms: the first term's, plus the tail.
        let scale_v = first_v + tail_v;
        let drive: f64 = self
            .drives
            .iter()
            .map(|d| d.amplitude.abs() * d.nodes.len() as f64)
            .sum();
        let scale_f = 4.0 * scale_x
            + (2.0 * self.two_zeta + 2.0 * self.beta) * scale_v
            + if self.muscles && self.limit.is_finite() {
                2.0 * self.limit
            } else {
                0.0
            }
            + drive
            + self.band_low.abs()
            + 1e-300;
        (scale_v + 1e-300, scale_f)
    }

    /// Lists the components with event functions under the current modes in `node_fns` and
    /// `muscle_fns`, unless they are there already: between events, span after span, the modes
    /// do not change.
    fn refresh_events(&mut self) {
        if !self.events_valid {
            let mut nodes = std::mem::take(&mut self.node_fns);
            let mut muscles = std::mem::take(&mut self.muscle_fns);
            nodes.clear();
            muscles.clear();
            self.node_slot.fill(usize::MAX);
            self.muscle_slot.fill(usize::MAX);
            // As `for_each_event`.
            let skip = self.pair.map(|(_, q)| q);
            for (i, &mode) in self.node.iter().enumerate() {
                let Some(sign) = velocity_sign(mode) else {
                    continue;
                };
                if Some(i) != skip {
                    self.node_slot[i] = nodes.len();
                    nodes.push((i, sign));
                }
            }
            if self.muscles {
                for (j, (&mode, &has)) in self.muscle.iter().zip(&self.has_muscle).enumerate() {
                    if has {
                        self.muscle_slot[j] = muscles.len();
                        muscles.push((j, mode));
                    }
                }
            }
            self.node_fns = nodes;
            self.muscle_fns = muscles;
            self.events_valid = true;
        }
    }

    /// Calls `visit(e, start, kind)` with every event function `e` of the current modes (listed
    /// by [`Exact::refresh_events`]), in the order of [`Exact::for_each_event`], with its value
    /// at the start of the current terms (as `event_coefficients`' first) and the kind of its
    /// tolerance, until `visit` returns `false`; returns whether it never did. One loop per kind of component,
    /// with no dispatch on the function: it runs over every function in every span and round.
    #[inline(always)]
    fn scan(&self, mut visit: impl FnMut(EventFn, f64, Kind) -> bool) -> bool {
        let n = self.n;
        let (w, f) = (&self.w[..self.dim], &self.f[..n]);
        let v = &w[n..2 * n];
        for &(i, sign) in &self.node_fns {
            if sign != 0.0 {
                // `-v` backward, `v` forward: the same number as `sign * v`.
                if !visit(EventFn::Velocity(i), sign * v[i], Kind::Velocity) {
                    return false;
                }
                continue;
            }
            let force = self.table_force(f, i);
            if !visit(EventFn::BandHigh(i), self.band_high - force, Kind::Band)
                || !visit(EventFn::BandLow(i), force - self.band_low, Kind::Band)
            {
                return false;
            }
        }
        let (neg_beta, limit) = (-self.beta, self.limit);
        for &(j, mode) in &self.muscle_fns {
            let h = if j + 1 == n { 0 } else { j + 1 };
            let command = laws::feedback_command(neg_beta, v[h] - v[j]);
            let go = match mode {
                MuscleMode::Off => visit(EventFn::MuscleOn(j), -command, Kind::Muscle),
                MuscleMode::Linear => {
                    visit(EventFn::MuscleOff(j), command, Kind::Muscle)
                        && (!limit.is_finite()
                            || visit(
                                EventFn::MuscleSaturate(j),
                                limit - command,
                                Kind::MuscleLimit,
                            ))
                }
                MuscleMode::Saturated => visit(
                    EventFn::MuscleRelease(j),
                    command - limit,
                    Kind::MuscleLimit,
                ),
            };
            if !go {
                return false;
            }
        }
        true
    }

    /// Calls `visit` with every event function of the current modes (the reference for
    /// [`Exact::scan`]'s order, in a test).
    #[cfg(test)]
    fn for_each_event(&self, mut visit: impl FnMut(EventFn)) {
        let skip = self.pair.map(|(_, q)| q);
        for i in 0..self.n {
            if Some(i) == skip {
                continue;
            }
            match self.node[i] {
                NodeMode::Forward | NodeMode::Backward => visit(EventFn::Velocity(i)),
                NodeMode::Stuck => {
                    visit(EventFn::BandHigh(i));
                    visit(EventFn::BandLow(i));
                }
                NodeMode::Pinned | NodeMode::Free => {}
            }
        }
        if self.muscles {
            for j in (0..self.segments).filter(|&j| self.has_muscle[j]) {
                match self.muscle[j] {
                    MuscleMode::Off => visit(EventFn::MuscleOn(j)),
                    MuscleMode::Linear => {
                        visit(EventFn::MuscleOff(j));
                        if self.limit.is_finite() {
                            visit(EventFn::MuscleSaturate(j));
                        }
                    }
                    MuscleMode::Saturated => visit(EventFn::MuscleRelease(j)),
                }
            }
        }
    }

    /// Initial modes from the state: nodes by the sign of `ẋ` or the friction table, muscles by
    /// their raw command. [`Exact::resolve`] then settles the boundary cases.
    fn classify(&mut self, state: &State) {
        let n = self.n;
        self.load(state);
        let mut f = vec![0.0; n];
        // Muscles first: the table force depends on them.
        if self.muscles {
            for j in 0..self.segments {
                let h = (j + 1) % n;
                let c = laws::feedback_command(-self.beta, state.v[h] - state.v[j]);
                // The clamp (Eq. 7) says which region the command is in.
                let u = laws::clamp(c, self.limit);
                self.muscle[j] = if u == 0.0 || !self.has_muscle[j] {
                    MuscleMode::Off
                } else if u == self.limit {
                    MuscleMode::Saturated
                } else {
                    MuscleMode::Linear
                };
            }
        }
        self.masks_valid = false;
        self.series(0.0, 1);
        f.copy_from_slice(&self.f[..n]);
        for i in 0..n {
            let v = state.v[i];
            self.node[i] = if self.pinned[i] {
                NodeMode::Pinned
            } else if !self.friction {
                NodeMode::Free
            } else if v > 0.0 {
                NodeMode::Forward
            } else if v < 0.0 {
                NodeMode::Backward
            } else {
                self.rest_mode(self.table_force(&f, i))
            };
        }
        if let Some((p, q)) = self.pair {
            self.node[q] = self.node[p];
        }
        for i in 0..n {
            self.counted[i] = state.v[i] != 0.0;
        }
        // A node at rest that the friction table sets sliding is not counted yet.
        self.moved = None;
        self.events_valid = false;
        self.masks_valid = false;
    }

    /// The friction table for a node at rest under force `f` (docs/model.md §2).
    fn rest_mode(&self, f: f64) -> NodeMode {
        let fr = laws::friction(&self.band, &laws::motion(0.0), f);
        if fr.forward {
            NodeMode::Forward
        } else if fr.backward {
            NodeMode::Backward
        } else {
            NodeMode::Stuck
        }
    }

    /// Settles the modes at the current state (module docs, *Events*): switches every component
    /// whose event function is on its boundary and heading out, until none is. Velocities of
    /// nodes that came to rest are set to exactly zero in `state`. Returns the number of mode
    /// changes and counts movements into `tally`.
    ///
    ///
    /// With `confirm` false (at an event found by [`Exact::first_event`]) it stops after the
    /// first round that switches anything, leaving the round that would confirm that nothing
    /// else heads out under the new modes (almost always so, and as costly as the switching
    /// round) to the next span's own search, and sets `unconfirmed` (movements are then counted
    /// by [`Exact::confirmed`]). A function on its boundary heading out is a root at `σ = 0`
    /// there ([`first_root`]'s leading-term test, as [`heads_out`]'s): then
    /// [`Exact::advance`] drops that span and calls `resolve` again on the same state and
    /// modes, which is the round that was skipped. So is every return from `advance` that
    /// shows the modes while they are unconfirmed (at rest, at the target time, cancelled, too
    /// many events).
    fn resolve(&mut self, state: &mut State, tally: &mut Tally, confirm: bool) -> u64 {
        let n = self.n;
        let mut changes = 0u64;
        let span = self.max_span();
        let mut coeffs = std::mem::take(&mut self.coeffs);
        let rounds = 4 * (n + self.segments) + 8;
        for _ in 0..rounds {
            self.load(state);
            self.refresh_events();
            let mut flips = std::mem::take(&mut self.list);
            if self.settle_from_two_terms(span, &mut flips, &mut coeffs) {
                if flips.is_empty() {
                    self.list = flips;
                    break;
                }
                self.list = flips;
                changes += self.switch(state);
                if !confirm {
                    self.unconfirmed = true;
                    break;
                }
                continue;
            }
            self.series(span, PROBE_TERMS);
            let (scale_v, scale_f) = self.scales();
            let tols = self.tolerances(scale_v, scale_f);
            flips.clear();
            let this = &*self;
            this.scan(
                #[inline(always)]
                |e, start, kind| {
                    // Only a function on its boundary can head out: most are far from it.
                    let tol = tols.by(kind);
                    if start > tol {
                        return true;
                    }
                    this.event_coefficients(e, &mut coeffs);
                    if heads_out(&coeffs[..this.terms], tol) {
                        flips.push(e);
                    }
                    true
                },
            );
            if flips.is_empty() {
                self.list = flips;
                break;
            }
            self.list = flips;
            changes += self.switch(state);
            if !confirm {
                self.unconfirmed = true;
                break;
            }
        }
        self.coeffs = coeffs;
        if !self.unconfirmed {
            self.count_movements(tally);
        }
        changes
    }

    /// The skipped confirming round of an unconfirmed [`Exact::resolve`], run now (on the
    /// same state and modes); returns its mode changes (rare: a cascade).
    fn confirm(&mut self, state: &mut State, tally: &mut Tally) -> u64 {
        self.unconfirmed = false;
        self.resolve(state, tally, true)
    }

    /// The modes of an unconfirmed [`Exact::resolve`] are confirmed: the next span's search
    /// found no function heading out of its region at its start. Counts the movements.
    fn confirmed(&mut self, tally: &mut Tally) {
        self.unconfirmed = false;
        self.count_movements(tally);
    }

    /// Counts the nodes that started sliding into `tally` (at the end of a resolution).
    ///
    /// Every node not switched since the last count keeps the mode that count saw, and the
    /// count leaves each node's `counted` as its mode says, so only the switched nodes are
    /// looked at (at most events, a muscle's switch: none); once more is the same.
    fn count_movements(&mut self, tally: &mut Tally) {
        let mut moved = self.moved.take().unwrap_or_else(|| (0..self.n).collect());
        for &i in &moved {
            if self.node[i].sliding() {
                if !self.counted[i] {
                    tally.movements[i] += 1;
                    self.counted[i] = true;
                }
            } else if self.node[i] != NodeMode::Free {
                self.counted[i] = false;
            }
        }
        moved.clear();
        self.moved = Some(moved);
    }

    /// Decides a round of [`Exact::resolve`] from the first two Taylor terms of the probe,
    /// where that decision is certain to be the probe's: if so fills `list` with the event
    /// functions heading out and returns `true`; otherwise returns `false` (the round then
    /// takes the probe's [`PROBE_TERMS`] terms, and `list` is filled there).
    ///
    /// The probe's tolerances depend on its terms through `Σ_k max_i |ẋ_i|`, which lies between
    /// that of the first term and the first term's plus a bound on the later ones (each at most
    /// `h L / k` times the one before it, `L` from [`Exact::growth`]). A function decided the
    /// same way under both ends of that range — far from its boundary, or on it with a first
    /// coefficient clearly of one sign — is decided as the probe would; the rest are left to
    /// the probe. At an event, every function is one or the other, and the probe's last four
    /// terms, most of a round's cost, are rarely needed.
    fn settle_from_two_terms(
        &mut self,
        span: f64,
        list: &mut Vec<EventFn>,
        coeffs: &mut [f64],
    ) -> bool {
        self.series(span, 2);
        let dim = self.dim;
        let rho = span * self.growth;
        let mut term = max_abs(&self.w[dim..2 * dim]);
        let mut later = 0.0;
        for k in 2..PROBE_TERMS {
            term *= rho / k as f64;
            later += term;
        }
        // A generous margin for the rounding of the terms' own arithmetic.
        let tail_hi = (self.tails.0 + later) * (1.0 + 1e-6);
        if !tail_hi.is_finite() {
            return false;
        }
        let sizes = self.first_sizes();
        let (v_lo, f_lo) = self.scales_of(sizes, self.tails.0);
        let (v_hi, f_hi) = self.scales_of(sizes, tail_hi);
        let (lo, hi) = (self.tolerances(v_lo, f_lo), self.tolerances(v_hi, f_hi));
        list.clear();
        let this = &*self;
        this.scan(
            #[inline(always)]
            |e, start, kind| {
                let (tol_lo, tol_hi) = (lo.by(kind), hi.by(kind));
                // As the probe: a function off its boundary cannot head out.
                if start > tol_hi {
                    return true;
                }
                if start > tol_lo || start.is_nan() {
                    return false;
                }
                // As `heads_out` with the probe's tolerance.
                this.event_coefficients(e, coeffs);
                let (a0, a1) = (coeffs[0], coeffs[1]);
                if a0 < -tol_hi {
                    list.push(e);
                } else if a0 >= -tol_lo && a1.abs() > tol_hi {
                    if a1 < 0.0 {
                        list.push(e);
                    }
                } else {
                    return false;
                }
                true
            },
        )
    }

    /// Switches the component of every event function in `self.list` (which is heading out of
    /// its region) to the neighbouring mode, each component once; returns the number of
    /// switches.
    fn switch(&mut self, state: &mut State) -> u64 {
        let n = self.n;
        let mut changes = 0;
        let flips = std::mem::take(&mut self.list);
        // Modes change. The lists of event functions and the series' masks are kept valid
        // here, entry by entry for the components switched (a round switches one or two of
        // them; listing or recomputing every node's and muscle's cost more than the switch
        // itself): a switched node goes between stuck and sliding, which keeps its place in
        // `node_fns`, and a muscle keeps its place in `muscle_fns`.
        let mut touched = std::mem::take(&mut self.touched);
        touched.fill(false);
        let (touched_nodes, touched_muscles) = touched.split_at_mut(n);
        for &e in &flips {
            match e {
                EventFn::Velocity(i) => {
                    if std::mem::replace(&mut touched_nodes[i], true) {
                        continue;
                    }
                    // Comes to rest: exactly zero, then the friction table decides.
                    let force = self.table_force(&self.f[..n], i);
                    let rest = self.rest_mode(force);
                    // A node heading back through zero under a force inside the band sticks;
                    // outside it reverses. It cannot carry on the way it came.
                    let mode = if rest == self.node[i] {
                        NodeMode::Stuck
                    } else {
                        rest
                    };
                    self.set_node(i, mode, state);
                    for k in self.pair_of(i) {
                        state.v[k] = 0.0;
                        self.counted[k] = false;
                    }
                }
                EventFn::BandHigh(i) | EventFn::BandLow(i) => {
                    if std::mem::replace(&mut touched_nodes[i], true) {
                        continue;
                    }
                    let mode = if matches!(e, EventFn::BandHigh(_)) {
                        NodeMode::Forward
                    } else {
                        NodeMode::Backward
                    };
                    self.set_node(i, mode, state);
                }
                EventFn::MuscleOn(j)
                | EventFn::MuscleOff(j)
                | EventFn::MuscleSaturate(j)
                | EventFn::MuscleRelease(j) => {
                    if std::mem::replace(&mut touched_muscles[j], true) {
                        continue;
                    }
                    let mode = match e {
                        EventFn::MuscleOn(_) | EventFn::MuscleRelease(_) => MuscleMode::Linear,
                        EventFn::MuscleOff(_) => MuscleMode::Off,
                        _ => MuscleMode::Saturated,
                    };
                    self.muscle[j] = mode;
                    (self.linear[j], self.saturated[j]) = mode.masks();
                    match self.muscle_fns.get_mut(self.muscle_slot[j]) {
                        Some(entry) => entry.1 = mode,
                        None => self.events_valid = false,
                    }
                }
            }
            changes += 1;
        }
        self.touched = touched;
        self.list = flips;
        changes
    }

    /// The node and, for the rigid pair, its partner (`[i, i]` otherwise).
    fn pair_of(&self, i: usize) -> [usize; 2] {
        match self.pair {
            Some((p, q)) if i == p || i == q => [p, q],
            _ => [i, i],
        }
    }

    fn set_node(&mut self, i: usize, mode: NodeMode, state: &mut State) {
        for k in self.pair_of(i) {
            if let Some(moved) = &mut self.moved {
                moved.push(k);
            }
            self.node[k] = mode;
            // As `refresh_events` lists them. A node that keeps its entry has its sign updated;
            // any other change (a node gaining or losing its functions, or the pair's partner,
            // which has no entry) has the lists made again, so their validity never rests on
            // which modes a node can go between.
            match (
                velocity_sign(mode),
                self.node_fns.get_mut(self.node_slot[k]),
            ) {
                (Some(sign), Some(entry)) => entry.1 = sign,
                _ => self.events_valid = false,
            }
            // As `series_in` sets them from the modes.
            self.moving[k] = mask(mode.moving());
            self.kinetic_of_node[k] = self.kinetic(mode);
            if mode == NodeMode::Stuck {
                state.v[k] = 0.0;
            }
        }
    }

    /// Whether every node is stuck or pinned (docs/model.md §5); a frictionless node only when it has
    /// no velocity and no force.
    fn at_rest(&self, state: &State) -> bool {
        let n = self.n;
        (0..n).all(|i| match self.node[i] {
            NodeMode::Pinned | NodeMode::Stuck => true,
            NodeMode::Forward | NodeMode::Backward => false,
            NodeMode::Free => state.v[i] == 0.0 && self.table_force(&self.f[..n], i) == 0.0,
        })
    }

    /// The ledger over `σ ∈ [0, s]` of the current span of length `h` (docs/model.md §3).
    ///
    /// The work is in two vectorisable passes, each lane doing the operations the scalar
    /// formulas would, in their order, so that the sums are the same numbers: every node's
    /// displacement at once, then the dampers' and linear muscles' `∫ ṡ²` four segments at a
    /// time; the per-node and per-segment results are then added up in node and segment order.
    fn integrate_ledger(&mut self, s: f64, h: f64, tally: &mut Tally) {
        let (n, dim, terms) = (self.n, self.dim, self.terms);
        let mut owned = std::mem::take(&mut self.powers);
        let mut p = s;
        for (m, slot) in owned.iter_mut().enumerate().take(2 * terms + 1).skip(1) {
            *slot = p / f64::from(m as u32);
            p *= s;
        }
        let powers = &owned[..];
        let mut rate = std::mem::take(&mut self.coeffs);
        let mut speed = std::mem::take(&mut self.coeffs2);
        // ∫₀ˢ P Q dσ for polynomials with coefficients a, b.
        let product = |a: &[f64], b: &[f64], powers: &[f64]| {
            let mut total = 0.0;
            for (k, ak) in a.iter().enumerate() {
                if *ak == 0.0 {
                    continue;
                }
                let inner: f64 = b
                    .iter()
                    .zip(&powers[k + 1..k + 1 + b.len()])
                    .map(|(bl, p)| bl * p)
                    .sum();
                total += ak * inner;
            }
            total
        };
        let w = &self.w;
        // Change of every position over the span, Σ_{k≥1} w_k s^k (no cancellation against
        // w_0), from `evaluate_at(s)`.
        let owned_change = std::mem::take(&mut self.change);
        let mut owned_rates = std::mem::take(&mut self.rates);
        let change = &owned_change[..n];
        let ledger = &mut tally.ledger;
        let mut friction = 0.0;
        for (&mode, &dx) in self.node.iter().zip(change) {
            let g = self.kinetic(mode);
            if g != 0.0 {
                friction -= g * dx;
            }
        }
        ledger.friction += friction;

        let (mut viscous, mut linear, mut saturated) = (0.0, 0.0, 0.0);
        let mut group = [0usize; QUADS * LANES];
        let mut filled = 0;
        let rates = &mut owned_rates[..terms];
        // The integrals of the group's segments (lane `l` of quad `q` is segment
        // `group[LANES * q + l]`), added up in segment order.
        macro_rules! flush {
            () => {
                // The group's strain rates, lane by lane (padding lanes stay zero).
                // Each lane's nodes once, then the lanes of every term in one flat run.
                let mut ends = [(0, 0); QUADS * LANES];
                for (end, &g) in ends.iter_mut().zip(&group[..filled]) {
                    *end = (g, if g + 1 == n { 0 } else { g + 1 });
                }
                let ends = &ends[..filled];
                for r in rates.iter_mut() {
                    *r = [[0.0; LANES]; QUADS];
                }
                // Lane by lane down the terms' velocity columns, each index checked once.
                let rows = w[..rates.len() * dim].chunks_exact(dim);
                for (l, &(g, gh)) in ends.iter().enumerate() {
                    let (q, lane) = (l / LANES, l % LANES);
                    assert!(q < QUADS && n + g < dim && n + gh < dim);
                    for (r, row) in rates.iter_mut().zip(rows.clone()) {
                        r[q][lane] = row[n + gh] - row[n + g];
                    }
                }
                let used = filled.div_ceil(LANES);
                #[cfg(target_arch = "x86_64")]
                let squared = match (self.v3, used) {
                    (Some(v3), 1) => v3.vectorize(quads::Squared::<1>(v3, rates, powers)),
                    (Some(v3), 2) => v3.vectorize(quads::Squared::<2>(v3, rates, powers)),
                    (Some(v3), _) => v3.vectorize(quads::Squared::<QUADS>(v3, rates, powers)),
                    (None, _) => squared_integrals(rates, used, powers),
                };
                #[cfg(not(target_arch = "x86_64"))]
                let squared = squared_integrals(rates, used, powers);
                for (l, &g) in group[..filled].iter().enumerate() {
                    let integral = squared[l / LANES][l % LANES];
                    viscous += integral;
                    if self.muscle[g] == MuscleMode::Linear {
                        linear += integral;
                    }
                }
            };
        }
        for j in 0..self.segments {
            let head = if j + 1 == n { 0 } else { j + 1 };
            let muscle = self.muscle[j];
            if muscle == MuscleMode::Saturated {
                saturated += change[head] - change[j];
            }
            if self.two_zeta == 0.0 && muscle != MuscleMode::Linear {
                continue;
            }
            group[filled] = j;
            filled += 1;
            if filled == QUADS * LANES {
                flush!();
                filled = 0;
            }
        }
        if filled > 0 {
            flush!();
        }
        ledger.viscous += h * self.two_zeta * viscous;
        ledger.muscle_work += h * self.beta * linear;
        if saturated != 0.0 {
            // Only with a finite limit: no muscle saturates at d = ∞.
            ledger.muscle_work -= self.limit * saturated;
        }

        for (d, drive) in self.drives.iter().enumerate() {
            let ci = 2 * n + 1 + 2 * d;
            for k in 0..terms {
                speed[k] = drive.nodes.iter().map(|&i| w[k * dim + n + i]).sum();
                rate[k] = w[k * dim + ci];
            }
            ledger.drive_work +=
                h * drive.amplitude * product(&rate[..terms], &speed[..terms], powers);
        }
        self.coeffs = rate;
        self.coeffs2 = speed;
        self.powers = owned;
        self.change = owned_change;
        self.rates = owned_rates;
    }

    /// The number of the current terms that the span's polynomial needs on `σ ∈ [0, s]`: the
    /// terms `w_k s^k` are those of a span `s h`, and [`Exact::series`]'s convergence test
    /// (two terms in a row below [`TRUNCATION`] of the scale) applied to them says where that
    /// shorter span's series would have stopped. The terms past it change no sum over
    /// `[0, s]` beyond rounding, and the state and ledger of an event at `σ = s` (most spans end
    /// well before `σ = 1`) are summed without them.
    fn terms_within(&self, s: f64) -> usize {
        let bound = TRUNCATION * self.scale_of_terms;
        let (mut power, mut previous) = (1.0, f64::INFINITY);
        for k in 1..self.terms {
            power *= s;
            let size = self.sizes[k] * power;
            if size + previous <= bound {
                return k + 1;
            }
            previous = size;
        }
        self.terms
    }

    /// The augmented state at `σ = s` of the current span into `self.z`, and each node's
    /// displacement `Σ_{k≥1} w_k s^k` (for the ledger: no cancellation against `w_0`) into
    /// `self.change`.
    fn evaluate_at(&mut self, s: f64) {
        let (n, dim, terms) = (self.n, self.dim, self.terms);
        let w = &self.w[..terms * dim];
        let change = &mut self.change[..n];
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = self.v3
            && n >= 4
        {
            v3.vectorize(quads::Horner(v3, w, &mut self.z, change, s));
            if s == 0.0 {
                self.z.copy_from_slice(&self.w[..dim]);
            }
            return;
        }
        self.z.copy_from_slice(&w[(terms - 1) * dim..]);
        for k in (0..terms - 1).rev() {
            let w = &w[k * dim..(k + 1) * dim];
            for (z, wk) in self.z.iter_mut().zip(w) {
                *z = *z * s + wk;
            }
        }
        change.fill(0.0);
        let mut sk = 1.0;
        for k in 1..terms {
            sk *= s;
            for (c, &x) in change.iter_mut().zip(&w[k * dim..k * dim + n]) {
                *c += x * sk;
            }
        }
        if s == 0.0 {
            self.z.copy_from_slice(&self.w[..dim]);
        }
    }

    /// The first event of the current span in `σ ∈ [0, 1]`, if any.
    fn first_event(&mut self) -> Option<f64> {
        let (scale_v, scale_f) = self.scales();
        let tols = self.tolerances(scale_v, scale_f);
        let mut coeffs = std::mem::take(&mut self.coeffs);
        let mut best: Option<f64> = None;
        self.refresh_events();
        let (tail_v, tail_f) = self.tails;
        // `|Δc_j| ≤ β (Σ_k |ẋ_{j+1}| + Σ_k |ẋ_j|)` over the span.
        let muscle_reach = 2.0 * self.beta * tail_v;
        let speeds = self.speeds_valid.then_some(&self.speeds[..self.n]);
        let (n, beta) = (self.n, self.beta);
        let this = &*self;
        this.scan(
            #[inline(always)]
            |e, start, kind| {
                // Cheap exclusion first: the function's value now, less the most its terms can
                // change it over the span, still above its tolerance means no root.
                let reach = match kind {
                    Kind::Velocity => tail_v,
                    Kind::Band => tail_f,
                    Kind::Muscle | Kind::MuscleLimit => muscle_reach,
                };
                let tol = tols.by(kind);
                if start - reach > tol {
                    return true;
                }
                let limit = best.unwrap_or(1.0);
                // The same for this one function, from its own velocities: `first_root`'s
                // first tests, `a_0 - Σ_{k≥1} |a_k| limit^k > tol`, with a bound on the sum
                // (at most `limit` times `Σ_{k≥1} |a_k|`, itself at most the bound from
                // `speeds` less its margin), so that a function they would pass is never
                // skipped.
                if let Some(speeds) = speeds {
                    let sum = match e {
                        EventFn::Velocity(i) => speeds[i],
                        EventFn::MuscleOn(j)
                        | EventFn::MuscleOff(j)
                        | EventFn::MuscleSaturate(j)
                        | EventFn::MuscleRelease(j) => {
                            let h = if j + 1 == n { 0 } else { j + 1 };
                            beta * (speeds[h] + speeds[j])
                        }
                        EventFn::BandHigh(_) | EventFn::BandLow(_) => f64::INFINITY,
                    };
                    if start - (sum * BOUND_MARGIN * limit + BOUND_FLOOR) > tol {
                        return true;
                    }
                }
                this.event_coefficients(e, &mut coeffs);
                if let Some(s) = first_root(&coeffs[..this.terms], tol, limit) {
                    best = Some(best.map_or(s, |b| b.min(s)));
                }
                true
            },
        );
        self.coeffs = coeffs;
        best
    }
}

/// [`Exact::series_in`] under `V3::vectorize` (a function object, whose call is inlined there,
/// as [`quads::Horner`]).
#[cfg(target_arch = "x86_64")]
struct Series<'a>(&'a mut Exact, f64, usize);

#[cfg(target_arch = "x86_64")]
impl pulp::NullaryFnOnce for Series<'_> {
    type Output = bool;
    #[inline(always)]
    fn call(self) -> bool {
        let Series(exact, h, limit) = self;
        exact.series_in(h, limit)
    }
}

/// The largest magnitude in `xs` (NaNs are skipped: a diverging state is caught at the end of
/// its span). A plain compare, not `f64::max`, whose NaN rule costs a blend per element; four
/// running maxima, one per lane, then the rest: the largest of a set is the same number in any
/// order.
#[inline(always)]
fn max_abs(xs: &[f64]) -> f64 {
    let keep = |m: f64, z: f64| {
        let a = z.abs();
        if a > m { a } else { m }
    };
    let chunks = xs.chunks_exact(4);
    let rest = chunks.remainder();
    let mut lanes = [0.0; 4];
    for chunk in chunks {
        for (m, &z) in lanes.iter_mut().zip(chunk) {
            *m = keep(*m, z);
        }
    }
    let m = lanes.into_iter().fold(0.0, keep);
    rest.iter().fold(m, |m, &z| keep(m, z))
}

/// The Taylor terms' loops over nodes and segments on `ymm` registers, four lanes at a time:
/// the chunks of four cover `0..len` (`len ≥ 4`) with the last one moved back to end at `len`,
/// overlapping the one before, so there is no scalar remainder; each element is computed from
/// other arrays only, so one done twice is the same number twice. Every lane does the IEEE
/// operations of the scalar loops in their order (no fused multiply–add), so the bits are
/// theirs.
#[cfg(target_arch = "x86_64")]
mod quads {
    use pulp::{cast, x86::V3};
    use std::arch::x86_64::{__m256d, _CMP_EQ_OQ, _CMP_GT_OQ};

    #[inline(always)]
    fn load(xs: &[f64], at: usize) -> __m256d {
        let lanes: [f64; 4] = xs[at..at + 4].try_into().expect("four lanes");
        cast(lanes)
    }
    #[inline(always)]
    fn mask(bits: &[u64], at: usize) -> __m256d {
        let lanes: [u64; 4] = bits[at..at + 4].try_into().expect("four lanes");
        cast(lanes)
    }
    #[inline(always)]
    fn store(xs: &mut [f64], at: usize, v: __m256d) {
        let lanes: [f64; 4] = cast(v);
        xs[at..at + 4].copy_from_slice(&lanes);
    }
    /// Calls `chunk` with the start of every chunk (a plain loop: `step_by` costs more than
    /// the chunk's arithmetic).
    #[inline(always)]
    fn each_start(len: usize, mut chunk: impl FnMut(usize)) {
        let last = len - 4;
        let mut at = 0;
        while at < last {
            chunk(at);
            at += 4;
        }
        chunk(last);
    }

    /// The tensions of segments `0..out.len()` (each joining node `j` to `j + 1`) into `out`,
    /// as `Exact::force_of`'s scalar loop. With `SATURATION` false the saturated muscles' term
    /// is left out, for a `saturation` whose bits are all zero (`d` times the `+0` constant state
    /// of every Taylor term past the first), whose term is then `+0`'s bits, which the `or` would
    /// leave unchanged.
    #[inline(always)]
    pub(super) fn tensions<const SATURATION: bool>(
        s: V3,
        (x, v): (&[f64], &[f64]),
        (linear, saturated): (&[u64], &[u64]),
        (neg_beta, two_zeta, saturation): (f64, f64, f64),
        out: &mut [f64],
    ) {
        let a = s.avx;
        let (neg_beta, two_zeta) = (a._mm256_set1_pd(neg_beta), a._mm256_set1_pd(two_zeta));
        let saturation = a._mm256_set1_pd(saturation);
        each_start(
            out.len(),
            #[inline(always)]
            |at| {
                let strain = a._mm256_sub_pd(load(x, at + 1), load(x, at));
                let rate = a._mm256_sub_pd(load(v, at + 1), load(v, at));
                let u = a._mm256_and_pd(a._mm256_mul_pd(neg_beta, rate), mask(linear, at));
                let u = if SATURATION {
                    a._mm256_or_pd(u, a._mm256_and_pd(saturation, mask(saturated, at)))
                } else {
                    u
                };
                let tension =
                    a._mm256_add_pd(a._mm256_add_pd(strain, a._mm256_mul_pd(two_zeta, rate)), u);
                store(out, at, tension);
            },
        );
    }

    /// `f_i = (0 - T_{i-1}) + T_i` from `tensions[i] = T_{i-1}`.
    #[inline(always)]
    pub(super) fn forces(s: V3, tensions: &[f64], f: &mut [f64]) {
        let a = s.avx;
        let zero = a._mm256_set1_pd(0.0);
        each_start(
            f.len(),
            #[inline(always)]
            |at| {
                let force = a._mm256_add_pd(
                    a._mm256_sub_pd(zero, load(tensions, at)),
                    load(tensions, at + 1),
                );
                store(f, at, force);
            },
        );
    }

    /// A term's positions and velocities from the last term's velocities and forces, as
    /// `Exact::series`'s scalar loop.
    #[inline(always)]
    pub(super) fn terms(
        s: V3,
        (pv, fp): (&[f64], &[f64]),
        (kinetic, moving): (&[f64], &[u64]),
        (c, factor): (f64, f64),
        (nx, nv): (&mut [f64], &mut [f64]),
    ) {
        let a = s.avx;
        let (c, factor) = (a._mm256_set1_pd(c), a._mm256_set1_pd(factor));
        each_start(
            nx.len(),
            #[inline(always)]
            |at| {
                let m = mask(moving, at);
                let x = a._mm256_mul_pd(load(pv, at), factor);
                let g = a._mm256_mul_pd(load(kinetic, at), c);
                let v = a._mm256_mul_pd(a._mm256_add_pd(load(fp, at), g), factor);
                store(nx, at, a._mm256_and_pd(x, m));
                store(nv, at, a._mm256_and_pd(v, m));
            },
        );
    }

    /// One whole Taylor term of `Exact::series_in` for a body without drives or rigid pair
    /// (`n ≥ 5` nodes, segments `0 … n-2` joining neighbours and, on a ring, the link): the
    /// term's positions and velocities from the last term's velocities and forces (as
    /// [`terms`]), their largest magnitudes, the tensions (as [`tensions`], the link's from
    /// `link` on the new positions and velocities), the forces (as [`forces`]) and their
    /// largest magnitude, in three loops over the nodes and segments with every slice cut to
    /// its length once (no bounds check left in the loops). Each value is computed by the same
    /// operations in the same order as in those passes, so the bits are theirs.
    ///
    /// Returns `(max(|x|, |ẋ|), max |ẋ|, max |F|)` of the new term, and adds each `|ẋ_i|` to
    /// `speeds[i]` (twice where chunks overlap: an upper bound on the sum, for a test).
    /// `SATURATION` as [`tensions`]'.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    pub(super) fn term<const SATURATION: bool>(
        s: V3,
        (pv, fp, kinetic, moving): (&[f64], &[f64], &[f64], &[u64]),
        (linear, saturated): (&[u64], &[u64]),
        (c, factor, neg_beta, two_zeta, saturation): (f64, f64, f64, f64, f64),
        (nx, nv, tensions, f): (&mut [f64], &mut [f64], &mut [f64], &mut [f64]),
        link: Option<super::MuscleMode>,
        speeds: &mut [f64],
    ) -> (f64, f64, f64) {
        let a = s.avx;
        let n = nx.len();
        let inner = n - 1;
        let (pv, fp, kinetic, moving) = (&pv[..n], &fp[..n], &kinetic[..n], &moving[..n]);
        let nv = &mut nv[..n];
        let speeds = &mut speeds[..n];
        let (linear, saturated) = (&linear[..inner], &saturated[..inner]);
        let tensions = &mut tensions[..n + 1];
        let f = &mut f[..n];
        let magnitude = a._mm256_set1_pd(f64::from_bits(!(1u64 << 63)));
        // `z > m` is false for a NaN, which is skipped (as `max_abs`).
        macro_rules! keep {
            ($m:expr, $z:expr) => {{
                let z = a._mm256_and_pd($z, magnitude);
                a._mm256_blendv_pd($m, z, a._mm256_cmp_pd::<_CMP_GT_OQ>(z, $m))
            }};
        }
        macro_rules! reduce {
            ($m:expr) => {{
                let [a0, a1, a2, a3]: [f64; 4] = cast($m);
                super::larger(super::larger(a0, a1), super::larger(a2, a3))
            }};
        }
        let zero = a._mm256_set1_pd(0.0);

        // Positions and velocities (as `terms`), and their largest magnitudes.
        let (cv, factor) = (a._mm256_set1_pd(c), a._mm256_set1_pd(factor));
        let (mut mx, mut mv) = (zero, zero);
        each_start(
            n,
            #[inline(always)]
            |at| {
                let m = mask(moving, at);
                let x = a._mm256_mul_pd(load(pv, at), factor);
                let g = a._mm256_mul_pd(load(kinetic, at), cv);
                let v = a._mm256_mul_pd(a._mm256_add_pd(load(fp, at), g), factor);
                let (x, v) = (a._mm256_and_pd(x, m), a._mm256_and_pd(v, m));
                store(nx, at, x);
                store(nv, at, v);
                let speed = a._mm256_and_pd(v, magnitude);
                store(speeds, at, a._mm256_add_pd(load(speeds, at), speed));
                mx = keep!(mx, x);
                mv = keep!(mv, v);
            },
        );
        let (x, v) = (&*nx, &*nv);

        // Tensions (as `tensions`, the link as `Exact::force_of`).
        let link = match link {
            Some(mode) => super::segment_tension(
                mode,
                x[0] - x[inner],
                v[0] - v[inner],
                neg_beta,
                two_zeta,
                saturation,
            ),
            None => 0.0,
        };
        tensions[0] = link;
        tensions[n] = link;
        self::tensions::<SATURATION>(
            s,
            (x, v),
            (linear, saturated),
            (neg_beta, two_zeta, saturation),
            &mut tensions[1..n],
        );

        // Forces (as `forces`) and their largest magnitude.
        let tensions = &*tensions;
        let mut mf = zero;
        each_start(
            n,
            #[inline(always)]
            |at| {
                let force = a._mm256_add_pd(
                    a._mm256_sub_pd(zero, load(tensions, at)),
                    load(tensions, at + 1),
                );
                store(f, at, force);
                mf = keep!(mf, force);
            },
        );
        // The largest of both sets, lane by lane, then across lanes: the same number as the larger
        // of their two largest (no lane holds a NaN).
        let mxv = a._mm256_blendv_pd(mx, mv, a._mm256_cmp_pd::<_CMP_GT_OQ>(mv, mx));
        (reduce!(mxv), reduce!(mv), reduce!(mf))
    }

    /// The Taylor terms `w_1, w_2, …` of `Exact::series_in` for a body without drives or rigid
    /// pair, each by [`term`], into the rows of `w` (`dim` long) and their forces into those of
    /// `f` (`n` long, `n = kinetic.len()`), the rows taken in turn from their iterators (no
    /// index arithmetic or bounds check per term), until the terms no longer change the sum
    /// or the rows run out; `w` and `f` hold `limit` rows, `w_0` and its forces in the first.
    /// The operations and their order are `series_in`'s loop's, so the bits are its.
    ///
    /// Returns the number of terms (`w_0` included), the tails `Σ_{k≥1} max_i |ẋ_i|` and
    /// `Σ_{k≥1} max_i |F_i|`, and whether the series converged; `speeds` (`n`) receives each
    /// node's `Σ_{k≥1} |ẋ_i|`, as [`term`] adds it up.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    pub(super) fn series(
        s: V3,
        (w, f, dim): (&mut [f64], &mut [f64], usize),
        (kinetic, moving): (&[f64], &[u64]),
        (linear, saturated): (&[u64], &[u64]),
        (h, neg_beta, two_zeta, limit): (f64, f64, f64, f64),
        (tensions, link): (&mut [f64], Option<super::MuscleMode>),
        (scale, speeds, sizes): (f64, &mut [f64], &mut [f64]),
    ) -> (usize, (f64, f64), bool) {
        // Every term's `saturation` is `d` times `0 · h/k`: for a finite `h` of positive sign
        // and a finite `d` of positive sign, `+0`, all of whose bits are zero.
        let parts = (
            (w, f, dim),
            (kinetic, moving),
            (linear, saturated),
            (h, neg_beta, two_zeta, limit),
            (tensions, link),
            (scale, speeds, sizes),
        );
        if h.is_finite() && h.is_sign_positive() && (limit * 0.0).to_bits() == 0 {
            series_with::<false>(s, parts.0, parts.1, parts.2, parts.3, parts.4, parts.5)
        } else {
            series_with::<true>(s, parts.0, parts.1, parts.2, parts.3, parts.4, parts.5)
        }
    }

    /// [`series`] with `SATURATION` as [`tensions`]': false only where every term's
    /// `saturation` is `+0`.
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn series_with<const SATURATION: bool>(
        s: V3,
        (w, f, dim): (&mut [f64], &mut [f64], usize),
        (kinetic, moving): (&[f64], &[u64]),
        (linear, saturated): (&[u64], &[u64]),
        (h, neg_beta, two_zeta, limit): (f64, f64, f64, f64),
        (tensions, link): (&mut [f64], Option<super::MuscleMode>),
        (scale, speeds, sizes): (f64, &mut [f64], &mut [f64]),
    ) -> (usize, (f64, f64), bool) {
        let n = kinetic.len();
        let speeds = &mut speeds[..n];
        speeds.fill(0.0);
        let mut w_rows = w.chunks_exact_mut(dim);
        let mut f_rows = f.chunks_exact_mut(n);
        let (Some(mut prev), Some(mut f_prev)) = (w_rows.next(), f_rows.next()) else {
            return (1, (0.0, 0.0), false);
        };
        let mut k = 1;
        let mut previous = f64::INFINITY;
        let (mut tail_v, mut tail_f) = (0.0, 0.0);
        for (next, f_next) in w_rows.zip(f_rows) {
            // `k < MAX_TERMS`: through `u32`, one conversion instruction, the same number.
            let factor = h / f64::from(k as u32);
            let c = prev[2 * n];
            let (nx, rest) = next.split_at_mut(n);
            let (nv, rest) = rest.split_at_mut(n);
            rest[0] = 0.0 * factor;
            let saturation = limit * rest[0];
            let (size, speed, force) = term::<SATURATION>(
                s,
                (&prev[n..2 * n], f_prev, kinetic, moving),
                (linear, saturated),
                (c, factor, neg_beta, two_zeta, saturation),
                (nx, nv, tensions, f_next),
                link,
                speeds,
            );
            sizes[k] = size;
            tail_v += speed;
            tail_f += force;
            k += 1;
            if size + previous <= super::TRUNCATION * scale {
                return (k, (tail_v, tail_f), true);
            }
            previous = size;
            (prev, f_prev) = (next, f_next);
        }
        (k, (tail_v, tail_f), false)
    }

    /// The first four values of `row` from `at` (`at + 4 <= row.len()`).
    #[inline(always)]
    fn four(row: &[f64], at: usize) -> __m256d {
        let lanes: [f64; 4] = row[at..at + 4].try_into().expect("four lanes");
        cast(lanes)
    }

    /// `Exact::evaluate_at`'s sums: its Horner sums `z = Σ_k w_k s^k` for the rows `w_k` of
    /// `.1` (each `z.len()` long), and the displacements `Σ_{k≥1} w_k s^k` of the first
    /// `change.len()` states (`≥ 4`) into `.3` (from `+0`, one product added per term in `k`
    /// order, `s^k` the running product), under `V3::vectorize` (a function object, whose call
    /// is inlined there). The rows are cut to `z.len()` once, so that the loops over them keep
    /// no bounds checks.
    pub(super) struct Horner<'a>(
        pub V3,
        pub &'a [f64],
        pub &'a mut [f64],
        pub &'a mut [f64],
        pub f64,
    );

    impl pulp::NullaryFnOnce for Horner<'_> {
        type Output = ();
        #[inline(always)]
        fn call(self) {
            let Horner(s, w, z, change, sigma) = self;
            let a = s.avx;
            let dim = z.len();
            let terms = w.len() / dim;
            let w = &w[..terms * dim];
            let (below, last) = w.split_at((terms - 1) * dim);
            let vsigma = a._mm256_set1_pd(sigma);
            each_start(
                dim,
                #[inline(always)]
                |at| {
                    assert!(at + 4 <= dim);
                    let mut acc = four(last, at);
                    for row in below.chunks_exact(dim).rev() {
                        acc = a._mm256_add_pd(a._mm256_mul_pd(acc, vsigma), four(row, at));
                    }
                    store(z, at, acc);
                },
            );
            let n = change.len();
            assert!(n <= dim);
            each_start(
                n,
                #[inline(always)]
                |at| {
                    assert!(at + 4 <= dim);
                    let mut acc = a._mm256_set1_pd(0.0);
                    let mut sk = 1.0;
                    for row in w.chunks_exact(dim).skip(1) {
                        sk *= sigma;
                        let x = four(row, at);
                        acc = a._mm256_add_pd(acc, a._mm256_mul_pd(x, a._mm256_set1_pd(sk)));
                    }
                    store(change, at, acc);
                },
            );
        }
    }

    /// `super::squared_integrals` of the first `G` quads (the same operations in each lane, in
    /// its order; each power of `σ` broadcast once for all of them).
    pub(super) struct Squared<'a, const G: usize>(
        pub V3,
        pub &'a [[[f64; 4]; super::QUADS]],
        pub &'a [f64],
    );

    impl<const G: usize> pulp::NullaryFnOnce for Squared<'_, G> {
        type Output = [[f64; 4]; super::QUADS];
        #[inline(always)]
        fn call(self) -> [[f64; 4]; super::QUADS] {
            let Squared(s, rates, powers) = self;
            let a = s.avx;
            let zero = a._mm256_set1_pd(0.0);
            let mut total = [zero; G];
            let powers = &powers[..2 * rates.len() + 1];
            for (k, r) in rates.iter().enumerate() {
                let mut inner = [a._mm256_set1_pd(-0.0); G];
                let mut accumulate = |row: &[[f64; 4]; super::QUADS], p: f64| {
                    let p = a._mm256_set1_pd(p);
                    for (acc, quad) in inner.iter_mut().zip(row) {
                        let rl: __m256d = cast(*quad);
                        *acc = a._mm256_add_pd(*acc, a._mm256_mul_pd(rl, p));
                    }
                };
                // Four rows at a time, each added in turn (the same sums in the same order),
                // then the rest: fewer loop steps per product.
                let powers = &powers[k + 1..k + 1 + rates.len()];
                let (rows, ps) = (rates.chunks_exact(4), powers.chunks_exact(4));
                let (rows_left, ps_left) = (rows.remainder(), ps.remainder());
                for (rows, ps) in rows.zip(ps) {
                    accumulate(&rows[0], ps[0]);
                    accumulate(&rows[1], ps[1]);
                    accumulate(&rows[2], ps[2]);
                    accumulate(&rows[3], ps[3]);
                }
                for (row, &p) in rows_left.iter().zip(ps_left) {
                    accumulate(row, p);
                }
                for ((t, quad), acc) in total.iter_mut().zip(r).zip(inner) {
                    let rk: __m256d = cast(*quad);
                    let add = a._mm256_add_pd(*t, a._mm256_mul_pd(rk, acc));
                    // A zero coefficient adds nothing (not even a signed zero).
                    *t = a._mm256_blendv_pd(add, *t, a._mm256_cmp_pd::<_CMP_EQ_OQ>(rk, zero));
                }
            }
            let mut out = [[0.0; 4]; super::QUADS];
            for (o, t) in out.iter_mut().zip(total) {
                *o = cast(t);
            }
            out
        }
    }

    /// `super::max_abs` of `xs`.
    #[inline(always)]
    pub(super) fn max_abs(s: V3, xs: &[f64]) -> f64 {
        let a = s.avx;
        let magnitude = a._mm256_set1_pd(f64::from_bits(!(1u64 << 63)));
        let mut m = a._mm256_set1_pd(0.0);
        each_start(
            xs.len(),
            #[inline(always)]
            |at| {
                let z = a._mm256_and_pd(load(xs, at), magnitude);
                // `z > m` is false for a NaN, which is skipped.
                m = a._mm256_blendv_pd(m, z, a._mm256_cmp_pd::<_CMP_GT_OQ>(z, m));
            },
        );
        let [a0, a1, a2, a3]: [f64; 4] = cast(m);
        super::larger(super::larger(a0, a1), super::larger(a2, a3))
    }
}

/// `∫₀ˢ r(σ)² dσ` of the polynomials `r = Σ r_k σ^k` in the lanes of the first `used` quads of
/// `rates`, from `powers[m] = s^m / m`: for each lane exactly the scalar sum
/// `Σ_k r_k Σ_l r_l powers[k+l+1]` (inner sums in `l` order, outer in `k` order, a zero `r_k`
/// skipped), so that the vector loop gives the scalar formula's bits.
#[inline]
fn squared_integrals(
    rates: &[[[f64; LANES]; QUADS]],
    used: usize,
    powers: &[f64],
) -> [[f64; LANES]; QUADS] {
    let mut out = [[0.0; LANES]; QUADS];
    for (q, total) in out.iter_mut().enumerate().take(used) {
        for (k, a) in rates.iter().enumerate() {
            let a = &a[q];
            let mut inner = [-0.0; LANES];
            for (r, &p) in rates.iter().zip(&powers[k + 1..k + 1 + rates.len()]) {
                for l in 0..LANES {
                    inner[l] += r[q][l] * p;
                }
            }
            for l in 0..LANES {
                let add = total[l] + a[l] * inner[l];
                total[l] = if a[l] == 0.0 { total[l] } else { add };
            }
        }
    }
    out
}

/// A segment's tension `s + 2ζ ṡ + u` (docs/model.md §2) with its muscle in `mode`: `u = 0`,
/// `-β ṡ` or the limit `d` (on the constant state, `saturated`).
#[inline(always)]
fn segment_tension(
    mode: MuscleMode,
    strain: f64,
    rate: f64,
    neg_beta: f64,
    two_zeta: f64,
    saturated: f64,
) -> f64 {
    let u = match mode {
        MuscleMode::Off => 0.0,
        MuscleMode::Linear => laws::feedback_command(neg_beta, rate),
        MuscleMode::Saturated => saturated,
    };
    laws::segment(strain, rate, two_zeta).0 + u
}

/// The larger of two magnitudes from [`max_abs`]: `max_abs` of a concatenation.
#[inline]
fn larger(a: f64, b: f64) -> f64 {
    if b > a { b } else { a }
}

/// Whether an event function with Taylor coefficients `a` (in `σ`) is on its boundary and about
/// to leave its region: `a_0` within `tol` of zero (or below it) and the first coefficient that
/// is not negligible negative. A function that stays within `tol` of zero throughout (a muscle
/// whose segment does not move) heads nowhere.
fn heads_out(a: &[f64], tol: f64) -> bool {
    if a[0] < -tol {
        return true;
    }
    if a[0] > tol {
        return false;
    }
    a[1..]
        .iter()
        .find(|c| c.abs() > tol)
        .is_some_and(|&c| c < 0.0)
}

/// The first root in `σ ∈ [0, limit]` of the polynomial `g(σ) = Σ a_k σ^k`, which is positive
/// (inside its region) just after `σ = 0`.
///
/// It never steps over a root: from a point where `g > 0`, with `M₂ = Σ k(k-1)|a_k| ≥ |g''|` on
/// `[0, 1]`, Taylor's theorem gives `g(σ+δ) ≥ g + g'δ - M₂δ²/2`, which is positive for every `δ`
/// below the span returned by `safe_span`. The search advances by that span; near a simple root
/// the spans shrink quadratically (as Newton's steps, from the safe side), so the root is found to
/// within `tol` of `g`, i.e. to rounding. A function that starts on its boundary heading inward
/// (after the event that put it there) is first moved off it by the size of its leading term.
pub fn first_root(a: &[f64], tol: f64, limit: f64) -> Option<f64> {
    let rest: f64 = a[1..].iter().map(|c| c.abs()).sum();
    if a[0] - rest > tol {
        return None; // |g - a_0| ≤ Σ|a_k| on [0, 1]: no root.
    }
    if limit < 1.0 {
        // The same on [0, limit], where |g - a_0| ≤ Σ|a_k| limit^k: most functions left are
        // far from a root before the earliest event found so far.
        let mut reach = 0.0;
        let mut power = 1.0;
        for c in &a[1..] {
            power *= limit;
            reach += c.abs() * power;
        }
        if a[0] - reach > tol {
            return None;
        }
    }
    // `Σ k(k-1)|a_k|` in `k` order, the weights from a table up to its end (a series' terms
    // never pass it), past it computed.
    let (listed, past) = a.split_at(a.len().min(CURVATURE.len()));
    let mut m2: f64 = listed
        .iter()
        .zip(&CURVATURE)
        .skip(2)
        .map(|(c, &weight)| weight * c.abs())
        .sum();
    for (k, c) in past.iter().enumerate() {
        let k = k + CURVATURE.len();
        m2 += (k * (k - 1)) as f64 * c.abs();
    }
    let mut s = 0.0;
    if a[0] <= tol {
        // On the boundary at the start: the leading non-negligible term says which way it goes.
        let Some(k0) = (1..a.len()).find(|&k| a[k].abs() > tol) else {
            return None; // Stays within rounding of zero: no crossing.
        };
        if a[k0] < 0.0 {
            return Some(0.0);
        }
        let higher: f64 = a[k0 + 1..].iter().map(|c| c.abs()).sum();
        // g ≥ σ^k0 (a_k0 - higher·σ) - (lower terms ≤ tol) > 0 for σ < a_k0 / higher.
        s = if higher > 0.0 {
            (0.5 * a[k0] / higher).min(1.0)
        } else {
            1.0
        };
        if s >= limit {
            return None;
        }
    }
    for _ in 0..MAX_ROOT_ITERATIONS {
        let (g, g1) = value_and_slope(a, s);
        if g <= tol {
            return Some(s);
        }
        let step = safe_span(g, g1, m2);
        if step.is_nan() || step <= 0.0 {
            return Some(s);
        }
        s += step;
        if s >= limit {
            return None;
        }
    }
    Some(s)
}

/// The largest `δ` with `g + g'δ - M₂δ²/2 > 0` for `g > 0`.
fn safe_span(g: f64, g1: f64, m2: f64) -> f64 {
    if m2 == 0.0 {
        return if g1 >= 0.0 { f64::INFINITY } else { g / -g1 };
    }
    let root = (g1 * g1 + 2.0 * m2 * g).sqrt();
    if g1 >= 0.0 {
        (g1 + root) / m2
    } else {
        2.0 * g / (root - g1)
    }
}

fn value_and_slope(a: &[f64], s: f64) -> (f64, f64) {
    let mut g = 0.0;
    let mut g1 = 0.0;
    for &c in a.iter().rev() {
        g1 = g1 * s + g;
        g = g * s + c;
    }
    (g, g1)
}

impl Integrator for Exact {
    fn scheme(&self) -> Scheme {
        Scheme::Exact
    }

    fn advance(
        &mut self,
        system: System<'_>,
        state: &mut State,
        tally: &mut Tally,
        t_target: f64,
        stop_at_rest: bool,
    ) -> Advance {
        let n = self.n;
        if !self.initialised {
            self.classify(state);
            tally.events += self.resolve(state, tally, true);
            self.initialised = true;
        }
        let frozen_at_rest = self.drives.is_empty() && !system.controller.is_time_dependent();
        loop {
            if self.unconfirmed
                && (t_target - state.t <= 0.0 || self.at_rest(state) || system.cancelled())
            {
                // A return below shows the modes: confirm them first.
                tally.events += self.confirm(state, tally);
            }
            // Forces of the current state, for the rest test of frictionless nodes.
            if self.node.contains(&NodeMode::Free) {
                self.load(state);
                self.series(0.0, 1);
            }
            let at_rest = self.at_rest(state);
            tally.note_rest(state.t, at_rest);
            if stop_at_rest && at_rest {
                return Advance::AtRest;
            }
            let remaining = t_target - state.t;
            if remaining <= 0.0 {
                return Advance::Reached;
            }
            // One look per span: a span costs far more than the look.
            if system.cancelled() {
                return Advance::Cancelled;
            }
            if at_rest && frozen_at_rest {
                // Nothing can change: every force is static and inside its band.
                state.t = t_target;
                return Advance::Reached;
            }

            // Spans adapt to the spacing of events: a span much longer than the next event only
            // costs Taylor terms that are never used.
            let mut h = self.span.min(self.max_span()).min(remaining);
            loop {
                self.load(state);
                if self.series(h, MAX_TERMS) || h < 1e-300 {
                    break;
                }
                h *= 0.5;
            }
            let event = self.first_event();
            if self.unconfirmed {
                if event == Some(0.0) {
                    // A function heads out at the start: the skipped round, which may switch
                    // it, on the same state and modes; this span is not taken.
                    tally.events += self.confirm(state, tally);
                    if tally.events > self.max_events {
                        return Advance::TooManyEvents {
                            t: state.t,
                            events: tally.events,
                        };
                    }
                    continue;
                }
                self.confirmed(tally);
            }
            let s = event.unwrap_or(1.0);
            // The span ends at `s`: its state and ledger need only the terms significant there
            // (the next span computes its own).
            if event.is_some() {
                self.terms = self.terms_within(s);
            }
            self.evaluate_at(s);
            if let Some(d) = first_non_finite(state.t + s * h, &self.z[..n], &self.z[n..2 * n]) {
                return Advance::Diverged(d);
            }
            self.integrate_ledger(s, h, tally);
            let t_new = if event.is_none() && h == remaining {
                t_target
            } else {
                state.t + s * h
            };
            for i in 0..n {
                if self.node[i] == NodeMode::Free && state.v[i] == 0.0 && self.z[n + i] != 0.0 {
                    tally.movements[i] += 1;
                }
            }
            let advanced = t_new > state.t;
            state.x.copy_from_slice(&self.z[..n]);
            for i in 0..n {
                // Nodes that do not move keep their velocity exactly (zero).
                if self.node[i].moving() {
                    state.v[i] = self.z[n + i];
                }
            }
            state.t = t_new;
            tally.steps += 1;
            self.span = if event.is_some() {
                (SPAN_GROWTH * s * h).max(self.max_span() / SPAN_FLOOR)
            } else {
                SPAN_GROWTH * h
            };
            if event.is_some() {
                let changes = self.resolve(state, tally, self.always_confirm);
                tally.events += changes;
                self.stalled = if advanced { 0 } else { self.stalled + 1 };
                if self.stalled > MAX_STALLED || tally.events > self.max_events {
                    if self.unconfirmed {
                        tally.events += self.confirm(state, tally);
                    }
                    return Advance::TooManyEvents {
                        t: state.t,
                        events: tally.events,
                    };
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fig. 6's body: the ring, γ_fb = 0.4, saturating muscles (d = 0.1).
    fn fig6_params() -> crate::ModelParams {
        let mut p = crate::ModelParams::default();
        p.body.topology = crate::Topology::Ring;
        p.friction.gamma_fb = 0.4;
        p.muscle_limit = 0.1;
        p
    }

    /// Node `i` at `slope · i`, the tail at -2 and pinned nodes at their rest position (0), with
    /// velocity `speed` on nodes 1, 1 + `every`, …, fitted to the model's constraints
    /// (`fitted` fixes up only velocities, hence the pinned positions).
    fn spread_start(model: &Model, slope: f64, every: usize, speed: f64) -> State {
        let n = model.nodes();
        let x: Vec<f64> = (0..n)
            .map(|i| match i {
                _ if model.is_pinned(i) => 0.0,
                _ if i + 1 == n => -2.0,
                _ => slope * i as f64,
            })
            .collect();
        let v = (0..n)
            .map(|i| if i % every == 1 { speed } else { 0.0 })
            .collect();
        State::fitted(model, x, v).unwrap()
    }

    #[test]
    fn root_of_a_line_is_found_to_rounding() {
        // g = 1 - 3σ: root at 1/3.
        let s = first_root(&[1.0, -3.0], 1e-15, 1.0).unwrap();
        assert!((s - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn two_close_roots_are_not_stepped_over() {
        // g = (σ - 0.5)² - 1e-10: roots at 0.5 ± 1e-5; the first one is found.
        let a = [0.25 - 1e-10, -1.0, 1.0];
        let s = first_root(&a, 1e-16, 1.0).unwrap();
        assert!((s - (0.5 - 1e-5)).abs() < 1e-12, "{s}");
    }

    #[test]
    fn a_function_heading_inward_from_its_boundary_is_no_event() {
        // g = σ² (γ_ks = 1 breakaway: zero value and slope), then a root at σ = 0.8.
        let a = [0.0, 0.0, 0.8, -1.0];
        let s = first_root(&a, 1e-16, 1.0).unwrap();
        assert!((s - 0.8).abs() < 1e-13, "{s}");
        assert!(!heads_out(&a, 1e-16));
        assert!(heads_out(&[0.0, 0.0, -1.0], 1e-16));
        assert!(first_root(&[0.0, 1e-20, 0.0], 1e-16, 1.0).is_none());
    }

    /// The AVX2 loops (`mod quads`, the dispatched `series`) and the scalar ones give the same
    /// bits: the same runs with the CPU's AVX2 and with it turned off compare equal (printed in
    /// full, shortest round-trip decimals). Only meaningful on a CPU with AVX2 (elsewhere both
    /// runs are scalar).
    #[test]
    fn avx2_and_scalar_loops_give_the_same_bits() {
        use crate::{Drive, ModelParams, PositiveFeedback, Topology};
        let run = |p: ModelParams, beta: f64, avx2: bool| {
            let model = Model::new(p).unwrap();
            let feedback = PositiveFeedback::new(beta).unwrap();
            let mut state = spread_start(&model, 0.1, 3, 0.3);
            let mut tally = Tally::open(&model, &state);
            let mut exact = Exact::new(&model, &feedback).unwrap();
            #[cfg(target_arch = "x86_64")]
            if !avx2 {
                exact.v3 = None;
            }
            let system = System {
                model: &model,
                controller: &feedback,
                cancel: None,
            };
            let end = exact.advance(system, &mut state, &mut tally, 15.0, false);
            format!("{end:?} {state:?} {tally:?}")
        };
        let mut bodies = Vec::new();
        let fig6 = fig6_params();
        bodies.push((fig6.clone(), 0.105));
        let mut driven = fig6.clone();
        driven.body.topology = Topology::Open;
        driven.body.pinned = vec![3];
        driven.zeta = 0.7;
        driven.drives = vec![Drive {
            nodes: vec![0, 5],
            amplitude: 0.8,
            omega: 2.0,
            phase: 0.3,
        }];
        bodies.push((driven, 0.3));
        let mut small = fig6.clone();
        small.body.nodes = 3;
        let mut rigid = fig6.clone();
        rigid.body.topology = Topology::Rigid;
        bodies.push((rigid, 0.2));
        bodies.push((small, 0.2));
        let mut five = fig6.clone();
        five.body.nodes = 5;
        five.muscle_limit = f64::INFINITY;
        bodies.push((five, 0.4));
        let mut frictionless = fig6;
        frictionless.friction.gamma = 0.0;
        bodies.push((frictionless, 0.1));
        for (p, beta) in bodies {
            let (a, b) = (run(p.clone(), beta, true), run(p.clone(), beta, false));
            assert_eq!(a, b, "{p:?}");
        }
    }

    /// `resolve` leaving its confirming round to the next span's search gives the bits of the
    /// old method (`always_confirm`: every round taken at the event), over several `advance`
    /// calls of bodies with feedback, drives, pins, a rigid pair, none or both frictions.
    #[test]
    fn skipping_the_confirming_round_gives_the_same_bits() {
        use crate::{Drive, ModelParams, PositiveFeedback, Topology};
        let run = |p: ModelParams, beta: f64, stop_at_rest: bool, always: bool| {
            let model = Model::new(p).unwrap();
            let feedback = PositiveFeedback::new(beta).unwrap();
            let mut state = spread_start(&model, 0.05, 4, 0.2);
            let mut tally = Tally::open(&model, &state);
            let mut exact = Exact::new(&model, &feedback).unwrap();
            exact.always_confirm = always;
            let system = System {
                model: &model,
                controller: &feedback,
                cancel: None,
            };
            // Several calls, as a run's samples make them: each return shows the modes.
            let mut out = String::new();
            for k in 1..=30 {
                let end =
                    exact.advance(system, &mut state, &mut tally, 0.5 * k as f64, stop_at_rest);
                out += &format!("{end:?} {state:?} {tally:?}\n");
                if !matches!(end, Advance::Reached) {
                    break;
                }
            }
            (out, tally.events)
        };
        let fig6 = fig6_params();
        let mut bodies = vec![(fig6.clone(), 0.105, false)];
        let mut passive = fig6.clone();
        passive.friction.gamma_fb = 0.9;
        bodies.push((passive.clone(), 0.0, true));
        passive.friction.gamma_ks = 1.0;
        bodies.push((passive, 0.0, true));
        let mut driven = fig6.clone();
        driven.body.topology = Topology::Open;
        driven.body.pinned = vec![3];
        driven.drives = vec![Drive {
            nodes: vec![0, 5],
            amplitude: 0.8,
            omega: 2.0,
            phase: 0.3,
        }];
        bodies.push((driven, 0.3, true));
        let mut rigid = fig6.clone();
        rigid.body.topology = Topology::Rigid;
        bodies.push((rigid, 0.2, false));
        let mut small = fig6.clone();
        small.body.nodes = 3;
        small.muscle_limit = f64::INFINITY;
        bodies.push((small, 0.4, true));
        let mut frictionless = fig6;
        frictionless.friction.gamma = 0.0;
        bodies.push((frictionless, 0.1, false));
        for (p, beta, stop) in bodies {
            let (a, b) = (
                run(p.clone(), beta, stop, false),
                run(p.clone(), beta, stop, true),
            );
            assert!(a.1 > 0, "{p:?}");
            assert_eq!(a, b, "{p:?}");
        }
    }

    /// `Exact::scan` visits the event functions of `for_each_event`, in its order, each with its
    /// first Taylor coefficient as its value (equal as numbers), under many mixes of modes.
    #[test]
    fn scan_visits_every_event_function_with_its_value() {
        use crate::{ModelParams, PositiveFeedback, Topology};
        let modes = [
            NodeMode::Forward,
            NodeMode::Backward,
            NodeMode::Stuck,
            NodeMode::Pinned,
        ];
        let muscles = [MuscleMode::Off, MuscleMode::Linear, MuscleMode::Saturated];
        for (topology, limit) in [(Topology::Ring, 0.1), (Topology::Open, f64::INFINITY)] {
            let mut p = ModelParams::default();
            p.body.topology = topology;
            p.muscle_limit = limit;
            let model = Model::new(p).unwrap();
            let n = model.nodes();
            let feedback = PositiveFeedback::new(0.3).unwrap();
            let x: Vec<f64> = (0..n)
                .map(|i| 0.37 * i as f64 - 0.02 * (i * i) as f64)
                .collect();
            let v: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64 * 1.7).sin()).collect();
            let state = State::new(&model, x, v).unwrap();
            let mut exact = Exact::new(&model, &feedback).unwrap();
            let mut seed = 7u64;
            for _ in 0..50 {
                for i in 0..n {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    exact.node[i] = modes[(seed >> 33) as usize % modes.len()];
                }
                for j in 0..exact.segments {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    let mode = muscles[(seed >> 33) as usize % muscles.len()];
                    exact.muscle[j] = if limit.is_finite() || mode != MuscleMode::Saturated {
                        mode
                    } else {
                        MuscleMode::Linear
                    };
                }
                exact.events_valid = false;
                exact.masks_valid = false;
                exact.load(&state);
                exact.series(0.2, 4);
                exact.refresh_events();
                let mut listed = Vec::new();
                exact.for_each_event(|e| listed.push(e));
                let mut scanned = Vec::new();
                let mut coeffs = vec![0.0; MAX_TERMS + 1];
                exact.scan(|e, start, _| {
                    exact.event_coefficients(e, &mut coeffs);
                    assert_eq!(start, coeffs[0], "{e:?}");
                    scanned.push(e);
                    true
                });
                assert_eq!(scanned, listed);
                assert!(!listed.is_empty());
            }
        }
    }

    #[test]
    fn no_root_means_none() {
        assert!(first_root(&[1.0, 0.5, -0.2], 1e-16, 1.0).is_none());
        // Dips to 1e-3 at σ = 0.5 without crossing.
        let a = [0.25 + 1e-3, -1.0, 1.0];
        assert!(first_root(&a, 1e-16, 1.0).is_none());
    }
}
