//! First-order activation dynamics of De Groote et al. (2016), as coded in
//! OpenSim 4.x `DeGrooteFregly2016Muscle::computeStateVariableDerivatives`:
//!
//! ```text
//! f  = ½ tanh(b (e − a))
//! z  = ½ + 1.5 a
//! ȧ  = [ (f + ½) / (τa z) + z (½ − f) / τd ] (e − a)
//! ```
//!
//! with `τa = 15 ms`, `τd = 60 ms` and OpenSim's smoothing `b = 0.1`.
//!
//! Note on `b`: with OpenSim's `b = 0.1`, `f` stays within ±0.05, so the rate is
//! an almost equal blend of the activation and deactivation terms; the asymmetry
//! between rise and fall comes mostly from `z(a)` (measured at the defaults: 0.01 → 0.9
//! in 62 ms, 1 → 0.1 in 58 ms). With a steep switch (large `b`, e.g. 10 or more)
//! rise follows `τa` and fall `τd`.
//!
//! # Stepping
//! [`ActivationDynamics::step`] integrates the ODE over `dt` with classical RK4
//! sub-steps of at most `max_substep` (default 1 ms) and at most
//! `0.5 / k_max`, where `k_max = 2/τa + 2/τd` bounds the rate factor
//! `ȧ/(e − a)` for every `a, e ∈ [0, 1]` and every `b` (≈ 167 s⁻¹ at the
//! defaults). So at the defaults `dt = 1 ms` is one RK4 step. Its error against
//! a fine (1 µs) RK4 reference, worst case over a grid of `a, e ∈ [0.01, 1]`:
//! 2.8e-6 with `b = 0.1` (3.1e-5 with `b = 10`); with `max_substep = 0.5 ms`
//! 1.6e-7 (1.7e-6). Cost ≈ 0.10 µs per 1 ms step on this machine (0.22 µs with
//! two sub-steps). Each sub-step's result is clamped between its start value
//! and `e`: the scheme never overshoots, so it is stable for any `dt` (for very
//! long steps, once `|e − a|` has provably decayed below 1e-17 the result is `e`). The result is always in `[min_activation, 1]`.
//! One step takes at most 100 000 sub-steps, which only valid but absurd parameters reach
//! (time constants far below a microsecond); rates that overflow to infinity relax `a` to `e`
//! at once.
//!
//! # Bad input
//! - Excitation is clamped to `[min_activation, 1]` before use, so the ODE's own
//!   solution stays in range (no kink from clamping the output).
//! - A NaN excitation is treated as zero (fail safe: a corrupt command relaxes the
//!   muscle); ±∞ clamp to the range ends.
//! - A NaN activation restarts from `min_activation`; a non-finite or
//!   non-positive `dt` leaves the (clamped) activation unchanged.
//!
//! So `step` never returns NaN.
//!
//! Activation depends only on the excitation history: compute it once per
//! excitation group, not once per fibre.
//!
//! # Minimum activation
//! The default `min_activation` is 0.01, like OpenSim's
//! `Millard2012EquilibriumMuscle::minimum_activation`. (`DeGrooteFregly2016Muscle`
//! itself has no floor; its excitation bound `min_control` defaults to 0.) The floor
//! keeps the fibres from becoming exactly passive, which eases the force–velocity
//! inversion some solvers do. Set it to 0 to match OpenSim's unbounded ODE.

use serde::{Deserialize, Serialize};

use super::hill::HillError;

/// Parameters of first-order activation dynamics. SI units.
///
/// # Examples
/// ```
/// use myolattice::mechanics::ActivationDynamics;
/// let dyn_ = ActivationDynamics::default(); // τa 15 ms, τd 60 ms, b 0.1, floor 0.01
/// let mut a = dyn_.min_activation;
/// for _ in 0..100 {
///     a = dyn_.step(a, 1.0, 1e-3); // 100 ms of full excitation
/// }
/// assert!(a > 0.95 && a <= 1.0);
/// assert_eq!(dyn_.step(a, f64::NAN, 1e-3).is_nan(), false);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActivationDynamics {
    /// Activation time constant `τa` (s), > 0. Default 0.015.
    pub tau_activation: f64,
    /// Deactivation time constant `τd` (s), > 0. Default 0.060.
    pub tau_deactivation: f64,
    /// Steepness `b` of the smooth activation/deactivation switch, > 0. Default 0.1 (OpenSim).
    pub smoothing_b: f64,
    /// Lower bound of activation (and of the excitation used), in [0, 1). Default 0.01.
    pub min_activation: f64,
    /// Longest RK4 sub-step (s), > 0. Default 0.001: one sub-step per 1 ms step.
    pub max_substep: f64,
}

impl Default for ActivationDynamics {
    fn default() -> Self {
        Self {
            tau_activation: 0.015,
            tau_deactivation: 0.060,
            smoothing_b: 0.1,
            min_activation: 0.01,
            max_substep: 1e-3,
        }
    }
}

/// Sub-steps are sized so that `h · k_max` stays at or below this.
const MAX_RATE_STEP: f64 = 0.5;

/// Most RK4 sub-steps of one [`ActivationDynamics::step`] (reached only with time
/// constants or `max_substep` far below a microsecond, or steps of many seconds):
/// bounds the work, while the per-sub-step clamping keeps the result in range.
const MAX_SUBSTEPS: usize = 100_000;

impl ActivationDynamics {
    /// Checks the parameters (positive finite time constants and `b`,
    /// `0 ≤ min_activation < 1`).
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{ActivationDynamics, HillError};
    /// assert!(ActivationDynamics::default().validate().is_ok());
    /// let d = ActivationDynamics { min_activation: 1.0, ..Default::default() };
    /// let err = d.validate().unwrap_err();
    /// assert!(matches!(err, HillError::InvalidParameter { name: "min_activation", .. }));
    /// assert!(err.to_string().ends_with("must be in [0, 1)"));
    /// ```
    pub fn validate(&self) -> Result<(), HillError> {
        let check = |name, value: f64, ok: bool, requirement| {
            if value.is_finite() && ok {
                Ok(())
            } else {
                Err(HillError::InvalidParameter {
                    name,
                    value,
                    requirement,
                })
            }
        };
        check(
            "tau_activation",
            self.tau_activation,
            self.tau_activation > 0.0,
            "must be > 0",
        )?;
        check(
            "tau_deactivation",
            self.tau_deactivation,
            self.tau_deactivation > 0.0,
            "must be > 0",
        )?;
        check(
            "smoothing_b",
            self.smoothing_b,
            self.smoothing_b > 0.0,
            "must be > 0",
        )?;
        check(
            "min_activation",
            self.min_activation,
            (0.0..1.0).contains(&self.min_activation),
            "must be in [0, 1)",
        )?;
        check(
            "max_substep",
            self.max_substep,
            self.max_substep > 0.0,
            "must be > 0",
        )
    }

    /// The excitation actually used for `e`: NaN → 0, then clamped to
    /// `[min_activation, 1]`.
    #[inline]
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::ActivationDynamics;
    /// let d = ActivationDynamics::default();
    /// assert_eq!(d.sanitize_excitation(f64::NAN), d.min_activation);
    /// assert_eq!(d.sanitize_excitation(-3.0), d.min_activation);
    /// assert_eq!((d.sanitize_excitation(0.5), d.sanitize_excitation(7.0)), (0.5, 1.0));
    /// ```
    pub fn sanitize_excitation(&self, e: f64) -> f64 {
        let e = if e.is_nan() { 0.0 } else { e };
        e.clamp(self.min_activation, 1.0)
    }

    /// Time derivative `ȧ(a, e)` (1/s), exactly OpenSim's expression, without any
    /// clamping of `a` or `e`.
    ///
    /// ```
    /// # use myolattice::mechanics::ActivationDynamics;
    /// let d = ActivationDynamics::default();
    /// assert!(d.derivative(0.2, 1.0) > 0.0);
    /// assert!(d.derivative(0.8, 0.1) < 0.0);
    /// assert_eq!(d.derivative(0.5, 0.5), 0.0);
    /// ```
    #[inline]
    pub fn derivative(&self, a: f64, e: f64) -> f64 {
        let z = 0.5 + 1.5 * a;
        let f = 0.5 * (self.smoothing_b * (e - a)).tanh();
        let rate = (f + 0.5) / (self.tau_activation * z) + (0.5 - f) * z / self.tau_deactivation;
        rate * (e - a)
    }

    /// Upper bound of the rate factor `ȧ / (e − a)` over `a, e ∈ [0, 1]` (1/s).
    #[inline]
    pub fn max_rate(&self) -> f64 {
        2.0 / self.tau_activation + 2.0 / self.tau_deactivation
    }

    /// Lower bound of the rate factor `ȧ / (e − a)` over `a, e ∈ [0, 1]` (1/s).
    #[inline]
    pub fn min_rate(&self) -> f64 {
        // (f+½)/(τa z) + z(½−f)/τd is linear in f ∈ [−½, ½]: its minimum is at an
        // end, and z ∈ [½, 2].
        (0.5 / self.tau_activation).min(0.5 / self.tau_deactivation)
    }

    /// Number of RK4 sub-steps [`Self::step`] uses for a step of `dt` (at most 100 000).
    #[inline]
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::ActivationDynamics;
    /// let d = ActivationDynamics::default();
    /// // a 1 ms step is one sub-step (max_substep = 1 ms, and h·k_max = 1e-3·(2/0.015 + 2/0.06) < ½)
    /// assert_eq!(d.substeps(1e-3), 1);
    /// assert_eq!(d.substeps(0.01), 10); // limited by max_substep
    /// assert_eq!(d.substeps(f64::NAN), 0);
    /// // the rate bounds hold over the unit square
    /// for a in [0.0, 0.3, 1.0] {
    ///     for e in [0.05, 0.6, 0.95] {
    ///         let k = d.derivative(a, e) / (e - a);
    ///         assert!(k >= d.min_rate() && k <= d.max_rate());
    ///     }
    /// }
    /// ```
    pub fn substeps(&self, dt: f64) -> usize {
        if !(dt > 0.0 && dt.is_finite()) {
            return 0;
        }
        let by_rate = dt * self.max_rate() / MAX_RATE_STEP;
        let by_length = if self.max_substep > 0.0 {
            dt / self.max_substep
        } else {
            1.0
        };
        // 1e-9 slack: dt = max_substep must not become two sub-steps by rounding
        ((by_rate.max(by_length) - 1e-9).ceil().max(1.0) as usize).min(MAX_SUBSTEPS)
    }

    /// Advances activation `a` over `dt` seconds under excitation `e`; see the
    /// module documentation for the scheme and how bad input is handled. The
    /// result is always finite and in `[min_activation, 1]`. Allocation-free.
    ///
    /// ```
    /// # use myolattice::mechanics::ActivationDynamics;
    /// let d = ActivationDynamics::default();
    /// let a = d.step(0.3, 1.0, 1e-3);
    /// assert!(a > 0.3 && a < 1.0);
    /// assert_eq!(d.step(0.3, 1.0, 1e3), 1.0); // a very long step lands on e
    /// ```
    pub fn step(&self, a: f64, e: f64, dt: f64) -> f64 {
        let lo = self.min_activation;
        let e = self.sanitize_excitation(e);
        let mut a = if a.is_nan() { lo } else { a.clamp(lo, 1.0) };
        if !(dt > 0.0 && dt.is_finite()) {
            return a;
        }
        // Past this point |e − a| ≤ exp(−k_min dt) < 1e-17: the answer is e.
        if dt * self.min_rate() > 40.0 {
            return e;
        }
        let n = self.substeps(dt);
        let h = dt / n as f64;
        let (inv_ta, inv_td, b) = (
            1.0 / self.tau_activation,
            1.0 / self.tau_deactivation,
            self.smoothing_b,
        );
        // the same expression as `derivative`, with the reciprocals hoisted
        let rhs = |a: f64| {
            let z = 0.5 + 1.5 * a;
            let f = 0.5 * (b * (e - a)).tanh();
            ((f + 0.5) * inv_ta / z + (0.5 - f) * z * inv_td) * (e - a)
        };
        for _ in 0..n {
            let k1 = rhs(a);
            let k2 = rhs(a + 0.5 * h * k1);
            let k3 = rhs(a + 0.5 * h * k2);
            let k4 = rhs(a + h * k3);
            let next = a + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            // never overshoot the target: the exact solution moves monotonically toward e;
            // NaN only comes from rates that overflow (τ near zero): relaxation is instant
            a = if next.is_nan() {
                e
            } else if e >= a {
                next.clamp(a, e)
            } else {
                next.clamp(e, a)
            };
        }
        a.clamp(lo, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fine fixed-step RK4 of the raw ODE (no clamping), `h = 1 µs`.
    fn reference(d: &ActivationDynamics, a0: f64, e: impl Fn(f64) -> f64, t_end: f64) -> f64 {
        let h = 1e-6;
        let n = (t_end / h).round() as usize;
        let mut a = a0;
        for i in 0..n {
            let ex = e(i as f64 * h);
            let k1 = d.derivative(a, ex);
            let k2 = d.derivative(a + 0.5 * h * k1, ex);
            let k3 = d.derivative(a + 0.5 * h * k2, ex);
            let k4 = d.derivative(a + h * k3, ex);
            a += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        a
    }

    fn pulse(t: f64) -> f64 {
        if (0.010..0.150).contains(&t) {
            1.0
        } else if (0.150..0.220).contains(&t) {
            0.3
        } else {
            0.05
        }
    }

    #[test]
    fn derivative_is_opensims_expression() {
        let d = ActivationDynamics::default();
        for &(a, e) in &[(0.1, 0.9), (0.7, 0.2), (0.01, 1.0), (1.0, 0.0)] {
            let z: f64 = 0.5 + 1.5 * a;
            let f = 0.5 * (0.1 * (e - a)).tanh();
            let want = ((f + 0.5) / (0.015 * z) + z * (0.5 - f) / 0.06) * (e - a);
            assert_eq!(d.derivative(a, e), want);
        }
    }

    #[test]
    fn step_matches_fine_rk4_reference() {
        let half = ActivationDynamics {
            max_substep: 5e-4,
            ..Default::default()
        };
        let steep = ActivationDynamics {
            smoothing_b: 10.0,
            ..Default::default()
        };
        for (d, tol) in [
            (ActivationDynamics::default(), 3e-6),
            (steep, 3.5e-5),
            (half, 2e-7),
            (
                ActivationDynamics {
                    max_substep: 5e-4,
                    ..steep
                },
                2e-6,
            ),
        ] {
            let dt = 1e-3;
            let mut a = 0.05;
            let mut worst: f64 = 0.0;
            // 300 steps; the excitation is constant within each 1 ms step (zero-order hold)
            let mut ref_a = 0.05;
            for i in 0..300 {
                let t = i as f64 * dt;
                let e = pulse(t);
                a = d.step(a, e, dt);
                ref_a = reference(&d, ref_a, |_| e, dt);
                worst = worst.max((a - ref_a).abs());
            }
            assert!(worst < tol, "b={} worst={worst:e}", d.smoothing_b);
            // and the whole trajectory, integrated in one go, ends at the same place
            let whole = reference(&d, 0.05, |t| pulse((t / dt).floor() * dt), 0.3);
            assert!((a - whole).abs() < 10.0 * tol, "{a} vs {whole}");
        }
    }

    #[test]
    fn rise_and_fall() {
        let times = |d: &ActivationDynamics| {
            let dt = 1e-3;
            let mut a = d.min_activation;
            let mut rise = None;
            for i in 1..=1000 {
                let next = d.step(a, 1.0, dt);
                assert!(next >= a, "rising activation must not decrease");
                a = next;
                if rise.is_none() && a >= 0.9 {
                    rise = Some(i as f64 * dt);
                }
            }
            let mut fall = None;
            for i in 1..=1000 {
                let next = d.step(a, 0.0, dt);
                assert!(next <= a, "falling activation must not increase");
                a = next;
                if fall.is_none() && a <= 0.1 {
                    fall = Some(i as f64 * dt);
                }
            }
            assert!((a - d.min_activation).abs() < 1e-6, "relaxes to the floor");
            (rise.unwrap(), fall.unwrap())
        };
        // OpenSim's b = 0.1: both directions take some tens of ms
        let (r, f) = times(&ActivationDynamics::default());
        assert!(r > 0.02 && r < 0.1, "rise {r}");
        assert!(f > 0.02 && f < 0.15, "fall {f}");
        // Steep switch: rise governed by τa = 15 ms, fall by τd = 60 ms
        let steep = ActivationDynamics {
            smoothing_b: 100.0,
            ..Default::default()
        };
        let (r2, f2) = times(&steep);
        assert!(r2 < r, "steep rise {r2} vs {r}");
        assert!(f2 > 2.0 * r2, "fall {f2} much slower than rise {r2}");
        // τa scaling: halving τa speeds up the steep rise
        let fast = ActivationDynamics {
            tau_activation: 0.0075,
            ..steep
        };
        let (r3, _) = times(&fast);
        assert!(r3 < 0.7 * r2, "{r3} vs {r2}");
    }

    #[test]
    fn always_in_range_and_finite() {
        let d = ActivationDynamics::default();
        let es = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -3.0,
            0.0,
            0.005,
            0.5,
            1.0,
            7.0,
        ];
        let as_ = [f64::NAN, -1.0, 0.0, 0.01, 0.4, 1.0, 2.0, f64::INFINITY];
        let dts = [
            -1.0,
            0.0,
            1e-9,
            1e-3,
            0.05,
            2.0,
            1e9,
            f64::NAN,
            f64::INFINITY,
        ];
        for &e in &es {
            for &a in &as_ {
                for &dt in &dts {
                    let out = d.step(a, e, dt);
                    assert!(
                        out.is_finite() && (d.min_activation..=1.0).contains(&out),
                        "step({a}, {e}, {dt}) = {out}"
                    );
                }
            }
        }
        // NaN excitation relaxes like zero excitation
        assert_eq!(d.step(0.6, f64::NAN, 1e-3), d.step(0.6, 0.0, 1e-3));
        // bad dt keeps activation
        assert_eq!(d.step(0.6, 1.0, f64::NAN), 0.6);
        assert_eq!(d.step(0.6, 1.0, -1e-3), 0.6);
    }

    #[test]
    fn never_overshoots_for_long_steps() {
        let d = ActivationDynamics {
            smoothing_b: 10.0,
            ..Default::default()
        };
        for &dt in &[1e-3, 0.01, 0.1, 0.5, 3.0] {
            for &(a, e) in &[(0.01, 1.0), (1.0, 0.01), (0.3, 0.31), (0.9, 0.5)] {
                let out = d.step(a, e, dt);
                let (lo, hi) = if a < e { (a, e) } else { (e, a) };
                assert!(out >= lo && out <= hi, "dt={dt} a={a} e={e} -> {out}");
            }
        }
        assert_eq!(d.substeps(1e-3), 1);
        assert_eq!(d.substeps(1e-2), 10);
        let half = ActivationDynamics {
            max_substep: 5e-4,
            ..d
        };
        assert_eq!(half.substeps(1e-3), 2);
        // the stability bound takes over for a long max_substep
        let long = ActivationDynamics {
            max_substep: 1.0,
            ..d
        };
        assert_eq!(long.substeps(0.1), 34); // 0.1 s · 166.7/s / 0.5
    }

    #[test]
    fn invalid_parameters_are_named() {
        let bad = ActivationDynamics {
            tau_deactivation: -1.0,
            ..Default::default()
        };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(msg.contains("tau_deactivation"), "{msg}");
        let bad = ActivationDynamics {
            min_activation: 1.0,
            ..Default::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("min_activation"));
        assert!(ActivationDynamics::default().validate().is_ok());
    }

    #[test]
    fn extreme_valid_parameters_neither_panic_nor_hang() {
        // Found by fuzzing (fuzz/regressions/hill_activation/subnormal_tau): τa = 2e-311 is
        // valid but 1/τa overflows, the rate became inf·0 = NaN and the next sub-step's clamp
        // panicked. A tiny τa also asked for ~1e297 sub-steps (a hang).
        let subnormal = ActivationDynamics {
            tau_activation: 2.144908267499e-311,
            tau_deactivation: 1.9992282399883562e37,
            smoothing_b: 1.3205773689332566e-239,
            min_activation: 1.35083400621e-312,
            max_substep: 2.607508427837e-312,
        };
        assert!(subnormal.validate().is_ok());
        assert_eq!(subnormal.substeps(1e-3), 100_000);
        for (a, e, dt) in [(0.0, 0.0, 8e-323), (0.2, 0.9, 1e-3), (0.9, 0.0, 1e-2)] {
            let out = subnormal.step(a, e, dt);
            assert!(
                out.is_finite() && (subnormal.min_activation..=1.0).contains(&out),
                "step({a}, {e}, {dt}) = {out}"
            );
        }
        let fast = ActivationDynamics {
            tau_activation: 1e-300,
            ..Default::default()
        };
        assert_eq!(fast.substeps(1e-3), 100_000);
        let out = fast.step(0.1, 1.0, 1e-3);
        assert!((0.1..=1.0).contains(&out), "{out}");
    }
}
