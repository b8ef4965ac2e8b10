//! Moment-arm model: joint angles → muscle–tendon length and velocity, tendon force → torques.
//!
//! Convention (OpenSim's): the moment arm is r = −∂L/∂θ. A positive moment arm shortens the
//! muscle–tendon unit as the angle grows, and a tension F ≥ 0 then produces a positive torque
//! τ = r(θ)·F about that joint. With r(θ) = Σ cₙ θⁿ and its antiderivative
//! R(θ) = Σ cₙ θⁿ⁺¹/(n+1):
//!
//! * L = L_rest − Σⱼ [Rⱼ(θⱼ) − Rⱼ(θ_ref,ⱼ)]
//! * dL/dt = −Σⱼ rⱼ(θⱼ) θ̇ⱼ
//! * τⱼ = rⱼ(θⱼ) F

use serde::{Deserialize, Serialize};

/// One joint the muscle crosses.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// let yaml = "joints:\n  - name: ankle\n    moment_arm: [0.05, -0.02]\n    valid_range: [-0.5, 0.5]\n";
/// let c = MechanicsConfig::from_yaml_str(yaml, "<memory>").unwrap();
/// let j = &c.joints[0];
/// // R(θ) is the antiderivative of r(θ): check it by a central difference
/// let (t, h) = (0.3, 1e-5);
/// let dr = (j.shortening_at(t + h) - j.shortening_at(t - h)) / (2.0 * h);
/// assert!((dr - j.moment_arm_at(t)).abs() < 1e-10);
/// assert_eq!(j.shortening_at(0.0), 0.0);
/// // a moment-arm coefficient over 1 m/radⁿ is refused, naming the joint and the coefficient
/// let bad = "joints:\n  - name: ankle\n    moment_arm: [5.0]\n";
/// assert_eq!(MechanicsConfig::from_yaml_str(bad, "<memory>").unwrap_err().field, "joints[0].moment_arm[0]");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointConfig {
    /// Joint name, matched against `sensor_msgs/JointState.name`.
    pub name: String,
    /// Polynomial coefficients of the moment arm r(θ) = c0 + c1 θ + … (m, θ in rad).
    pub moment_arm: Vec<f64>,
    /// Angle (rad) at which this joint leaves the muscle–tendon length at rest.
    #[serde(default)]
    pub reference_angle: f64,
    /// The angles `[min, max]` (rad) over which the moment-arm polynomial holds: the range it
    /// was fitted or measured over. The node rejects joint angles outside it (and outside its
    /// `kinematics.min_angle`/`max_angle`); `None` leaves only the node's range.
    #[serde(default)]
    pub valid_range: Option<[f64; 2]>,
}

impl JointConfig {
    /// Moment arm r(θ) (m), Horner's rule.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::JointConfig;
    /// let j = JointConfig { name: "ankle".into(), moment_arm: vec![0.05, -0.01], reference_angle: 0.0, valid_range: None };
    /// assert!((j.moment_arm_at(0.5) - 0.045).abs() < 1e-15);
    /// ```
    pub fn moment_arm_at(&self, angle: f64) -> f64 {
        self.moment_arm
            .iter()
            .rev()
            .fold(0.0, |acc, &c| acc * angle + c)
    }

    /// R(θ) = ∫₀^θ r: the shortening of the muscle–tendon unit from θ = 0 (m).
    pub fn shortening_at(&self, angle: f64) -> f64 {
        self.moment_arm
            .iter()
            .enumerate()
            .rev()
            .fold(0.0, |acc, (n, &c)| acc * angle + c / (n + 1) as f64)
            * angle
    }
}

/// The joints of one muscle and its rest length: the whole kinematic map.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{JointConfig, JointCoupling};
/// let ankle = JointConfig { name: "ankle".into(), moment_arm: vec![0.05], reference_angle: 0.0, valid_range: None };
/// let c = JointCoupling::new(vec![ankle], 0.30);
/// // 0.2 rad of plantarflexion shortens the muscle–tendon unit by 0.05 m × 0.2
/// assert!((c.length(&[0.2]) - 0.29).abs() < 1e-15);
/// assert!((c.lengthening_velocity(&[0.2], &[1.0]) + 0.05).abs() < 1e-15);
/// let mut tau = [0.0];
/// c.torques(&[0.2], 100.0, &mut tau);
/// assert!((tau[0] - 5.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct JointCoupling {
    joints: Vec<JointConfig>,
    rest_length: f64,
    reference_shortening: f64,
}

impl JointCoupling {
    /// Couples `joints` to a muscle whose rest muscle–tendon length is `rest_length` (m).
    pub fn new(joints: Vec<JointConfig>, rest_length: f64) -> Self {
        let reference_shortening = joints
            .iter()
            .map(|j| j.shortening_at(j.reference_angle))
            .sum();
        Self {
            joints,
            rest_length,
            reference_shortening,
        }
    }

    /// The joints, in configuration order.
    pub fn joints(&self) -> &[JointConfig] {
        &self.joints
    }

    /// Number of joints.
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// No joints.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// The reference angles (the pose of the rest length).
    pub fn reference_angles(&self) -> impl Iterator<Item = f64> + '_ {
        self.joints.iter().map(|j| j.reference_angle)
    }

    /// Muscle–tendon length (m) at `angles` (one per joint, rad).
    pub fn length(&self, angles: &[f64]) -> f64 {
        let s: f64 = self
            .joints
            .iter()
            .zip(angles)
            .map(|(j, &a)| j.shortening_at(a))
            .sum();
        self.rest_length - (s - self.reference_shortening)
    }

    /// Lengthening velocity dL/dt (m/s) at `angles` moving with `velocities` (rad/s).
    pub fn lengthening_velocity(&self, angles: &[f64], velocities: &[f64]) -> f64 {
        -self
            .joints
            .iter()
            .zip(angles.iter().zip(velocities))
            .map(|(j, (&a, &w))| j.moment_arm_at(a) * w)
            .sum::<f64>()
    }

    /// Torques τⱼ = rⱼ(θⱼ)·F (N·m) of a tension `force` (N) into `out` (one per joint).
    pub fn torques(&self, angles: &[f64], force: f64, out: &mut [f64]) {
        for ((t, j), &a) in out.iter_mut().zip(&self.joints).zip(angles) {
            *t = j.moment_arm_at(a) * force;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn joint(c: Vec<f64>, r: f64) -> JointConfig {
        JointConfig {
            name: "j".into(),
            moment_arm: c,
            reference_angle: r,
            valid_range: None,
        }
    }

    #[test]
    fn rest_length_at_reference() {
        let c = JointCoupling::new(
            vec![
                joint(vec![0.04, 0.01, -0.02], 0.3),
                joint(vec![-0.02], -0.1),
            ],
            0.25,
        );
        assert!((c.length(&[0.3, -0.1]) - 0.25).abs() < 1e-15);
    }

    proptest! {
        // r = −dL/dθ: the moment arm equals minus the finite-difference length derivative.
        #[test]
        fn moment_arm_is_minus_length_derivative(
            c0 in -0.1f64..0.1, c1 in -0.1f64..0.1, c2 in -0.1f64..0.1, c3 in -0.1f64..0.1,
            theta in -1.5f64..1.5, reference in -1.0f64..1.0,
        ) {
            let j = joint(vec![c0, c1, c2, c3], reference);
            let c = JointCoupling::new(vec![j.clone()], 0.3);
            let h = 1e-6;
            let fd = (c.length(&[theta + h]) - c.length(&[theta - h])) / (2.0 * h);
            prop_assert!((fd + j.moment_arm_at(theta)).abs() < 1e-8, "fd {fd} r {}", j.moment_arm_at(theta));
            // the velocity is the chain rule of the same derivative
            let v = c.lengthening_velocity(&[theta], &[2.0]);
            prop_assert!((v - 2.0 * fd).abs() < 2e-8);
        }

        // Virtual work: the torque times a small rotation equals the force times the shortening.
        #[test]
        fn torque_does_the_work_of_the_tension(theta in -1.0f64..1.0, f in 0.0f64..3000.0) {
            let c = JointCoupling::new(vec![joint(vec![0.05, 0.02], 0.0)], 0.3);
            let mut tau = [0.0];
            c.torques(&[theta], f, &mut tau);
            let d = 1e-6;
            let work_by_tension = f * (c.length(&[theta]) - c.length(&[theta + d]));
            prop_assert!((tau[0] * d - work_by_tension).abs() < 1e-9 * f.max(1.0));
        }
    }
}
