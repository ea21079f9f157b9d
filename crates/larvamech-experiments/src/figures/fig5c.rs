//! Fig. 5C (ours): whether friction broadens the lowest resonance peak depends on how hard the
//! drive pushes against it — the paper's "lowers the peaks without broadening" (Fig. 5B) under
//! every drive amplitude `F`, for the rigid link and the spring ring (docs/model.md §6).
//!
//! For each link and amplitude: the mean power of `F cos(ωt)` on the tail over 100 cycles from
//! rest on 81 frequencies over `ω₁ ± 20 %` (ζ = 0.05) with and without friction, the width at
//! half maximum of each (edges interpolated linearly between grid points), and the damping
//! ratio `ζ_eq` at which the frictionless peak is as low as friction makes it, with its width:
//! friction that lowered the peak the way damping does would broaden it as much as `ζ_eq` does.

use crate::common::{Ctx, body, friction, param, series};
use crate::readings::{Job, grid_scheme, half_maximum_width, run_jobs_timed};
use crate::{Claim, Error, Figure, Panel, Table};
use larvamech::{Drive, FrictionParams, Model, ModelParams, RunSettings, Topology, normal_modes};

/// The links of Fig. 5C: the text's rigid link and the spring ring.
pub(crate) const RESONANCE_LINKS: [Topology; 2] = [Topology::Rigid, Topology::Ring];

/// Damping ratio of the Fig. 5B comparison.
const ZETA: f64 = 0.05;

/// The driven body of Fig. 5 (at rest, `F cos(ωt)` on the tail).
pub(crate) fn driven(
    link: Topology,
    f: FrictionParams,
    zeta: f64,
    amplitude: f64,
    omega: f64,
) -> Job {
    Job::new(
        ModelParams {
            body: body(11, link, vec![]),
            friction: f,
            zeta,
            drives: vec![Drive {
                nodes: vec![0],
                amplitude,
                omega,
                phase: 0.0,
            }],
            ..ModelParams::default()
        },
        None,
        vec![0.0; 11],
        vec![0.0; 11],
    )
}

/// The lowest non-zero normal-mode frequency of a body of this link.
pub(crate) fn lowest_mode(link: Topology) -> Result<f64, Error> {
    let model = Model::new(ModelParams {
        body: body(11, link, vec![]),
        ..ModelParams::default()
    })?;
    Ok(normal_modes(&model)
        .omega
        .into_iter()
        .filter(|&w| w > 1e-9)
        .fold(f64::INFINITY, f64::min))
}

/// One power evaluation: link, friction, ζ, amplitude, ω.
pub(crate) type Point = (Topology, FrictionParams, f64, f64, f64);

/// Mean drive power at every point, batched by duration; each point's value is remembered
/// (Figs. 5B and 5C and the readings of the Fig. 5B claim ask for the same points).
pub(crate) fn powers(ctx: &Ctx<'_>, points: &[Point]) -> Result<Vec<f64>, Error> {
    let p = ctx.p;
    let scheme = grid_scheme(p.scheme);
    let key = |&(link, f, zeta, a, w): &Point| {
        format!(
            "power {link} {f:?} {zeta:?} {a:?} {w:?} {:?} {:?} {scheme}",
            p.fig5_cycles, p.fig5_dt
        )
    };
    let mut out: Vec<Option<f64>> = points
        .iter()
        .map(|pt| ctx.recall::<f64>(&key(pt)))
        .collect();
    let missing: Vec<usize> = (0..points.len()).filter(|&k| out[k].is_none()).collect();
    let jobs: Vec<(Job, f64)> = missing
        .iter()
        .map(|&k| {
            let (link, f, zeta, a, w) = points[k];
            (
                driven(link, f, zeta, a, w),
                p.fig5_cycles * std::f64::consts::TAU / w,
            )
        })
        .collect();
    let base = RunSettings {
        scheme,
        dt: p.fig5_dt,
        record_every: u64::MAX / 4,
        stop_at_rest: false,
        ..RunSettings::default()
    };
    for (&k, r) in missing.iter().zip(run_jobs_timed(ctx, &jobs, base)?) {
        let power = r.energy.drive_work / r.state.t;
        ctx.remember(key(&points[k]), power);
        out[k] = Some(power);
    }
    Ok(out
        .into_iter()
        .map(|v| v.expect("every point ran"))
        .collect())
}

/// What Fig. 5C measures for one link and amplitude.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PeakWidths {
    pub link: Topology,
    pub amplitude: f64,
    pub width_frictionless: f64,
    pub width_friction: f64,
    pub peak_frictionless: f64,
    pub peak_friction: f64,
    pub zeta_equivalent: f64,
    pub width_equivalent: f64,
}

impl PeakWidths {
    /// Width with friction over width without.
    pub fn ratio(&self) -> f64 {
        self.width_friction / self.width_frictionless
    }
    /// The fraction of the frictionless peak height that friction removes.
    pub fn peak_drop(&self) -> f64 {
        1.0 - self.peak_friction / self.peak_frictionless
    }
}

/// The widths of the lowest-mode peak for every (link, amplitude), link slowest, with each
/// link's frequency grid and the curves (per link: the frictionless one at F = 1, then one with
/// friction per amplitude).
#[allow(clippy::type_complexity)]
pub(crate) fn peak_widths(
    ctx: &Ctx<'_>,
    links: &[Topology],
    amplitudes: &[f64],
) -> Result<(Vec<Vec<f64>>, Vec<Vec<f64>>, Vec<PeakWidths>), Error> {
    let p = ctx.p;
    let n = p.fig5c_points;
    let fric = friction(p.fig5b_gamma_fb, 0.1);
    let grids: Vec<Vec<f64>> = links
        .iter()
        .map(|&l| {
            let w1 = lowest_mode(l)?;
            Ok((0..n)
                .map(|k| w1 * (0.8 + 0.4 * k as f64 / (n - 1) as f64))
                .collect())
        })
        .collect::<Result<_, Error>>()?;
    // The frictionless body is linear: its power is F² times that at F = 1, its width the same
    // at every amplitude, so it is run once per link.
    let mut points: Vec<Point> = Vec::new();
    for (li, &l) in links.iter().enumerate() {
        for &w in &grids[li] {
            points.push((l, FrictionParams::none(), ZETA, 1.0, w));
            for &a in amplitudes {
                points.push((l, fric, ZETA, a, w));
            }
        }
    }
    let power = powers(ctx, &points)?;
    let per_w = amplitudes.len() + 1;
    let per_link = n * per_w;
    let curve = |li: usize, which: usize| -> Vec<f64> {
        (0..n)
            .map(|k| power[li * per_link + k * per_w + which])
            .collect()
    };
    let mut out = Vec::new();
    let mut curves = Vec::new();
    for (li, &l) in links.iter().enumerate() {
        let free = curve(li, 0);
        let width_free = half_maximum_width(&grids[li], &free);
        let top_free = free.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        curves.push(free.clone());
        for (ai, &a) in amplitudes.iter().enumerate() {
            let with = curve(li, ai + 1);
            out.push(PeakWidths {
                link: l,
                amplitude: a,
                width_frictionless: width_free,
                width_friction: half_maximum_width(&grids[li], &with),
                peak_frictionless: a * a * top_free,
                peak_friction: with.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
                zeta_equivalent: f64::NAN,
                width_equivalent: f64::NAN,
            });
            curves.push(with);
        }
    }
    equivalent_damping(ctx, links, &grids, &curves, amplitudes.len(), &mut out)?;
    Ok((grids, curves, out))
}

/// Fills in `ζ_eq`, the damping ratio at which the frictionless peak (at F = 1, scaled by F²)
/// is as high as the friction peak, by secant steps on `ln P_max` against `ln ζ` (nearly a
/// line: a damped mode's peak power goes as 1/ζ), then the width of its curve. `ζ_eq` is NaN
/// where the steps do not bring the peak within 0.1 % of the target (friction that stops the
/// drive altogether has no equivalent damping ratio below 10).
fn equivalent_damping(
    ctx: &Ctx<'_>,
    links: &[Topology],
    grids: &[Vec<f64>],
    curves: &[Vec<f64>],
    amplitudes: usize,
    out: &mut [PeakWidths],
) -> Result<(), Error> {
    let p = ctx.p;
    let n = grids[0].len();
    // The frictionless peak stays at the mode as ζ grows: look near the ζ = 0.05 maximum.
    let apex: Vec<usize> = (0..links.len())
        .map(|li| {
            let free = &curves[li * (amplitudes + 1)];
            (0..n).fold(0, |b, k| if free[k] > free[b] { k } else { b })
        })
        .collect();
    let near = |li: usize| apex[li].saturating_sub(4)..(apex[li] + 5).min(n);
    // Frictionless power at F = 1 for each (reading, ζ, grid index), batched.
    let at = |asks: &[(usize, f64, usize)]| -> Result<Vec<f64>, Error> {
        let points: Vec<Point> = asks
            .iter()
            .map(|&(r, z, k)| {
                let li = r / amplitudes;
                (links[li], FrictionParams::none(), z, 1.0, grids[li][k])
            })
            .collect();
        powers(ctx, &points)
    };
    let peak_at = |zetas: &[(usize, f64)]| -> Result<Vec<f64>, Error> {
        let asks: Vec<(usize, f64, usize)> = zetas
            .iter()
            .flat_map(|&(r, z)| near(r / amplitudes).map(move |k| (r, z, k)))
            .collect();
        let power = at(&asks)?;
        let mut from = 0;
        Ok(zetas
            .iter()
            .map(|&(r, _)| {
                let m = near(r / amplitudes).len();
                let top = power[from..from + m]
                    .iter()
                    .cloned()
                    .fold(f64::NEG_INFINITY, f64::max);
                from += m;
                top
            })
            .collect())
    };
    // Targets at F = 1: the friction peak over F².
    let target: Vec<f64> = out
        .iter()
        .map(|w| (w.peak_friction / (w.amplitude * w.amplitude)).ln())
        .collect();
    let base: Vec<f64> = out
        .iter()
        .map(|w| (w.peak_frictionless / (w.amplitude * w.amplitude)).ln())
        .collect();
    let (lo, hi) = (1e-3_f64.ln(), 10.0_f64.ln());
    // Secant on ln ζ from ζ = 0.05 and the 1/ζ guess; each reading's steps depend on its own
    // values only.
    let mut prev: Vec<(f64, f64)> = (0..out.len()).map(|r| (ZETA.ln(), base[r])).collect();
    let mut cur: Vec<f64> = (0..out.len())
        .map(|r| (ZETA.ln() + (base[r] - target[r])).clamp(lo, hi))
        .collect();
    let mut found: Vec<Option<f64>> = vec![None; out.len()];
    let mut open: Vec<bool> = target.iter().map(|t| t.is_finite()).collect();
    for _ in 0..p.fig5c_secant_steps {
        let ask: Vec<(usize, f64)> = (0..out.len())
            .filter(|&r| open[r])
            .map(|r| (r, cur[r].exp()))
            .collect();
        if ask.is_empty() {
            break;
        }
        let got = peak_at(&ask)?;
        for (&(r, z), g) in ask.iter().zip(got) {
            let lg = g.ln();
            if (lg - target[r]).abs() < 1e-3 {
                found[r] = Some(z);
                open[r] = false;
                continue;
            }
            let (z0, l0) = prev[r];
            let slope = (lg - l0) / (cur[r] - z0);
            prev[r] = (cur[r], lg);
            // The peak falls as ζ grows; a step the wrong way is replaced by the 1/ζ guess.
            let slope = if slope.is_finite() && slope < 0.0 {
                slope
            } else {
                -1.0
            };
            cur[r] = (cur[r] + ((target[r] - lg) / slope).clamp(-1.0, 1.0)).clamp(lo, hi);
        }
    }
    // The width of each equivalent curve: walk out from the apex until the power is below half
    // its maximum on both sides (or the grid ends).
    let mut span: Vec<(usize, usize)> = (0..out.len())
        .map(|r| {
            let k = near(r / amplitudes);
            (k.start, k.end - 1)
        })
        .collect();
    let mut done: Vec<bool> = found.iter().map(|f| f.is_none()).collect();
    let mut curve: Vec<Vec<f64>> = vec![Vec::new(); out.len()];
    loop {
        let asks: Vec<(usize, f64, usize)> = (0..out.len())
            .filter(|&r| !done[r])
            .flat_map(|r| {
                let z = found[r].expect("a found ratio");
                (span[r].0..=span[r].1).map(move |k| (r, z, k))
            })
            .collect();
        if asks.is_empty() {
            break;
        }
        let power = at(&asks)?;
        let mut from = 0;
        for r in 0..out.len() {
            if done[r] {
                continue;
            }
            let (a, b) = span[r];
            let y = power[from..from + (b - a + 1)].to_vec();
            from += b - a + 1;
            let top = y.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let (left_low, right_low) = (y[0] < top / 2.0, y[b - a] < top / 2.0);
            if (left_low || a == 0) && (right_low || b + 1 == n) {
                done[r] = true;
                curve[r] = y;
            } else {
                span[r] = (
                    if left_low { a } else { a.saturating_sub(4) },
                    if right_low { b } else { (b + 4).min(n - 1) },
                );
            }
        }
    }
    for (r, w) in out.iter_mut().enumerate() {
        let Some(z) = found[r] else { continue };
        let li = r / amplitudes;
        let (a, b) = span[r];
        w.zeta_equivalent = z;
        w.width_equivalent = half_maximum_width(&grids[li][a..=b], &curve[r]);
    }
    Ok(())
}

pub(crate) fn fig5c(ctx: &Ctx<'_>) -> Result<Figure, Error> {
    let p = ctx.p;
    let amps = &p.fig5c_amplitudes.0;
    let (_, _, widths) = peak_widths(ctx, &RESONANCE_LINKS, amps)?;
    let names: Vec<String> = widths.iter().map(|w| w.link.name().to_string()).collect();
    let main = Table {
        name: "fig5c_widths".into(),
        columns: [
            "topology",
            "amplitude",
            "width_frictionless",
            "width_friction",
            "ratio",
            "peak_drop",
        ]
        .map(String::from)
        .to_vec(),
        rows: widths
            .iter()
            .map(|w| {
                vec![
                    f64::NAN,
                    w.amplitude,
                    w.width_frictionless,
                    w.width_friction,
                    w.ratio(),
                    w.peak_drop(),
                ]
            })
            .collect(),
        text: vec![(0, names.clone())],
    };
    let equivalent = Table {
        name: "fig5c_equivalent_damping".into(),
        columns: [
            "topology",
            "amplitude",
            "zeta_equivalent",
            "width_equivalent",
        ]
        .map(String::from)
        .to_vec(),
        rows: widths
            .iter()
            .map(|w| vec![f64::NAN, w.amplitude, w.zeta_equivalent, w.width_equivalent])
            .collect(),
        text: vec![(0, names)],
    };
    let by_link = |f: &dyn Fn(&PeakWidths) -> f64, label: &str| {
        RESONANCE_LINKS
            .iter()
            .map(|&l| {
                let rows: Vec<&PeakWidths> = widths.iter().filter(|w| w.link == l).collect();
                series(
                    format!("{}{label}", l.name()),
                    rows.iter().map(|w| w.amplitude).collect(),
                    rows.iter().map(|w| f(w)).collect(),
                )
            })
            .collect::<Vec<_>>()
    };
    let ratio_series = by_link(&|w| w.ratio(), "");
    let mut width_series = by_link(&|w| w.width_friction, ", friction");
    width_series.extend(by_link(&|w| w.width_frictionless, ", no friction"));
    width_series.extend(by_link(&|w| w.width_equivalent, ", no friction at ζ_eq"));
    let summary: Vec<String> = widths
        .iter()
        .map(|w| {
            format!(
                "{} F = {}: ratio {:.3}, peak drop {:.3}, ζ_eq {:.3} (width {:.4})",
                w.link.name(),
                w.amplitude,
                w.ratio(),
                w.peak_drop(),
                w.zeta_equivalent,
                w.width_equivalent
            )
        })
        .collect();
    let log_lines = |title: &str, y: &str, s: Vec<crate::Series>| Panel::Lines {
        title: title.into(),
        x_label: "drive amplitude F".into(),
        y_label: y.into(),
        series: s,
        x_bands: vec![],
        x_marks: vec![],
        log_y: false,
        log_x: true,
    };
    Ok(Figure {
        id: "fig5c".into(),
        title: "Friction's broadening of the lowest resonance peak against drive amplitude".into(),
        caption: format!(
            "Width at half maximum (edges interpolated linearly) of the lowest-mode peak of the mean power of F cos(ωt) on the tail, over {} cycles from rest on {} frequencies over ω₁ ± 20 %, ζ = {ZETA}, without friction and with γ = 0.9, γ_fb = {}, γ_ks = 0.1, against F ∈ {{{}}}, for the rigid link and the spring ring; and the width of the frictionless peak at the damping ratio ζ_eq that lowers it as much as friction does.",
            p.fig5_cycles, p.fig5c_points, p.fig5b_gamma_fb, p.fig5c_amplitudes
        ),
        comparison: format!("The paper does not state F. {}.", summary.join("; ")),
        parameters: vec![
            param("amplitude", &p.fig5c_amplitudes),
            param("links", "rigid, ring"),
            param("zeta", ZETA),
            param("frequencies", format!("{} over ω₁ ± 20 %", p.fig5c_points)),
            param("cycles", p.fig5_cycles),
            param("dt", p.fig5_dt),
            param("gamma_fb", p.fig5b_gamma_fb),
        ],
        panels: vec![
            log_lines(
                "Width with friction / width without",
                "width ratio",
                ratio_series,
            ),
            log_lines("Half-maximum widths", "width (1/t_c)", width_series),
        ],
        tables: vec![main, equivalent],
        claims: Vec::<Claim>::new(),
    })
}
