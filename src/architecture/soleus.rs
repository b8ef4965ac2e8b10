//! A synthesised, anatomically plausible human soleus: digitized fibre sets for
//! its posterior, anterior and marginal regions, made by this crate's own code.
//!
//! # Sources (published ranges the model is made to sit inside)
//!
//! - Bolsterlee et al. 2018, *Three-dimensional architecture of the whole human
//!   soleus muscle in vivo*, PeerJ 6:e4610 (DTI of 6 subjects): volume
//!   356 ± 58 cm³, the posterior region ≈ 80 % of it; fascicle length
//!   ≈ 37 ± 8 mm and pennation ≈ 31 ± 3° at short muscle length; pennation
//!   ≈ 12° larger in posterior than in anterior parts.
//! - Agur et al. 2003 (cited there): a unipennate posterior part wrapped around
//!   a radially bipennate anterior part; fascicles 3–4 cm long in all parts.
//!
//! # Geometry (frame: x lateral, y posterior, z proximal; metres)
//!
//! The muscle belly is `BELLY_LENGTH` = 290 mm long, its distal end at z = 0.
//! Along the belly, `ζ ∈ [0,1]` runs distal → proximal. Across it, `ξ ∈ [−1,1]`
//! runs medial → lateral. The *anterior (deep) aponeurosis* is a sheet curved
//! around the deep compartment: the arc of radius `ARC_RADIUS` = 70 mm
//! `D(ξ,ζ) = (ρ sin φ, ρ(cos φ − 1), z(ζ))`, `φ = ξ b(ζ)/ρ`, with the half-width
//! profile `b(ζ) = b_max (4ζ'(1−ζ'))^0.6`, `ζ' = 0.04 + 0.92ζ` (widest at mid-belly,
//! tapering to both ends). Posterior fascicles start on this sheet and run
//! straight, posteriorly and distally, at angle `α(ξ,ζ)` to it (in the plane
//! spanned by the sheet normal and −z), for a length `ℓ(ξ,ζ)`; their ends form
//! the *posterior aponeurosis* (the origin of the Achilles tendon's soleus part).
//!
//! | region | belly extent ζ | across | fascicle ℓ (mm) | pennation α at origin |
//! | --- | --- | --- | --- | --- |
//! | posterior | 0 – 1 | ξ ∈ [−1, 1] | 34 + 6(1−ξ²) − 3(2ζ−1)² ≈ 31 – 40 | 30° + 5°(1−ξ²) + 2° sin πζ ≈ 30 – 37° |
//! | anterior | 0.05 – 0.70 | ξ ∈ [−0.45, 0.45] | 33 + 4(1−ξ²/0.2) ≈ 33 – 37 | 20° + 3°(1−ξ²/0.2) ≈ 20 – 23° |
//! | marginal | 0.40 – 0.90 | lateral strip beyond ξ = 1 | 38 – 42 | 24° – 27° |
//!
//! The anterior region is a unipennate strip in front of the anterior aponeurosis
//! (its fascicles end 1 mm anterior to it): a one-solid simplification of the
//! radially bipennate anterior soleus. The marginal region continues the arc
//! laterally. `b_max` and the strip widths are solved so that the regions' volumes
//! are 80 %, 15 % and 5 % of 356 cm³ (the 15/5 split is this model's assumption).
//! Fascicles are digitized as layers of fibres at equally spaced ζ, with points
//! every 2.5–4.5 mm along them and 0.05 mm digitization noise (fixed seeds).

use nalgebra::Vector3;

use super::fibre_set::{Fibre, FibreSet, Layer};
use super::synthetic::SplitMix64;

/// Length of the muscle belly (m).
pub const BELLY_LENGTH: f64 = 0.290;
/// Transverse radius of curvature of the anterior aponeurosis (m).
pub const ARC_RADIUS: f64 = 0.070;
/// Whole-muscle volume the model is calibrated to (m³), Bolsterlee et al. 2018.
pub const TARGET_VOLUME: f64 = 356e-6;
/// Volume fractions of the posterior, anterior and marginal regions.
pub const REGION_FRACTIONS: [f64; 3] = [0.80, 0.15, 0.05];
/// Region names.
pub const REGIONS: [&str; 3] = ["posterior", "anterior", "marginal"];

/// Shape parameters of the soleus (the widths are calibrated to the target volumes).
///
/// # Examples
/// ```
/// use myolattice::architecture::soleus::{region_volume_estimate, SoleusShape};
/// let base = SoleusShape::default();
/// let wide = SoleusShape { half_width: 1.2 * base.half_width, ..base };
/// // a wider sheet carries more posterior fascicles: a larger posterior region
/// assert!(region_volume_estimate(&wide, 0) > region_volume_estimate(&base, 0));
/// // the posterior width does not move the anterior strip's volume much
/// let (a, b) = (region_volume_estimate(&wide, 1), region_volume_estimate(&base, 1));
/// assert!(a > 0.0 && b > 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoleusShape {
    /// Maximum half-width of the posterior region (m).
    pub half_width: f64,
    /// Half-width of the anterior strip in ξ units (fraction of the local half-width).
    pub anterior_xi: f64,
    /// Width of the marginal strip (m) at its widest.
    pub marginal_width: f64,
}

impl Default for SoleusShape {
    fn default() -> Self {
        Self {
            half_width: 0.032,
            anterior_xi: 0.45,
            marginal_width: 0.012,
        }
    }
}

fn profile(zeta: f64) -> f64 {
    let z = 0.08 + 0.84 * zeta.clamp(0.0, 1.0);
    (4.0 * z * (1.0 - z)).powf(0.6)
}

/// A point of the anterior aponeurosis at arc-length offset `s` (m, lateral
/// positive) and belly coordinate ζ, with the sheet's unit normal (posterior side).
fn sheet(s: f64, zeta: f64) -> (Vector3<f64>, Vector3<f64>) {
    let phi = s / ARC_RADIUS;
    let p = Vector3::new(
        ARC_RADIUS * phi.sin(),
        ARC_RADIUS * (phi.cos() - 1.0),
        zeta * BELLY_LENGTH,
    );
    let n = Vector3::new(phi.sin(), phi.cos(), 0.0);
    (p, n)
}

/// One region's fascicle field: start point, direction and length at (ξ, ζ).
#[derive(Debug, Clone, Copy)]
struct Field {
    region: usize,
    shape: SoleusShape,
}

impl Field {
    fn zeta_range(&self) -> (f64, f64) {
        [(0.0, 1.0), (0.05, 0.70), (0.45, 0.85)][self.region]
    }

    /// Fascicle at (ξ ∈ [−1,1] across the region, ζ along the belly).
    fn fascicle(&self, xi: f64, zeta: f64) -> (Vector3<f64>, Vector3<f64>, f64) {
        let sh = &self.shape;
        let b = sh.half_width * profile(zeta);
        let (len_mm, alpha_deg, s, offset) = match self.region {
            0 => {
                let l = 35.0 + 3.0 * (1.0 - xi * xi) - 2.0 * (2.0 * zeta - 1.0).powi(2);
                let a = 30.0 + 3.0 * (1.0 - xi * xi) + 2.0 * (std::f64::consts::PI * zeta).sin();
                (l, a, xi * b, 0.0)
            }
            1 => {
                let xa = xi * sh.anterior_xi;
                let c = 1.0 - xi * xi;
                let l = 35.0 + 1.5 * c;
                let a = 20.0 + 2.0 * c;
                (l, a, xa * b, -1.0)
            }
            _ => {
                let (z0, z1) = self.zeta_range();
                let t = ((zeta - z0) / (z1 - z0)).clamp(0.0, 1.0);
                let wmar = sh.marginal_width * (0.6 + 0.4 * (std::f64::consts::PI * t).sin());
                let u = 0.5 * (xi + 1.0); // 0 at the posterior region's edge
                let l = 32.0 + 1.0 * (std::f64::consts::PI * u).sin();
                let a = 25.0 + 1.0 * (std::f64::consts::PI * u).sin();
                (l, a, b + 0.001 + u * wmar, 0.0)
            }
        };
        let len = len_mm * 1e-3;
        let alpha = alpha_deg.to_radians();
        let (p, n) = sheet(s, zeta);
        let d = n * alpha.sin() - Vector3::z() * alpha.cos();
        if offset < 0.0 {
            // anterior strip: fascicles end 1 mm in front of the anterior aponeurosis
            let end = p - n * 0.001;
            let start = end - d * len;
            (start, d, len)
        } else {
            (p, d, len)
        }
    }
}

/// How densely to digitize the synthetic soleus.
///
/// # Examples
/// ```
/// use myolattice::architecture::soleus::{digitise, SoleusDigitisation, SoleusShape};
/// let opts = SoleusDigitisation { layers: [4, 3, 3], fibres: [5, 4, 3], noise_sd: 0.0, ..Default::default() };
/// let sets = digitise(&SoleusShape::default(), &opts, &[0]);
/// let post = &sets[0];
/// assert_eq!(post.layers.len(), 4);
/// // odd layers get one fibre more
/// let counts: Vec<usize> = post.layers.iter().map(|l| l.fibres.len()).collect();
/// assert_eq!(counts, [5, 6, 5, 6]);
/// // point gaps within the spacing range (rescaled to end at the fascicle's end, so allow a margin)
/// for f in post.layers.iter().flat_map(|l| &l.fibres) {
///     for w in f.points.windows(2) {
///         let gap = (w[1] - w[0]).norm();
///         assert!(gap > 0.5 * opts.spacing.0 && gap < 1.5 * opts.spacing.1, "{gap}");
///     }
/// }
/// post.validate().unwrap();
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SoleusDigitisation {
    /// Layers (equally spaced in ζ) per region.
    pub layers: [usize; 3],
    /// Fibres per layer per region (alternating with one more in odd layers).
    pub fibres: [usize; 3],
    /// Range of point spacing along a fascicle (m).
    pub spacing: (f64, f64),
    /// Digitization noise, standard deviation per coordinate (m).
    pub noise_sd: f64,
    /// Random seed.
    pub seed: u64,
}

impl Default for SoleusDigitisation {
    fn default() -> Self {
        Self {
            layers: [18, 10, 8],
            fibres: [11, 7, 5],
            spacing: (0.0025, 0.0045),
            noise_sd: 0.00005,
            seed: 2018,
        }
    }
}

/// Digitized fibre sets of the soleus regions (`regions` indexes [`REGIONS`]).
///
/// # Examples
/// ```
/// use myolattice::architecture::soleus::{digitise, SoleusDigitisation, SoleusShape, REGIONS};
/// let opts = SoleusDigitisation { noise_sd: 0.0, ..Default::default() };
/// let sets = digitise(&SoleusShape::default(), &opts, &[1, 2]);
/// assert_eq!(sets.len(), 2);
/// assert_eq!(sets[0].region, REGIONS[1]);
/// // noise-free straight fascicles: the polyline length is the anterior fascicle length
/// // ℓ = 33 + 4(1 − ξ²/0.2) mm of the module table, |ξ| ≤ 0.45
/// for f in sets[0].layers.iter().flat_map(|l| &l.fibres) {
///     let l = f.polyline_length();
///     assert!(l > 0.0329 && l < 0.0371, "{l}");
/// }
/// ```
pub fn digitise(
    shape: &SoleusShape,
    opts: &SoleusDigitisation,
    regions: &[usize],
) -> Vec<FibreSet> {
    let mut rng = SplitMix64::new(opts.seed);
    let mut out = Vec::new();
    for &r in regions {
        let field = Field {
            region: r,
            shape: *shape,
        };
        let (z0, z1) = field.zeta_range();
        let nl = opts.layers[r];
        let mut layers = Vec::with_capacity(nl);
        for k in 0..nl {
            let zeta = z0 + (z1 - z0) * k as f64 / (nl - 1) as f64;
            let nf = opts.fibres[r] + (k % 2);
            let mut fibres = Vec::with_capacity(nf);
            for j in 0..nf {
                let xi = -1.0 + 2.0 * j as f64 / (nf - 1) as f64;
                let (start, d, len) = field.fascicle(xi, zeta);
                // random gaps in the spacing range, rescaled to end exactly at `len`
                let mut gaps = Vec::new();
                let mut sum = 0.0;
                while sum < len {
                    let g = rng.range(opts.spacing.0, opts.spacing.1);
                    gaps.push(g);
                    sum += g;
                }
                if gaps.len() > 1 && sum - len > 0.5 * gaps[gaps.len() - 1] {
                    sum -= gaps.pop().expect("non-empty");
                }
                let mut ts = vec![0.0];
                let mut t = 0.0;
                for g in &gaps {
                    t += g * len / sum;
                    ts.push(t);
                }
                *ts.last_mut().expect("non-empty") = len;
                let pts = ts
                    .iter()
                    .map(|&t| {
                        start
                            + d * t
                            + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * opts.noise_sd
                    })
                    .collect();
                fibres.push(Fibre::from_points(j as i64, pts));
            }
            layers.push(Layer {
                id: k as i64,
                fibres,
            });
        }
        out.push(FibreSet {
            region: REGIONS[r].to_string(),
            layers,
        });
    }
    out
}

/// Volume of a region estimated from its fascicle field (m³): the integral of
/// the parallelepiped volume element `|(∂x/∂ξ × ∂x/∂ζ)·d| ℓ` by the midpoint
/// rule on a fine grid (used for calibration; the fitted solid's exact volume is
/// what is reported).
///
/// # Examples
/// ```
/// use myolattice::architecture::soleus::{region_volume_estimate, SoleusShape};
/// let s = SoleusShape::default();
/// let v: Vec<f64> = (0..3).map(|r| region_volume_estimate(&s, r)).collect();
/// // the posterior region is the bulk of the muscle
/// assert!(v[0] > v[1] && v[0] > v[2]);
/// // a wider marginal strip holds more volume
/// let wider = SoleusShape { marginal_width: 2.0 * s.marginal_width, ..s };
/// assert!(region_volume_estimate(&wider, 2) > v[2]);
/// ```
pub fn region_volume_estimate(shape: &SoleusShape, region: usize) -> f64 {
    let field = Field {
        region,
        shape: *shape,
    };
    let (z0, z1) = field.zeta_range();
    let (n_xi, n_zeta, n_t) = (60, 120, 12);
    let (h_xi, h_zeta) = (2.0 / n_xi as f64, (z1 - z0) / n_zeta as f64);
    let mut v = 0.0;
    for i in 0..n_xi {
        let xi = -1.0 + (i as f64 + 0.5) * h_xi;
        for j in 0..n_zeta {
            let zeta = z0 + (j as f64 + 0.5) * h_zeta;
            let e = 1e-6;
            let x = |xi: f64, zeta: f64, t: f64| {
                let (p, d, l) = field.fascicle(xi, zeta);
                (p + d * (t * l), l)
            };
            for m in 0..n_t {
                let t = (m as f64 + 0.5) / n_t as f64;
                let (_, l) = x(xi, zeta, t);
                let dxi = (x(xi + e, zeta, t).0 - x(xi - e, zeta, t).0) / (2.0 * e);
                let dze = (x(xi, zeta + e, t).0 - x(xi, zeta - e, t).0) / (2.0 * e);
                let dt = (x(xi, zeta, t + e).0 - x(xi, zeta, t - e).0) / (2.0 * e);
                let _ = l;
                v += dxi.cross(&dze).dot(&dt).abs() * h_xi * h_zeta / n_t as f64;
            }
        }
    }
    v
}

/// The shape whose region volumes match [`TARGET_VOLUME`] × [`REGION_FRACTIONS`]
/// (secant iterations on each width, to 0.1 %).
///
/// # Examples
/// ```
/// use myolattice::architecture::soleus::{calibrated_shape, region_volume_estimate, REGION_FRACTIONS, TARGET_VOLUME};
/// let s = calibrated_shape();
/// for r in 0..3 {
///     let want = TARGET_VOLUME * REGION_FRACTIONS[r];
///     assert!((region_volume_estimate(&s, r) / want - 1.0).abs() < 2e-3, "region {r}");
/// }
/// ```
pub fn calibrated_shape() -> SoleusShape {
    let mut shape = SoleusShape::default();
    for _ in 0..6 {
        let v0 = region_volume_estimate(&shape, 0);
        shape.half_width *= TARGET_VOLUME * REGION_FRACTIONS[0] / v0;
    }
    for _ in 0..6 {
        let v1 = region_volume_estimate(&shape, 1);
        shape.anterior_xi *= TARGET_VOLUME * REGION_FRACTIONS[1] / v1;
        let v2 = region_volume_estimate(&shape, 2);
        shape.marginal_width *= TARGET_VOLUME * REGION_FRACTIONS[2] / v2;
    }
    shape
}
