//! Normal modes of the frictionless, undamped body (docs/model.md §5).
//!
//! The free nodes' motion obeys `M q̈ = -K q` with `K = Pᵀ D2 P` and `M = Pᵀ P`, where `P` maps
//! the free coordinates to node displacements: one coordinate per free node, pinned nodes
//! removed, and in `rigid` one shared coordinate (of mass 2) for head and tail. The modes solve
//! `K φ = ω² M φ`, computed as the symmetric eigenproblem of `M^{-1/2} K M^{-1/2}`.
//!
//! For the ring `ω_k = 2 sin(π k / N)`; for the open chain `ω_k = 2 sin(π k / (2N))`,
//! `k = 0 … N-1`.

use super::Model;
use nalgebra::{DMatrix, SymmetricEigen};

/// Angular frequencies and shapes of the normal modes, ascending in frequency.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct NormalModes {
    /// Angular frequencies `ω_k ≥ 0`, ascending (zero modes included).
    pub omega: Vec<f64>,
    /// `shapes[k]` is mode `k` as a displacement of every node (`N` entries, zero on pinned
    /// nodes, equal on a rigid head–tail pair), of unit length (`Σ φ_i² = 1`, the mass norm with
    /// unit node masses), signed so that its largest entry is positive.
    pub shapes: Vec<Vec<f64>>,
}

/// The normal modes of `model` (its friction, damping, muscles and drives play no part).
///
/// A body with no free node (every node pinned) has no mode: both lists are empty.
pub fn normal_modes(model: &Model) -> NormalModes {
    let n = model.nodes();
    // Column c of P: the nodes that coordinate c moves.
    let mut columns: Vec<Vec<usize>> = Vec::new();
    let pair = model.rigid_pair();
    for i in 0..n {
        if model.is_pinned(i) {
            continue;
        }
        match pair {
            Some((p, q)) if i == p => columns.push(vec![p, q]),
            Some((_, q)) if i == q => {}
            _ => columns.push(vec![i]),
        }
    }
    let r = columns.len();
    if r == 0 {
        return NormalModes {
            omega: Vec::new(),
            shapes: Vec::new(),
        };
    }
    let mut p = DMatrix::<f64>::zeros(n, r);
    for (c, nodes) in columns.iter().enumerate() {
        for &i in nodes {
            p[(i, c)] = 1.0;
        }
    }
    let k = p.transpose() * model.stiffness_matrix() * &p;
    // M is diagonal: the number of nodes each coordinate moves.
    let inv_sqrt_m: Vec<f64> = columns
        .iter()
        .map(|c| 1.0 / (c.len() as f64).sqrt())
        .collect();
    let l = DMatrix::from_fn(r, r, |a, b| inv_sqrt_m[a] * k[(a, b)] * inv_sqrt_m[b]);
    let eigen = SymmetricEigen::new(l);

    let mut order: Vec<usize> = (0..r).collect();
    order.sort_by(|&a, &b| eigen.eigenvalues[a].total_cmp(&eigen.eigenvalues[b]));
    // Rigid-body modes come out of the solver as eigenvalues of rounding size (~1e-16, whose
    // square root is a spurious ~1e-8); below 64 ε ‖K‖ an eigenvalue is a zero mode.
    let zero_level = 64.0
        * f64::EPSILON
        * eigen
            .eigenvalues
            .iter()
            .fold(0.0_f64, |m, &l| m.max(l.abs()));
    let mut omega = Vec::with_capacity(r);
    let mut shapes = Vec::with_capacity(r);
    for &m in &order {
        let lambda = eigen.eigenvalues[m];
        omega.push(if lambda.abs() <= zero_level {
            0.0
        } else {
            lambda.max(0.0).sqrt()
        });
        let y = eigen.eigenvectors.column(m);
        let mut phi = vec![0.0; n];
        for (c, nodes) in columns.iter().enumerate() {
            for &i in nodes {
                phi[i] = y[c] * inv_sqrt_m[c];
            }
        }
        let (largest, _) = phi
            .iter()
            .enumerate()
            .fold((0, 0.0_f64), |(bi, bv), (i, &v)| {
                if v.abs() > bv.abs() + 1e-12 {
                    (i, v)
                } else {
                    (bi, bv)
                }
            });
        let sign = if phi[largest] < 0.0 { -1.0 } else { 1.0 };
        // `+ 0.0` turns a negative zero into a positive one.
        phi.iter_mut().for_each(|v| *v = sign * *v + 0.0);
        shapes.push(phi);
    }
    NormalModes { omega, shapes }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{BodyParams, ModelParams, Topology};
    use approx::assert_abs_diff_eq;
    use std::f64::consts::PI;

    fn model(nodes: usize, topology: Topology, pinned: Vec<usize>) -> Model {
        Model::new(ModelParams {
            body: BodyParams {
                nodes,
                topology,
                pinned,
            },
            ..ModelParams::default()
        })
        .unwrap()
    }

    fn sorted(mut v: Vec<f64>) -> Vec<f64> {
        v.sort_by(f64::total_cmp);
        v
    }

    #[test]
    fn ring_frequencies_are_two_sin_pi_k_over_n() {
        for n in [3, 4, 11, 20] {
            let modes = normal_modes(&model(n, Topology::Ring, vec![]));
            let expected = sorted(
                (0..n)
                    .map(|k| 2.0 * (PI * k as f64 / n as f64).sin())
                    .collect(),
            );
            for (w, e) in modes.omega.iter().zip(&expected) {
                assert_abs_diff_eq!(w, e, epsilon = 1e-12);
            }
        }
    }

    #[test]
    fn open_chain_frequencies_are_two_sin_pi_k_over_2n() {
        for n in [2, 5, 11] {
            let modes = normal_modes(&model(n, Topology::Open, vec![]));
            for (k, w) in modes.omega.iter().enumerate() {
                assert_abs_diff_eq!(
                    *w,
                    2.0 * (PI * k as f64 / (2.0 * n as f64)).sin(),
                    epsilon = 1e-12
                );
            }
        }
    }

    #[test]
    fn shapes_solve_the_eigenproblem_and_respect_constraints() {
        for (topology, pinned) in [
            (Topology::Ring, vec![]),
            (Topology::Rigid, vec![]),
            (Topology::Open, vec![2]),
            (Topology::Ring, vec![0, 5]),
        ] {
            let m = model(7, topology, pinned);
            let d2 = m.stiffness_matrix();
            let modes = normal_modes(&m);
            for (w, phi) in modes.omega.iter().zip(&modes.shapes) {
                let norm: f64 = phi.iter().map(|v| v * v).sum();
                assert_abs_diff_eq!(norm, 1.0, epsilon = 1e-12);
                let kphi = &d2 * nalgebra::DVector::from_column_slice(phi);
                for i in 0..7 {
                    if m.is_pinned(i) {
                        assert_eq!(phi[i], 0.0);
                    }
                }
                if let Some((p, q)) = m.rigid_pair() {
                    assert_eq!(phi[p], phi[q]);
                    // The pair's coordinate feels the sum of both nodes' forces and has mass 2.
                    assert_abs_diff_eq!(kphi[p] + kphi[q], w * w * 2.0 * phi[p], epsilon = 1e-10);
                }
                for i in (0..7).filter(|&i| {
                    !m.is_pinned(i) && m.rigid_pair().is_none_or(|(p, q)| i != p && i != q)
                }) {
                    assert_abs_diff_eq!(kphi[i], w * w * phi[i], epsilon = 1e-10);
                }
            }
        }
    }

    #[test]
    fn one_free_node_on_a_pinned_spring_has_unit_frequency() {
        let modes = normal_modes(&model(2, Topology::Open, vec![0]));
        assert_eq!(modes.omega.len(), 1);
        assert_abs_diff_eq!(modes.omega[0], 1.0, epsilon = 1e-14);
        assert_eq!(modes.shapes[0], vec![0.0, 1.0]);
    }

    #[test]
    fn a_body_with_every_node_pinned_has_no_mode() {
        for topology in Topology::ALL {
            let modes = normal_modes(&model(4, topology, vec![0, 1, 2, 3]));
            assert!(
                modes.omega.is_empty() && modes.shapes.is_empty(),
                "{topology}"
            );
        }
    }

    #[test]
    fn rigid_ring_has_one_fewer_mode_and_a_zero_mode() {
        let modes = normal_modes(&model(11, Topology::Rigid, vec![]));
        assert_eq!(modes.omega.len(), 10);
        assert_abs_diff_eq!(modes.omega[0], 0.0, epsilon = 1e-7);
    }
}
