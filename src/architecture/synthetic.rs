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
