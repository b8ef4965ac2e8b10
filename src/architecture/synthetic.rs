//! An analytic pennate muscle with known fibre lengths, pennation angles and
//! volume, and a "digitizer" that samples it like a dissection would (irregular
//! point spacing, noise, shuffled rows). Used by the accuracy tests.
//!
//! # Geometry
//!
//! In a planar frame `(x, y)` the deep aponeurosis is the line `y = 0` and the
//! superficial one the line `y = h₀ + k·x`. Fibres are straight, all with
//! direction `(cos α, sin α)`; fibre `s ∈ [0, S]` starts at `(s, 0)` and ends on
//! the superficial aponeurosis after `t(s) = (h₀ + k s)/(sin α − k cos α)`.
//! The planar section is the quadrilateral swept by the fibres; its copies for
//! `z ∈ [0, W]` are stacked as layers. The whole block is then bent around an
//! axis parallel to y at radius `R` (`(x, y, z) ↦ ((R+z) sin(x/R), y, (R+z) cos(x/R) − R)`),
//! which turns the fibres into helices on cylinders. Everything stays closed-form:
//!
//! - speed factor `c(z) = √(((R+z)/R)² cos²α + sin²α)`, fibre length `t(s)·c(z)`;
//! - pennation against the deep aponeurosis (the plane y = 0): `asin(sin α / c)`;
//! - against the superficial one: `asin(r |sin α − k cos α| / (c √(k²R² + r²)))`, `r = R + z`;
//! - volume `A·(W + W²/(2R))`, `A` the area of the planar quadrilateral.
//!
//! Layers are digitized in order of decreasing z (layer 0 at z = W), so that
//! (fibre, s, layer) is right-handed: the fibre through parameters `(ṽ, w̃)` of
//! a fit is the one with `s = ṽS`, `z = (1 − w̃)W` (to within the CVSF's
//! chord-length parametrisation).

use nalgebra::Vector3;

use super::fibre_set::{Fibre, FibreSet, Layer};

/// A small deterministic pseudo-random generator (SplitMix64) for synthetic data.
///
/// # Examples
/// ```
/// use myolattice::architecture::synthetic::SplitMix64;
/// // deterministic: the same seed, the same stream
/// let (mut a, mut b) = (SplitMix64::new(42), SplitMix64::new(42));
/// assert!((0..100).all(|_| a.next_u64() == b.next_u64()));
/// // uniform draws in [0, 1) with mean ½, normal draws with mean 0 and variance 1
/// let mut r = SplitMix64::new(1);
/// let n = 20_000;
/// let u: Vec<f64> = (0..n).map(|_| r.uniform()).collect();
/// assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
/// assert!((u.iter().sum::<f64>() / n as f64 - 0.5).abs() < 0.01);
/// let z: Vec<f64> = (0..n).map(|_| r.normal()).collect();
/// let mean = z.iter().sum::<f64>() / n as f64;
/// let var = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
/// assert!(mean.abs() < 0.03 && (var - 1.0).abs() < 0.05);
/// // a shuffle is a permutation
/// let mut v: Vec<u32> = (0..50).collect();
/// r.shuffle(&mut v);
/// v.sort();
/// assert_eq!(v, (0..50).collect::<Vec<_>>());
/// ```
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
    /// Shuffles a slice in place (Fisher–Yates).
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            let j = (self.next_u64() % (i as u64 + 1)) as usize;
            v.swap(i, j);
        }
    }
}

/// The analytic pennate muscle (see the module docs). Lengths in metres, angles in radians.
///
/// # Examples
/// ```
/// use myolattice::architecture::synthetic::PennateMuscle;
/// // unbent: fibres are straight segments between y = 0 and y = h₀ + k x
/// let m = PennateMuscle { bend_radius: f64::INFINITY, ..Default::default() };
/// let s = 0.02;
/// let t = m.planar_length(s);
/// let end = m.point(s, t, 0.01);
/// assert!((end.y - (m.h0 + m.slope * end.x)).abs() < 1e-15);
/// assert_eq!(m.fibre_length(s, 0.01), t);
/// assert_eq!(m.pennation_start(s, 0.0), m.alpha); // against the flat deep aponeurosis
/// // no bend: the volume is the section swept over the width
/// assert!((m.volume() - m.section_area() * m.width).abs() < 1e-18);
/// // bending around R lengthens the outer fibres by (R + z)/R along x
/// let bent = PennateMuscle::default();
/// assert!(bent.fibre_length(s, bent.width) > bent.fibre_length(s, 0.0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PennateMuscle {
    /// Fibre angle α to the deep aponeurosis in the planar frame.
    pub alpha: f64,
    /// Distance between the aponeuroses at s = 0 (m).
    pub h0: f64,
    /// Slope k of the superficial aponeurosis.
    pub slope: f64,
    /// Extent S of the fibre origins along the deep aponeurosis (m).
    pub extent: f64,
    /// Width W of the layer stack (m).
    pub width: f64,
    /// Bend radius R (m); `f64::INFINITY` for no bend.
    pub bend_radius: f64,
}

impl Default for PennateMuscle {
    fn default() -> Self {
        Self {
            alpha: 25f64.to_radians(),
            h0: 0.015,
            slope: 0.1,
            extent: 0.06,
            width: 0.04,
            bend_radius: 0.08,
        }
    }
}

/// How to digitize a [`PennateMuscle`].
///
/// # Examples
/// ```
/// use myolattice::architecture::synthetic::{DigitiseOptions, PennateMuscle};
/// let m = PennateMuscle::default();
/// let opts = DigitiseOptions { fibres_per_layer: vec![4, 5, 4], noise_sd: 0.0, ..Default::default() };
/// let set = m.digitise(&opts);
/// assert_eq!(set.layers.iter().map(|l| l.fibres.len()).collect::<Vec<_>>(), [4, 5, 4]);
/// // layer 0 at z = W, fibre 0 at s = 0: its first point is the fibre's start
/// let first = set.layers[0].fibres[0].points[0];
/// assert!((first - m.point(0.0, 0.0, m.width)).norm() < 1e-15);
/// // noise-free points lie on the fibre, so the polyline is a little shorter than the helix
/// let f = &set.layers[0].fibres[0];
/// let l = m.fibre_length(0.0, m.width);
/// assert!(f.polyline_length() <= l && f.polyline_length() > 0.999 * l);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DigitiseOptions {
    /// Number of fibres in each layer (the number of layers is its length).
    pub fibres_per_layer: Vec<usize>,
    /// Range of the arc-length gap between consecutive points (m).
    pub spacing: (f64, f64),
    /// Standard deviation of the Gaussian noise on each coordinate (m).
    pub noise_sd: f64,
    /// Seed of the random generator.
    pub seed: u64,
}

impl Default for DigitiseOptions {
    fn default() -> Self {
        Self {
            fibres_per_layer: vec![8, 10, 9, 11, 8, 10, 9],
            spacing: (0.001, 0.005),
            noise_sd: 0.0002,
            seed: 7,
        }
    }
}

impl PennateMuscle {
    /// Length t(s) of a fibre in the planar frame.
    pub fn planar_length(&self, s: f64) -> f64 {
        (self.h0 + self.slope * s) / (self.alpha.sin() - self.slope * self.alpha.cos())
    }

    fn ratio(&self, z: f64) -> f64 {
        if self.bend_radius.is_finite() {
            (self.bend_radius + z) / self.bend_radius
        } else {
            1.0
        }
    }

    fn speed(&self, z: f64) -> f64 {
        let (sa, ca) = self.alpha.sin_cos();
        ((self.ratio(z) * ca).powi(2) + sa * sa).sqrt()
    }

    /// The point at `τ` along fibre `s` of layer `z` (τ ∈ [0, t(s)]).
    pub fn point(&self, s: f64, tau: f64, z: f64) -> Vector3<f64> {
        let (sa, ca) = self.alpha.sin_cos();
        let x = s + tau * ca;
        let y = tau * sa;
        if self.bend_radius.is_finite() {
            let r = self.bend_radius + z;
            let th = x / self.bend_radius;
            Vector3::new(r * th.sin(), y, r * th.cos() - self.bend_radius)
        } else {
            Vector3::new(x, y, z)
        }
    }

    /// True length of fibre `(s, z)`.
    pub fn fibre_length(&self, s: f64, z: f64) -> f64 {
        self.planar_length(s) * self.speed(z)
    }

    /// True pennation of fibre `(s, z)` against the deep aponeurosis (its start).
    pub fn pennation_start(&self, _s: f64, z: f64) -> f64 {
        (self.alpha.sin() / self.speed(z)).asin()
    }

    /// True pennation of fibre `(s, z)` against the superficial aponeurosis (its end).
    pub fn pennation_end(&self, _s: f64, z: f64) -> f64 {
        let (sa, ca) = self.alpha.sin_cos();
        let k = self.slope;
        let c = self.speed(z);
        if self.bend_radius.is_finite() {
            let r = self.bend_radius + z;
            let kr = k * self.bend_radius;
            (r * (sa - k * ca).abs() / (c * (kr * kr + r * r).sqrt())).asin()
        } else {
            ((sa - k * ca).abs() / (1.0 + k * k).sqrt()).asin()
        }
    }

    /// Area of the planar quadrilateral section (m²).
    pub fn section_area(&self) -> f64 {
        let (sa, ca) = self.alpha.sin_cos();
        let (t0, t1) = (self.planar_length(0.0), self.planar_length(self.extent));
        let p = [
            (0.0, 0.0),
            (self.extent, 0.0),
            (self.extent + t1 * ca, t1 * sa),
            (t0 * ca, t0 * sa),
        ];
        let mut a = 0.0;
        for i in 0..4 {
            let (x0, y0) = p[i];
            let (x1, y1) = p[(i + 1) % 4];
            a += x0 * y1 - x1 * y0;
        }
        0.5 * a.abs()
    }

    /// True volume (m³).
    pub fn volume(&self) -> f64 {
        let w = self.width;
        let bend = if self.bend_radius.is_finite() {
            w * w / (2.0 * self.bend_radius)
        } else {
            0.0
        };
        self.section_area() * (w + bend)
    }

    /// Truth at fit parameters `(v, w)`: (length, pennation start, pennation end).
    pub fn truth_at(&self, v: f64, w: f64) -> (f64, f64, f64) {
        let (s, z) = (v * self.extent, (1.0 - w) * self.width);
        (
            self.fibre_length(s, z),
            self.pennation_start(s, z),
            self.pennation_end(s, z),
        )
    }

    /// Digitizes the muscle: layers at equally spaced z (decreasing), fibres at equally spaced
    /// s, points at random arc-length gaps in `opts.spacing` (first and last point
    /// at the fibre's ends), each coordinate perturbed by N(0, noise_sd²).
    pub fn digitise(&self, opts: &DigitiseOptions) -> FibreSet {
        let mut rng = SplitMix64::new(opts.seed);
        let nl = opts.fibres_per_layer.len();
        let mut layers = Vec::with_capacity(nl);
        for (k, &nf) in opts.fibres_per_layer.iter().enumerate() {
            let z = self.width * (1.0 - k as f64 / (nl - 1).max(1) as f64);
            let mut fibres = Vec::with_capacity(nf);
            for j in 0..nf {
                let s = self.extent * j as f64 / (nf - 1).max(1) as f64;
                let t = self.planar_length(s);
                // random gaps in planar τ (arc length ∝ τ), rescaled to end at t
                let c = self.speed(z);
                let mut gaps = Vec::new();
                let mut sum = 0.0;
                while sum < t * c {
                    let g = rng.range(opts.spacing.0, opts.spacing.1);
                    gaps.push(g);
                    sum += g;
                }
                let scale = t / sum;
                let mut tau = 0.0;
                let mut pts = Vec::with_capacity(gaps.len() + 1);
                let noise = |rng: &mut SplitMix64| {
                    Vector3::new(rng.normal(), rng.normal(), rng.normal()) * opts.noise_sd
                };
                pts.push(self.point(s, 0.0, z) + noise(&mut rng));
                for (i, g) in gaps.iter().enumerate() {
                    tau += g * scale;
                    let tt = if i + 1 == gaps.len() { t } else { tau };
                    pts.push(self.point(s, tt, z) + noise(&mut rng));
                }
                fibres.push(Fibre::from_points(j as i64, pts));
            }
            layers.push(Layer {
                id: k as i64,
                fibres,
            });
        }
        FibreSet {
            region: "synthetic".to_string(),
            layers,
        }
    }
}

/// CSV text of `sets` with the data rows in random order (header first).
///
/// # Examples
/// ```
/// use myolattice::architecture::{synthetic::{shuffled_csv, PennateMuscle}, FibreSet, LengthUnit};
/// let set = PennateMuscle::default().digitise(&Default::default());
/// let sets = std::slice::from_ref(&set);
/// let text = shuffled_csv(sets, 9);
/// let ordered = FibreSet::to_csv_string(sets, &[]);
/// assert_ne!(text, ordered);
/// // the reader orders rows by their indices: the same points come back as from the
/// // ordered text (both written with 8 decimals of a metre, so within 5 nm of the set)
/// let back = FibreSet::parse_csv(&text, "shuffled.csv", LengthUnit::Metre).unwrap();
/// let want = FibreSet::parse_csv(&ordered, "ordered.csv", LengthUnit::Metre).unwrap();
/// for ((a, b), c) in back[0].layers.iter().zip(&want[0].layers).zip(&set.layers) {
///     for ((fa, fb), fc) in a.fibres.iter().zip(&b.fibres).zip(&c.fibres) {
///         assert_eq!(fa.points, fb.points);
///         assert!(fa.points.iter().zip(&fc.points).all(|(p, q)| (p - q).amax() <= 5e-9 + 1e-15));
///     }
/// }
/// ```
pub fn shuffled_csv(sets: &[FibreSet], seed: u64) -> String {
    let text = FibreSet::to_csv_string(sets, &[]);
    let mut lines: Vec<&str> = text.lines().collect();
    let header = lines.remove(0);
    SplitMix64::new(seed).shuffle(&mut lines);
    let mut out = String::with_capacity(text.len());
    out.push_str(header);
    out.push('\n');
    for l in lines {
        out.push_str(l);
        out.push('\n');
    }
    out
}

// ---------------------------------------------------------------------------------------
// A random family of analytic muscles (issue 13): pennation gradients, curved
// aponeuroses, thin wedge corners, unipennate and bipennate, irregular digitization.
// ---------------------------------------------------------------------------------------

/// One half (or the whole, if unipennate) of an [`AnalyticMuscle`]: a planar-fibred
/// pennate block with closed-form fibre ends.
///
/// In the frame `(x, y, z)`, layer `z ∈ [0, W]` holds the fibres `s ∈ [0, S]` that start
/// on the deep aponeurosis `y = g(z) = κ (z − W/2)²` at `(s, g(z), z)` and run straight in
/// the plane z = const with angle `α(s) = α₀ + (α₁ − α₀) s/S` to the x axis, until they meet
/// the superficial aponeurosis `y = g(z) + φ(z) H(x)`, with `H(x) = h₀ + k x + q x²` and
/// `φ(z) = φ₀ + (φ₁ − φ₀) z/W`. The length `t(s, z)` is the smallest positive root of
/// `t sin α = φ H(s + t cos α)`, a quadratic (solved in closed form). With `σ = −1` the
/// block is mirrored (`y → −y`), the other half of a bipennate muscle.
///
/// Closed-form truths:
/// - pennation at the start: `asin(sin α / √(1 + g'²))`;
/// - pennation at the end: `asin(|sin α − φ H'(x_e) cos α| / √(1 + (φH')² + (g' + φ'H)²))`
///   at `x_e = s + t cos α` (the angle between the fibre and the tangent plane of the
///   aponeurosis, i.e. 90° − the angle to its normal `∇(y − g − φH)`);
/// - volume `∫₀ᵂ A(z) dz`, with `A(z)` the area of the planar section (two straight
///   fibres, the deep segment and the parabolic superficial arc; Green's theorem, exact),
///   integrated by 10-point Gauss–Legendre on 16 panels.
///
/// # Examples
/// ```
/// # use myolattice::architecture::synthetic::PennateHalf;
/// // a parallelogram section: fibres at 30° between two flat, parallel aponeuroses 10 mm apart
/// let a = 30f64.to_radians();
/// let half = PennateHalf {
///     extent: 0.05, width: 0.02, alpha: (a, a), thickness: (0.01, 0.0, 0.0),
///     phi: (1.0, 1.0), deep_curvature: 0.0, side: 1.0,
/// };
/// // length h₀ / sin α, both angles α, volume S·h₀·W
/// assert!((half.fibre_length(0.01, 0.005).unwrap() - 0.02).abs() < 1e-15);
/// assert!((half.pennation_start(0.01, 0.005) - a).abs() < 1e-12);
/// assert!((half.pennation_end(0.01, 0.005).unwrap() - a).abs() < 1e-12);
/// assert!((half.volume().unwrap() / (0.05 * 0.01 * 0.02) - 1.0).abs() < 1e-12);
/// let end = half.point(0.01, 0.02, 0.005);
/// assert!((end - nalgebra::Vector3::new(0.01 + 0.02 * a.cos(), 0.01, 0.005)).norm() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PennateHalf {
    /// Extent S of the deep aponeurosis along x (m).
    pub extent: f64,
    /// Width W across the layers (m).
    pub width: f64,
    /// Fibre angle α at s = 0 and at s = S (radians).
    pub alpha: (f64, f64),
    /// Coefficients (h₀, k, q) of H(x) (m, 1, 1/m).
    pub thickness: (f64, f64, f64),
    /// φ at z = 0 and at z = W.
    pub phi: (f64, f64),
    /// Curvature κ of the deep aponeurosis across the width (1/m).
    pub deep_curvature: f64,
    /// +1, or −1 for the mirrored half.
    pub side: f64,
}

impl PennateHalf {
    fn alpha_at(&self, s: f64) -> f64 {
        self.alpha.0 + (self.alpha.1 - self.alpha.0) * s / self.extent
    }
    fn phi_at(&self, z: f64) -> f64 {
        self.phi.0 + (self.phi.1 - self.phi.0) * z / self.width
    }
    fn g(&self, z: f64) -> f64 {
        self.deep_curvature * (z - 0.5 * self.width).powi(2)
    }
    fn dg(&self, z: f64) -> f64 {
        2.0 * self.deep_curvature * (z - 0.5 * self.width)
    }
    fn h(&self, x: f64) -> f64 {
        let (h0, k, q) = self.thickness;
        h0 + k * x + q * x * x
    }
    fn dh(&self, x: f64) -> f64 {
        self.thickness.1 + 2.0 * self.thickness.2 * x
    }

    /// Length of fibre `(s, z)` (closed form); `None` if it never meets the superficial aponeurosis.
    pub fn fibre_length(&self, s: f64, z: f64) -> Option<f64> {
        let a = self.alpha_at(s);
        let (sa, ca) = a.sin_cos();
        let phi = self.phi_at(z);
        let (h0, k, q) = self.thickness;
        let qa = phi * q * ca * ca;
        let qb = phi * (k * ca + 2.0 * q * s * ca) - sa;
        let qc = phi * (h0 + k * s + q * s * s);
        let disc = qb * qb - 4.0 * qa * qc;
        if !(qc > 0.0) || disc < 0.0 || qb >= 0.0 {
            return None;
        }
        let t = 2.0 * qc / (-qb + disc.sqrt());
        (t > 0.0 && t.is_finite()).then_some(t)
    }

    /// The point at distance `tau` along fibre `(s, z)`.
    pub fn point(&self, s: f64, tau: f64, z: f64) -> Vector3<f64> {
        let (sa, ca) = self.alpha_at(s).sin_cos();
        Vector3::new(s + tau * ca, self.side * (self.g(z) + tau * sa), z)
    }

    /// True pennation (radians) of fibre `(s, z)` at its start (deep aponeurosis).
    pub fn pennation_start(&self, s: f64, z: f64) -> f64 {
        let sa = self.alpha_at(s).sin();
        (sa / (1.0 + self.dg(z).powi(2)).sqrt()).asin()
    }

    /// True pennation (radians) of fibre `(s, z)` at its end (superficial aponeurosis).
    pub fn pennation_end(&self, s: f64, z: f64) -> Option<f64> {
        let t = self.fibre_length(s, z)?;
        let (sa, ca) = self.alpha_at(s).sin_cos();
        let xe = s + t * ca;
        let phi = self.phi_at(z);
        let dphi = (self.phi.1 - self.phi.0) / self.width;
        let n = Vector3::new(-phi * self.dh(xe), 1.0, -(self.dg(z) + dphi * self.h(xe)));
        Some(
            ((sa - phi * self.dh(xe) * ca).abs() / n.norm())
                .min(1.0)
                .asin(),
        )
    }

    /// Area of the planar section at `z` (m²).
    pub fn section_area(&self, z: f64) -> Option<f64> {
        let g = self.g(z);
        let phi = self.phi_at(z);
        let (t0, t1) = (
            self.fibre_length(0.0, z)?,
            self.fibre_length(self.extent, z)?,
        );
        let p = |s: f64, t: f64| {
            let (sa, ca) = self.alpha_at(s).sin_cos();
            (s + t * ca, g + t * sa)
        };
        let (a0, b0) = (0.0, g);
        let (a1, b1) = (self.extent, g);
        let (a2, b2) = p(self.extent, t1);
        let (a3, b3) = p(0.0, t0);
        // ½∮(x dy − y dx): deep segment, fibre S, superficial arc (from a2 back to a3), fibre 0
        let mut area = 0.5 * (a0 * b1 - a1 * b0) + 0.5 * (a1 * b2 - a2 * b1);
        // arc y(x) = g + φ H(x): ½∫ (x y' − y) dx from a2 to a3, a quadratic: 2-point GL is exact
        let (m, r) = (0.5 * (a2 + a3), 0.5 * (a3 - a2));
        let node = 1.0 / 3f64.sqrt();
        for x in [m - r * node, m + r * node] {
            area += 0.5 * r * (x * phi * self.dh(x) - (g + phi * self.h(x)));
        }
        area += 0.5 * (a3 * b0 - a0 * b3);
        Some(area)
    }

    /// True volume (m³).
    pub fn volume(&self) -> Option<f64> {
        let panels = 16;
        let h = self.width / panels as f64;
        let f = |z: f64| self.section_area(z).unwrap_or(f64::NAN);
        let v: f64 = (0..panels)
            .map(|p| super::quadrature::gauss_legendre_10(&f, p as f64 * h, (p + 1) as f64 * h))
            .sum();
        v.is_finite().then_some(v)
    }

    /// det ∂X/∂(ũ, ṽ, w̃) of the map `X = point(ṽS, ũ t, w̃W)` (central differences of the
    /// closed form); used to check a random case and to measure its wedge.
    pub fn det_j(&self, u: f64, v: f64, w: f64) -> Option<f64> {
        let e = 1e-6;
        let x = |u: f64, v: f64, w: f64| -> Option<Vector3<f64>> {
            let (s, z) = (v * self.extent, w * self.width);
            Some(self.point(s, u * self.fibre_length(s, z)?, z))
        };
        let c = |a: f64| a.clamp(e, 1.0 - e);
        let (u, v, w) = (c(u), c(v), c(w));
        let du = (x(u + e, v, w)? - x(u - e, v, w)?) / (2.0 * e);
        let dv = (x(u, v + e, w)? - x(u, v - e, w)?) / (2.0 * e);
        let dw = (x(u, v, w + e)? - x(u, v, w - e)?) / (2.0 * e);
        Some(nalgebra::Matrix3::from_columns(&[du, dv, dw]).determinant() * self.side)
    }
}

/// How a family case is digitized.
///
/// # Examples
/// ```
/// # use myolattice::architecture::synthetic::PennateHalf;
/// // a parallelogram section: fibres at 30° between two flat, parallel aponeuroses 10 mm apart
/// let a = 30f64.to_radians();
/// let half = PennateHalf {
///     extent: 0.05, width: 0.02, alpha: (a, a), thickness: (0.01, 0.0, 0.0),
///     phi: (1.0, 1.0), deep_curvature: 0.0, side: 1.0,
/// };
/// # use myolattice::architecture::synthetic::{AnalyticMuscle, FamilyDigitise};
/// let d = FamilyDigitise {
///     fibres_per_layer: vec![5, 6, 5, 6], points: (5, 8), noise_sd: 0.0,
///     cluster_probability: 0.0, gap_probability: 0.0,
/// };
/// let m = AnalyticMuscle { halves: vec![half], digitise: vec![d], wedge_ratio: 1.0 };
/// let set = m.digitised(3).remove(0);
/// assert_eq!(set.region, "half0");
/// for (l, &nf) in set.layers.iter().zip(&m.digitise[0].fibres_per_layer) {
///     assert_eq!(l.fibres.len(), nf);
///     // noise-free points on straight fibres: every polyline is the fibre, h₀ / sin α long
///     assert!(l.fibres.iter().all(|f| (f.polyline_length() - 0.02).abs() < 1e-12));
/// }
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct FamilyDigitise {
    /// Number of fibres in each layer (number of layers = its length).
    pub fibres_per_layer: Vec<usize>,
    /// Range of the number of points per fibre (inclusive).
    pub points: (usize, usize),
    /// Noise SD per coordinate (m).
    pub noise_sd: f64,
    /// Probability that a fibre has a cluster of 2–3 points closer than 0.1 mm.
    pub cluster_probability: f64,
    /// Probability that a fibre's interior points leave a gap of 30–50 % of its length.
    pub gap_probability: f64,
}

/// A random analytic muscle: one or two [`PennateHalf`] blocks with their digitizations.
///
/// # Examples
/// ```
/// # use myolattice::architecture::synthetic::PennateHalf;
/// // a parallelogram section: fibres at 30° between two flat, parallel aponeuroses 10 mm apart
/// let a = 30f64.to_radians();
/// let half = PennateHalf {
///     extent: 0.05, width: 0.02, alpha: (a, a), thickness: (0.01, 0.0, 0.0),
///     phi: (1.0, 1.0), deep_curvature: 0.0, side: 1.0,
/// };
/// # use myolattice::architecture::synthetic::{AnalyticMuscle, FamilyDigitise};
/// let d = FamilyDigitise {
///     fibres_per_layer: vec![5, 6, 5, 6], points: (5, 8), noise_sd: 0.0,
///     cluster_probability: 0.0, gap_probability: 0.0,
/// };
/// let m = AnalyticMuscle { halves: vec![half], digitise: vec![d], wedge_ratio: 1.0 };
/// // the fibre starts map back to their fibres: the truth is the closed form
/// let starts: Vec<_> = [0.0, 0.02, 0.05].iter().map(|&s| m.halves[0].point(s, 0.0, 0.01)).collect();
/// let t = AnalyticMuscle::truth_at_starts(&m.halves[0], &starts).unwrap();
/// assert!((t.length - 0.02).abs() < 1e-12 && (t.start - a).abs() < 1e-12);
/// assert_eq!(m.digitised(5), m.digitised(5)); // deterministic per seed
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct AnalyticMuscle {
    /// The halves (one if unipennate, two mirrored ones if bipennate).
    pub halves: Vec<PennateHalf>,
    /// Digitization of each half.
    pub digitise: Vec<FamilyDigitise>,
    /// True det J at the thinnest corner over det J at the centre (smallest of the halves).
    pub wedge_ratio: f64,
}

/// A case's truth averaged over seeds: mean length, mean pennation at both ends (radians).
///
/// # Examples
/// ```
/// use myolattice::architecture::synthetic::AnalyticMuscle;
/// # use myolattice::architecture::synthetic::PennateHalf;
/// // a parallelogram section: fibres at 30° between two flat, parallel aponeuroses 10 mm apart
/// let a = 30f64.to_radians();
/// let half = PennateHalf {
///     extent: 0.05, width: 0.02, alpha: (a, a), thickness: (0.01, 0.0, 0.0),
///     phi: (1.0, 1.0), deep_curvature: 0.0, side: 1.0,
/// };
/// let starts: Vec<_> = [(0.0, 0.0), (0.025, 0.01), (0.05, 0.02)].iter().map(|&(s, z)| half.point(s, 0.0, z)).collect();
/// let t = AnalyticMuscle::truth_at_starts(&half, &starts).unwrap();
/// // every fibre of a parallelogram block is alike: the means are the closed form
/// assert!((t.length - 0.01 / a.sin()).abs() < 1e-12);
/// assert!((t.start - a).abs() < 1e-12 && (t.end - a).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfTruth {
    /// Mean fibre length (m).
    pub length: f64,
    /// Mean pennation at the start (radians).
    pub start: f64,
    /// Mean pennation at the end (radians).
    pub end: f64,
}

impl AnalyticMuscle {
    /// Draws a random valid case from `rng`: unipennate or bipennate (1 in 3), pennation
    /// 5–45° with a gradient of up to ±15° along the muscle, curved deep (sag up to 3 mm)
    /// and superficial aponeuroses, fibre lengths varying ±30 %, a thin wedge corner
    /// (true det J 3–6 % of its centre value, set by bisection on the corner's thickness) in
    /// 1 case in 3 (drawn before the retries of invalid draws, so wedges keep that share), 4–8 layers of 6–12 fibres
    /// (counts differ between layers), 5–15 points per fibre, noise 0–0.5 mm.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::synthetic::{AnalyticMuscle, SplitMix64};
    /// let m = AnalyticMuscle::random(&mut SplitMix64::new(1));
    /// let sets = m.digitised(2);
    /// assert_eq!(sets.len(), m.halves.len());
    /// assert!(m.halves[0].volume().unwrap() > 0.0);
    /// ```
    pub fn random(rng: &mut SplitMix64) -> Self {
        // the kind is drawn once, before the retries, so that the rejection of invalid
        // draws (more frequent for wedges) does not thin out the wedges
        let wedge = rng.uniform() < 1.0 / 3.0;
        for _ in 0..100_000 {
            if let Some(m) = Self::try_random(rng, wedge) {
                return m;
            }
        }
        panic!("no valid random muscle in 100000 draws");
    }

    fn try_random(rng: &mut SplitMix64, wedge: bool) -> Option<Self> {
        let bipennate = rng.uniform() < 1.0 / 3.0;
        let noise_sd = rng.range(0.0, 0.5e-3);
        let n_halves = if bipennate { 2 } else { 1 };
        let extent = rng.range(0.04, 0.08);
        let width = rng.range(0.02, 0.04);
        let mut halves = Vec::new();
        let mut digitise = Vec::new();
        let mut wedge_ratio = f64::INFINITY;
        for h in 0..n_halves {
            let a0 = rng.range(5.0, 45.0);
            let a1 = (a0 + rng.range(-15.0, 15.0)).clamp(5.0, 45.0);
            let (a0, a1) = (a0.to_radians(), a1.to_radians());
            let amid = 0.5 * (a0 + a1);
            // centre fibre length 30–60 mm → thickness at the centre
            let lc = rng.range(0.03, 0.06);
            let hc = lc * amid.sin();
            // a wedge: the thickness at s = 0 and along z = 0 is a fraction ρ of the
            // centre's, so the corner (0, 0) is thin; ρ is set below for a drawn ratio
            let grow = rng.range(0.0, 0.3);
            let (d, g, dmid) = (
                rng.range(-0.3, 0.3),
                rng.range(-0.2, 0.2),
                1.0 + rng.range(-0.1, 0.1),
            );
            let sag = rng.range(0.0, 0.003) * if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
            let target = rng.range(0.03, 0.06);
            let make = |rho: f64| {
                let (d0, dm, d1, phi) = if wedge {
                    (rho, 1.0, 1.0 + grow, (rho, 1.0))
                } else {
                    (1.0 - d, dmid, 1.0 + d, (1.0 - g, 1.0 + g))
                };
                // H through (0, hc d0), (S/2, hc dm), (S, hc d1)
                let (y0, ym, y1) = (hc * d0, hc * dm, hc * d1);
                let s = extent;
                let q = 2.0 * (y0 - 2.0 * ym + y1) / (s * s);
                let k = (y1 - y0) / s - q * s;
                PennateHalf {
                    extent,
                    width,
                    alpha: (a0, a1),
                    thickness: (y0, k, q),
                    phi,
                    deep_curvature: sag / (0.5 * width).powi(2),
                    side: if h == 0 { 1.0 } else { -1.0 },
                }
            };
            let g: Vec<f64> = (0..9).map(|i| i as f64 / 8.0).collect();
            // smallest det J over the centre's on a 9³ grid (faces, edges, corners included);
            // None if a fibre never ends or det J ≤ 0 somewhere
            let min_ratio_of = |half: &PennateHalf| -> Option<f64> {
                let centre = half.det_j(0.5, 0.5, 0.5)?;
                let mut r = f64::INFINITY;
                for &u in &g {
                    for &v in &g {
                        for &w in &g {
                            let x = half.det_j(u, v, w)? / centre;
                            if !(x > 0.0) {
                                return None;
                            }
                            r = r.min(x);
                        }
                    }
                }
                Some(r)
            };
            let half = if wedge {
                // the ratio grows with ρ: bisection for the drawn target (3–6 %), as in
                // issue13_muscle, so that a wedge is drawn in 1 case in 3 and kept
                let (mut lo, mut hi) = (0.01, 0.6);
                let r_lo = min_ratio_of(&make(lo)).unwrap_or(0.0);
                let r_hi = min_ratio_of(&make(hi))?;
                if !(r_lo < target && r_hi > target) {
                    return None;
                }
                for _ in 0..30 {
                    let mid = 0.5 * (lo + hi);
                    if min_ratio_of(&make(mid)).is_none_or(|r| r < target) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                make(hi)
            } else {
                make(1.0)
            };
            // validity: every fibre ends, det J > 0 on a grid, fibres not too short
            let min_ratio = min_ratio_of(&half)?;
            half.volume().filter(|v| *v > 0.0)?;
            // realistic ends: pennation of at least 4° against both aponeuroses
            for &v in &g {
                for &w in &g {
                    let (s, z) = (v * extent, w * width);
                    if half.pennation_start(s, z) < 4f64.to_radians()
                        || half.pennation_end(s, z)? < 4f64.to_radians()
                    {
                        return None;
                    }
                }
            }
            if wedge {
                if !(0.03..=0.06).contains(&min_ratio) {
                    return None;
                }
            } else if min_ratio < 0.2 {
                return None;
            }
            wedge_ratio = wedge_ratio.min(min_ratio);
            let layers = 4 + (rng.next_u64() % 5) as usize;
            let fibres_per_layer = (0..layers)
                .map(|_| 6 + (rng.next_u64() % 7) as usize)
                .collect();
            digitise.push(FamilyDigitise {
                fibres_per_layer,
                points: (5, 15),
                noise_sd,
                cluster_probability: 0.4,
                gap_probability: 0.4,
            });
            halves.push(half);
        }
        Some(Self {
            halves,
            digitise,
            wedge_ratio,
        })
    }

    /// Digitizes every half (one fibre set per half, regions `half0`, `half1`).
    pub fn digitised(&self, seed: u64) -> Vec<FibreSet> {
        let mut rng = SplitMix64::new(seed);
        self.halves
            .iter()
            .zip(&self.digitise)
            .enumerate()
            .map(|(h, (half, d))| digitise_half(half, d, &mut rng, &format!("half{h}")))
            .collect()
    }

    /// Truth for the fibres of a fitted solid that start at `starts` (their u = 0
    /// points): each start is mapped back to its fibre `(s, z) = (x, z)` of the closed
    /// form, and lengths and angles are averaged.
    pub fn truth_at_starts(half: &PennateHalf, starts: &[Vector3<f64>]) -> Option<HalfTruth> {
        let (mut l, mut a, mut b) = (0.0, 0.0, 0.0);
        for p in starts {
            let s = p.x.clamp(0.0, half.extent);
            let z = p.z.clamp(0.0, half.width);
            l += half.fibre_length(s, z)?;
            a += half.pennation_start(s, z);
            b += half.pennation_end(s, z)?;
        }
        let n = starts.len() as f64;
        Some(HalfTruth {
            length: l / n,
            start: a / n,
            end: b / n,
        })
    }
}

/// Random interior positions along a fibre of length `t` (fractions in (0, 1)), with
/// optional clusters (< 0.1 mm) and a gap of 30–50 % of the fibre.
fn fibre_fractions(rng: &mut SplitMix64, n: usize, t: f64, d: &FamilyDigitise) -> Vec<f64> {
    let interior = n.saturating_sub(2);
    let mut f: Vec<f64> = (0..interior).map(|_| rng.range(0.02, 0.98)).collect();
    f.sort_by(f64::total_cmp);
    if interior >= 2 && rng.uniform() < d.gap_probability {
        // squeeze the interior points to one side, leaving a gap of 30–50 % of the fibre
        let gap = rng.range(0.3, 0.5);
        let left = rng.uniform() < 0.5;
        for x in f.iter_mut() {
            *x = if left {
                *x * (1.0 - gap)
            } else {
                gap + *x * (1.0 - gap)
            };
        }
    }
    if interior >= 2 && rng.uniform() < d.cluster_probability {
        // replace up to two points by companions 0.01–0.1 mm from a third
        let i = (rng.next_u64() % interior as u64) as usize;
        let base = f[i];
        let extra = 1 + (rng.next_u64() % 2) as usize;
        let mut off = 0.0;
        for e in 0..extra.min(interior - 1) {
            off += rng.range(0.01e-3, 0.1e-3) / t;
            let j = (i + 1 + e) % interior;
            f[j] = (base + off).min(0.999);
        }
        f.sort_by(f64::total_cmp);
    }
    f
}

fn digitise_half(
    half: &PennateHalf,
    d: &FamilyDigitise,
    rng: &mut SplitMix64,
    region: &str,
) -> FibreSet {
    let nl = d.fibres_per_layer.len();
    let mut layers = Vec::with_capacity(nl);
    for (k, &nf) in d.fibres_per_layer.iter().enumerate() {
        let z = half.width * k as f64 / (nl - 1) as f64;
        let mut fibres = Vec::with_capacity(nf);
        for j in 0..nf {
            let s = half.extent * j as f64 / (nf - 1) as f64;
            let t = half.fibre_length(s, z).expect("valid case");
            let n = d.points.0 + (rng.next_u64() % (d.points.1 - d.points.0 + 1) as u64) as usize;
            let mut fr = vec![0.0];
            fr.extend(fibre_fractions(rng, n, t, d));
            fr.push(1.0);
            let pts = fr
                .iter()
                .map(|&f| {
                    half.point(s, f * t, z)
                        + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * d.noise_sd
                })
                .collect();
            fibres.push(Fibre::from_points(j as i64, pts));
        }
        layers.push(Layer {
            id: k as i64,
            fibres,
        });
    }
    FibreSet {
        region: region.to_string(),
        layers,
    }
}

/// The issue-13 failing case: unipennate, pennation 22° → 34° along the muscle, deep
/// aponeurosis curved across its width (3 mm sag over 30 mm), a thin wedge corner (true
/// det J 4.0 % of the centre), layers of 9–12 fibres, 6–10 points per fibre at irregular
/// spacing with clustered points (13 µm and 74 µm apart, then a long gap), 0.2 mm noise.
///
/// Built constructively: extent 100 mm, width 30 mm, superficial aponeurosis
/// `y = g(z) + φ(z) (h₀ + 0.28 x)` with `φ` from 0.5 (at z = 0) to 1. Its slope (at most
/// 15.6°) stays below the smallest fibre angle (22°), so every fibre meets it at 5.8° or
/// more, and `t α' < sin α` everywhere (fibres fan but never cross), so det J > 0 on the
/// whole cube. The thin corner is `(s, z) = (0, 0)`, where the thickness `φ h₀` is smallest;
/// `h₀` is found by bisection so that the smallest det J on a 9³ grid of the parameter cube
/// (faces, edges and corners included) is 4.0 % of the centre value (`h₀` ≈ 0.89 mm:
/// corner fibres ≈ 1.8 mm long, centre fibres ≈ 39 mm, the longest ≈ 88 mm).
///
/// # Examples
/// ```
/// let m = myolattice::architecture::synthetic::issue13_muscle();
/// assert!((m.wedge_ratio - 0.04).abs() < 1e-3, "{}", m.wedge_ratio);
/// ```
pub fn issue13_muscle() -> AnalyticMuscle {
    let (a0, a1) = (22f64.to_radians(), 34f64.to_radians());
    let (extent, width, slope, phi0) = (0.10, 0.03, 0.28, 0.5);
    let half = |h0: f64| PennateHalf {
        extent,
        width,
        alpha: (a0, a1),
        thickness: (h0, slope, 0.0),
        phi: (phi0, 1.0),
        deep_curvature: 0.003 / (0.5 * width).powi(2),
        side: 1.0,
    };
    let grid: Vec<f64> = (0..9).map(|i| i as f64 / 8.0).collect();
    let ratio = |h: &PennateHalf| -> f64 {
        let centre = h.det_j(0.5, 0.5, 0.5).expect("centre fibre ends");
        let mut r = f64::INFINITY;
        for &u in &grid {
            for &v in &grid {
                for &w in &grid {
                    r = r.min(h.det_j(u, v, w).expect("every fibre ends") / centre);
                }
            }
        }
        r
    };
    // the ratio grows with h₀: bisection on [0.1 mm, 10 mm]
    let (mut lo, mut hi) = (1e-4, 1e-2);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if ratio(&half(mid)) < 0.04 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let h = half(0.5 * (lo + hi));
    AnalyticMuscle {
        halves: vec![h],
        digitise: vec![FamilyDigitise {
            fibres_per_layer: vec![9, 11, 10, 12, 9, 11, 10],
            points: (6, 10),
            noise_sd: 0.2e-3,
            cluster_probability: 0.5,
            gap_probability: 0.5,
        }],
        wedge_ratio: ratio(&h),
    }
}

/// The issue's named fibre: points 13 µm and 74 µm apart followed by a 31 mm gap, on
/// fibre 4 of layer 3 of [`issue13_muscle`]'s digitization (the rest as [`AnalyticMuscle::digitised`]).
///
/// # Examples
/// ```
/// use myolattice::architecture::synthetic::{issue13_digitised, issue13_muscle};
/// let set = issue13_digitised(1);
/// let plain = issue13_muscle().digitised(1).remove(0);
/// // only the named fibre differs: six points (τ = 0, 4 mm, +13 µm, +74 µm, +31 mm, end)
/// assert_eq!(set.layers[3].fibres[4].points.len(), 6);
/// for (k, (a, b)) in set.layers.iter().zip(&plain.layers).enumerate() {
///     for (j, (fa, fb)) in a.fibres.iter().zip(&b.fibres).enumerate() {
///         assert_eq!(fa == fb, (k, j) != (3, 4));
///     }
/// }
/// ```
pub fn issue13_digitised(seed: u64) -> FibreSet {
    let m = issue13_muscle();
    let mut set = m.digitised(seed).remove(0);
    let half = &m.halves[0];
    let nl = m.digitise[0].fibres_per_layer.len();
    let (k, j) = (3usize, 4usize);
    let nf = m.digitise[0].fibres_per_layer[k];
    let z = half.width * k as f64 / (nl - 1) as f64;
    let s = half.extent * j as f64 / (nf - 1) as f64;
    let t = half.fibre_length(s, z).expect("valid");
    let mut rng = SplitMix64::new(seed ^ 0x5eed);
    let taus = [
        0.0,
        0.004,
        0.004 + 13e-6,
        0.004 + 87e-6,
        0.004 + 87e-6 + 0.031,
        t,
    ];
    let taus: Vec<f64> = taus.iter().map(|&x| x.min(t)).collect();
    let pts = taus
        .iter()
        .map(|&tau| {
            half.point(s, tau, z)
                + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * m.digitise[0].noise_sd
        })
        .collect();
    set.layers[k].fibres[j] = Fibre::from_points(j as i64, pts);
    set
}

/// Errors of one fitted half against its closed-form truth.
///
/// # Examples
/// ```
/// use myolattice::architecture::FitOptions;
/// # use myolattice::architecture::synthetic::PennateHalf;
/// // a parallelogram section: fibres at 30° between two flat, parallel aponeuroses 10 mm apart
/// let a = 30f64.to_radians();
/// let half = PennateHalf {
///     extent: 0.05, width: 0.02, alpha: (a, a), thickness: (0.01, 0.0, 0.0),
///     phi: (1.0, 1.0), deep_curvature: 0.0, side: 1.0,
/// };
/// # use myolattice::architecture::synthetic::{AnalyticMuscle, FamilyDigitise};
/// let d = FamilyDigitise {
///     fibres_per_layer: vec![5, 6, 5, 6], points: (5, 8), noise_sd: 0.0,
///     cluster_probability: 0.0, gap_probability: 0.0,
/// };
/// let m = AnalyticMuscle { halves: vec![half], digitise: vec![d], wedge_ratio: 1.0 };
/// // an affine block, noise-free: the cubic fit reproduces it, so every error vanishes
/// let e = m.fit_and_compare(3, [4, 4, 4], 3, &FitOptions::default()).unwrap()[0];
/// assert!(e.length.abs() < 1e-6 && e.volume.abs() < 1e-6);
/// assert!(e.start_deg.abs() < 1e-4 && e.end_deg.abs() < 1e-4);
/// assert!(!e.smoothed && !e.approximating);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfErrors {
    /// Relative error of the mean fibre length.
    pub length: f64,
    /// Error of the mean pennation at the start (degrees).
    pub start_deg: f64,
    /// Error of the mean pennation at the end (degrees).
    pub end_deg: f64,
    /// Relative error of the volume.
    pub volume: f64,
    /// Whether the interpolating CVSF folded and the smoothing one was used.
    pub smoothed: bool,
    /// Whether the approximating solid fit was used.
    pub approximating: bool,
}

/// Why [`AnalyticMuscle::compare_sets`] could not compare a half.
///
/// # Examples
/// ```
/// use myolattice::architecture::synthetic::CompareError;
/// let e = CompareError::Undefined { region: "posterior".into(), what: "volume" };
/// assert_eq!(e.to_string(), "region posterior: the closed-form volume is undefined");
/// assert!(!e.is_fold());
/// ```
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// The fit of the half's digitization failed.
    #[error("region {region}: fit failed")]
    Fit {
        /// The half's region.
        region: String,
        /// The fit's error.
        #[source]
        source: Box<super::ArchitectureFitError>,
    },
    /// Measuring the fitted solid's fibres failed.
    #[error("region {region}: measuring the fitted fibres failed")]
    Measure {
        /// The half's region.
        region: String,
        /// The measurement's error.
        #[source]
        source: super::MeasureError,
    },
    /// The closed form has no value for this half (a fibre never reaches the aponeurosis).
    #[error("region {region}: the closed-form {what} is undefined")]
    Undefined {
        /// The half's region.
        region: String,
        /// Which truth.
        what: &'static str,
    },
}

impl CompareError {
    /// Whether the fit was refused because a solid (or its CVSF) folds.
    pub fn is_fold(&self) -> bool {
        matches!(
            self,
            CompareError::Fit { source, .. } if matches!(
                **source,
                super::ArchitectureFitError::SolidFolds { .. } | super::ArchitectureFitError::CvsfFolds(_)
            )
        )
    }
}

impl AnalyticMuscle {
    /// Digitizes (seed `seed`), fits every half with [`super::fit_robust`] (lattice
    /// `size`, degree `degree`), measures 256 Sobol fibres and compares mean length, mean
    /// pennation at both ends and volume with the closed form.
    ///
    /// # Failures
    /// [`CompareError`] naming the half's region: its fit or measurement failed, or the
    /// closed form is undefined for it.
    pub fn fit_and_compare(
        &self,
        seed: u64,
        size: [usize; 3],
        degree: usize,
        opts: &super::FitOptions,
    ) -> Result<Vec<HalfErrors>, CompareError> {
        let sets = self.digitised(seed);
        self.compare_sets(&sets, size, degree, opts)
    }

    /// As [`AnalyticMuscle::fit_and_compare`] for given digitizations (one per half).
    ///
    /// # Failures
    /// [`CompareError`] naming the half's region: its fit or measurement failed, or the
    /// closed form is undefined for it.
    pub fn compare_sets(
        &self,
        sets: &[FibreSet],
        size: [usize; 3],
        degree: usize,
        opts: &super::FitOptions,
    ) -> Result<Vec<HalfErrors>, CompareError> {
        let seeds = super::sobol_seeds(256);
        let mut out = Vec::new();
        for (half, set) in self.halves.iter().zip(sets) {
            let fit = super::fit_robust(set, size, [degree; 3], opts).map_err(|source| {
                CompareError::Fit {
                    region: set.region.clone(),
                    source: Box::new(source),
                }
            })?;
            let solid = &fit.fit.solid;
            let m =
                super::measure_fibres(solid, &seeds).map_err(|source| CompareError::Measure {
                    region: set.region.clone(),
                    source,
                })?;
            let starts: Vec<Vector3<f64>> =
                seeds.iter().map(|s| solid.eval(0.0, s[0], s[1])).collect();
            let truth =
                Self::truth_at_starts(half, &starts).ok_or_else(|| CompareError::Undefined {
                    region: set.region.clone(),
                    what: "fibre length or pennation",
                })?;
            let n = m.len() as f64;
            let length = m.iter().map(|f| f.length).sum::<f64>() / n;
            let start = m.iter().map(|f| f.pennation_start).sum::<f64>() / n;
            let end = m.iter().map(|f| f.pennation_end).sum::<f64>() / n;
            let vt = half.volume().ok_or_else(|| CompareError::Undefined {
                region: set.region.clone(),
                what: "volume",
            })?;
            out.push(HalfErrors {
                length: (length - truth.length) / truth.length,
                start_deg: (start - truth.start).to_degrees(),
                end_deg: (end - truth.end).to_degrees(),
                volume: (solid.volume() - vt) / vt,
                smoothed: matches!(fit.prepared.cvsf.method(), super::CvsfMethod::Smoothing(_)),
                approximating: matches!(fit.fit.method, super::SolidMethod::LeastSquares { .. }),
            });
        }
        Ok(out)
    }
}
