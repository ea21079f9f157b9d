//! The model and its parameters (docs/model.md §1–2).
//!
//! * `params.rs` — plain-data parameters, nondimensional ([`ModelParams`]) and dimensional;
//! * here — [`Model`], the body those parameters are validated into, and its [`Segment`]s;
//! * `friction.rs` — the friction table of a validated model, as a value ([`Friction`]);
//! * `state.rs` — [`State`], the time, displacements, velocities and controller memory;
//! * `modes.rs` — the normal modes of a body ([`normal_modes`]).

mod friction;
mod modes;
mod params;
mod state;

pub use friction::{Friction, FrictionForce};
pub use modes::{NormalModes, normal_modes};
pub use params::{
    BodyParams, DimensionalParams, Drive, FrictionParams, ModelParams, Nondimensional, Scales,
    Topology,
};
pub use state::State;
pub(crate) use state::first_non_finite;

use crate::error::{Field, ParamError, check};
use nalgebra::DMatrix;

/// The largest node count a model may have (the state of a million nodes is 16 MB; larger
/// counts are almost surely a typo).
pub const MAX_NODES: usize = 1_000_000;

/// A spring and a damper in parallel (and a muscle) between two nodes (docs/model.md §1).
///
/// Its strain is `s = x[head] - x[tail]` (negative = compressed). A muscle tension `u` pulls the
/// tail node forward and the head node backward.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Segment {
    /// Node on the segment's posterior side (`j`).
    pub tail: usize,
    /// Node on the segment's anterior side (`j + 1`, or `0` for the ring's head–tail link).
    pub head: usize,
}

/// A body whose every parameter has been checked (built by [`Model::new`]).
///
/// After construction nothing about a model can be invalid, so integrators never fail on it;
/// a run can only end early by a reported [`Divergence`](crate::Divergence).
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    params: ModelParams,
    segments: Vec<Segment>,
    pinned: Vec<bool>,
    friction: Friction,
}

impl Model {
    /// Validates `params` (docs/model.md §1–2) and builds the model.
    ///
    /// Refused: NaN or infinite values where not allowed, `ζ < 0`, `γ < 0`, `γ_fb ≤ 0`,
    /// `γ_ks ∉ [0, 1]`, `d < 0`, fewer nodes than the topology needs
    /// ([`Topology::min_nodes`]), pinned or driven node indices out of range or repeated.
    pub fn new(params: ModelParams) -> Result<Model, ParamError> {
        let n = params.body.nodes;
        let topology = params.body.topology;
        check(
            n >= topology.min_nodes(),
            Field::Nodes,
            n,
            &format!(
                "the {topology} topology needs at least {} nodes",
                topology.min_nodes()
            ),
        )?;
        check(
            n <= MAX_NODES,
            Field::Nodes,
            n,
            &format!("at most {MAX_NODES} nodes"),
        )?;
        params.friction.validate()?;
        check(
            params.zeta.is_finite() && params.zeta >= 0.0,
            Field::Zeta,
            params.zeta,
            "must be finite and >= 0",
        )?;
        check(
            params.muscle_limit >= 0.0,
            Field::MuscleLimit,
            params.muscle_limit,
            "must be >= 0 (omit it, or use infinity, for no saturation)",
        )?;
        let mut pinned = vec![false; n];
        for (k, &i) in params.body.pinned.iter().enumerate() {
            check(
                i < n,
                Field::Pinned(Some(k)),
                i,
                &format!("node indices run from 0 to {}", n - 1),
            )?;
            check(
                !pinned[i],
                Field::Pinned(Some(k)),
                i,
                "each node may be pinned once",
            )?;
            pinned[i] = true;
        }
        if topology == Topology::Rigid && (pinned[0] || pinned[n - 1]) {
            // Head and tail are one rigid body: pinning either pins both.
            pinned[0] = true;
            pinned[n - 1] = true;
        }
        for (index, drive) in params.drives.iter().enumerate() {
            validate_drive(index, drive, n)?;
        }
        let segments = (0..topology.segment_count(n))
            .map(|j| Segment {
                tail: j,
                head: (j + 1) % n,
            })
            .collect();
        Ok(Model {
            friction: Friction::new(params.friction),
            params,
            segments,
            pinned,
        })
    }

    /// The parameters this model was built from.
    pub fn params(&self) -> &ModelParams {
        &self.params
    }
    /// Node count `N`.
    pub fn nodes(&self) -> usize {
        self.params.body.nodes
    }
    /// Head–tail coupling.
    pub fn topology(&self) -> Topology {
        self.params.body.topology
    }
    /// The segments, segment `j` joining node `j` to node `j + 1` (mod `N` for the ring).
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }
    /// Whether node `i` is held at rest. In `rigid`, pinning head or tail pins both.
    pub fn is_pinned(&self, i: usize) -> bool {
        self.pinned[i]
    }
    /// The pinned flag of every node.
    pub fn pinned_mask(&self) -> &[bool] {
        &self.pinned
    }
    /// Damping ratio `ζ`.
    pub fn zeta(&self) -> f64 {
        self.params.zeta
    }
    /// The friction table.
    pub fn friction(&self) -> &Friction {
        &self.friction
    }
    /// Friction parameters `γ, γ_fb, γ_ks`.
    pub fn friction_params(&self) -> FrictionParams {
        self.params.friction
    }
    /// Muscle tension limit `d` (possibly infinite).
    pub fn muscle_limit(&self) -> f64 {
        self.params.muscle_limit
    }
    /// External drives.
    pub fn drives(&self) -> &[Drive] {
        &self.params.drives
    }
    /// The pair of nodes that move as one in `rigid` (tail, head), if any.
    pub fn rigid_pair(&self) -> Option<(usize, usize)> {
        (self.topology() == Topology::Rigid).then(|| (0, self.nodes() - 1))
    }

    /// Strains `s_j = x[head] - x[tail]` of every segment, written into `s`.
    pub fn strains_into(&self, x: &[f64], s: &mut [f64]) {
        for (sj, seg) in s.iter_mut().zip(&self.segments) {
            *sj = x[seg.head] - x[seg.tail];
        }
    }

    /// Strains of every segment.
    pub fn strains(&self, x: &[f64]) -> Vec<f64> {
        let mut s = vec![0.0; self.segments.len()];
        self.strains_into(x, &mut s);
        s
    }

    /// Kinetic energy `K = ½ Σ ẋ_i²` (unit masses; docs/model.md §3).
    pub fn kinetic_energy(&self, v: &[f64]) -> f64 {
        0.5 * v.iter().map(|v| v * v).sum::<f64>()
    }

    /// Elastic energy `U = ½ Σ s_j²` (docs/model.md §3).
    pub fn elastic_energy(&self, x: &[f64]) -> f64 {
        0.5 * self
            .segments
            .iter()
            .map(|seg| {
                let s = x[seg.head] - x[seg.tail];
                s * s
            })
            .sum::<f64>()
    }

    /// Clamps raw muscle commands into `[0, d]` (docs/model.md §2). A NaN command stays NaN, so
    /// that a diverging controller is caught by the run's finiteness check. A segment without a
    /// muscle (the link of [`Topology::RingPassiveLink`]) gets `0` whatever its command.
    #[inline]
    pub fn clamp_tensions(&self, u: &mut [f64]) {
        let d = self.params.muscle_limit;
        if self.topology() == Topology::RingPassiveLink
            && let Some(link) = u.get_mut(self.nodes() - 1)
        {
            *link = 0.0;
        }
        for uj in u {
            *uj = crate::laws::clamp(*uj, d);
        }
    }

    /// The stiffness matrix `D2 = Aᵀ A` (a graph Laplacian; docs/model.md §1), dense.
    pub fn stiffness_matrix(&self) -> DMatrix<f64> {
        let n = self.nodes();
        let mut d2 = DMatrix::zeros(n, n);
        for seg in &self.segments {
            let (a, b) = (seg.tail, seg.head);
            d2[(a, a)] += 1.0;
            d2[(b, b)] += 1.0;
            d2[(a, b)] -= 1.0;
            d2[(b, a)] -= 1.0;
        }
        d2
    }
}

fn validate_drive(index: usize, drive: &Drive, n: usize) -> Result<(), ParamError> {
    let field = |field| Field::Drive { index, field };
    check(
        !drive.nodes.is_empty(),
        field("nodes"),
        "[]",
        "a drive must act on at least one node",
    )?;
    let mut seen = vec![false; n];
    for &i in &drive.nodes {
        check(
            i < n,
            field("nodes"),
            i,
            &format!("node indices run from 0 to {}", n - 1),
        )?;
        check(
            !seen[i],
            field("nodes"),
            i,
            "each node may appear once per drive",
        )?;
        seen[i] = true;
    }
    check(
        drive.amplitude.is_finite(),
        field("amplitude"),
        drive.amplitude,
        "must be finite",
    )?;
    check(
        drive.omega.is_finite() && drive.omega >= 0.0,
        field("omega"),
        drive.omega,
        "must be finite and >= 0",
    )?;
    check(
        drive.phase.is_finite(),
        field("phase"),
        drive.phase,
        "must be finite",
    )
}

#[cfg(test)]
mod tests {
    use super::BodyParams;
    use super::*;

    fn body(nodes: usize, topology: Topology) -> ModelParams {
        ModelParams {
            body: BodyParams {
                nodes,
                topology,
                pinned: vec![],
            },
            ..ModelParams::default()
        }
    }

    #[test]
    fn ring_stiffness_is_the_circulant_second_difference() {
        let m = Model::new(body(5, Topology::Ring)).unwrap();
        let d2 = m.stiffness_matrix();
        for i in 0..5 {
            assert_eq!(d2[(i, i)], 2.0);
            assert_eq!(d2[(i, (i + 1) % 5)], -1.0);
            assert_eq!(d2[(i, (i + 4) % 5)], -1.0);
            assert_eq!(d2.row(i).sum(), 0.0);
        }
    }

    #[test]
    fn open_and_rigid_have_no_head_tail_spring() {
        for t in [Topology::Open, Topology::Rigid] {
            let m = Model::new(body(4, t)).unwrap();
            assert_eq!(m.segments().len(), 3);
            assert_eq!(m.stiffness_matrix()[(0, 3)], 0.0);
        }
    }

    #[test]
    fn rejects_each_bad_field_by_name() {
        type Edit = Box<dyn Fn(&mut ModelParams)>;
        let cases: Vec<(Edit, &str)> = vec![
            (Box::new(|p| p.zeta = -0.1), "damping.zeta = -0.1"),
            (Box::new(|p| p.zeta = f64::NAN), "damping.zeta = NaN"),
            (Box::new(|p| p.zeta = f64::INFINITY), "damping.zeta = inf"),
            (Box::new(|p| p.friction.gamma = -1.0), "friction.gamma = -1"),
            (
                Box::new(|p| p.friction.gamma_fb = 0.0),
                "friction.gamma_fb = 0 is not allowed: must be finite and > 0",
            ),
            (
                Box::new(|p| p.friction.gamma_ks = 1.5),
                "friction.gamma_ks = 1.5 is not allowed: must lie in [0, 1]",
            ),
            (
                Box::new(|p| p.friction.gamma_ks = f64::NAN),
                "friction.gamma_ks = NaN",
            ),
            (Box::new(|p| p.muscle_limit = -0.1), "control.d = -0.1"),
            (Box::new(|p| p.muscle_limit = f64::NAN), "control.d = NaN"),
            (
                Box::new(|p| p.body.nodes = 2),
                "body.nodes = 2 is not allowed: the rigid topology needs at least 3 nodes",
            ),
            (
                Box::new(|p| p.body.pinned = vec![3, 11]),
                "body.pinned[1] = 11 is not allowed: node indices run from 0 to 10",
            ),
            (
                Box::new(|p| p.body.pinned = vec![3, 3]),
                "body.pinned[1] = 3",
            ),
            (
                Box::new(|p| {
                    p.drives = vec![Drive {
                        nodes: vec![0],
                        amplitude: 1.0,
                        omega: f64::NAN,
                        phase: 0.0,
                    }]
                }),
                "drive[0].omega = NaN",
            ),
            (
                Box::new(|p| {
                    p.drives = vec![Drive {
                        nodes: vec![12],
                        amplitude: 1.0,
                        omega: 1.0,
                        phase: 0.0,
                    }]
                }),
                "drive[0].nodes = 12",
            ),
        ];
        for (edit, expected) in cases {
            let mut p = ModelParams::default();
            edit(&mut p);
            let err = Model::new(p).unwrap_err().to_string();
            assert!(
                err.starts_with(expected),
                "`{err}` should start with `{expected}`"
            );
        }
    }

    #[test]
    fn infinite_muscle_limit_is_allowed_and_clamps_only_below() {
        let m = Model::new(ModelParams::default()).unwrap();
        let mut u = [-1.0, 0.5, 1e300, f64::NAN];
        m.clamp_tensions(&mut u);
        assert_eq!(&u[..3], &[0.0, 0.5, 1e300]);
        assert!(u[3].is_nan());
    }

    #[test]
    fn pinning_one_end_of_a_rigid_body_pins_both() {
        let mut p = body(5, Topology::Rigid);
        p.body.pinned = vec![4];
        let m = Model::new(p).unwrap();
        assert!(m.is_pinned(0) && m.is_pinned(4));
    }
}
