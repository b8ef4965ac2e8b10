//! The tendon (insertion mode `tendon`): a spring of stiffness `insertion.tendon_stiffness`,
//! shared evenly by the tendon-edge points, from each point to its slack position moved along
//! the line of action by the prescribed muscle–tendon length change. It pulls on the muscle
//! and never pushes (`tendon_extension`); a sliding insertion is pulled only along the line
//! of action.

use super::{ForceElement, StepMatrix};
use crate::mechanics::config::{InsertionMode, MechanicsConfig};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// The tendon spring on the tendon-edge points (inactive, k = 0, outside tendon mode).
#[derive(Debug, Clone)]
pub(crate) struct Tendon {
    /// Stiffness per point (N/m), 0 when off.
    k: f64,
    points: Vec<usize>,
    /// Slack positions of `points` at rest.
    rest: Vec<V3>,
    line_of_action: V3,
    sliding: bool,
    /// Where the slack positions are moved along the line of action (m·e).
    anchor: V3,
    /// What the tendon edge exerts on the tendon (N), from the last `add_forces`.
    pull: V3,
    /// The tendon's axial tension (N, ≥ 0), from the last `add_forces`.
    tension: f64,
}

impl Tendon {
    /// The tendon on the insertion's tendon-edge `points` (rest positions `rest_x`).
    pub(crate) fn new(
        config: &MechanicsConfig,
        points: &[usize],
        rest_x: &[V3],
        line_of_action: V3,
    ) -> Self {
        let k = if config.insertion.mode == InsertionMode::Tendon {
            config.insertion.tendon_stiffness / points.len() as f64
        } else {
            0.0
        };
        Self {
            k,
            points: points.to_vec(),
            rest: points.iter().map(|&p| rest_x[p]).collect(),
            line_of_action,
            sliding: config.insertion.sliding,
            anchor: V3::zeros(),
            pull: V3::zeros(),
            tension: 0.0,
        }
    }

    /// Whether the tendon acts (tendon mode).
    pub(crate) fn active(&self) -> bool {
        self.k > 0.0
    }
    /// Moves the slack positions to rest + `offset` (m) along the line of action.
    pub(crate) fn set_offset(&mut self, offset: f64) {
        self.anchor = self.line_of_action * offset;
    }
    /// What the tendon edge exerts on the tendon (N).
    pub(crate) fn pull(&self) -> V3 {
        self.pull
    }
    /// Axial tension (N, ≥ 0): Σ k·max(stretch, 0), summed axially (projecting the pull would
    /// add the rounding of its sideways parts).
    pub(crate) fn tension(&self) -> f64 {
        self.tension
    }
}

impl ForceElement for Tendon {
    fn add_forces(&mut self, x: &[V3], _v: &[V3], force: &mut [V3], energy: &mut f64) {
        if !self.active() {
            return;
        }
        let e = self.line_of_action;
        let anchor = self.anchor;
        self.pull = V3::zeros();
        self.tension = 0.0;
        for (&p, rest) in self.points.iter().zip(&self.rest) {
            let offset = x[p] - (rest + anchor);
            // a sliding insertion is pulled only along the line of action
            let d = if self.sliding {
                e * offset.dot(&e).min(0.0)
            } else {
                tendon_extension(offset, e)
            };
            force[p] -= d * self.k;
            self.pull += d * self.k;
            // the stretch along the line of action; a slack point adds exactly 0
            self.tension += self.k * (-offset.dot(&e)).max(0.0);
            *energy += 0.5 * self.k * d.norm_squared();
        }
    }

    /// Its stiffness on each tendon point's diagonal.
    fn add_to_step_matrix(&self, matrix: &mut StepMatrix) {
        if self.active() {
            for &p in &self.points {
                matrix.diagonal(p, self.k);
            }
        }
    }
}

/// The part of a tendon point's offset `d` from its slack position that the tendon resists:
/// all of it sideways (the tendon edge is guided), but along the line of action `e` only when
/// the tendon is stretched (the point proximal of its slack position). A tendon can pull on
/// the muscle, never push it.
pub(crate) fn tendon_extension(d: V3, e: V3) -> V3 {
    d - e * d.dot(&e).max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tendon_pulls_but_never_pushes() {
        let e = V3::new(0.0, 0.0, -1.0);
        // the tendon edge proximal of its slack position (stretched tendon): all of it resisted
        let stretched = V3::new(1e-3, 0.0, 2e-3);
        assert_eq!(tendon_extension(stretched, e), stretched);
        // distal of it (slack): only the sideways part
        let slack = V3::new(1e-3, -2e-3, -3e-3);
        assert_eq!(tendon_extension(slack, e), V3::new(1e-3, -2e-3, 0.0));
    }
}
