//! Readings: the choices the paper leaves open (docs/model.md §6, "Known ambiguities"), and the
//! machinery the sensitivity figures (`fig5c`, `fig6b`, `fig7c`) share.
//!
//! A *reading* is one assignment of the open choices (the head–tail link, the start compression,
//! the drive amplitude, the window, `γ_fb`, …). The sensitivity figures evaluate whole grids of
//! readings at once; every run goes through the batched engine ([`run_jobs`]): bodies are
//! grouped by layout, cut into chunks of a fixed size and the chunks spread over rayon, each
//! body's result bit for bit what the one-body path gives, collected in input order — so every
//! table is byte-identical whatever the thread count.

use crate::Error;
use crate::common::{Ctx, run_many, run_one};
use larvamech::batch::LANES;
use larvamech::{
    Controller, Model, ModelParams, Observer, Passive, PositiveFeedback, RunResult, RunSettings,
    Scheme, State, Termination, Topology,
};
use rayon::prelude::*;
use std::fmt;
use std::str::FromStr;

/// The head–tail links a whole-body figure can be read under (docs/model.md §1), in the order
/// the tables list them: the text's rigid link first.
pub const LINKS: [Topology; 4] = [
    Topology::Rigid,
    Topology::Ring,
    Topology::RingPassiveLink,
    Topology::Open,
];

/// Whether the link of `topology` carries a muscle (only the spring ring's does).
pub(crate) fn link_muscle(topology: Topology) -> bool {
    topology == Topology::Ring
}

/// How a ledger error is normalised (the convergence study's acceptance test, docs/model.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LedgerNorm {
    /// By all the energy ever available, `K0 + U0 + |muscle work| + |drive work|` (`e0+work`).
    E0PlusWork,
    /// By the initial energy `K0 + U0` alone, the natural reading of "1 % of the energy" (`e0`).
    E0,
}

impl LedgerNorm {
    /// The name used with `--set ledger_norm=…`.
    pub fn name(self) -> &'static str {
        match self {
            LedgerNorm::E0PlusWork => "e0+work",
            LedgerNorm::E0 => "e0",
        }
    }

    /// The ledger error of `e` under this normalisation.
    pub fn error(self, e: &larvamech::EnergyReport) -> f64 {
        let scale = match self {
            LedgerNorm::E0PlusWork => e.initial + e.muscle_work.abs() + e.drive_work.abs(),
            LedgerNorm::E0 => e.initial,
        };
        if scale > 0.0 {
            e.residual.abs() / scale
        } else {
            e.residual.abs()
        }
    }
}

impl fmt::Display for LedgerNorm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for LedgerNorm {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [LedgerNorm::E0PlusWork, LedgerNorm::E0]
            .into_iter()
            .find(|n| n.name() == s)
            .ok_or_else(|| format!("unknown normalisation `{s}`: expected e0+work or e0"))
    }
}

/// Which gain Fig. 6's claim is judged at: the paper's β (`literal`) or the root of Fig. 7A
/// under the same reading (`tuned`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GainChoice {
    /// `fig6_beta`, the paper's 0.105.
    Literal,
    /// The gain with ΔE = 0 over Fig. 7A's window for Fig. 6's body and start.
    Tuned,
}

impl fmt::Display for GainChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            GainChoice::Literal => "literal",
            GainChoice::Tuned => "tuned",
        })
    }
}

impl FromStr for GainChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "literal" => Ok(GainChoice::Literal),
            "tuned" => Ok(GainChoice::Tuned),
            _ => Err(format!("unknown gain `{s}`: expected literal or tuned")),
        }
    }
}

/// A list of numbers as a reproduce parameter, written `1, 2, 5` (commas, optional spaces).
#[derive(Debug, Clone, PartialEq)]
pub struct NumList(pub Vec<f64>);

impl fmt::Display for NumList {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let parts: Vec<String> = self.0.iter().map(|v| v.to_string()).collect();
        f.write_str(&parts.join(", "))
    }
}

impl FromStr for NumList {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let values = s
            .split(',')
            .map(|part| {
                part.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("`{}` is not a number", part.trim()))
            })
            .collect::<Result<Vec<f64>, String>>()?;
        if values.is_empty() {
            return Err("the list is empty".into());
        }
        Ok(NumList(values))
    }
}

/// The fixed-step scheme the sensitivity grids run with: the figures' own if it is fixed-step,
/// else semi-implicit Euler (an exact-scheme grid of thousands of runs would take hours; the
/// convergence study says how far `dt = 1e-3` is from it).
pub(crate) fn grid_scheme(scheme: Scheme) -> Scheme {
    if scheme.is_fixed_step() {
        scheme
    } else {
        Scheme::Symplectic
    }
}

/// One body to run: its model, its feedback gain (`None`: passive) and its start.
#[derive(Debug, Clone)]
pub(crate) struct Job {
    pub model: Model,
    pub beta: Option<f64>,
    pub start: State,
}

impl Job {
    /// A body of `params` at `start` (velocities zero), valid by construction.
    pub fn new(params: ModelParams, beta: Option<f64>, x: Vec<f64>, v: Vec<f64>) -> Job {
        let model = Model::new(params).expect("reading parameters are valid");
        let start = State::new(&model, x, v).expect("reading start is valid");
        Job { model, beta, start }
    }
}

/// Bodies per chunk of the batched engine: a fixed number (not one derived from the thread
/// count), so that the work each chunk does is the same on any machine.
const CHUNK: usize = 2 * LANES;

/// Runs every job with `settings`, in parallel, and returns the results in input order.
///
/// Fixed-step runs go through the batched engine (a chunk per [`CHUNK`] bodies of one layout);
/// exact runs one body at a time.
pub(crate) fn run_jobs(
    ctx: &Ctx<'_>,
    jobs: &[Job],
    settings: RunSettings,
) -> Result<Vec<RunResult>, Error> {
    // Nothing is recorded; a stride past the end (asking for the ends only) is the run's length.
    let settings = RunSettings {
        record_every: settings.record_every.min(settings.steps().max(1)),
        ..settings
    };
    let feedback: Vec<Option<PositiveFeedback>> = jobs
        .iter()
        .map(|j| j.beta.map(PositiveFeedback::new).transpose())
        .collect::<Result<_, _>>()?;
    let controller = |k: usize| -> &dyn Controller {
        match &feedback[k] {
            Some(f) => f,
            None => &Passive,
        }
    };
    let models: Vec<&Model> = jobs.iter().map(|j| &j.model).collect();
    let controllers: Vec<&dyn Controller> = (0..jobs.len()).map(controller).collect();
    let states: Vec<State> = jobs.iter().map(|j| j.start.clone()).collect();
    if !settings.scheme.is_fixed_step() {
        // One body at a time (the exact scheme's events are each body's own), cancellable.
        return run_many(ctx, &models, &controllers, &states, settings);
    }
    // Group by layout (the batched engine runs one layout per chunk), keeping input order
    // within each group.
    let mut groups: Vec<(Topology, usize, Vec<usize>)> = Vec::new();
    for (k, j) in jobs.iter().enumerate() {
        let key = (j.model.topology(), j.model.nodes());
        match groups.iter_mut().find(|g| (g.0, g.1) == key) {
            Some(g) => g.2.push(k),
            None => groups.push((key.0, key.1, vec![k])),
        }
    }
    let chunks: Vec<&[usize]> = groups.iter().flat_map(|g| g.2.chunks(CHUNK)).collect();
    // Each chunk looks at the cancellation flag before it starts (`run_many`).
    let done: Vec<Vec<(usize, RunResult)>> = chunks
        .par_iter()
        .map(|idx| {
            let m: Vec<&Model> = idx.iter().map(|&k| models[k]).collect();
            let c: Vec<&dyn Controller> = idx.iter().map(|&k| controllers[k]).collect();
            let st: Vec<State> = idx.iter().map(|&k| states[k].clone()).collect();
            let results = run_many(ctx, &m, &c, &st, settings)?;
            Ok(idx.iter().copied().zip(results).collect())
        })
        .collect::<Result<_, Error>>()?;
    let mut out: Vec<Option<RunResult>> = vec![None; jobs.len()];
    for (k, r) in done.into_iter().flatten() {
        out[k] = Some(r);
    }
    Ok(out.into_iter().map(|r| r.expect("every job ran")).collect())
}

/// `E(T) − E(0)` of a run (`E = K + U`), or NaN if it diverged.
pub(crate) fn delta_e(r: &RunResult) -> f64 {
    if r.divergence().is_some() {
        return f64::NAN;
    }
    r.energy.kinetic + r.energy.elastic - r.energy.initial
}

/// The first upward sign change of `values` on `grid` (`values[k] < 0 ≤ values[k+1]`, both
/// finite), as the bracketing pair of grid points.
pub(crate) fn first_upward_bracket(grid: &[f64], values: &[f64]) -> Option<(f64, f64)> {
    let k = values
        .windows(2)
        .position(|w| w[0].is_finite() && w[1].is_finite() && w[0] < 0.0 && w[1] >= 0.0)?;
    Some((grid[k], grid[k + 1]))
}

/// Evaluates `g` at `(index, midpoint)` pairs, all at once.
pub(crate) type Midpoints<'a> = dyn Fn(&[(usize, f64)]) -> Result<Vec<f64>, Error> + 'a;

/// Bisects every bracket `(a, b)` of `brackets` (`g(a) < 0 ≤ g(b)`) until it is at most `tol`
/// wide and returns its midpoint. `evaluate` takes the midpoints of every open bracket at once
/// (so that one call can run them all as one batch) and returns `g` at each.
pub(crate) fn bisect_all(
    brackets: &[Option<(f64, f64)>],
    tol: f64,
    evaluate: &Midpoints<'_>,
) -> Result<Vec<Option<f64>>, Error> {
    let mut open: Vec<Option<(f64, f64)>> = brackets.to_vec();
    loop {
        let mids: Vec<(usize, f64)> = open
            .iter()
            .enumerate()
            .filter_map(|(k, b)| {
                b.filter(|(a, b)| b - a > tol)
                    .map(|(a, b)| (k, 0.5 * (a + b)))
            })
            .collect();
        if mids.is_empty() {
            break;
        }
        let values = evaluate(&mids)?;
        for (&(k, m), g) in mids.iter().zip(values) {
            let (a, b) = open[k].expect("an open bracket");
            // A diverged midpoint (NaN) counts as ΔE ≥ 0: divergence means energy grew.
            open[k] = Some(if g < 0.0 { (m, b) } else { (a, m) });
        }
    }
    Ok(open
        .into_iter()
        .map(|b| b.map(|(a, b)| 0.5 * (a + b)))
        .collect())
}

/// Grid `0, step, 2·step, …` up to `max` (within rounding), each point `k · step`.
pub(crate) fn step_grid(step: f64, max: f64) -> Vec<f64> {
    let n = (max / step + 1e-9).floor() as usize;
    (0..=n).map(|k| k as f64 * step).collect()
}

/// Full width at half maximum of the highest peak of `y(x)`, its two edges interpolated
/// linearly between the grid points that straddle half the maximum. NaN if the curve does not
/// fall below half its maximum on both sides within the grid.
pub fn half_maximum_width(x: &[f64], y: &[f64]) -> f64 {
    let Some((k, &top)) = y.iter().enumerate().filter(|(_, v)| v.is_finite()).fold(
        None,
        |best: Option<(usize, &f64)>, (i, v)| match best {
            Some((_, b)) if *b >= *v => best,
            _ => Some((i, v)),
        },
    ) else {
        return f64::NAN;
    };
    let half = top / 2.0;
    let crossing = |i: usize, j: usize| -> f64 {
        // y[i] > half ≥ y[j]: the point between x[i] and x[j] where the line is at half.
        x[i] + (x[j] - x[i]) * (y[i] - half) / (y[i] - y[j])
    };
    let mut lo = k;
    while lo > 0 && y[lo - 1] > half {
        lo -= 1;
    }
    let mut hi = k;
    while hi + 1 < y.len() && y[hi + 1] > half {
        hi += 1;
    }
    if lo == 0 || hi + 1 == y.len() {
        return f64::NAN;
    }
    crossing(hi, hi + 1) - crossing(lo, lo - 1)
}

/// A table cell for a value that may be missing: empty for `None`, else the number as the CSV
/// writer spells numbers (shortest round-trip text, exponent form outside `[1e-5, 1e16)`).
pub(crate) fn cell(v: Option<f64>) -> String {
    match v {
        None => String::new(),
        Some(v) if v != 0.0 && v.is_finite() && !(1e-5..1e16).contains(&v.abs()) => {
            format!("{v:e}")
        }
        Some(v) => v.to_string(),
    }
}

/// Runs jobs that each have their own duration (`t_end`): those of one duration share
/// batches ([`run_jobs`]); results in input order.
pub(crate) fn run_jobs_timed(
    ctx: &Ctx<'_>,
    jobs: &[(Job, f64)],
    base: RunSettings,
) -> Result<Vec<RunResult>, Error> {
    let mut spans: Vec<u64> = jobs.iter().map(|(_, t)| t.to_bits()).collect();
    spans.sort_unstable();
    spans.dedup();
    let mut out: Vec<Option<RunResult>> = vec![None; jobs.len()];
    // Durations in increasing order; each group's runs are independent of the others'.
    let groups: Vec<(u64, Vec<usize>)> = spans
        .into_iter()
        .map(|s| {
            (
                s,
                (0..jobs.len())
                    .filter(|&k| jobs[k].1.to_bits() == s)
                    .collect(),
            )
        })
        .collect();
    let done: Vec<Vec<RunResult>> = groups
        .par_iter()
        .map(|(s, idx)| {
            let js: Vec<Job> = idx.iter().map(|&k| jobs[k].0.clone()).collect();
            run_jobs(
                ctx,
                &js,
                RunSettings {
                    t_end: f64::from_bits(*s),
                    ..base
                },
            )
        })
        .collect::<Result<_, Error>>()?;
    for ((_, idx), rs) in groups.iter().zip(done) {
        for (&k, r) in idx.iter().zip(rs) {
            out[k] = Some(r);
        }
    }
    Ok(out.into_iter().map(|r| r.expect("every job ran")).collect())
}

/// Whether a run sustains locomotion over its last part (`fig6b`): every node slides at some
/// sample, and the centre of mass advances more than a set distance.
#[derive(Debug, Clone)]
pub(crate) struct SustainWatch {
    slid: Vec<bool>,
    com_first: Option<f64>,
    com_last: f64,
}

impl SustainWatch {
    /// A watch over a body of `nodes` nodes; it sees every sample it is handed.
    pub fn new(nodes: usize) -> Self {
        SustainWatch {
            slid: vec![false; nodes],
            com_first: None,
            com_last: f64::NAN,
        }
    }

    /// Every node slid at some sample and the centre of mass advanced more than `advance`.
    pub fn sustained(&self, advance: f64) -> bool {
        self.slid.iter().all(|&s| s)
            && self
                .com_first
                .is_some_and(|first| self.com_last - first > advance)
    }

    /// How far the centre of mass advanced between the first and last samples.
    pub fn advance(&self) -> f64 {
        self.com_first
            .map_or(f64::NAN, |first| self.com_last - first)
    }
}

impl Observer for SustainWatch {
    fn record(&mut self, _: f64, x: &[f64], v: &[f64], _: &[f64]) {
        for (s, &vi) in self.slid.iter_mut().zip(v) {
            *s |= vi != 0.0;
        }
        let com = x.iter().sum::<f64>() / x.len() as f64;
        self.com_first.get_or_insert(com);
        self.com_last = com;
    }
}

/// Runs each job for `t_end` and reports whether it sustains locomotion over its last
/// `fraction` (every node sliding at some sample `sample` apart, the centre of mass advancing
/// more than `advance`), with the advance.
///
/// The first `1 − fraction` of each run, which needs no samples, goes through the batched
/// engine ([`run_jobs`]); a body that comes to rest there stays at rest (under feedback,
/// `u = 0` when no segment moves) and is not sustained. The last part runs on the one-body path
/// from the state the batch reached, with [`SustainWatch`] looking at every sample: the model
/// is autonomous (no drive), so the trajectory is bit for bit that of one uninterrupted run.
#[allow(clippy::too_many_arguments)]
pub(crate) fn sustained_runs(
    ctx: &Ctx<'_>,
    jobs: &[Job],
    scheme: Scheme,
    dt: f64,
    t_end: f64,
    fraction: f64,
    sample: f64,
    advance: f64,
) -> Result<Vec<(bool, f64)>, Error> {
    let record_every = ((sample / dt).round() as u64).max(1);
    let lead = t_end * (1.0 - fraction);
    let first: Vec<Option<State>> = if lead > 0.0 {
        let s = RunSettings {
            scheme,
            dt,
            t_end: lead,
            record_every: u64::MAX / 4,
            stop_at_rest: true,
            ..RunSettings::default()
        };
        run_jobs(ctx, jobs, s)?
            .into_iter()
            .map(|r| (r.termination == Termination::Completed).then_some(r.state))
            .collect()
    } else {
        jobs.iter().map(|j| Some(j.start.clone())).collect()
    };
    let tail = RunSettings {
        scheme,
        dt,
        t_end: t_end - lead,
        record_every,
        stop_at_rest: true,
        ..RunSettings::default()
    };
    (0..jobs.len())
        .into_par_iter()
        .map(|k| {
            let Some(state) = &first[k] else {
                return Ok((false, f64::NAN));
            };
            let job = &jobs[k];
            let start = State::new(&job.model, state.x.clone(), state.v.clone())?;
            let feedback = job.beta.map(PositiveFeedback::new).transpose()?;
            let controller: &dyn Controller = match &feedback {
                Some(f) => f,
                None => &Passive,
            };
            let mut watch = SustainWatch::new(job.model.nodes());
            // Sliced, so the cancellation flag is looked at throughout the run.
            let r = run_one(ctx, &job.model, controller, start, tail, &mut watch)?;
            let ok = r.termination == Termination::Completed && watch.sustained(advance);
            Ok((ok, watch.advance()))
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------
// Every claim under every reading.

/// A claim's verdict under one reading of the paper.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadingVerdict {
    /// The reading: the open choices and their values, by the names `--set` takes.
    pub reading: Vec<(String, String)>,
    /// Whether the claim holds under it.
    pub holds: bool,
    /// What was measured under it.
    pub measured: String,
}

/// The readings of a figure's claims: the overrides to evaluate them under, and whether the
/// figure is passive (no muscle acts: `ring-passive-link` is then the ring, bit for bit).
fn plan(id: &str, p: &crate::ReproduceParams) -> (Vec<Vec<(&'static str, String)>>, bool) {
    let links: Vec<String> = LINKS.iter().map(|t| t.name().to_string()).collect();
    let product = |axes: Vec<(&'static str, Vec<String>)>| {
        let mut out: Vec<Vec<(&'static str, String)>> = vec![vec![]];
        for (name, values) in axes {
            out = out
                .into_iter()
                .flat_map(|r| {
                    values.iter().map(move |v| {
                        let mut r = r.clone();
                        r.push((name, v.clone()));
                        r
                    })
                })
                .collect();
        }
        out
    };
    let nums = |l: &NumList| l.0.iter().map(|v| v.to_string()).collect::<Vec<_>>();
    let strs = |l: &[&str]| l.iter().map(|v| v.to_string()).collect::<Vec<_>>();
    match id {
        "fig4a" => (
            product(vec![
                ("link", links),
                ("gamma_fb", strs(&["0.4", "0.9"])),
                ("compression", strs(&["1", "2", "3"])),
            ]),
            true,
        ),
        "fig4c" => (
            product(vec![
                ("link", links),
                ("compression", strs(&["1", "2", "3"])),
            ]),
            true,
        ),
        "fig5a" => (product(vec![("link", links)]), true),
        // The rigid link at every amplitude of Fig. 5C, the spring ring at the figure's own
        // (each reading is a whole frequency sweep; Fig. 5C has the ring's widths at every F).
        "fig5b" => {
            let mut r = product(vec![
                ("link", strs(&["rigid"])),
                ("fig5_amplitude", nums(&p.fig5c_amplitudes)),
            ]);
            r.push(vec![
                ("link", "ring".into()),
                ("fig5_amplitude", p.fig5_amplitude.to_string()),
            ]);
            (r, true)
        }
        "fig6" => (
            product(vec![
                ("link", links),
                ("compression", nums(&p.fig6b_compressions)),
                ("fig6_gain", strs(&["literal", "tuned"])),
            ]),
            false,
        ),
        "fig7a" => (
            product(vec![
                ("link", links),
                ("gamma_fb", nums(&p.fig7c_gamma_fb)),
                ("compression", nums(&p.fig7c_compressions)),
                ("fig7_window", nums(&p.fig7c_windows)),
            ]),
            false,
        ),
        "fig7b" => (product(vec![("link", links)]), false),
        "convergence" => (
            product(vec![("ledger_norm", strs(&["e0+work", "e0"]))]),
            false,
        ),
        _ => (vec![vec![]], true),
    }
}

/// Computes a figure's claims under some parameters.
type ClaimsFn<'a> = dyn Fn(&Ctx<'_>) -> Result<Vec<crate::Claim>, Error> + Sync + 'a;

/// Regenerates a figure with `f` and evaluates its claims under every reading of its plan,
/// honouring the cancellation flag of `ctx` throughout.
pub(crate) fn with_readings(
    f: crate::registry::FigureFn,
    ctx: &Ctx<'_>,
) -> Result<crate::Figure, Error> {
    let mut fig = f(ctx)?;
    // Fig. 5B's claim needs only its ζ = 0.05 curves, not the figure's six.
    let claims: Box<ClaimsFn<'_>> = match fig.id.as_str() {
        "fig5b" => Box::new(crate::figures::fig5::fig5b_claims),
        _ => Box::new(move |c: &Ctx<'_>| Ok(f(c)?.claims)),
    };
    attach(&mut fig, ctx, &*claims)?;
    Ok(fig)
}

/// The figure's claims recomputed under `ctx.p` (remembered: readings of different claims, and
/// a reading equal to another, share one run; a cancelled computation is not remembered).
fn claims_under(id: &str, f: &ClaimsFn<'_>, ctx: &Ctx<'_>) -> Result<Vec<crate::Claim>, Error> {
    let key = format!("claims {id} {:?}", ctx.p);
    if let Some(c) = ctx.recall::<Vec<crate::Claim>>(&key) {
        return Ok(c);
    }
    let claims = f(ctx)?;
    ctx.remember(key, claims.clone());
    Ok(claims)
}

/// Work that lets many readings share batches, done before they are evaluated one by one.
fn prefetch(id: &str, ctx: &Ctx<'_>, readings: &[crate::ReproduceParams]) -> Result<(), Error> {
    use crate::figures::{fig5, fig6, fig7, fig7c};
    // Readings of one search (scheme, grid) share one batch.
    let by_search = |f: &dyn Fn(&crate::ReproduceParams) -> Vec<fig7c::EnergyReading>| {
        let mut groups: Vec<(fig7c::RootSearch, Vec<fig7c::EnergyReading>)> = Vec::new();
        for r in readings {
            let search = fig7c::RootSearch::of(r);
            match groups.iter_mut().find(|g| g.0 == search) {
                Some(g) => g.1.extend(f(r)),
                None => groups.push((search, f(r))),
            }
        }
        groups
            .iter()
            .try_for_each(|(search, all)| fig7c::energy_change_roots(ctx, search, all).map(|_| ()))
    };
    match id {
        "fig7a" => by_search(&fig7::fig7a_readings)?,
        "fig6" => by_search(&|r| vec![fig6::fig6_tuning_reading(r)])?,
        "fig5b" => fig5::fig5b_prefetch(ctx, readings)?,
        _ => {}
    }
    Ok(())
}

/// One reading: its overrides, the parameters it is computed with, and whether those are an
/// alias (ring-passive-link computed as the ring).
type Case = (Vec<(&'static str, String)>, crate::ReproduceParams, bool);

/// Evaluates every claim of `fig` under every reading of its plan and attaches the verdicts.
fn attach(fig: &mut crate::Figure, ctx: &Ctx<'_>, f: &ClaimsFn<'_>) -> Result<(), Error> {
    if fig.claims.is_empty() {
        return Ok(());
    }
    let p = ctx.p;
    let (grid, passive) = plan(&fig.id, p);
    // Each reading's parameters, and those it is computed with (ring-passive-link is the ring
    // in a passive figure).
    let mut cases: Vec<Case> = Vec::new();
    for overrides in grid {
        let mut q = p.clone();
        let mut alias = false;
        for (name, value) in &overrides {
            let value = if passive && *name == "link" && value == "ring-passive-link" {
                alias = true;
                "ring"
            } else {
                value.as_str()
            };
            q.set(name, value)?;
        }
        // Every reading but the default is one of a grid of many: it runs in the figures'
        // fixed-step scheme (semi-implicit Euler when the figures themselves run exact).
        if q != *p {
            q.scheme = grid_scheme(q.scheme);
        }
        // A reading built from valid parameters can still clash with them (a list value
        // against another parameter): refuse it as the parameter error it is.
        q.validate()?;
        cases.push((overrides, q, alias));
    }
    let distinct: Vec<crate::ReproduceParams> = cases.iter().map(|c| c.1.clone()).collect();
    prefetch(&fig.id, ctx, &distinct)?;
    let default_claims = fig.claims.clone();
    ctx.remember(format!("claims {} {p:?}", fig.id), default_claims);
    let under: Vec<Vec<crate::Claim>> = cases
        .iter()
        .map(|(_, q, _)| claims_under(&fig.id, f, &ctx.with_params(q)))
        .collect::<Result<_, Error>>()?;
    for claim in &mut fig.claims {
        claim.readings = cases
            .iter()
            .zip(&under)
            .map(|((overrides, _, alias), claims)| {
                let c = claims
                    .iter()
                    .find(|c| c.id == claim.id)
                    .expect("a figure makes the same claims under every reading");
                ReadingVerdict {
                    reading: overrides
                        .iter()
                        .map(|(n, v)| (n.to_string(), v.clone()))
                        .collect(),
                    holds: c.holds,
                    measured: if *alias {
                        format!(
                            "the same bits as ring (no muscle acts in this passive figure): {}",
                            c.measured
                        )
                    } else if overrides.is_empty() {
                        format!(
                            "no open choice of the paper enters this claim: {}",
                            c.measured
                        )
                    } else {
                        c.measured.clone()
                    },
                }
            })
            .collect();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_maximum_width_of_a_triangle_is_interpolated_exactly() {
        // A triangle of height 2 on [−1, 1], its apex on the grid: width at half maximum
        // exactly 1, though the edges ±0.5 fall between grid points.
        let x: Vec<f64> = (0..=12).map(|k| -1.2 + 0.2 * k as f64).collect();
        let y: Vec<f64> = x.iter().map(|&v| (2.0 - 2.0 * v.abs()).max(0.0)).collect();
        assert!((half_maximum_width(&x, &y) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn half_maximum_width_is_nan_when_the_peak_is_cut_off() {
        let x = [0.0, 1.0, 2.0];
        assert!(half_maximum_width(&x, &[3.0, 2.0, 1.0]).is_nan());
    }

    #[test]
    fn bisection_brackets_the_root_to_the_tolerance() {
        let g = |b: f64| b * b - 0.02;
        let grid = step_grid(0.01, 0.3);
        let values: Vec<f64> = grid.iter().map(|&b| g(b)).collect();
        let bracket = first_upward_bracket(&grid, &values);
        let roots = bisect_all(&[bracket, None], 1e-4, &|mids| {
            Ok(mids.iter().map(|&(_, m)| g(m)).collect())
        })
        .unwrap();
        assert!((roots[0].unwrap() - 0.02_f64.sqrt()).abs() <= 0.5e-4);
        assert_eq!(roots[1], None);
    }

    #[test]
    fn step_grid_is_whole_multiples_of_the_step() {
        let g = step_grid(0.005, 0.3);
        assert_eq!(g.len(), 61);
        assert_eq!(g[60], 60.0 * 0.005);
    }

    /// Runs a job on the one-body path, recording every tenth step.
    fn trajectory(job: &Job, t_end: f64) -> larvamech::Trajectory {
        let mut tr = larvamech::Trajectory::new(&job.model);
        let feedback = job.beta.map(|b| PositiveFeedback::new(b).unwrap());
        let controller: &dyn Controller = match &feedback {
            Some(f) => f,
            None => &Passive,
        };
        let s = RunSettings {
            t_end,
            record_every: 10,
            ..RunSettings::default()
        };
        larvamech::run(&job.model, controller, job.start.clone(), s, &mut tr).unwrap();
        tr
    }

    #[test]
    fn the_rigid_link_moves_tail_and_head_as_one_in_every_sensitivity_figure() {
        let p = crate::ReproduceParams::default();
        let jobs = [
            // Fig. 5C (and 5B's claim): driven on the tail alone.
            crate::figures::fig5c::driven(
                Topology::Rigid,
                crate::common::friction(0.4, 0.1),
                0.05,
                5.0,
                crate::figures::fig5c::lowest_mode(Topology::Rigid).unwrap(),
            ),
            // Fig. 6B.
            crate::figures::fig6b::fig6b_job(&p, Topology::Rigid, 2.0, 0.1),
            // Figs. 6, 7A and 7C.
            crate::figures::fig7c::EnergyReading {
                link: Topology::Rigid,
                d: f64::INFINITY,
                gamma_fb: 0.9,
                compression: 1.5,
                window: 40.0,
            }
            .job(0.2),
        ];
        for job in &jobs {
            let tr = trajectory(job, 30.0);
            let mut moved = false;
            for k in 0..tr.len() {
                let v = tr.v_at(k);
                assert_eq!(
                    v[0], v[10],
                    "tail and head velocities differ at t = {}",
                    tr.t[k]
                );
                moved |= v[0] != 0.0;
            }
            assert!(moved, "the pair never moved: the test would prove nothing");
        }
    }

    #[test]
    fn number_lists_round_trip() {
        let l: NumList = "0.9, 1.2,2".parse().unwrap();
        assert_eq!(l.0, vec![0.9, 1.2, 2.0]);
        assert_eq!(l.to_string().parse::<NumList>().unwrap(), l);
        assert!("1,,2".parse::<NumList>().is_err());
    }
}
