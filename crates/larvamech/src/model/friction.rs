//! The friction table of docs/model.md §2 (paper Eq. 5), asymmetric Coulomb friction with
//! stiction, as a value of the model.

use super::FrictionParams;
use crate::laws::{self, Band};

/// Friction of the denticle bands with its four thresholds precomputed: the table of
/// docs/model.md §2 as a value. The table itself is `crate::laws::friction`, which every
/// integrator calls; [`Friction::force`] asks it too.
///
/// Positive `x` is forward. Backward sliding is resisted by the static limit `γ` and the kinetic
/// force `γ_ks γ`; forward sliding by `γ_fb γ` and `γ_fb γ_ks γ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    params: FrictionParams,
    band: Band<f64>,
}

/// What the friction table says of one node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionForce {
    /// The friction force `G_i`.
    pub force: f64,
    /// Whether the node is at rest and held by static friction (`ẋ_i = 0` and
    /// `-γ ≤ F_i ≤ γ_fb γ`); then `force = -F_i`.
    pub stuck: bool,
}

impl Friction {
    /// Friction with the given (already validated) parameters.
    pub(crate) fn new(params: FrictionParams) -> Self {
        Friction {
            params,
            band: Band::of(params),
        }
    }

    /// The four numbers of the table, for the laws.
    pub(crate) fn band(&self) -> &Band<f64> {
        &self.band
    }

    /// The parameters `γ, γ_fb, γ_ks`.
    pub fn params(&self) -> FrictionParams {
        self.params
    }

    /// Whether there is any friction (`γ > 0`).
    pub fn is_active(&self) -> bool {
        self.params.gamma > 0.0
    }

    /// The band of non-friction forces a resting node withstands: `[-γ, γ_fb γ]`.
    pub fn static_band(&self) -> (f64, f64) {
        (self.band.neg_backward_static, self.band.forward_static)
    }

    /// Kinetic friction while sliding with velocity sign `forward` (`true`: `ẋ > 0`).
    #[inline]
    pub fn kinetic(&self, forward: bool) -> f64 {
        if forward {
            self.band.neg_forward_kinetic
        } else {
            self.band.backward_kinetic
        }
    }

    /// The friction table: `G_i` for a node of velocity `v` under non-friction force `f`.
    ///
    /// | state | `G_i` |
    /// |---|---|
    /// | `v > 0`, or `v = 0` and `f > γ_fb γ` | `-γ_fb γ_ks γ` |
    /// | `v < 0`, or `v = 0` and `f < -γ` | `+γ_ks γ` |
    /// | `v = 0` and `-γ ≤ f ≤ γ_fb γ` | `-f` (stuck) |
    #[inline]
    pub fn force(&self, v: f64, f: f64) -> FrictionForce {
        let fr = laws::friction(&self.band, &laws::motion(v), f);
        let slide = |force| FrictionForce {
            force,
            stuck: false,
        };
        if fr.forward {
            slide(self.kinetic(true))
        } else if fr.backward {
            slide(self.kinetic(false))
        } else {
            FrictionForce {
                force: -f,
                stuck: true,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Friction {
        Friction::new(FrictionParams {
            gamma: 0.9,
            gamma_fb: 0.4,
            gamma_ks: 0.1,
        })
    }

    #[test]
    fn sliding_nodes_feel_kinetic_friction_against_their_motion() {
        let fr = paper();
        assert_eq!(fr.force(1.0, 100.0).force, -0.4 * 0.1 * 0.9);
        assert_eq!(fr.force(-1.0, -100.0).force, 0.1 * 0.9);
        assert!(!fr.force(1e-300, 0.0).stuck);
    }

    #[test]
    fn resting_node_is_held_inside_the_band_and_breaks_away_outside() {
        let fr = paper();
        let (lo, hi) = fr.static_band();
        assert_eq!((lo, hi), (-0.9, 0.4 * 0.9));
        for f in [lo, 0.0, hi] {
            let g = fr.force(0.0, f);
            assert!(g.stuck);
            assert_eq!(g.force + f, 0.0);
        }
        let above = fr.force(0.0, hi + 1e-12);
        assert!(!above.stuck && above.force < 0.0);
        let below = fr.force(0.0, lo - 1e-12);
        assert!(!below.stuck && below.force > 0.0);
    }

    #[test]
    fn no_friction_holds_only_an_exactly_balanced_node() {
        let fr = Friction::new(FrictionParams::none());
        assert!(!fr.is_active());
        assert_eq!(fr.force(0.0, 1e-300).force, 0.0);
        assert!(!fr.force(0.0, 1e-300).stuck);
        assert!(fr.force(0.0, 0.0).stuck);
    }
}
