//! Measurements on trajectories and curves: sliding episodes, continuous locomotion, peaks and
//! their widths, the first root of a sampled function.

use crate::Error;
use larvamech::Trajectory;

/// The start time of every sliding episode of node `i` in a trajectory.
pub(crate) fn episode_starts(traj: &Trajectory, i: usize) -> Vec<f64> {
    let mut starts = Vec::new();
    let mut moving = false;
    for k in 0..traj.len() {
        let now = traj.v_at(k)[i] != 0.0;
        if now && !moving {
            starts.push(traj.t[k]);
        }
        moving = now;
    }
    starts
}

/// Continuous locomotion: in the last `fraction` of the run every node slides at some sample and
/// the centre of mass advances.
pub(crate) fn continuous(tr: &Trajectory, fraction: f64) -> bool {
    let Some(&t_end) = tr.t.last() else {
        return false;
    };
    let from =
        tr.t.iter()
            .position(|&t| t >= t_end * (1.0 - fraction))
            .unwrap_or(0);
    let last = tr.len() - 1;
    let com = |k: usize| tr.x_at(k).iter().sum::<f64>() / tr.nodes as f64;
    let all_move = (0..tr.nodes).all(|i| (from..tr.len()).any(|k| tr.v_at(k)[i] != 0.0));
    all_move && com(last) > com(from)
}

/// Local maxima of a curve, as (x, y).
pub(crate) fn peaks(x: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    (1..y.len() - 1)
        .filter(|&k| y[k] > y[k - 1] && y[k] >= y[k + 1])
        .map(|k| (x[k], y[k]))
        .collect()
}

/// Full width at half maximum of the highest peak (in x units).
pub(crate) fn fwhm(x: &[f64], y: &[f64]) -> f64 {
    let (k, &top) =
        y.iter().enumerate().fold(
            (0, &f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    let half = top / 2.0;
    let mut lo = k;
    while lo > 0 && y[lo] > half {
        lo -= 1;
    }
    let mut hi = k;
    while hi + 1 < y.len() && y[hi] > half {
        hi += 1;
    }
    x[hi] - x[lo]
}

/// The first zero of `g` on the grid, refined by bisection.
pub(crate) fn first_root(
    grid: &[f64],
    values: &[f64],
    g: &dyn Fn(f64) -> Result<f64, Error>,
) -> Result<Option<f64>, Error> {
    let k = values
        .windows(2)
        .position(|w| w[0].is_finite() && w[1].is_finite() && w[0] < 0.0 && w[1] >= 0.0);
    let Some(k) = k else {
        return Ok(None);
    };
    let (mut a, mut b) = (grid[k], grid[k + 1]);
    for _ in 0..40 {
        let m = 0.5 * (a + b);
        if g(m)? < 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    Ok(Some(0.5 * (a + b)))
}
