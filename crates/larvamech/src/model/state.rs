//! The state of a body: time, displacements and velocities.

use super::Model;
use crate::error::{Divergence, Field, ParamError, Quantity, check};

/// Time `t`, displacements `x` (from each node's rest position, `+x` forward) and velocities
/// `v = ẋ` of every node. A node is at rest when its velocity is exactly `0.0`: the stick rule
/// (docs/model.md §4) sets it so, which is what makes stuck nodes detectable.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct State {
    /// Time, in units of `t_c`. Default 0 (when read with serde).
    #[cfg_attr(feature = "serde", serde(default))]
    pub t: f64,
    /// Displacement of every node.
    pub x: Vec<f64>,
    /// Velocity of every node.
    pub v: Vec<f64>,
    /// The controller's memory ([`Controller::memory_len`](crate::Controller::memory_len)
    /// numbers; empty for a memoryless controller). A run started from a state whose memory is
    /// empty starts its controller from
    /// [`Controller::initial_memory`](crate::Controller::initial_memory).
    #[cfg_attr(feature = "serde", serde(default))]
    pub memory: Vec<f64>,
}

impl State {
    /// A state at `t = 0`, checked against `model`: `x` and `v` must have `N` finite entries,
    /// pinned nodes must have zero velocity, and in `rigid` head and tail must share one velocity.
    pub fn new(model: &Model, x: Vec<f64>, v: Vec<f64>) -> Result<State, ParamError> {
        let n = model.nodes();
        check(
            x.len() == n,
            Field::InitialX(None),
            format!("a list of {}", x.len()),
            &format!("must list {n} values, one per node"),
        )?;
        check(
            v.len() == n,
            Field::InitialV(None),
            format!("a list of {}", v.len()),
            &format!("must list {n} values, one per node"),
        )?;
        for (i, &xi) in x.iter().enumerate() {
            check(
                xi.is_finite(),
                Field::InitialX(Some(i)),
                xi,
                "must be finite",
            )?;
        }
        for (i, &vi) in v.iter().enumerate() {
            check(
                vi.is_finite(),
                Field::InitialV(Some(i)),
                vi,
                "must be finite",
            )?;
            if model.is_pinned(i) {
                check(
                    vi == 0.0,
                    Field::InitialV(Some(i)),
                    vi,
                    &format!("must be 0: node {i} is pinned"),
                )?;
            }
        }
        if let Some((tail, head)) = model.rigid_pair() {
            check(
                v[tail] == v[head],
                Field::InitialV(Some(head)),
                v[head],
                &format!(
                    "must equal initial.v[{tail}] = {}: the rigid topology moves head and tail as one body",
                    v[tail]
                ),
            )?;
        }
        Ok(State {
            t: 0.0,
            x,
            v,
            memory: Vec::new(),
        })
    }

    /// As [`State::new`], with `v` first made to obey the model's constraints: every pinned
    /// node's velocity set to `0` and, in `rigid`, the head given the tail's velocity (the two
    /// checks [`State::new`] makes on velocities; every other entry is left as it is).
    ///
    /// For states drawn or written without regard to the model (tests, stress runs, sweeps over
    /// topologies), so that the fix-up is done one way everywhere.
    pub fn fitted(model: &Model, x: Vec<f64>, mut v: Vec<f64>) -> Result<State, ParamError> {
        // Lengths are checked by `new`; fix up only what is there.
        for (vi, &pinned) in v.iter_mut().zip(model.pinned_mask()) {
            if pinned {
                *vi = 0.0;
            }
        }
        if let Some((tail, head)) = model.rigid_pair()
            && head < v.len()
        {
            v[head] = v[tail];
        }
        State::new(model, x, v)
    }

    /// The body at rest in its rest shape at `t = 0`.
    pub fn at_rest(model: &Model) -> State {
        let n = model.nodes();
        State {
            t: 0.0,
            x: vec![0.0; n],
            v: vec![0.0; n],
            memory: Vec::new(),
        }
    }

    /// Mean displacement (unit masses): the centre of mass relative to its rest position.
    pub fn centre_of_mass(&self) -> f64 {
        self.x.iter().sum::<f64>() / self.x.len() as f64
    }
}
/// The first non-finite position, else the first non-finite velocity, of the state at time `t`
/// (the first state that is not finite: a divergence is dated by it).
pub(crate) fn first_non_finite(t: f64, x: &[f64], v: &[f64]) -> Option<Divergence> {
    let bad = |xs: &[f64], quantity| {
        xs.iter()
            .position(|z| !z.is_finite())
            .map(|node| Divergence {
                t,
                node,
                quantity,
                value: xs[node],
            })
    };
    bad(x, Quantity::Position).or_else(|| bad(v, Quantity::Velocity))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ModelParams, Topology};

    /// `fitted` repairs exactly the two velocity constraints that `new` refuses, and nothing
    /// else.
    #[test]
    fn fitted_obeys_the_constraints_new_checks() {
        let mut p = ModelParams::default();
        p.body.topology = Topology::Rigid;
        p.body.pinned = vec![3];
        let model = Model::new(p).unwrap();
        let n = model.nodes();
        let x: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
        let v: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
        assert!(State::new(&model, x.clone(), v.clone()).is_err());
        let (tail, head) = model.rigid_pair().unwrap();
        let s = State::fitted(&model, x.clone(), v.clone()).unwrap();
        assert_eq!(s.x, x);
        assert_eq!(s.v[3], 0.0);
        assert_eq!(s.v[head], v[tail]);
        for i in (0..n).filter(|&i| i != 3 && i != head) {
            assert_eq!(s.v[i], v[i], "node {i} untouched");
        }
        // A state that already obeys them comes back unchanged.
        assert_eq!(State::fitted(&model, s.x.clone(), s.v.clone()).unwrap(), s);
        // Wrong lengths are still refused, not repaired.
        assert!(State::fitted(&model, x, vec![0.0; n - 1]).is_err());
    }
}
