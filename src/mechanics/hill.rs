//! DeGroote–Fregly 2016 Hill-type fibre curves with the constants of OpenSim 4.x
//! (`OpenSim::DeGrooteFregly2016Muscle`), and a contractile fibre built on them.
//!
//! Conventions (the same as OpenSim's):
//! - normalised fibre length `l̃ = l / L_opt`;
//! - normalised fibre velocity `ṽ = v / (v_max · L_opt)`, with `v_max` in optimal
//!   lengths per second (default 10). Positive = lengthening, negative = shortening;
//!   `ṽ = −1` is the maximum shortening velocity, where `f_V = 0`.
//!
//! Curves:
//! - active force–length `f_AL(l̃)`: a sum of three Gaussian-like terms
//!   `b1·exp(−½ (x−b2)² / (b3 + b4·x)²)`, `x = (l̃ − 1)/s + 1` with the active force
//!   width scale `s` (default 1). `f_AL(1) = 1`.
//! - force–velocity `f_V(ṽ) = d1·ln(d2·ṽ + d3 + √((d2·ṽ + d3)² + 1)) + d4`;
//!   `f_V(−1) = 0`, `f_V(0) = 1`, `f_V → ≈1.794` for fast lengthening. Its inverse
//!   is `ṽ = (sinh((f − d4)/d1) − d3)/d2`.
//! - passive force–length, OpenSim's shifted exponential
//!   `f_PE(l̃) = (exp(kPE (l̃ − 1)/e0) − exp(kPE (l̃_min − 1)/e0)) / (exp(kPE) − exp(kPE (l̃_min − 1)/e0))`
//!   with `kPE = 4`, `e0 = 0.6` (passive strain at one normalised force), `l̃_min = 0.2`:
//!   `f_PE(0.2) = 0` and `f_PE(1 + e0) = 1`. Note the denominator uses `exp(kPE)`,
//!   not `exp(kPE/e0)`: this is exactly OpenSim's
//!   `DeGrooteFregly2016Muscle::calcPassiveForceMultiplier`.
//!
//! The fibre force (OpenSim's `calcFiberForce`) is
//! `F = F_max · (a · f_AL(l̃) · f_V(ṽ) + f_PE(l̃) + β · ṽ)` with the fibre damping `β`.
//!
//! All evaluation is allocation-free. Inputs outside OpenSim's domain
//! (`l̃ ∈ [0.2, 1.8]`, `ṽ ∈ [−1, 1]`) are evaluated by the same formulas
//! (OpenSim does the same); `f_PE` becomes slightly negative below `l̃ = 0.2`.
//! A Gaussian term whose width `b3 + b4·x` vanishes evaluates to its limit 0
//! instead of NaN. Non-finite inputs give non-finite outputs: the integrator is
//! expected to detect them.

use serde::{Deserialize, Serialize};

/// Error for an invalid Hill-type or activation parameter.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{HillError, HillFibre, HillParameters};
/// let bad = HillParameters { optimal_length: -0.04, ..Default::default() };
/// let err = HillFibre::new(bad).unwrap_err();
/// assert!(matches!(err, HillError::InvalidParameter { name: "optimal_length", value, .. } if value == -0.04));
/// assert!(err.to_string().starts_with("invalid parameter `optimal_length` = -0.04"));
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum HillError {
    /// A parameter is out of its valid range (or not finite).
    #[error("invalid parameter `{name}` = {value}: {requirement}")]
    InvalidParameter {
        /// Field name, as in the configuration file.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        requirement: &'static str,
    },
}

fn check(
    name: &'static str,
    value: f64,
    ok: bool,
    requirement: &'static str,
) -> Result<(), HillError> {
    if value.is_finite() && ok {
        Ok(())
    } else {
        Err(HillError::InvalidParameter {
            name,
            value,
            requirement,
        })
    }
}

/// Active force–length Gaussian-like terms `(b1, b2, b3, b4)` of OpenSim 4.x
/// (`b11..b43` in `DeGrooteFregly2016Muscle.h`).
pub const ACTIVE_FORCE_LENGTH_TERMS: [[f64; 4]; 3] = [
    [
        0.8150671134243542,
        1.055033428970575,
        0.162384573599574,
        0.063303448465465,
    ],
    [
        0.433004984392647,
        0.716775413397760,
        -0.029947116970696,
        0.200356847296188,
    ],
    [0.1, 1.0, 0.353553390593274, 0.0],
];

/// Force–velocity constant `d1` of OpenSim 4.x.
pub const FV_D1: f64 = -0.3211346127989808;
/// Force–velocity constant `d2` of OpenSim 4.x.
pub const FV_D2: f64 = -8.149;
/// Force–velocity constant `d3` of OpenSim 4.x.
pub const FV_D3: f64 = -0.374;
/// Force–velocity constant `d4` of OpenSim 4.x.
pub const FV_D4: f64 = 0.8825327733249912;
/// Passive force–length exponential shape factor `kPE` of OpenSim 4.x.
pub const K_PE: f64 = 4.0;
/// Lower end of the valid normalised fibre length range; `f_PE` is zero here.
pub const MIN_NORM_FIBER_LENGTH: f64 = 0.2;
/// Upper end of the valid normalised fibre length range.
pub const MAX_NORM_FIBER_LENGTH: f64 = 1.8;

#[inline]
fn gaussian_like(x: f64, b: &[f64; 4]) -> f64 {
    let s = b[2] + b[3] * x;
    let z = (x - b[1]) / s;
    let expo = -0.5 * z * z;
    if expo < -745.0 {
        // exp underflows to 0 here; also the s → 0 limit (z = ±inf).
        return 0.0;
    }
    b[0] * expo.exp()
}

#[inline]
fn gaussian_like_derivative(x: f64, b: &[f64; 4]) -> f64 {
    let s = b[2] + b[3] * x;
    let z = (x - b[1]) / s;
    let expo = -0.5 * z * z;
    if expo < -745.0 {
        return 0.0;
    }
    // d/dx = g · (b2 − x)(b3 + b2·b4) / s³, OpenSim's calcGaussianLikeCurveDerivative.
    b[0] * expo.exp() * (b[1] - x) * (b[2] + b[1] * b[3]) / (s * s * s)
}

/// The three normalised DeGroote–Fregly 2016 curves with their shape parameters.
///
/// `Default` gives OpenSim 4.x's defaults: `passive_strain_at_one_norm_force = 0.6`,
/// `active_force_width_scale = 1`.
///
/// # Examples
/// ```
/// use myolattice::mechanics::DeGrooteFregly2016;
/// let c = DeGrooteFregly2016::default();
/// assert!((c.active_force_length(0.7) - 0.684233276772).abs() < 1e-9);
/// assert!((DeGrooteFregly2016::force_velocity(-0.5) - 0.234036393549).abs() < 1e-9);
/// assert!((c.passive_force_length(1.5) - 0.513374088169).abs() < 1e-9);
/// assert!((DeGrooteFregly2016::force_velocity(0.0) - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DeGrooteFregly2016 {
    /// Passive fibre strain at one normalised force, `e0` (OpenSim
    /// `passive_fiber_strain_at_one_norm_force`, default 0.6): `f_PE(1 + e0) = 1`.
    pub passive_strain_at_one_norm_force: f64,
    /// Width scale of the active force–length curve (OpenSim
    /// `active_force_width_scale`, default 1, must be ≥ 1).
    pub active_force_width_scale: f64,
}

impl Default for DeGrooteFregly2016 {
    fn default() -> Self {
        Self {
            passive_strain_at_one_norm_force: 0.6,
            active_force_width_scale: 1.0,
        }
    }
}

impl DeGrooteFregly2016 {
    /// Checks the parameters: `e0 > 0`, width scale ≥ 1 (OpenSim's checks), both finite.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{DeGrooteFregly2016, HillError};
    /// assert!(DeGrooteFregly2016::default().validate().is_ok());
    /// // OpenSim requires a width scale of at least 1
    /// let c = DeGrooteFregly2016 { active_force_width_scale: 0.5, ..Default::default() };
    /// assert!(matches!(c.validate(), Err(HillError::InvalidParameter { name: "active_force_width_scale", .. })));
    /// ```
    pub fn validate(&self) -> Result<(), HillError> {
        check(
            "passive_strain_at_one_norm_force",
            self.passive_strain_at_one_norm_force,
            self.passive_strain_at_one_norm_force > 0.0,
            "must be > 0",
        )?;
        check(
            "active_force_width_scale",
            self.active_force_width_scale,
            self.active_force_width_scale >= 1.0,
            "must be >= 1",
        )
    }

    /// Active force–length multiplier `f_AL(l̃)`.
    ///
    /// ```
    /// # use myolattice::mechanics::DeGrooteFregly2016;
    /// assert!((DeGrooteFregly2016::default().active_force_length(1.0) - 1.0).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn active_force_length(&self, norm_length: f64) -> f64 {
        let s = self.active_force_width_scale;
        let x = (norm_length - 1.0) / s + 1.0;
        ACTIVE_FORCE_LENGTH_TERMS
            .iter()
            .map(|b| gaussian_like(x, b))
            .sum()
    }

    /// Derivative `d f_AL / d l̃` of [`Self::active_force_length`].
    ///
    /// ```
    /// # use myolattice::mechanics::DeGrooteFregly2016;
    /// assert!(DeGrooteFregly2016::default().active_force_length_derivative(0.7) > 0.0);
    /// ```
    #[inline]
    pub fn active_force_length_derivative(&self, norm_length: f64) -> f64 {
        let s = self.active_force_width_scale;
        let x = (norm_length - 1.0) / s + 1.0;
        let sum: f64 = ACTIVE_FORCE_LENGTH_TERMS
            .iter()
            .map(|b| gaussian_like_derivative(x, b))
            .sum();
        sum / s
    }

    /// Force–velocity multiplier `f_V(ṽ)`, `ṽ` normalised by `v_max · L_opt`,
    /// negative = shortening. Strictly increasing; `f_V(−1) = 0`, `f_V(0) = 1`.
    ///
    /// ```
    /// # use myolattice::mechanics::DeGrooteFregly2016;
    /// assert!(DeGrooteFregly2016::force_velocity(-1.0).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn force_velocity(norm_velocity: f64) -> f64 {
        let t = FV_D2 * norm_velocity + FV_D3;
        FV_D1 * (t + (t * t + 1.0).sqrt()).ln() + FV_D4
    }

    /// Derivative `d f_V / d ṽ = d1·d2 / √((d2·ṽ + d3)² + 1)` (always > 0).
    ///
    /// ```
    /// # use myolattice::mechanics::DeGrooteFregly2016;
    /// assert!(DeGrooteFregly2016::force_velocity_derivative(0.0) > 0.0);
    /// ```
    #[inline]
    pub fn force_velocity_derivative(norm_velocity: f64) -> f64 {
        let t = FV_D2 * norm_velocity + FV_D3;
        FV_D1 * FV_D2 / (t * t + 1.0).sqrt()
    }

    /// Inverse of [`Self::force_velocity`]: the normalised velocity at which the
    /// force–velocity multiplier equals `f`.
    ///
    /// ```
    /// # use myolattice::mechanics::DeGrooteFregly2016;
    /// let v = DeGrooteFregly2016::force_velocity_inverse(0.5);
    /// assert!((DeGrooteFregly2016::force_velocity(v) - 0.5).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn force_velocity_inverse(f: f64) -> f64 {
        (((f - FV_D4) / FV_D1).sinh() - FV_D3) / FV_D2
    }

    #[inline]
    fn passive_offset_denominator(&self) -> (f64, f64) {
        let e0 = self.passive_strain_at_one_norm_force;
        let offset = (K_PE * (MIN_NORM_FIBER_LENGTH - 1.0) / e0).exp();
        (offset, K_PE.exp() - offset)
    }

    /// Passive force–length multiplier `f_PE(l̃)` (OpenSim's shifted exponential,
    /// zero at `l̃ = 0.2`, one at `l̃ = 1 + e0`).
    ///
    /// ```
    /// # use myolattice::mechanics::DeGrooteFregly2016;
    /// let c = DeGrooteFregly2016::default();
    /// assert!(c.passive_force_length(0.2).abs() < 1e-15);
    /// assert!((c.passive_force_length(1.6) - 1.0).abs() < 1e-12);
    /// ```
    #[inline]
    pub fn passive_force_length(&self, norm_length: f64) -> f64 {
        let e0 = self.passive_strain_at_one_norm_force;
        let (offset, denom) = self.passive_offset_denominator();
        ((K_PE * (norm_length - 1.0) / e0).exp() - offset) / denom
    }

    /// Derivative `d f_PE / d l̃` of [`Self::passive_force_length`] (always > 0).
    ///
    /// ```
    /// # use myolattice::mechanics::DeGrooteFregly2016;
    /// assert!(DeGrooteFregly2016::default().passive_force_length_derivative(1.0) > 0.0);
    /// ```
    #[inline]
    pub fn passive_force_length_derivative(&self, norm_length: f64) -> f64 {
        let e0 = self.passive_strain_at_one_norm_force;
        let (_, denom) = self.passive_offset_denominator();
        K_PE * (K_PE * (norm_length - 1.0) / e0).exp() / (e0 * denom)
    }

    /// Integral `∫_{0.2}^{l̃} f_PE(x) dx` (OpenSim's
    /// `calcPassiveForceMultiplierIntegral`); times `F_max · L_opt` it is the
    /// elastic energy stored in the parallel element (J).
    ///
    /// ```
    /// # use myolattice::mechanics::DeGrooteFregly2016;
    /// assert_eq!(DeGrooteFregly2016::default().passive_force_length_integral(0.2), 0.0);
    /// ```
    #[inline]
    pub fn passive_force_length_integral(&self, norm_length: f64) -> f64 {
        let e0 = self.passive_strain_at_one_norm_force;
        let (offset, denom) = self.passive_offset_denominator();
        let grow = (K_PE * (norm_length - 1.0) / e0).exp();
        (e0 / K_PE * (grow - offset) - offset * (norm_length - MIN_NORM_FIBER_LENGTH)) / denom
    }
}

/// Parameters of one Hill-type contractile fibre. SI units.
///
/// `Default`: `F_max = 1 N`, `L_opt = 1 m` (i.e. normalised), `v_max = 10 L_opt/s`,
/// damping 0.01 and OpenSim's default curve shapes. Note that OpenSim 4.6's own
/// default `fiber_damping` is 0; 0.01 is the value commonly used with Moco and
/// gives the fibre a little velocity-proportional damping that helps the integrator.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{HillFibre, HillParameters};
/// let p = HillParameters { max_isometric_force: 100.0, optimal_length: 0.04, ..Default::default() };
/// let fibre = HillFibre::new(p).unwrap();
/// let f = fibre.forces(0.04, 0.0, 1.0); // at L_opt, isometric, full activation
/// assert!((f.active - 100.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HillParameters {
    /// Maximum isometric force `F_max` (N), > 0.
    pub max_isometric_force: f64,
    /// Optimal fibre length `L_opt` (m), > 0.
    pub optimal_length: f64,
    /// Maximum contraction velocity `v_max` in optimal lengths per second, > 0 (default 10).
    pub max_contraction_velocity: f64,
    /// Fibre damping coefficient `β` (OpenSim `fiber_damping`), ≥ 0: damping force
    /// `F_max · β · ṽ` (default 0.01).
    pub damping: f64,
    /// Curve shape parameters.
    pub curves: DeGrooteFregly2016,
}

impl Default for HillParameters {
    fn default() -> Self {
        Self {
            max_isometric_force: 1.0,
            optimal_length: 1.0,
            max_contraction_velocity: 10.0,
            damping: 0.01,
            curves: DeGrooteFregly2016::default(),
        }
    }
}

impl HillParameters {
    /// Checks every parameter's range (and that it is finite).
    pub fn validate(&self) -> Result<(), HillError> {
        check(
            "max_isometric_force",
            self.max_isometric_force,
            self.max_isometric_force > 0.0,
            "must be > 0",
        )?;
        check(
            "optimal_length",
            self.optimal_length,
            self.optimal_length > 0.0,
            "must be > 0",
        )?;
        check(
            "max_contraction_velocity",
            self.max_contraction_velocity,
            self.max_contraction_velocity > 0.0,
            "must be > 0",
        )?;
        check("damping", self.damping, self.damping >= 0.0, "must be >= 0")?;
        self.curves.validate()
    }
}

/// Forces of one fibre at one instant, with the partial derivatives a
/// semi-implicit integrator needs. Forces in N, positive = tension.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{HillFibre, HillParameters};
/// let fib = HillFibre::new(HillParameters { max_isometric_force: 10.0, ..Default::default() }).unwrap();
/// let f = fib.forces(1.2, -0.5, 0.5); // L_opt = 1 m: l̃ = 1.2, ṽ = −0.05
/// assert_eq!(f.total(), f.active + f.passive());
/// // linearised force after a small change (dl, dv): F + ∂F/∂l·dl + ∂F/∂v·dv
/// let g = fib.forces(1.2 + 1e-6, -0.5, 0.5);
/// assert!((g.total() - (f.total() + f.d_force_d_length * 1e-6)).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FibreForces {
    /// Normalised length `l̃ = l / L_opt`.
    pub norm_length: f64,
    /// Normalised velocity `ṽ = v / (v_max L_opt)`.
    pub norm_velocity: f64,
    /// `f_AL(l̃)`.
    pub f_al: f64,
    /// `f_V(ṽ)`.
    pub f_v: f64,
    /// `f_PE(l̃)`.
    pub f_pe: f64,
    /// Active (contractile) force `F_max · a · f_AL · f_V`.
    pub active: f64,
    /// Conservative passive (parallel elastic) force `F_max · f_PE`.
    pub passive_elastic: f64,
    /// Non-conservative passive (damping) force `F_max · β · ṽ`.
    pub damping: f64,
    /// `∂F/∂l` of the total force (N/m) at fixed velocity and activation.
    pub d_force_d_length: f64,
    /// `∂F/∂v` of the total force (N·s/m) at fixed length and activation.
    pub d_force_d_velocity: f64,
    /// `∂F/∂a` of the total force (N).
    pub d_force_d_activation: f64,
}

impl FibreForces {
    /// Passive force: elastic plus damping (OpenSim's "passive fiber force").
    #[inline]
    pub fn passive(&self) -> f64 {
        self.passive_elastic + self.damping
    }

    /// Total fibre force: active + elastic + damping.
    #[inline]
    pub fn total(&self) -> f64 {
        self.active + self.passive_elastic + self.damping
    }
}

/// A Hill-type contractile fibre with DeGroote–Fregly 2016 curves, with its
/// normalisation constants precomputed. `Copy`, no heap data: evaluation never
/// allocates.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{HillFibre, HillParameters};
/// let fibre = HillFibre::new(HillParameters {
///     max_isometric_force: 50.0,
///     optimal_length: 0.037,
///     ..Default::default()
/// })
/// .unwrap();
/// // shortening at half the maximum velocity: f_V(−0.5) ≈ 0.234
/// let v = -0.5 * 10.0 * 0.037;
/// let f = fibre.forces(0.037, v, 1.0);
/// assert!((f.f_v - 0.234036393549).abs() < 1e-9);
/// assert!(f.active < 50.0 * 0.25);
/// assert!(f.d_force_d_velocity > 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HillFibre {
    params: HillParameters,
    inv_opt_length: f64,
    inv_max_velocity: f64,
    pe_scale: f64,
    pe_offset: f64,
    pe_inv_denom: f64,
    inv_width: f64,
}

impl HillFibre {
    /// Builds a fibre after checking the parameters.
    pub fn new(params: HillParameters) -> Result<Self, HillError> {
        params.validate()?;
        let e0 = params.curves.passive_strain_at_one_norm_force;
        let (offset, denom) = params.curves.passive_offset_denominator();
        Ok(Self {
            params,
            inv_opt_length: 1.0 / params.optimal_length,
            inv_max_velocity: 1.0 / (params.max_contraction_velocity * params.optimal_length),
            pe_scale: K_PE / e0,
            pe_offset: offset,
            pe_inv_denom: 1.0 / denom,
            inv_width: 1.0 / params.curves.active_force_width_scale,
        })
    }

    /// The parameters this fibre was built with.
    pub fn params(&self) -> &HillParameters {
        &self.params
    }

    /// Normalised length `l / L_opt`.
    #[inline]
    pub fn norm_length(&self, length: f64) -> f64 {
        length * self.inv_opt_length
    }

    /// Normalised velocity `v / (v_max L_opt)`.
    #[inline]
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{HillFibre, HillParameters};
    /// let fib = HillFibre::new(HillParameters { optimal_length: 0.04, max_contraction_velocity: 10.0, ..Default::default() }).unwrap();
    /// assert!((fib.norm_length(0.05) - 1.25).abs() < 1e-15);
    /// // shortening at v_max · L_opt = 0.4 m/s is ṽ = −1, where the fibre can pull no force
    /// assert!((fib.norm_velocity(-0.4) + 1.0).abs() < 1e-15);
    /// assert!(fib.forces(0.04, -0.4, 1.0).active.abs() < 1e-9);
    /// ```
    pub fn norm_velocity(&self, velocity: f64) -> f64 {
        velocity * self.inv_max_velocity
    }

    /// Forces and their partial derivatives at fibre `length` (m), lengthening
    /// `velocity` (m/s, negative = shortening) and `activation` (used as given;
    /// the caller keeps it in [0, 1]).
    #[inline]
    pub fn forces(&self, length: f64, velocity: f64, activation: f64) -> FibreForces {
        let fmax = self.params.max_isometric_force;
        let beta = self.params.damping;
        let l = length * self.inv_opt_length;
        let v = velocity * self.inv_max_velocity;

        let x = (l - 1.0) * self.inv_width + 1.0;
        let mut f_al = 0.0;
        let mut df_al = 0.0;
        for b in &ACTIVE_FORCE_LENGTH_TERMS {
            f_al += gaussian_like(x, b);
            df_al += gaussian_like_derivative(x, b);
        }
        df_al *= self.inv_width;

        let t = FV_D2 * v + FV_D3;
        let root = (t * t + 1.0).sqrt();
        let f_v = FV_D1 * (t + root).ln() + FV_D4;
        let df_v = FV_D1 * FV_D2 / root;

        let grow = (self.pe_scale * (l - 1.0)).exp();
        let f_pe = (grow - self.pe_offset) * self.pe_inv_denom;
        let df_pe = self.pe_scale * grow * self.pe_inv_denom;

        FibreForces {
            norm_length: l,
            norm_velocity: v,
            f_al,
            f_v,
            f_pe,
            active: fmax * activation * f_al * f_v,
            passive_elastic: fmax * f_pe,
            damping: fmax * beta * v,
            d_force_d_length: fmax * (activation * df_al * f_v + df_pe) * self.inv_opt_length,
            d_force_d_velocity: fmax * (activation * f_al * df_v + beta) * self.inv_max_velocity,
            d_force_d_activation: fmax * f_al * f_v,
        }
    }

    /// Elastic energy stored in the parallel element at `length` (J), zero at
    /// `l̃ = 0.2`: `F_max · L_opt · ∫_{0.2}^{l̃} f_PE`.
    #[inline]
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{HillFibre, HillParameters};
    /// let fib = HillFibre::new(HillParameters { max_isometric_force: 50.0, optimal_length: 0.04, ..Default::default() }).unwrap();
    /// // the energy's derivative is the conservative passive force
    /// let (l, h) = (0.05, 1e-7);
    /// let de = (fib.passive_energy(l + h) - fib.passive_energy(l - h)) / (2.0 * h);
    /// let f = fib.forces(l, 0.0, 0.0).passive_elastic;
    /// assert!((de - f).abs() < 1e-6 * f, "{de} vs {f}");
    /// assert!(fib.passive_energy(0.2 * 0.04).abs() < 1e-15); // zero at l̃ = 0.2
    /// ```
    pub fn passive_energy(&self, length: f64) -> f64 {
        self.params.max_isometric_force
            * self.params.optimal_length
            * self
                .params
                .curves
                .passive_force_length_integral(length * self.inv_opt_length)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const C: DeGrooteFregly2016 = DeGrooteFregly2016 {
        passive_strain_at_one_norm_force: 0.6,
        active_force_width_scale: 1.0,
    };

    fn central(f: impl Fn(f64) -> f64, x: f64) -> f64 {
        let h = 1e-6 * x.abs().max(1.0);
        (f(x + h) - f(x - h)) / (2.0 * h)
    }

    #[test]
    fn published_reference_values() {
        assert!((C.active_force_length(0.7) - 0.684233276772).abs() < 1e-9);
        assert!((DeGrooteFregly2016::force_velocity(-0.5) - 0.234036393549).abs() < 1e-9);
        assert!((C.passive_force_length(1.5) - 0.513374088169).abs() < 1e-9);
    }

    #[test]
    fn key_points() {
        assert!((C.active_force_length(1.0) - 1.0).abs() < 1e-12);
        assert!(DeGrooteFregly2016::force_velocity(-1.0).abs() < 1e-12);
        assert!((DeGrooteFregly2016::force_velocity(0.0) - 1.0).abs() < 1e-12);
        assert!(C.passive_force_length(MIN_NORM_FIBER_LENGTH).abs() < 1e-15);
        assert!((C.passive_force_length(1.6) - 1.0).abs() < 1e-12);
        // f_AL is unimodal; OpenSim's curve peaks at l̃ ≈ 1.0133 with f_AL ≈ 1.00107
        // (it passes through (1, 1) by construction, not through its maximum there).
        let (mut best, mut arg) = (0.0, 0.0);
        for i in 0..=1600 {
            let l = 0.2 + i as f64 * 1e-3;
            let f = C.active_force_length(l);
            if f > best {
                best = f;
                arg = l;
            }
        }
        assert!((arg - 1.0133).abs() < 1.5e-3, "peak at {arg}");
        assert!((best - 1.00107).abs() < 1e-5, "peak value {best}");
        // f_V's lengthening asymptote (OpenSim documents the range [0, 1.794]).
        let fmax = DeGrooteFregly2016::force_velocity(1.0);
        assert!(fmax > 1.7 && fmax < 1.8, "{fmax}");
    }

    #[test]
    fn force_velocity_near_isometric() {
        // Smooth through 0: slope ≈ d1·d2/√(d3²+1), symmetric finite differences agree.
        let s = DeGrooteFregly2016::force_velocity_derivative(0.0);
        assert!((s - FV_D1 * FV_D2 / (FV_D3 * FV_D3 + 1.0).sqrt()).abs() < 1e-15);
        for &dv in &[1e-6, 1e-4, 1e-2] {
            let lin = 1.0 + s * dv;
            let up = DeGrooteFregly2016::force_velocity(dv);
            let dn = DeGrooteFregly2016::force_velocity(-dv);
            assert!(up > 1.0 && dn < 1.0);
            assert!((up - lin).abs() < 5.0 * dv * dv, "dv={dv}");
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for i in 0..=160 {
            let l = 0.2 + i as f64 * 0.01;
            for c in [
                C,
                DeGrooteFregly2016 {
                    passive_strain_at_one_norm_force: 0.45,
                    active_force_width_scale: 1.6,
                },
            ] {
                let fd = central(|x| c.active_force_length(x), l);
                assert!(
                    (c.active_force_length_derivative(l) - fd).abs() < 1e-7,
                    "fAL' at {l}"
                );
                let fd = central(|x| c.passive_force_length(x), l);
                assert!(
                    (c.passive_force_length_derivative(l) - fd).abs() < 1e-7 * fd.abs().max(1.0),
                    "fPE' at {l}"
                );
                let fd = central(|x| c.passive_force_length_integral(x), l);
                assert!((c.passive_force_length(l) - fd).abs() < 1e-7, "∫fPE at {l}");
            }
        }
        for i in 0..=220 {
            let v = -1.1 + i as f64 * 0.01;
            let fd = central(DeGrooteFregly2016::force_velocity, v);
            assert!((DeGrooteFregly2016::force_velocity_derivative(v) - fd).abs() < 1e-7);
        }
    }

    #[test]
    fn monotonicity() {
        let mut prev_fv = f64::NEG_INFINITY;
        for i in 0..=2000 {
            let v = -1.0 + i as f64 * 1e-3;
            let fv = DeGrooteFregly2016::force_velocity(v);
            assert!(fv > prev_fv);
            prev_fv = fv;
        }
        let mut prev_pe = f64::NEG_INFINITY;
        for i in 0..=1600 {
            let l = 0.2 + i as f64 * 1e-3;
            let pe = C.passive_force_length(l);
            assert!(pe > prev_pe && pe >= 0.0);
            prev_pe = pe;
            // f_AL rises up to the optimum and falls after it.
            let d = C.active_force_length_derivative(l);
            if l < 1.013 {
                assert!(d > 0.0, "fAL' at {l} = {d}");
            } else if l > 1.014 {
                assert!(d < 0.0, "fAL' at {l} = {d}");
            }
        }
    }

    #[test]
    fn inverse_force_velocity_roundtrip() {
        for i in 0..=200 {
            let v = -1.0 + i as f64 * 0.01;
            let f = DeGrooteFregly2016::force_velocity(v);
            assert!((DeGrooteFregly2016::force_velocity_inverse(f) - v).abs() < 1e-12);
        }
    }

    #[test]
    fn vanishing_gaussian_width_is_not_nan() {
        // second term's width b3 + b4·x is zero at x = −b3/b4 ≈ 0.1495
        let b = ACTIVE_FORCE_LENGTH_TERMS[1];
        let x = -b[2] / b[3];
        assert_eq!(gaussian_like(x, &b), 0.0);
        assert_eq!(gaussian_like_derivative(x, &b), 0.0);
        assert!(C.active_force_length(x).is_finite());
        assert!(C.active_force_length_derivative(x).is_finite());
        for i in 0..=1000 {
            let l = -1.0 + i as f64 * 0.005;
            assert!(C.active_force_length(l).is_finite());
            assert!(C.active_force_length_derivative(l).is_finite());
        }
    }

    #[test]
    fn fibre_matches_curves_and_derivatives() {
        let p = HillParameters {
            max_isometric_force: 37.0,
            optimal_length: 0.04,
            max_contraction_velocity: 10.0,
            damping: 0.01,
            curves: DeGrooteFregly2016 {
                passive_strain_at_one_norm_force: 0.5,
                active_force_width_scale: 1.2,
            },
        };
        let fib = HillFibre::new(p).unwrap();
        let c = p.curves;
        for &(l, v, a) in &[
            (0.03, -0.1, 0.7),
            (0.04, 0.0, 1.0),
            (0.055, 0.2, 0.3),
            (0.02, -0.35, 0.05),
        ] {
            let f = fib.forces(l, v, a);
            let ln = l / 0.04;
            let vn = v / 0.4;
            assert!((f.f_al - c.active_force_length(ln)).abs() < 1e-14);
            assert!((f.f_pe - c.passive_force_length(ln)).abs() < 1e-13);
            assert!((f.f_v - DeGrooteFregly2016::force_velocity(vn)).abs() < 1e-14);
            assert!((f.active - 37.0 * a * f.f_al * f.f_v).abs() < 1e-12);
            assert!((f.damping - 37.0 * 0.01 * vn).abs() < 1e-13);
            let total = |l: f64, v: f64, a: f64| fib.forces(l, v, a).total();
            let h = 1e-7;
            let dl = (total(l + h, v, a) - total(l - h, v, a)) / (2.0 * h);
            let dv = (total(l, v + h, a) - total(l, v - h, a)) / (2.0 * h);
            let da = (total(l, v, a + 1e-6) - total(l, v, a - 1e-6)) / 2e-6;
            assert!(
                (f.d_force_d_length - dl).abs() < 1e-5 * dl.abs().max(1.0),
                "{l} {v}"
            );
            assert!((f.d_force_d_velocity - dv).abs() < 1e-5 * dv.abs().max(1.0));
            assert!((f.d_force_d_activation - da).abs() < 1e-6 * da.abs().max(1.0));
            // energy derivative = elastic force
            let de = (fib.passive_energy(l + h) - fib.passive_energy(l - h)) / (2.0 * h);
            assert!((de - f.passive_elastic).abs() < 1e-5 * f.passive_elastic.abs().max(1.0));
        }
    }

    #[test]
    fn invalid_parameters_are_named() {
        let bad = HillParameters {
            optimal_length: 0.0,
            ..Default::default()
        };
        let err = HillFibre::new(bad).unwrap_err();
        assert!(err.to_string().contains("optimal_length"), "{err}");
        let bad = HillParameters {
            damping: f64::NAN,
            ..Default::default()
        };
        assert!(HillFibre::new(bad)
            .unwrap_err()
            .to_string()
            .contains("damping"));
        let bad = HillParameters {
            curves: DeGrooteFregly2016 {
                passive_strain_at_one_norm_force: 0.6,
                active_force_width_scale: 0.5,
            },
            ..Default::default()
        };
        assert!(HillFibre::new(bad)
            .unwrap_err()
            .to_string()
            .contains("active_force_width_scale"));
    }
}
