//! The friction table of MODEL.md §2 (paper Eq. 5): asymmetric Coulomb friction with stiction.

use crate::params::FrictionParams;

/// Friction of the denticle bands with its four thresholds precomputed.
///
/// Positive `x` is forward. Backward sliding is resisted by the static limit `γ` and the kinetic
/// force `γ_ks γ`; forward sliding by `γ_fb γ` and `γ_fb γ_ks γ`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    params: FrictionParams,
    /// Static limit against forward motion, `γ_fb γ`.
    forward_static: f64,
    /// Static limit against backward motion, `γ`.
    backward_static: f64,
    /// Kinetic friction while sliding forward, `γ_fb γ_ks γ` (acts backward).
    forward_kinetic: f64,
    /// Kinetic friction while sliding backward, `γ_ks γ` (acts forward).
    backward_kinetic: f64,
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
        let FrictionParams {
            gamma,
            gamma_fb,
            gamma_ks,
        } = params;
        Friction {
            params,
            forward_static: gamma_fb * gamma,
            backward_static: gamma,
            forward_kinetic: gamma_fb * gamma_ks * gamma,
            backward_kinetic: gamma_ks * gamma,
        }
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
        (-self.backward_static, self.forward_static)
    }

    /// Kinetic friction while sliding with velocity sign `forward` (`true`: `ẋ > 0`).
    #[inline]
    pub fn kinetic(&self, forward: bool) -> f64 {
        if forward {
            -self.forward_kinetic
        } else {
            self.backward_kinetic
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
        let slide = |force| FrictionForce {
            force,
            stuck: false,
        };
        if v > 0.0 {
            slide(-self.forward_kinetic)
        } else if v < 0.0 {
            slide(self.backward_kinetic)
        } else if f > self.forward_static {
            slide(-self.forward_kinetic)
        } else if f < -self.backward_static {
            slide(self.backward_kinetic)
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
