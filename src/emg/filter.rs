//! Butterworth filters as cascades of biquads, designed in code with the
//! bilinear transform (frequency pre-warped, as `scipy.signal.butter` does).
//!
//! A filter of order N is ⌊N/2⌋ second-order sections plus one first-order
//! section when N is odd. Each section runs in transposed direct form II.
//! [`Sos::process`] does no allocation.

use std::f64::consts::PI;

use super::EmgError;

/// One second-order section `H(z) = (b0 + b1 z⁻¹ + b2 z⁻²) / (1 + a1 z⁻¹ + a2 z⁻²)`
/// with its state (transposed direct form II).
///
/// # Examples
/// ```
/// use myolattice::emg::filter::Biquad;
/// // a two-sample moving average: y[n] = (x[n] + x[n-1]) / 2
/// let mut avg = Biquad::new([0.5, 0.5, 0.0], [0.0, 0.0]);
/// assert_eq!(avg.process(2.0), 1.0);
/// assert_eq!(avg.process(4.0), 3.0);
/// assert!(avg.magnitude(250.0, 1000.0) < 0.71); // cos(pi/4) at fs/4
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    /// Numerator coefficients b0, b1, b2.
    pub b: [f64; 3],
    /// Denominator coefficients a1, a2 (a0 = 1).
    pub a: [f64; 2],
    z1: f64,
    z2: f64,
}

impl Biquad {
    /// A section with the given coefficients and zero state.
    pub fn new(b: [f64; 3], a: [f64; 2]) -> Self {
        Self {
            b,
            a,
            z1: 0.0,
            z2: 0.0,
        }
    }

    /// Filter one sample.
    #[inline]
    pub fn process(&mut self, x: f64) -> f64 {
        let y = self.b[0] * x + self.z1;
        self.z1 = self.b[1] * x - self.a[0] * y + self.z2;
        self.z2 = self.b[2] * x - self.a[1] * y;
        y
    }

    /// Set the state to the steady state for a constant input `x` (so a
    /// filter started on a signal with an offset does not ring).
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::filter::{Kind, Sos};
    /// let lp = Sos::butterworth(Kind::LowPass, 2, 5.0, 1000.0).unwrap();
    /// let mut s = lp.sections()[0].clone();
    /// s.settle(3.0);
    /// // no start-up transient on a constant signal (unit DC gain)
    /// assert!((s.process(3.0) - 3.0).abs() < 1e-12);
    /// ```
    pub fn settle(&mut self, x: f64) {
        // Steady state: y = H(1) x; z2 = b2 x - a2 y; z1 = y - b0 x.
        let gain = (self.b[0] + self.b[1] + self.b[2]) / (1.0 + self.a[0] + self.a[1]);
        let y = gain * x;
        self.z2 = self.b[2] * x - self.a[1] * y;
        self.z1 = y - self.b[0] * x;
    }

    /// Zero the state.
    pub fn reset(&mut self) {
        self.z1 = 0.0;
        self.z2 = 0.0;
    }

    /// Magnitude of the frequency response at `f` Hz for sample rate `fs`.
    pub fn magnitude(&self, f: f64, fs: f64) -> f64 {
        let w = 2.0 * PI * f / fs;
        let (c1, s1, c2, s2) = (w.cos(), w.sin(), (2.0 * w).cos(), (2.0 * w).sin());
        let nr = self.b[0] + self.b[1] * c1 + self.b[2] * c2;
        let ni = -self.b[1] * s1 - self.b[2] * s2;
        let dr = 1.0 + self.a[0] * c1 + self.a[1] * c2;
        let di = -self.a[0] * s1 - self.a[1] * s2;
        ((nr * nr + ni * ni) / (dr * dr + di * di)).sqrt()
    }
}

/// Response type of a Butterworth filter.
///
/// # Examples
/// ```
/// use myolattice::emg::filter::{Kind, Sos};
/// let hp = Sos::butterworth(Kind::HighPass, 2, 20.0, 1000.0).unwrap();
/// assert!(hp.magnitude(0.0, 1000.0) < 1e-12); // blocks DC (electrode offset)
/// assert!((hp.magnitude(400.0, 1000.0) - 1.0).abs() < 1e-2);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// Low-pass.
    LowPass,
    /// High-pass.
    HighPass,
}

/// A cascade of [`Biquad`] sections (scipy's "sos" form).
///
/// # Examples
/// ```
/// use myolattice::emg::filter::{Kind, Sos};
/// let mut lp = Sos::butterworth(Kind::LowPass, 4, 6.0, 1000.0).unwrap();
/// let mut y = 0.0;
/// for _ in 0..5000 { y = lp.process(1.0); }
/// assert!((y - 1.0).abs() < 1e-9); // unit DC gain
/// assert!(lp.magnitude(60.0, 1000.0) < 1e-3); // -80 dB a decade above the cutoff
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Sos {
    sections: Vec<Biquad>,
}

impl Sos {
    /// A cascade of the given sections.
    pub fn new(sections: Vec<Biquad>) -> Self {
        Self { sections }
    }

    /// Digital Butterworth filter of `order` (1..=16) with cutoff `cutoff_hz`
    /// (−3 dB) at sample rate `fs_hz`, by the bilinear transform with
    /// pre-warping (the same transfer function as `scipy.signal.butter(order,
    /// cutoff_hz, btype, fs=fs_hz)`).
    ///
    /// # Failures
    /// [`EmgError::Design`] for an order outside 1..=16, a sample rate that is not positive,
    /// or a cutoff not strictly between 0 and the Nyquist frequency.
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::filter::{Kind, Sos};
    /// let lp = Sos::butterworth(Kind::LowPass, 4, 6.0, 1000.0).unwrap();
    /// assert_eq!((lp.order(), lp.sections().len()), (4, 2));
    /// // -3 dB at the cutoff
    /// assert!((lp.magnitude(6.0, 1000.0) - 0.5f64.sqrt()).abs() < 1e-9);
    /// assert!(Sos::butterworth(Kind::LowPass, 4, 600.0, 1000.0).is_err()); // above Nyquist
    /// ```
    pub fn butterworth(
        kind: Kind,
        order: usize,
        cutoff_hz: f64,
        fs_hz: f64,
    ) -> Result<Self, EmgError> {
        if !(1..=16).contains(&order) {
            return Err(EmgError::Design(format!(
                "filter order {order}: use 1 to 16"
            )));
        }
        if !(fs_hz.is_finite() && fs_hz > 0.0) {
            return Err(EmgError::Design(format!(
                "sample rate {fs_hz} Hz: must be positive"
            )));
        }
        if !(cutoff_hz.is_finite() && cutoff_hz > 0.0 && cutoff_hz < 0.5 * fs_hz) {
            return Err(EmgError::Design(format!(
                "cutoff {cutoff_hz} Hz: must be in (0, {}) Hz (Nyquist at sample rate {fs_hz} Hz)",
                0.5 * fs_hz
            )));
        }
        // Pre-warped analog cutoff, normalised so the bilinear map is s = (z-1)/(z+1).
        let k = (PI * cutoff_hz / fs_hz).tan();
        let mut sections = Vec::with_capacity(order.div_ceil(2));
        for i in 0..order / 2 {
            // Pole pair of the normalised prototype: s² + s/Q + 1,
            // 1/Q = 2 sin(π(2i+1)/(2N)).
            let inv_q = 2.0 * (PI * (2 * i + 1) as f64 / (2 * order) as f64).sin();
            let norm = 1.0 / (1.0 + k * inv_q + k * k);
            let a = [2.0 * (k * k - 1.0) * norm, (1.0 - k * inv_q + k * k) * norm];
            let b = match kind {
                Kind::LowPass => {
                    let b0 = k * k * norm;
                    [b0, 2.0 * b0, b0]
                }
                Kind::HighPass => [norm, -2.0 * norm, norm],
            };
            sections.push(Biquad::new(b, a));
        }
        if order % 2 == 1 {
            let norm = 1.0 / (1.0 + k);
            let a = [(k - 1.0) * norm, 0.0];
            let b = match kind {
                Kind::LowPass => [k * norm, k * norm, 0.0],
                Kind::HighPass => [norm, -norm, 0.0],
            };
            sections.push(Biquad::new(b, a));
        }
        Ok(Self { sections })
    }

    /// The sections, in processing order.
    pub fn sections(&self) -> &[Biquad] {
        &self.sections
    }

    /// Filter one sample (no allocation).
    #[inline]
    pub fn process(&mut self, x: f64) -> f64 {
        let mut y = x;
        for s in &mut self.sections {
            y = s.process(y);
        }
        y
    }

    /// Put every section into the steady state of a constant input `x`.
    pub fn settle(&mut self, x: f64) {
        let mut y = x;
        for s in &mut self.sections {
            s.settle(y);
            let g = (s.b[0] + s.b[1] + s.b[2]) / (1.0 + s.a[0] + s.a[1]);
            y *= g;
        }
    }

    /// Zero the state of every section.
    pub fn reset(&mut self) {
        for s in &mut self.sections {
            s.reset();
        }
    }

    /// Magnitude of the frequency response at `f` Hz for sample rate `fs`.
    pub fn magnitude(&self, f: f64, fs: f64) -> f64 {
        self.sections.iter().map(|s| s.magnitude(f, fs)).product()
    }

    /// The cascade as one transfer function (b, a), highest power of z⁻¹ last,
    /// `a[0] = 1` (scipy's `output='ba'`).
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::filter::{Kind, Sos};
    /// // first-order low-pass at fs/4: b = [0.5, 0.5], a = [1, 0] (bilinear transform)
    /// let (b, a) = Sos::butterworth(Kind::LowPass, 1, 250.0, 1000.0).unwrap().transfer_function();
    /// assert!((b[0] - 0.5).abs() < 1e-12 && (b[1] - 0.5).abs() < 1e-12);
    /// assert!((a[0] - 1.0).abs() < 1e-15 && a[1].abs() < 1e-12);
    /// ```
    pub fn transfer_function(&self) -> (Vec<f64>, Vec<f64>) {
        let mut b = vec![1.0];
        let mut a = vec![1.0];
        for s in &self.sections {
            b = poly_mul(&b, &s.b);
            a = poly_mul(&a, &[1.0, s.a[0], s.a[1]]);
        }
        // A first-order section contributes a trailing zero coefficient.
        let order = self.order();
        b.truncate(order + 1);
        a.truncate(order + 1);
        (b, a)
    }

    /// Filter order (number of poles).
    pub fn order(&self) -> usize {
        self.sections
            .iter()
            .map(|s| if s.a[1] == 0.0 && s.b[2] == 0.0 { 1 } else { 2 })
            .sum()
    }

    /// Group delay at DC in samples (the low-frequency delay of the envelope).
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::filter::{Biquad, Sos};
    /// // a 3-tap symmetric average delays by exactly one sample
    /// let avg = Sos::new(vec![Biquad::new([1.0 / 3.0; 3], [0.0, 0.0])]);
    /// assert!((avg.dc_group_delay() - 1.0).abs() < 1e-9);
    /// ```
    pub fn dc_group_delay(&self) -> f64 {
        // For H = B/A, τ(0) = Σ n a_n / Σ a_n − Σ n b_n / Σ b_n (per section).
        self.sections
            .iter()
            .map(|s| {
                let sb = s.b[0] + s.b[1] + s.b[2];
                let sa = 1.0 + s.a[0] + s.a[1];
                (s.a[0] + 2.0 * s.a[1]) / sa - (s.b[1] + 2.0 * s.b[2]) / sb
            })
            .map(|t| -t)
            .sum()
    }
}

fn poly_mul(p: &[f64], q: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; p.len() + q.len() - 1];
    for (i, x) in p.iter().enumerate() {
        for (j, y) in q.iter().enumerate() {
            r[i + j] += x * y;
        }
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cutoff_is_minus_3_db() {
        for order in 1..=8 {
            for kind in [Kind::LowPass, Kind::HighPass] {
                let f = Sos::butterworth(kind, order, 25.0, 2000.0).unwrap();
                assert!((f.magnitude(25.0, 2000.0) - 0.5f64.sqrt()).abs() < 1e-12);
                assert_eq!(f.order(), order);
            }
        }
    }

    #[test]
    fn bad_designs_are_errors() {
        assert!(Sos::butterworth(Kind::LowPass, 0, 5.0, 100.0).is_err());
        assert!(Sos::butterworth(Kind::LowPass, 2, 50.0, 100.0).is_err());
        assert!(Sos::butterworth(Kind::LowPass, 2, 5.0, f64::NAN).is_err());
    }

    #[test]
    fn dc_group_delay_matches_analog_prototype() {
        // Analog 4th-order Butterworth: τ(0) = 2 (sin π/8 + sin 3π/8) / ωc.
        let fs = 10_000.0;
        let f = Sos::butterworth(Kind::LowPass, 4, 5.0, fs).unwrap();
        let analog = 2.0 * ((PI / 8.0).sin() + (3.0 * PI / 8.0).sin()) / (2.0 * PI * 5.0);
        assert!(
            (f.dc_group_delay() / fs - analog).abs() < 1e-5,
            "{}",
            f.dc_group_delay() / fs
        );
    }
}
