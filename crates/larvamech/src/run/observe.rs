//! Observers: what sees a run's samples. The integrators keep nothing but the running counts;
//! every recording a run does is an observer's.

use crate::model::Model;

/// Sees the state at every recorded sample. Observers do all the recording a run does; the
/// integrators themselves keep nothing but the running counts.
pub trait Observer {
    /// A sample at time `t`: displacements, velocities and the (clamped) muscle tensions acting
    /// at that state.
    fn record(&mut self, t: f64, x: &[f64], v: &[f64], u: &[f64]);
}

/// An observer that keeps nothing.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoRecord;

impl Observer for NoRecord {
    fn record(&mut self, _: f64, _: &[f64], _: &[f64], _: &[f64]) {}
}

/// An observer that keeps every sample in memory, row-major.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Trajectory {
    /// Node count.
    pub nodes: usize,
    /// Segment count.
    pub segments: usize,
    /// Sample times (`T`).
    pub t: Vec<f64>,
    /// Displacements, `T × N`, row-major.
    pub x: Vec<f64>,
    /// Velocities, `T × N`, row-major.
    pub v: Vec<f64>,
    /// Muscle tensions, `T × segments`, row-major.
    pub u: Vec<f64>,
}

impl Trajectory {
    /// An empty trajectory for `model`.
    pub fn new(model: &Model) -> Self {
        Trajectory {
            nodes: model.nodes(),
            segments: model.segments().len(),
            ..Self::default()
        }
    }
    /// Number of samples `T`.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether no sample was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Displacements of sample `k`.
    pub fn x_at(&self, k: usize) -> &[f64] {
        &self.x[k * self.nodes..(k + 1) * self.nodes]
    }
    /// Velocities of sample `k`.
    pub fn v_at(&self, k: usize) -> &[f64] {
        &self.v[k * self.nodes..(k + 1) * self.nodes]
    }
    /// Tensions of sample `k`.
    pub fn u_at(&self, k: usize) -> &[f64] {
        &self.u[k * self.segments..(k + 1) * self.segments]
    }
}

impl Observer for Trajectory {
    fn record(&mut self, t: f64, x: &[f64], v: &[f64], u: &[f64]) {
        self.t.push(t);
        self.x.extend_from_slice(x);
        self.v.extend_from_slice(v);
        self.u.extend_from_slice(u);
    }
}
