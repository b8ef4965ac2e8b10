//! Parametric muscle architectures (issue 16, point 1): a [`MuscleSpec`] (the
//! `myolattice-spec` format, version 1) turned into closed-form muscles that can be
//! digitized like a dissection, fitted through the same path as real data, and measured
//! back against their own truths.
//!
//! Pure: no file I/O here (the YAML reader and the writers are in `crate::io::spec`).
//!
//! # Kinds
//!
//! * **Pennate** (unipennate, bipennate, multipennate): every compartment is a
//!   [`PennateHalf`] (planar fibres starting on a deep aponeurosis, ending on a superficial
//!   one, closed-form ends) with a linear width taper applied across the layers
//!   ([`PennateBlock`]). In the compartment's frame the deep aponeurosis runs along x from 0
//!   to S (`aponeurosis.length`), y points from the deep to the superficial aponeurosis and
//!   z runs across the width. A fibre that starts at `x = s` has the angle
//!   `α(s) = α₀ + (α₁ − α₀) s/S` to the x axis and, at mid-width, the length
//!   `ℓ(s)`, with `ℓ(0) = ℓ₀` and `ℓ(S) = ℓ₁` exactly (`fibres.length`); the superficial
//!   aponeurosis is the parabola through both fibres' ends whose mid-chord bulge is
//!   `curvature.superficial_sag`, so the lengths in between follow from it (closed form).
//!   The deep aponeurosis sags by `curvature.deep_sag` across each compartment's width;
//!   the thickness across the width scales by `belly.thickness_across` (linear). The width
//!   is `aponeurosis.width` at x = 0 and x = S, linear in x (every x-section is scaled
//!   about the muscle's centre line, which keeps the fibres straight).
//!   A bipennate muscle is two mirrored halves on one shared central aponeurosis; a
//!   multipennate one `compartments` halves: bipennate pairs side by side across the
//!   width (the last one single if the count is odd), each pair `width / pairs` wide.
//! * **Fusiform** ([`FusiformBelly`]): fibres run the whole belly length L along x,
//!   fibre `(p, r) ∈ [−1, 1]²` at `(x, c(x) + r T(x)/2, p W(x)/2)` with width W and
//!   thickness T quadratic in x (through the proximal, middle and distal values of
//!   `belly.width` / `belly.thickness`) and a bow `c(x) = 4 b ξ(1 − ξ)`, `ξ = x/L`
//!   (`curvature.bow`). The cross-section is a rectangle; the origin and insertion
//!   faces are the end planes x = 0 and x = L.
//!
//! # Truths (what `myolattice measure` must find)
//!
//! [`FibreTruth`] holds a fibre's length and its angles to the two end faces, the
//! quantities [`super::measure_fibres`] reports. For a pennate compartment, with
//! `m(x)` the width scale (`m(0) = 1`), `B = (z − Z_c) m'` and `d = (cos α, sin α, B cos α)`:
//!
//! - length `t(s, z) |d|`, `t` the planar length of [`PennateHalf::fibre_length`];
//! - at the deep aponeurosis `asin(m(s) sin α / (|d| |n₀|))`, `n₀ = (−B g', −m(s), g')`;
//! - at the superficial one `asin(D |sin α − A cos α| / (|d| |n₁|))`,
//!   `n₁ = (AD − BC, −D, C)`, with `A = φH'`, `C = g' + φ'H`, `D = m` at the fibre's end;
//! - volume `∫ (A(z) + m' Mₓ(z)) dz`, `A` the section area and `Mₓ` its first moment
//!   (Green's theorem, exact on the straight edges and the parabolic arc), 10-point
//!   Gauss–Legendre on 16 panels across the width.
//!
//! For the fusiform belly, with `e(x) = (1, c' + r T'/2, p W'/2)`: length `∫₀ᴸ |e| dx`
//! (adaptive Gauss–Legendre to 1e-12), angle to the end plane `asin(1/|e|)` at x = 0 and
//! x = L (90° for a fibre along the line of action), volume `∫₀ᴸ W T dx` (exact).
//!
//! # Examples
//! ```
//! use myolattice::architecture::parametric::{MuscleSpec, ArchitectureKind};
//! let spec = MuscleSpec::example(ArchitectureKind::Unipennate);
//! let m = spec.build().unwrap();
//! let c = &m.compartments[0];
//! // the requested fibre length and pennation at the proximal end, mid-width
//! let t = c.truth_at(0.0, 0.5).unwrap();
//! assert!((t.length - 0.045).abs() < 1e-12);
//! assert!((t.start.to_degrees() - 20.0).abs() < 1e-9);
//! assert!(m.volume().unwrap() > 0.0);
//! ```

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::fibre_set::{Fibre, FibreSet, Layer};
use super::quadrature::{gauss_legendre_10, integrate_adaptive};
use super::synthetic::{PennateHalf, SplitMix64};
use crate::spline::Face;

/// The format tag every spec file carries.
pub const SPEC_FORMAT_TAG: &str = "myolattice-spec";
/// The spec format version this library reads.
pub const SPEC_FORMAT_VERSION: u32 = 1;

/// A muscle architecture to generate (the `myolattice-spec` file, version 1). SI metres;
/// angles in degrees. See the module docs and `docs/spec-format.md`.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// let s = MuscleSpec::example(ArchitectureKind::Fusiform);
/// s.validate().unwrap();
/// assert_eq!(s.build().unwrap().compartments.len(), 1);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    /// Always [`SPEC_FORMAT_TAG`].
    pub format: String,
    /// Always [`SPEC_FORMAT_VERSION`].
    pub version: u32,
    /// Muscle name (model names and file names derive from it).
    pub name: String,
    /// Region name (default: the name); compartments of a multi-compartment muscle get
    /// `_0`, `_1`, … appended.
    #[serde(default)]
    pub region: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// The architecture kind.
    pub architecture: ArchitectureKind,
    /// Number of pennate compartments (multipennate only, ≥ 3; default 4).
    #[serde(default)]
    pub compartments: Option<usize>,
    /// Belly shape.
    #[serde(default)]
    pub belly: BellySpec,
    /// The deep (fibre-origin) aponeurosis of each pennate compartment.
    #[serde(default)]
    pub aponeurosis: Option<AponeurosisSpec>,
    /// Fibre length and pennation (pennate kinds).
    #[serde(default)]
    pub fibres: Option<FibreSpec>,
    /// Curvature of aponeuroses or belly.
    #[serde(default)]
    pub curvature: CurvatureSpec,
    /// Origin and insertion regions (default: see [`AttachmentSpec`]).
    #[serde(default)]
    pub attachments: Option<AttachmentSpec>,
    /// How the generated muscle is digitized.
    #[serde(default)]
    pub digitise: DigitiseSpec,
    /// How the digitization is fitted.
    #[serde(default)]
    pub fit: FitSpec,
}

/// The four architecture kinds.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// // written in lower case in a spec file, and back
/// let k: ArchitectureKind = serde_saphyr::from_str("bipennate").unwrap();
/// assert_eq!(k, ArchitectureKind::Bipennate);
/// assert_eq!(serde_saphyr::to_string(&k).unwrap().trim(), "bipennate");
/// // one compartment, two mirrored ones, or `compartments` of them
/// for (kind, n) in [(ArchitectureKind::Unipennate, 1), (ArchitectureKind::Bipennate, 2)] {
///     assert_eq!(MuscleSpec::example(kind).build().unwrap().compartments.len(), n);
/// }
/// let mut s = MuscleSpec::example(ArchitectureKind::Multipennate);
/// s.compartments = Some(5);
/// assert_eq!(s.build().unwrap().compartments.len(), 5);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ArchitectureKind {
    /// Fibres along the line of action, spindle-shaped belly.
    Fusiform,
    /// One pennate compartment.
    Unipennate,
    /// Two mirrored compartments on a shared central aponeurosis.
    Bipennate,
    /// Three or more compartments (bipennate pairs side by side).
    Multipennate,
}

impl ArchitectureKind {
    fn name(self) -> &'static str {
        match self {
            Self::Fusiform => "fusiform",
            Self::Unipennate => "unipennate",
            Self::Bipennate => "bipennate",
            Self::Multipennate => "multipennate",
        }
    }
}

/// Belly shape.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, Body, MuscleSpec};
/// // a pennate muscle given by its belly length: S = length − ℓ₁ cos α₁
/// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// s.aponeurosis.as_mut().unwrap().length = None;
/// s.belly.length = Some(0.09);
/// let m = s.build().unwrap();
/// let Body::Pennate(b) = &m.compartments[0].body else { panic!("a pennate body") };
/// let (l1, a1) = (s.fibres.as_ref().unwrap().length[1], s.fibres.as_ref().unwrap().pennation_deg[1]);
/// assert!((b.half.extent - (0.09 - l1 * a1.to_radians().cos())).abs() < 1e-15);
/// // giving both lengths is an error that names both
/// s.aponeurosis.as_mut().unwrap().length = Some(0.06);
/// let e = s.validate().unwrap_err().to_string();
/// assert!(e.contains("aponeurosis.length = 0.06") && e.contains("belly.length = 0.09"), "{e}");
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BellySpec {
    /// Belly length along the line of action (m). Fusiform: required. Pennate: optional,
    /// instead of `aponeurosis.length` (then `S = length − ℓ₁ cos α₁`).
    #[serde(default)]
    pub length: Option<f64>,
    /// Fusiform: width (m) at the proximal end, middle and distal end (1 value = constant,
    /// 2 = linear, 3 = quadratic through the three).
    #[serde(default)]
    pub width: Option<Vec<f64>>,
    /// Fusiform: thickness (m), as `width`.
    #[serde(default)]
    pub thickness: Option<Vec<f64>>,
    /// Pennate: relative thickness at the two side edges of a compartment (z = 0 and
    /// z = W), linear across; the fibre lengths apply at mid-width. Default `[1, 1]`.
    #[serde(default)]
    pub thickness_across: Option<[f64; 2]>,
}

/// The deep aponeurosis of a pennate compartment.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{AponeurosisSpec, ArchitectureKind, Body, MuscleSpec};
/// let a: AponeurosisSpec = serde_saphyr::from_str("{length: 0.06, width: [0.03, 0.025]}").unwrap();
/// let s = MuscleSpec::example(ArchitectureKind::Multipennate); // 4 compartments: 2 pairs
/// assert_eq!(s.aponeurosis.as_ref(), Some(&a));
/// for (i, c) in s.build().unwrap().compartments.iter().enumerate() {
///     let Body::Pennate(b) = &c.body else { panic!("a pennate body") };
///     // each pair is width / pairs wide, the pairs side by side
///     assert_eq!(b.half.width, 0.03 / 2.0);
///     assert_eq!(b.z_offset, (i / 2) as f64 * 0.015);
///     // the width scale m(x) = 1 + m'x runs from 1 to the distal / proximal width ratio
///     assert!((1.0 + b.taper * 0.06 - 0.025 / 0.03).abs() < 1e-15);
/// }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AponeurosisSpec {
    /// Length S along the muscle (m); omit to derive it from `belly.length`.
    #[serde(default)]
    pub length: Option<f64>,
    /// Width of the whole muscle (m) at the proximal and distal end of the deep
    /// aponeurosis (1 value = constant).
    pub width: Vec<f64>,
}

/// Fibre length and pennation of a pennate compartment, proximal → distal (1 value = no
/// gradient, 2 = linear gradient along the deep aponeurosis).
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, CurvatureSpec, FibreSpec, MuscleSpec};
/// // one value each (no gradient) between flat, parallel aponeuroses
/// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// s.fibres = Some(FibreSpec { length: vec![0.04], pennation_deg: vec![25.0] });
/// s.curvature = CurvatureSpec::default();
/// s.belly.thickness_across = None;
/// let c = &s.build().unwrap().compartments[0];
/// for v in [0.0, 0.5, 1.0] {
///     // every mid-width fibre has the requested length, and meets both aponeuroses at α
///     let t = c.truth_at(v, 0.5).unwrap();
///     assert!((t.length - 0.04).abs() < 1e-12);
///     assert!((t.start.to_degrees() - 25.0).abs() < 1e-9);
///     assert!((t.end - t.start).abs() < 1e-9);
/// }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FibreSpec {
    /// Fibre length at mid-width (m).
    pub length: Vec<f64>,
    /// Pennation: angle of the fibres to the deep aponeurosis (degrees, in (0, 90)).
    pub pennation_deg: Vec<f64>,
}

/// Curvatures (m); all default 0.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, CurvatureSpec, FibreSpec, MuscleSpec};
/// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// s.fibres = Some(FibreSpec { length: vec![0.04], pennation_deg: vec![25.0] });
/// s.curvature = CurvatureSpec::default();
/// let sum = s.build().unwrap().compartments[0].summary();
/// // flat: the superficial aponeurosis is the deep one moved along the fibres, S long
/// let big_s = s.aponeurosis.as_ref().unwrap().length.unwrap();
/// assert!((sum.superficial_aponeurosis_length_m.unwrap() - big_s).abs() < 1e-12);
/// // a bulge δ makes it a parabola on the chord S, end slopes ±k with k = 4δ/S
/// let delta = 0.002;
/// s.curvature.superficial_sag = delta;
/// let c = &s.build().unwrap().compartments[0];
/// let k = 4.0 * delta / big_s;
/// let arc = 0.5 * big_s * ((1.0 + k * k).sqrt() + k.asinh() / k);
/// let sum = c.summary();
/// assert!((sum.superficial_aponeurosis_length_m.unwrap() - arc).abs() < 1e-10);
/// // the end fibres keep the requested length, the middle one reaches further out
/// assert!((sum.fibres[2].truth.length - 0.04).abs() < 1e-12);
/// assert!(sum.fibres[1].truth.length > 0.04);
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurvatureSpec {
    /// Pennate: sag of the deep aponeurosis across each compartment's width (m; positive
    /// = the side edges bend towards the fibres).
    #[serde(default)]
    pub deep_sag: f64,
    /// Pennate: bulge of the superficial aponeurosis at the middle of its chord (m;
    /// positive = outwards).
    #[serde(default)]
    pub superficial_sag: f64,
    /// Fusiform: offset of the belly's centre line at mid-length across the thickness (m).
    #[serde(default)]
    pub bow: f64,
}

/// Origin and insertion regions, in the model's (u, v, w) faces. For pennate muscles
/// U0 is the deep aponeurosis (fibre starts), U1 the superficial one, v runs along the
/// muscle (0 proximal, 1 distal) and w across its width (0 at z = 0); for a fusiform
/// belly U0 is the proximal end plane, U1 the distal one, v runs across the width and w
/// across the thickness. `make` maps w to the fitted model's orientation and writes a
/// mechanics config with `origin` and `insertion.tendon_edge` for each compartment.
///
/// Default: origin the whole U0 face, bonded; tendon edge V1 (the distal edge of the
/// superficial aponeurosis) for pennate muscles, U1 (the whole distal end) for fusiform.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, AttachmentSpec, MuscleSpec};
/// use myolattice::model::Face;
/// // hold the proximal half of the deep aponeurosis; the tendon leaves the distal edge
/// let a: AttachmentSpec =
///     serde_saphyr::from_str("origin: {v: [0, 0.5]}\ninsertion: {tendon_edge: V1}").unwrap();
/// assert_eq!((a.origin.face, a.origin.w, a.origin.sliding), (Face::U0, [0.0, 1.0], false));
/// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// s.attachments = Some(a);
/// let r = s.build().unwrap().compartments[0].attachments.clone();
/// assert_eq!((r.origin_face, r.insertion_face), (Face::U0, Face::U1));
/// assert_eq!((r.origin_v, r.tendon_edge), ([0.0, 0.5], Face::V1));
/// // the tendon may leave the insertion face, not the origin face
/// s.attachments.as_mut().unwrap().insertion.tendon_edge = Some(Face::U0);
/// let e = s.validate().unwrap_err().to_string();
/// assert!(e.contains("attachments.insertion.tendon_edge = U0"), "{e}");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AttachmentSpec {
    /// The origin patch.
    #[serde(default)]
    pub origin: OriginSpec,
    /// The insertion.
    #[serde(default)]
    pub insertion: InsertionSpec,
}

/// The origin patch: a (v, w) region of face U0 or U1.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{
///     ArchitectureKind, AttachmentSpec, InsertionSpec, MuscleSpec, OriginSpec,
/// };
/// use myolattice::model::Face;
/// // every field has a default: the whole face U0, bonded
/// let o: OriginSpec = serde_saphyr::from_str("{}").unwrap();
/// assert_eq!(o, OriginSpec::default());
/// assert_eq!((o.face, o.v, o.w, o.sliding), (Face::U0, [0.0, 1.0], [0.0, 1.0], false));
/// // a range runs forwards inside [0, 1]
/// let mut s = MuscleSpec::example(ArchitectureKind::Fusiform);
/// s.attachments = Some(AttachmentSpec {
///     origin: OriginSpec { v: [0.6, 0.2], ..o },
///     insertion: InsertionSpec::default(),
/// });
/// let e = s.validate().unwrap_err().to_string();
/// assert!(e.contains("attachments.origin.v = [0.6, 0.2]"), "{e}");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OriginSpec {
    /// U0 or U1.
    #[serde(default = "face_u0")]
    pub face: Face,
    /// Range of v held (fractions).
    #[serde(default = "unit_range")]
    pub v: [f64; 2],
    /// Range of w held (fractions).
    #[serde(default = "unit_range")]
    pub w: [f64; 2],
    /// Whether the patch slides in its plane (`origin.sliding` of the mechanics config).
    #[serde(default)]
    pub sliding: bool,
}

/// The insertion: the face opposite the origin; where its tendon leaves.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{
///     ArchitectureKind, AttachmentSpec, InsertionSpec, MuscleSpec, OriginSpec,
/// };
/// use myolattice::model::Face;
/// // no tendon edge given: the distal edge V1 (pennate) or the whole insertion face (fusiform)
/// for (kind, edge) in [(ArchitectureKind::Unipennate, Face::V1), (ArchitectureKind::Fusiform, Face::U1)] {
///     let mut s = MuscleSpec::example(kind);
///     s.attachments = Some(AttachmentSpec {
///         origin: OriginSpec::default(),
///         insertion: InsertionSpec::default(),
///     });
///     assert_eq!(s.build().unwrap().compartments[0].attachments.tendon_edge, edge);
/// }
/// // the insertion face is the one opposite the origin
/// let mut s = MuscleSpec::example(ArchitectureKind::Fusiform);
/// s.attachments = Some(AttachmentSpec {
///     origin: OriginSpec { face: Face::U1, ..Default::default() },
///     insertion: InsertionSpec { sliding: true, ..Default::default() },
/// });
/// let r = s.build().unwrap().compartments[0].attachments.clone();
/// assert_eq!((r.insertion_face, r.tendon_edge, r.insertion_sliding), (Face::U0, Face::U0, true));
/// ```
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertionSpec {
    /// A V or W face (an edge of the insertion face) or the insertion face itself; default
    /// V1 (pennate) or the insertion face (fusiform).
    #[serde(default)]
    pub tendon_edge: Option<Face>,
    /// Whether the insertion slides across the line of action.
    #[serde(default)]
    pub sliding: bool,
}

fn face_u0() -> Face {
    Face::U0
}
fn unit_range() -> [f64; 2] {
    [0.0, 1.0]
}

impl Default for OriginSpec {
    fn default() -> Self {
        Self {
            face: Face::U0,
            v: [0.0, 1.0],
            w: [0.0, 1.0],
            sliding: false,
        }
    }
}

/// How the generated muscle is digitized (per compartment).
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, DigitiseSpec, MuscleSpec};
/// let d: DigitiseSpec = serde_saphyr::from_str("{layers: 3}").unwrap();
/// assert_eq!(d, DigitiseSpec { layers: 3, ..DigitiseSpec::default() });
/// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// s.digitise = DigitiseSpec { fibres: 4, points: 5, ..d };
/// let m = s.build().unwrap();
/// let (set, c) = (m.digitised().remove(0), &m.compartments[0]);
/// assert_eq!((set.fibre_count(), set.point_count()), (3 * 4, 3 * 4 * 5));
/// // noise-free points on straight fibres: each polyline is as long as its fibre's truth
/// for (k, layer) in set.layers.iter().enumerate() {
///     let w = k as f64 / 2.0;
///     let w = if c.w_reversed { 1.0 - w } else { w };
///     for (j, f) in layer.fibres.iter().enumerate() {
///         let t = c.truth_at(j as f64 / 3.0, w).unwrap();
///         assert!((f.polyline_length() - t.length).abs() < 1e-12);
///     }
/// }
/// // the noise SD is bounded
/// s.digitise.noise = 0.02;
/// let e = s.validate().unwrap_err().to_string();
/// assert!(e.contains("digitise.noise = 0.02"), "{e}");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DigitiseSpec {
    /// Number of layers (≥ 2).
    #[serde(default = "default_layers")]
    pub layers: usize,
    /// Fibres per layer (≥ 2).
    #[serde(default = "default_fibres")]
    pub fibres: usize,
    /// Points per fibre (≥ 2), equally spaced along it.
    #[serde(default = "default_points")]
    pub points: usize,
    /// Gaussian noise SD on each coordinate (m).
    #[serde(default)]
    pub noise: f64,
    /// Seed of the noise.
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_layers() -> usize {
    7
}
fn default_fibres() -> usize {
    9
}
fn default_points() -> usize {
    9
}
fn default_seed() -> u64 {
    1
}

impl Default for DigitiseSpec {
    fn default() -> Self {
        Self {
            layers: default_layers(),
            fibres: default_fibres(),
            points: default_points(),
            noise: 0.0,
            seed: default_seed(),
        }
    }
}

/// How the digitization is fitted (the options of `myolattice fit`).
///
/// # Examples
/// ```
/// use myolattice::architecture::fit_fibre_set;
/// use myolattice::architecture::parametric::{ArchitectureKind, FitSpec, MuscleSpec};
/// let f: FitSpec = serde_saphyr::from_str("{degree: 2}").unwrap();
/// assert_eq!(f, FitSpec { degree: 2, ..FitSpec::default() });
/// // the lattice needs degree + 1 control points or more in each direction
/// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// s.fit = FitSpec { lattice: [3, 6, 6], degree: 3 };
/// let e = s.validate().unwrap_err().to_string();
/// assert!(e.contains("fit.lattice[0] = 3") && e.contains("degree + 1 = 4"), "{e}");
/// // what `make` does with it: fit the digitization, close to the closed-form volume
/// s.fit = FitSpec { lattice: [4, 5, 4], degree: 2 };
/// let m = s.build().unwrap();
/// let fit = fit_fibre_set(&m.digitised()[0], m.fit.lattice, [m.fit.degree; 3]).unwrap();
/// assert_eq!((fit.solid.size(), fit.solid.degrees()), ([4, 5, 4], [2, 2, 2]));
/// let v = m.volume().unwrap();
/// assert!((fit.solid.volume() - v).abs() < 0.02 * v);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    /// Control points in u, v, w.
    #[serde(default = "default_lattice")]
    pub lattice: [usize; 3],
    /// B-spline degree (all directions).
    #[serde(default = "default_degree")]
    pub degree: usize,
}

fn default_lattice() -> [usize; 3] {
    [6, 6, 6]
}
fn default_degree() -> usize {
    3
}

impl Default for FitSpec {
    fn default() -> Self {
        Self {
            lattice: default_lattice(),
            degree: default_degree(),
        }
    }
}

/// A spec value that is missing, out of range or inconsistent: names the field and value.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec, SpecError};
/// // Field: a value out of range, named with its index
/// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// s.fibres.as_mut().unwrap().length[1] = -0.01;
/// match s.build().unwrap_err() {
///     SpecError::Field { field, value, .. } => assert_eq!((&*field, &*value), ("fibres.length[1]", "-0.01")),
///     e => panic!("{e}"),
/// }
/// // Geometry: valid values that give no muscle (a belly shorter than the last fibre's reach)
/// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// s.aponeurosis.as_mut().unwrap().length = None;
/// s.belly.length = Some(0.02);
/// let e = s.build().unwrap_err();
/// assert!(matches!(e, SpecError::Geometry { .. }));
/// assert!(e.to_string().starts_with("belly.length = 0.02"), "{e}");
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// A field's value is out of range.
    #[error("{field} = {value}: {requirement}")]
    Field {
        /// Dotted field path, with an index (`fibres.pennation_deg[1]`).
        field: String,
        /// The value as written.
        value: String,
        /// What it must be.
        requirement: String,
    },
    /// The values are individually valid but give no valid muscle.
    #[error("{what}")]
    Geometry {
        /// What is wrong, naming the fields involved.
        what: String,
    },
}

fn field_err(field: impl Into<String>, value: impl ToString, req: impl Into<String>) -> SpecError {
    SpecError::Field {
        field: field.into(),
        value: value.to_string(),
        requirement: req.into(),
    }
}

fn positive(field: &str, v: f64) -> Result<f64, SpecError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(field_err(field, v, "must be a finite length > 0"))
    }
}

fn list_of(field: &str, v: &[f64], max: usize) -> Result<(), SpecError> {
    if v.is_empty() || v.len() > max {
        return Err(field_err(
            field,
            format!("{v:?}"),
            format!("must hold 1 to {max} values"),
        ));
    }
    Ok(())
}

fn positive_list(field: &str, v: &[f64], max: usize) -> Result<(), SpecError> {
    list_of(field, v, max)?;
    for (i, &x) in v.iter().enumerate() {
        positive(&format!("{field}[{i}]"), x)?;
    }
    Ok(())
}

fn fraction_range(field: &str, r: [f64; 2]) -> Result<(), SpecError> {
    if !(r[0].is_finite() && r[1].is_finite() && 0.0 <= r[0] && r[0] < r[1] && r[1] <= 1.0) {
        return Err(field_err(
            field,
            format!("[{}, {}]", r[0], r[1]),
            "must be [from, to] with 0 <= from < to <= 1",
        ));
    }
    Ok(())
}

/// `[a]` → (a, a); `[a, b]` → (a, b).
fn pair(v: &[f64]) -> (f64, f64) {
    (v[0], *v.get(1).unwrap_or(&v[0]))
}

impl MuscleSpec {
    /// A small valid spec of each kind (the examples in `config/specs/`).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
    /// assert!(MuscleSpec::example(ArchitectureKind::Multipennate).build().is_ok());
    /// ```
    pub fn example(kind: ArchitectureKind) -> Self {
        let pennate = kind != ArchitectureKind::Fusiform;
        Self {
            format: SPEC_FORMAT_TAG.into(),
            version: SPEC_FORMAT_VERSION,
            name: kind.name().into(),
            region: None,
            description: String::new(),
            architecture: kind,
            compartments: (kind == ArchitectureKind::Multipennate).then_some(4),
            belly: if pennate {
                BellySpec {
                    thickness_across: Some([0.9, 1.1]),
                    ..Default::default()
                }
            } else {
                BellySpec {
                    length: Some(0.10),
                    width: Some(vec![0.012, 0.03, 0.014]),
                    thickness: Some(vec![0.008, 0.02, 0.01]),
                    thickness_across: None,
                }
            },
            aponeurosis: pennate.then(|| AponeurosisSpec {
                length: Some(0.06),
                width: vec![0.03, 0.025],
            }),
            fibres: pennate.then(|| FibreSpec {
                length: vec![0.045, 0.035],
                pennation_deg: vec![20.0, 28.0],
            }),
            curvature: if pennate {
                CurvatureSpec {
                    deep_sag: 0.001,
                    superficial_sag: 0.001,
                    bow: 0.0,
                }
            } else {
                CurvatureSpec {
                    bow: 0.004,
                    ..Default::default()
                }
            },
            attachments: None,
            digitise: DigitiseSpec::default(),
            fit: FitSpec::default(),
        }
    }

    /// Checks the tag, the version and every value's range (before [`MuscleSpec::build`]
    /// checks the geometry).
    ///
    /// # Failures
    /// [`SpecError::Field`] naming the first bad field and its value.
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
    /// let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
    /// s.fibres.as_mut().unwrap().pennation_deg[1] = 95.0;
    /// let e = s.validate().unwrap_err().to_string();
    /// assert!(e.contains("fibres.pennation_deg[1] = 95"), "{e}");
    /// ```
    pub fn validate(&self) -> Result<(), SpecError> {
        use ArchitectureKind::*;
        if self.format != SPEC_FORMAT_TAG {
            return Err(field_err(
                "format",
                &self.format,
                format!("must be '{SPEC_FORMAT_TAG}'"),
            ));
        }
        if self.version != SPEC_FORMAT_VERSION {
            return Err(field_err(
                "version",
                self.version,
                format!("this reader reads version {SPEC_FORMAT_VERSION}"),
            ));
        }
        if self.name.trim().is_empty() {
            return Err(field_err("name", "''", "must not be empty"));
        }
        let kind = self.architecture;
        let not_for = |field: &str, what: String| {
            field_err(
                field,
                what,
                format!("is not used by a {} muscle; remove it", kind.name()),
            )
        };
        match (kind, self.compartments) {
            (Multipennate, Some(n)) if n < 3 => {
                return Err(field_err(
                    "compartments",
                    n,
                    "a multipennate muscle has at least 3 compartments",
                ))
            }
            (Multipennate, Some(n)) if n > 16 => {
                return Err(field_err("compartments", n, "at most 16"))
            }
            (Multipennate, _) | (_, None) => {}
            (_, Some(n)) => return Err(not_for("compartments", n.to_string())),
        }
        let b = &self.belly;
        if kind == Fusiform {
            positive(
                "belly.length",
                b.length.ok_or_else(|| missing("belly.length"))?,
            )?;
            positive_list(
                "belly.width",
                b.width.as_deref().ok_or_else(|| missing("belly.width"))?,
                3,
            )?;
            positive_list(
                "belly.thickness",
                b.thickness
                    .as_deref()
                    .ok_or_else(|| missing("belly.thickness"))?,
                3,
            )?;
            if let Some(t) = b.thickness_across {
                return Err(not_for("belly.thickness_across", format!("{t:?}")));
            }
            if let Some(a) = &self.aponeurosis {
                return Err(not_for("aponeurosis", format!("{a:?}")));
            }
            if let Some(f) = &self.fibres {
                return Err(not_for("fibres", format!("{f:?}")));
            }
            for (f, v) in [
                ("curvature.deep_sag", self.curvature.deep_sag),
                ("curvature.superficial_sag", self.curvature.superficial_sag),
            ] {
                if v != 0.0 {
                    return Err(not_for(f, v.to_string()));
                }
            }
            finite("curvature.bow", self.curvature.bow)?;
        } else {
            if let Some(l) = b.length {
                positive("belly.length", l)?;
            }
            if let Some(w) = &b.width {
                return Err(not_for("belly.width", format!("{w:?}")));
            }
            if let Some(t) = &b.thickness {
                return Err(not_for("belly.thickness", format!("{t:?}")));
            }
            if let Some(t) = b.thickness_across {
                for (i, x) in t.iter().enumerate() {
                    if !(x.is_finite() && *x > 0.0) {
                        return Err(field_err(
                            format!("belly.thickness_across[{i}]"),
                            x,
                            "must be a finite relative thickness > 0",
                        ));
                    }
                }
            }
            let a = self
                .aponeurosis
                .as_ref()
                .ok_or_else(|| missing("aponeurosis"))?;
            match (a.length, b.length) {
                (Some(l), None) => {
                    positive("aponeurosis.length", l)?;
                }
                (None, Some(_)) => {}
                (Some(l), Some(bl)) => {
                    return Err(field_err(
                        "aponeurosis.length",
                        l,
                        format!("and belly.length = {bl} both set the muscle's length; give one"),
                    ))
                }
                (None, None) => {
                    return Err(field_err(
                        "aponeurosis.length",
                        "(missing)",
                        "a pennate muscle needs aponeurosis.length or belly.length",
                    ))
                }
            }
            positive_list("aponeurosis.width", &a.width, 2)?;
            let f = self.fibres.as_ref().ok_or_else(|| missing("fibres"))?;
            positive_list("fibres.length", &f.length, 2)?;
            list_of("fibres.pennation_deg", &f.pennation_deg, 2)?;
            for (i, &p) in f.pennation_deg.iter().enumerate() {
                if !(p.is_finite() && p > 0.0 && p < 90.0) {
                    return Err(field_err(
                        format!("fibres.pennation_deg[{i}]"),
                        p,
                        "must be an angle in (0, 90) degrees",
                    ));
                }
            }
            finite("curvature.deep_sag", self.curvature.deep_sag)?;
            finite("curvature.superficial_sag", self.curvature.superficial_sag)?;
            if self.curvature.bow != 0.0 {
                return Err(not_for("curvature.bow", self.curvature.bow.to_string()));
            }
        }
        if let Some(att) = &self.attachments {
            let o = &att.origin;
            if !matches!(o.face, Face::U0 | Face::U1) {
                return Err(field_err(
                    "attachments.origin.face",
                    format!("{:?}", o.face),
                    "must be U0 or U1 (a fibre-end face)",
                ));
            }
            fraction_range("attachments.origin.v", o.v)?;
            fraction_range("attachments.origin.w", o.w)?;
            if let Some(e) = att.insertion.tendon_edge {
                let insertion = if o.face == Face::U0 {
                    Face::U1
                } else {
                    Face::U0
                };
                if e.axis() == 0 && e != insertion {
                    return Err(field_err(
                        "attachments.insertion.tendon_edge",
                        format!("{e:?}"),
                        format!("must be a V or W face or the insertion face {insertion:?}"),
                    ));
                }
            }
        }
        let d = &self.digitise;
        for (f, n, lo) in [
            ("digitise.layers", d.layers, 2),
            ("digitise.fibres", d.fibres, 2),
            ("digitise.points", d.points, 2),
        ] {
            if n < lo || n > 200 {
                return Err(field_err(f, n, format!("must be between {lo} and 200")));
            }
        }
        if !(d.noise.is_finite() && d.noise >= 0.0 && d.noise < 0.01) {
            return Err(field_err(
                "digitise.noise",
                d.noise,
                "must be a length in [0, 0.01) m",
            ));
        }
        let fit = &self.fit;
        if !(1..=5).contains(&fit.degree) {
            return Err(field_err("fit.degree", fit.degree, "must be 1 to 5"));
        }
        for (i, &n) in fit.lattice.iter().enumerate() {
            if n < fit.degree + 1 || n > 40 {
                return Err(field_err(
                    format!("fit.lattice[{i}]"),
                    n,
                    format!("must be between degree + 1 = {} and 40", fit.degree + 1),
                ));
            }
        }
        Ok(())
    }

    /// The region name of compartment `c` of `n`.
    fn region_of(&self, c: usize, n: usize) -> String {
        let base = self.region.clone().unwrap_or_else(|| self.name.clone());
        if n == 1 {
            base
        } else {
            format!("{base}_{c}")
        }
    }

    /// Validates and builds the closed-form muscle.
    ///
    /// # Failures
    /// [`SpecError::Field`] (see [`MuscleSpec::validate`]) or [`SpecError::Geometry`] when
    /// the values give no valid muscle (a fibre that never reaches the superficial
    /// aponeurosis, a folded or inverted block, a width that vanishes).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
    /// let m = MuscleSpec::example(ArchitectureKind::Bipennate).build().unwrap();
    /// assert_eq!(m.compartments.len(), 2);
    /// ```
    pub fn build(&self) -> Result<ParametricMuscle, SpecError> {
        self.validate()?;
        let kind = self.architecture;
        let att = self.attachments.clone().unwrap_or(AttachmentSpec {
            origin: OriginSpec::default(),
            insertion: InsertionSpec::default(),
        });
        let insertion_face = if att.origin.face == Face::U0 {
            Face::U1
        } else {
            Face::U0
        };
        let tendon_edge =
            att.insertion
                .tendon_edge
                .unwrap_or(if kind == ArchitectureKind::Fusiform {
                    insertion_face
                } else {
                    Face::V1
                });
        let mut compartments = Vec::new();
        if kind == ArchitectureKind::Fusiform {
            let b = &self.belly;
            let belly = FusiformBelly {
                length: b.length.expect("validated"),
                width: Profile::through(b.width.as_deref().expect("validated")),
                thickness: Profile::through(b.thickness.as_deref().expect("validated")),
                bow: self.curvature.bow,
            };
            belly.check()?;
            compartments.push(Compartment::new(
                self.region_of(0, 1),
                Body::Fusiform(belly),
                &att,
                tendon_edge,
            ));
        } else {
            let n = match kind {
                ArchitectureKind::Unipennate => 1,
                ArchitectureKind::Bipennate => 2,
                _ => self.compartments.unwrap_or(4),
            };
            let pairs = n.div_ceil(2);
            let a = self.aponeurosis.as_ref().expect("validated");
            let f = self.fibres.as_ref().expect("validated");
            let (w_p, w_d) = pair(&a.width);
            let (l0, l1) = pair(&f.length);
            let (p0, p1) = pair(&f.pennation_deg);
            let (a0, a1) = (p0.to_radians(), p1.to_radians());
            let extent = match a.length {
                Some(s) => s,
                None => {
                    let s = self.belly.length.expect("validated") - l1 * a1.cos();
                    if !(s > 0.0) {
                        return Err(SpecError::Geometry {
                            what: format!(
                                "belly.length = {} is shorter than the last fibre's reach along the muscle, fibres.length[1] cos(fibres.pennation_deg[1]) = {:.6} m: no room for the deep aponeurosis",
                                self.belly.length.unwrap_or(0.0),
                                l1 * a1.cos()
                            ),
                        });
                    }
                    s
                }
            };
            let cw = w_p / pairs as f64;
            let taper = (w_d / w_p - 1.0) / extent;
            let ta = self.belly.thickness_across.unwrap_or([1.0, 1.0]);
            let mid = 0.5 * (ta[0] + ta[1]);
            let phi = (ta[0] / mid, ta[1] / mid);
            // superficial aponeurosis at mid-width: the parabola through both end fibres'
            // ends with the requested mid-chord bulge
            let (x0, y0) = (l0 * a0.cos(), l0 * a0.sin());
            let (x1, y1) = (extent + l1 * a1.cos(), l1 * a1.sin());
            let chord = x1 - x0;
            if !(chord > 0.0) {
                return Err(SpecError::Geometry {
                    what: format!(
                        "the superficial aponeurosis would run backwards: the first fibre ends at x = {x0:.6} m, the last at x = {x1:.6} m (aponeurosis length {extent} m, fibres.length, fibres.pennation_deg)"
                    ),
                });
            }
            let q = -4.0 * self.curvature.superficial_sag / (chord * chord);
            let k = (y1 - y0) / chord - q * (x0 + x1);
            let h0 = y0 - k * x0 - q * x0 * x0;
            let kappa = self.curvature.deep_sag / (0.5 * cw).powi(2);
            for c in 0..n {
                let side = if c % 2 == 0 { 1.0 } else { -1.0 };
                let half = PennateHalf {
                    extent,
                    width: cw,
                    alpha: (a0, a1),
                    thickness: (h0, k, q),
                    phi,
                    // the mirrored half shares the deep aponeurosis: y = g(z) in both
                    deep_curvature: kappa * side,
                    side,
                };
                let block = PennateBlock {
                    half,
                    z_offset: (c / 2) as f64 * cw,
                    z_centre: 0.5 * w_p,
                    taper,
                };
                block.check()?;
                compartments.push(Compartment::new(
                    self.region_of(c, n),
                    Body::Pennate(block),
                    &att,
                    tendon_edge,
                ));
            }
        }
        Ok(ParametricMuscle {
            name: self.name.clone(),
            kind,
            compartments,
            digitise: self.digitise.clone(),
            fit: self.fit.clone(),
        })
    }
}

fn missing(field: &str) -> SpecError {
    field_err(field, "(missing)", "is required for this architecture")
}

fn finite(field: &str, v: f64) -> Result<(), SpecError> {
    if v.is_finite() && v.abs() < 1.0 {
        Ok(())
    } else {
        Err(field_err(field, v, "must be a finite length below 1 m"))
    }
}

/// A quadratic profile `P(ξ)`, ξ ∈ [0, 1], through the proximal, middle and distal values.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::Profile;
/// let p = Profile { values: [0.012, 0.03, 0.014] };
/// // through its three values, the slope its derivative
/// assert_eq!((p.at(0.0), p.at(1.0)), (0.012, 0.014));
/// assert!((p.at(0.5) - 0.03).abs() < 1e-15);
/// let h = 1e-6;
/// for x in [0.0, 0.3, 1.0] {
///     assert!((p.slope(x) - (p.at(x + h) - p.at(x - h)) / (2.0 * h)).abs() < 1e-9);
/// }
/// // the ends' midpoint in the middle makes it linear: a constant slope, end − start
/// let l = Profile { values: [0.01, 0.015, 0.02] };
/// assert!((l.slope(0.2) - 0.01).abs() < 1e-15 && (l.slope(0.9) - 0.01).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Profile {
    /// Values at ξ = 0, ½, 1.
    pub values: [f64; 3],
}

impl Profile {
    /// 1 value: constant; 2: linear; 3: quadratic through them.
    fn through(v: &[f64]) -> Self {
        let values = match v.len() {
            1 => [v[0]; 3],
            2 => [v[0], 0.5 * (v[0] + v[1]), v[1]],
            _ => [v[0], v[1], v[2]],
        };
        Self { values }
    }
    /// Value at ξ.
    pub fn at(&self, x: f64) -> f64 {
        let [a, m, b] = self.values;
        a * (1.0 - x) * (1.0 - 2.0 * x) + 4.0 * m * x * (1.0 - x) + b * x * (2.0 * x - 1.0)
    }
    /// dP/dξ.
    pub fn slope(&self, x: f64) -> f64 {
        let [a, m, b] = self.values;
        a * (4.0 * x - 3.0) + 4.0 * m * (1.0 - 2.0 * x) + b * (4.0 * x - 1.0)
    }
}

/// A fusiform belly (see the module docs).
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{FusiformBelly, Profile};
/// use nalgebra::Vector3;
/// // linear width, constant thickness, no bow: the edge fibre p = 1 is a straight line
/// let (l, w0, w1, t) = (0.1, 0.01, 0.02, 0.008);
/// let b = FusiformBelly {
///     length: l,
///     width: Profile { values: [w0, 0.5 * (w0 + w1), w1] },
///     thickness: Profile { values: [t; 3] },
///     bow: 0.0,
/// };
/// let chord = b.point(1.0, 0.0, l) - b.point(1.0, 0.0, 0.0);
/// assert!((chord - Vector3::new(l, 0.0, 0.5 * (w1 - w0))).norm() < 1e-15);
/// let truth = b.truth(1.0, 0.0);
/// assert!((truth.length - chord.norm()).abs() < 1e-12);
/// // it meets both end planes at asin(L / length)
/// assert!((truth.start - (l / chord.norm()).asin()).abs() < 1e-12);
/// assert!((truth.end - truth.start).abs() < 1e-12);
/// // volume ∫ W T dx: the mean width times the thickness and the length
/// assert!((b.volume() - l * t * 0.5 * (w0 + w1)).abs() < 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FusiformBelly {
    /// Belly length L (m).
    pub length: f64,
    /// Width W(ξ) (m).
    pub width: Profile,
    /// Thickness T(ξ) (m).
    pub thickness: Profile,
    /// Bow b (m).
    pub bow: f64,
}

impl FusiformBelly {
    fn check(&self) -> Result<(), SpecError> {
        for i in 0..=200 {
            let x = i as f64 / 200.0;
            for (name, p) in [
                ("belly.width", &self.width),
                ("belly.thickness", &self.thickness),
            ] {
                if !(p.at(x) > 0.0) {
                    return Err(SpecError::Geometry {
                        what: format!(
                            "{name} = {:?}: the quadratic profile through these values reaches {:.3e} m at {:.0} % of the length; it must stay > 0",
                            p.values,
                            p.at(x),
                            x * 100.0
                        ),
                    });
                }
            }
        }
        Ok(())
    }
    /// Tangent `e(x)` of fibre `(p, r)` per unit x.
    fn tangent(&self, p: f64, r: f64, x: f64) -> Vector3<f64> {
        let l = self.length;
        let xi = x / l;
        let dc = 4.0 * self.bow * (1.0 - 2.0 * xi) / l;
        Vector3::new(
            1.0,
            dc + 0.5 * r * self.thickness.slope(xi) / l,
            0.5 * p * self.width.slope(xi) / l,
        )
    }
    /// The point of fibre `(p, r)` at `x`.
    pub fn point(&self, p: f64, r: f64, x: f64) -> Vector3<f64> {
        let xi = x / self.length;
        Vector3::new(
            x,
            4.0 * self.bow * xi * (1.0 - xi) + 0.5 * r * self.thickness.at(xi),
            0.5 * p * self.width.at(xi),
        )
    }
    /// Truth for fibre `(p, r)`.
    pub fn truth(&self, p: f64, r: f64) -> FibreTruth {
        let length = integrate_adaptive(
            |x| self.tangent(p, r, x).norm(),
            0.0,
            self.length,
            &[],
            1e-12,
        );
        FibreTruth {
            length,
            start: (1.0 / self.tangent(p, r, 0.0).norm()).asin(),
            end: (1.0 / self.tangent(p, r, self.length).norm()).asin(),
        }
    }
    /// Volume `∫ W T dx` (exact: a quartic by 10-point Gauss–Legendre).
    pub fn volume(&self) -> f64 {
        let f = |x: f64| self.width.at(x) * self.thickness.at(x);
        gauss_legendre_10(&f, 0.0, 1.0) * self.length
    }
}

/// A pennate compartment: a [`PennateHalf`] whose width is scaled linearly along x about
/// the muscle's centre line (see the module docs).
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::PennateBlock;
/// use myolattice::architecture::synthetic::PennateHalf;
/// // flat, parallel aponeuroses h = 10 mm apart, fibres at 30°, S = 50 mm, W = 20 mm
/// let (h, a, big_s, w) = (0.01, 30f64.to_radians(), 0.05, 0.02);
/// let half = PennateHalf {
///     extent: big_s, width: w, alpha: (a, a), thickness: (h, 0.0, 0.0),
///     phi: (1.0, 1.0), deep_curvature: 0.0, side: 1.0,
/// };
/// let block = PennateBlock { half, z_offset: 0.0, z_centre: 0.5 * w, taper: 0.0 };
/// // untapered: every fibre is h / sin α long and meets both aponeuroses at α; volume S h W
/// let t = block.truth(0.02, 0.005).unwrap();
/// assert!((t.length - h / a.sin()).abs() < 1e-15);
/// assert!((t.start - a).abs() < 1e-12 && (t.end - a).abs() < 1e-12);
/// assert!((block.volume().unwrap() / (big_s * h * w) - 1.0).abs() < 1e-12);
/// // the width tapers to half at x = S: the centre-line fibre keeps its length, an edge
/// // fibre is the (straight) chord between its ends
/// let tapered = PennateBlock { taper: -0.5 / big_s, ..block };
/// assert!((tapered.truth(0.02, 0.5 * w).unwrap().length - h / a.sin()).abs() < 1e-15);
/// let chord = tapered.point(0.02, h / a.sin(), 0.0) - tapered.point(0.02, 0.0, 0.0);
/// assert!((tapered.truth(0.02, 0.0).unwrap().length - chord.norm()).abs() < 1e-14);
/// // volume W ∫∫ m(x) dA = S h W (1 + m' x̄), x̄ = (S + h cot α) / 2 the section's centroid
/// let xbar = 0.5 * (big_s + h / a.tan());
/// let v = big_s * h * w * (1.0 + tapered.taper * xbar);
/// assert!((tapered.volume().unwrap() / v - 1.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PennateBlock {
    /// The untapered half, in its local z ∈ [0, W].
    pub half: PennateHalf,
    /// Global z of the half's z = 0 edge (m).
    pub z_offset: f64,
    /// Global z of the muscle's centre line, about which the width scales (m).
    pub z_centre: f64,
    /// `m'`: the width scale is `m(x) = 1 + m' x` (1/m).
    pub taper: f64,
}

impl PennateBlock {
    fn m(&self, x: f64) -> f64 {
        1.0 + self.taper * x
    }
    fn alpha(&self, s: f64) -> f64 {
        let h = &self.half;
        h.alpha.0 + (h.alpha.1 - h.alpha.0) * s / h.extent
    }
    fn phi(&self, z: f64) -> f64 {
        let h = &self.half;
        h.phi.0 + (h.phi.1 - h.phi.0) * z / h.width
    }
    fn dphi(&self) -> f64 {
        (self.half.phi.1 - self.half.phi.0) / self.half.width
    }
    fn dg(&self, z: f64) -> f64 {
        2.0 * self.half.deep_curvature * (z - 0.5 * self.half.width)
    }
    fn h(&self, x: f64) -> f64 {
        let (h0, k, q) = self.half.thickness;
        h0 + k * x + q * x * x
    }
    fn dh(&self, x: f64) -> f64 {
        self.half.thickness.1 + 2.0 * self.half.thickness.2 * x
    }

    /// The point at distance `tau` (planar) along fibre `(s, z)` (z local).
    pub fn point(&self, s: f64, tau: f64, z: f64) -> Vector3<f64> {
        let p = self.half.point(s, tau, z);
        let zg = self.z_offset + z;
        Vector3::new(p.x, p.y, self.z_centre + (zg - self.z_centre) * self.m(p.x))
    }

    /// Truth of fibre `(s, z)` (z local); `None` if it never ends.
    pub fn truth(&self, s: f64, z: f64) -> Option<FibreTruth> {
        let t = self.half.fibre_length(s, z)?;
        let (sa, ca) = self.alpha(s).sin_cos();
        let b = (self.z_offset + z - self.z_centre) * self.taper;
        let d = (1.0 + (b * ca).powi(2)).sqrt();
        let gp = self.dg(z);
        let ms = self.m(s);
        let n0 = Vector3::new(-b * gp, -ms, gp).norm();
        let xe = s + t * ca;
        let phi = self.phi(z);
        let a = phi * self.dh(xe);
        let c = gp + self.dphi() * self.h(xe);
        let dd = self.m(xe);
        let n1 = Vector3::new(a * dd - b * c, -dd, c).norm();
        Some(FibreTruth {
            length: t * d,
            start: (ms * sa / (d * n0)).min(1.0).asin(),
            end: (dd * (sa - a * ca).abs() / (d * n1)).min(1.0).asin(),
        })
    }

    /// Area and first moment ∫∫x dA of the planar section at local z.
    fn section(&self, z: f64) -> Option<(f64, f64)> {
        let h = &self.half;
        let g = h.deep_curvature * (z - 0.5 * h.width).powi(2);
        let phi = self.phi(z);
        let (t0, t1) = (h.fibre_length(0.0, z)?, h.fibre_length(h.extent, z)?);
        let end = |s: f64, t: f64| {
            let (sa, ca) = self.alpha(s).sin_cos();
            (s + t * ca, g + t * sa)
        };
        let p = [(0.0, g), (h.extent, g), end(h.extent, t1), end(0.0, t0)];
        let (mut area, mut mx) = (0.0, 0.0);
        // straight edges 0→1, 1→2, 3→0: ½∮(x dy − y dx) and ½∮x² dy (exact)
        for (i, j) in [(0, 1), (1, 2), (3, 0)] {
            let ((x0, y0), (x1, y1)) = (p[i], p[j]);
            area += 0.5 * (x0 * y1 - x1 * y0);
            mx += 0.5 * (y1 - y0) * (x0 * x0 + x0 * x1 + x1 * x1) / 3.0;
        }
        // the superficial arc 2→3, y = g + φH(x): 2-point Gauss–Legendre is exact for
        // both integrands (degree ≤ 3)
        let (a2, a3) = (p[2].0, p[3].0);
        let (m, r) = (0.5 * (a2 + a3), 0.5 * (a3 - a2));
        let node = 1.0 / 3f64.sqrt();
        for x in [m - r * node, m + r * node] {
            let dy = phi * self.dh(x);
            area += 0.5 * r * (x * dy - (g + phi * self.h(x)));
            mx += 0.5 * r * x * x * dy;
        }
        Some((area, mx))
    }

    /// Volume (m³).
    pub fn volume(&self) -> Option<f64> {
        let panels = 16;
        let w = self.half.width / panels as f64;
        let f = |z: f64| {
            self.section(z)
                .map(|(a, mx)| (a + self.taper * mx).abs())
                .unwrap_or(f64::NAN)
        };
        let v: f64 = (0..panels)
            .map(|p| gauss_legendre_10(&f, p as f64 * w, (p + 1) as f64 * w))
            .sum();
        v.is_finite().then_some(v)
    }

    fn check(&self) -> Result<(), SpecError> {
        let h = &self.half;
        let grid: Vec<f64> = (0..9).map(|i| i as f64 / 8.0).collect();
        let centre = h.det_j(0.5, 0.5, 0.5);
        for &u in &grid {
            for &v in &grid {
                for &w in &grid {
                    let (s, z) = (v * h.extent, w * h.width);
                    let Some(t) = self.truth(s, z) else {
                        return Err(SpecError::Geometry {
                            what: format!(
                                "the fibre starting {:.1} mm along the deep aponeurosis, {:.1} mm across, never reaches the superficial aponeurosis, or that aponeurosis, extended back over the fibre's start, rises more steeply than the fibre (fibres.pennation_deg, fibres.length, curvature.superficial_sag, belly.thickness_across)",
                                s * 1e3, z * 1e3
                            ),
                        });
                    };
                    let det = h.det_j(u, v, w).zip(centre).map(|(d, c)| d / c);
                    if !det.is_some_and(|d| d > 1e-3) {
                        return Err(SpecError::Geometry {
                            what: format!(
                                "the fibres cross or the block folds near {:.0} % along the deep aponeurosis, {:.0} % across, {:.0} % along the fibre: the pennation gradient or the superficial aponeurosis' curvature is too steep for these fibre lengths (fibres, curvature.superficial_sag)",
                                v * 100.0, w * 100.0, u * 100.0
                            ),
                        });
                    }
                    if t.end < 1f64.to_radians() {
                        return Err(SpecError::Geometry {
                            what: format!(
                                "the fibre starting {:.1} mm along the deep aponeurosis meets the superficial aponeurosis at {:.2}° (below 1°): the superficial aponeurosis runs almost along the fibres (fibres, curvature.superficial_sag)",
                                s * 1e3,
                                t.end.to_degrees()
                            ),
                        });
                    }
                    let x = s + h.fibre_length(s, z).unwrap_or(0.0) * self.alpha(s).cos();
                    if !(self.m(x) > 0.05 && self.m(s) > 0.05) {
                        return Err(SpecError::Geometry {
                            what: format!(
                                "aponeurosis.width: the linear width taper reaches zero within the belly (at x = {x:.4} m)"
                            ),
                        });
                    }
                }
            }
        }
        Ok(())
    }
}

/// One compartment's closed-form body.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, Body, MuscleSpec};
/// let s = MuscleSpec::example(ArchitectureKind::Fusiform);
/// let m = s.build().unwrap();
/// let Body::Fusiform(f) = &m.compartments[0].body else { panic!("a fusiform body") };
/// // the spec's belly as written: three widths give the quadratic through them
/// assert_eq!(Some(f.length), s.belly.length);
/// assert_eq!(Some(f.width.values.to_vec()), s.belly.width);
/// assert_eq!(f.bow, s.curvature.bow);
/// // a pennate compartment's deep aponeurosis is the spec's
/// let m = MuscleSpec::example(ArchitectureKind::Unipennate).build().unwrap();
/// assert!(matches!(m.compartments[0].body, Body::Pennate(b) if b.half.extent == 0.06));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Body {
    /// A pennate compartment.
    Pennate(PennateBlock),
    /// A fusiform belly.
    Fusiform(FusiformBelly),
}

/// A fibre's length (m) and its angles (radians) to the start face U0 and the end face U1:
/// what [`super::measure_fibres`] measures.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// let s = MuscleSpec::example(ArchitectureKind::Fusiform);
/// let c = &s.build().unwrap().compartments[0];
/// // the central fibre follows the bow 4 b ξ (1 − ξ): a parabola with end slopes ±k, k = 4b/L
/// let (l, b) = (s.belly.length.unwrap(), s.curvature.bow);
/// let k = 4.0 * b / l;
/// let t = c.truth_at(0.5, 0.5).unwrap();
/// assert!((t.length - 0.5 * l * ((1.0 + k * k).sqrt() + k.asinh() / k)).abs() < 1e-12);
/// // it leaves and meets the end planes at the same angle, atan(1 / k)
/// assert!((t.start - (1.0 / k).atan()).abs() < 1e-12);
/// assert!((t.end - t.start).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FibreTruth {
    /// Fibre length (m).
    pub length: f64,
    /// Angle to the U0 face (radians).
    pub start: f64,
    /// Angle to the U1 face (radians).
    pub end: f64,
}

/// Attachments resolved to one fitted compartment's faces (the mechanics config fields).
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{
///     ArchitectureKind, AttachmentSpec, InsertionSpec, MuscleSpec, OriginSpec,
/// };
/// use myolattice::model::Face;
/// // hold the first quarter of the spec's width; the tendon leaves along the W0 edge
/// let mut s = MuscleSpec::example(ArchitectureKind::Bipennate);
/// s.attachments = Some(AttachmentSpec {
///     origin: OriginSpec { w: [0.0, 0.25], ..Default::default() },
///     insertion: InsertionSpec { tendon_edge: Some(Face::W0), sliding: false },
/// });
/// let m = s.build().unwrap();
/// // the mirrored halves have opposite handedness in the spec's (u, v, w)
/// assert_ne!(m.compartments[0].w_reversed, m.compartments[1].w_reversed);
/// for c in &m.compartments {
///     // in the fitted model's (v, w): mirrored where the model's w runs opposite to the spec's
///     let (w, edge) = if c.w_reversed { ([0.75, 1.0], Face::W1) } else { ([0.0, 0.25], Face::W0) };
///     let r = &c.attachments;
///     assert_eq!((r.origin_v, r.origin_w, r.tendon_edge), ([0.0, 1.0], w, edge));
/// }
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResolvedAttachments {
    /// The model's origin face (U0 or U1).
    pub origin_face: Face,
    /// The model's insertion face.
    pub insertion_face: Face,
    /// `origin.v` of the mechanics config.
    pub origin_v: [f64; 2],
    /// `origin.w` of the mechanics config.
    pub origin_w: [f64; 2],
    /// `origin.sliding`.
    pub origin_sliding: bool,
    /// `insertion.tendon_edge`.
    pub tendon_edge: Face,
    /// `insertion.sliding`.
    pub insertion_sliding: bool,
}

/// One compartment: its region name, body, digitization orientation and attachments.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// let m = MuscleSpec::example(ArchitectureKind::Unipennate).build().unwrap();
/// let c = &m.compartments[0];
/// assert_eq!(c.region, "unipennate");
/// // pennate fibres are straight: the chord from u = 0 to u = 1 is the truth's length
/// let (v, w) = (0.3, 0.7);
/// let (a, b) = (c.point(v, w, 0.0), c.point(v, w, 1.0));
/// let t = c.truth_at(v, w).unwrap();
/// assert!(((b - a).norm() - t.length).abs() < 1e-12);
/// // the fibre's start point maps back to the same fibre
/// let back = c.truth_at_start(&a).unwrap();
/// assert!((back.length - t.length).abs() < 1e-12 && (back.start - t.start).abs() < 1e-9);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Compartment {
    /// Region name (the fibre CSV's `region`, and the model's).
    pub region: String,
    /// The closed-form body.
    pub body: Body,
    /// Whether layers are digitized in decreasing z (pennate) or r (fusiform) so that the
    /// fitted solid is right-handed; then the model's w is 1 − the spec's.
    pub w_reversed: bool,
    /// Attachments in the fitted model's (v, w).
    pub attachments: ResolvedAttachments,
}

impl Compartment {
    fn new(region: String, body: Body, att: &AttachmentSpec, tendon_edge: Face) -> Self {
        let mut c = Self {
            region,
            body,
            w_reversed: false,
            attachments: ResolvedAttachments {
                origin_face: att.origin.face,
                insertion_face: if att.origin.face == Face::U0 {
                    Face::U1
                } else {
                    Face::U0
                },
                origin_v: att.origin.v,
                origin_w: att.origin.w,
                origin_sliding: att.origin.sliding,
                tendon_edge,
                insertion_sliding: att.insertion.sliding,
            },
        };
        // (fibre direction, next fibre, next layer) must be right-handed
        let p = |v: f64, w: f64, u: f64| c.point(v, w, u);
        let e = 1e-4;
        let du = p(0.5, 0.5, 0.5 + e) - p(0.5, 0.5, 0.5 - e);
        let dv = p(0.5 + e, 0.5, 0.5) - p(0.5 - e, 0.5, 0.5);
        let dw = p(0.5, 0.5 + e, 0.5) - p(0.5, 0.5 - e, 0.5);
        if du.dot(&dv.cross(&dw)) < 0.0 {
            c.w_reversed = true;
            let a = &mut c.attachments;
            a.origin_w = [1.0 - a.origin_w[1], 1.0 - a.origin_w[0]];
            a.tendon_edge = match a.tendon_edge {
                Face::W0 => Face::W1,
                Face::W1 => Face::W0,
                f => f,
            };
        }
        c
    }

    /// The point at fraction `u` along the fibre through the spec's fractions `(v, w)`
    /// (v along the muscle / across the width, w across the width / thickness).
    pub fn point(&self, v: f64, w: f64, u: f64) -> Vector3<f64> {
        match &self.body {
            Body::Pennate(b) => {
                let (s, z) = (v * b.half.extent, w * b.half.width);
                let t = b.half.fibre_length(s, z).unwrap_or(0.0);
                b.point(s, u * t, z)
            }
            Body::Fusiform(f) => f.point(2.0 * v - 1.0, 2.0 * w - 1.0, u * f.length),
        }
    }

    /// Truth of the fibre through the spec's fractions `(v, w)`.
    pub fn truth_at(&self, v: f64, w: f64) -> Option<FibreTruth> {
        match &self.body {
            Body::Pennate(b) => b.truth(v * b.half.extent, w * b.half.width),
            Body::Fusiform(f) => Some(f.truth(2.0 * v - 1.0, 2.0 * w - 1.0)),
        }
    }

    /// Truth of the fibre that starts at `p` (a point on the U0 face, e.g. a fitted
    /// solid's `eval(0, v, w)`): `p` is mapped back to the fibre of the closed form.
    pub fn truth_at_start(&self, p: &Vector3<f64>) -> Option<FibreTruth> {
        match &self.body {
            Body::Pennate(b) => {
                let s = p.x.clamp(0.0, b.half.extent);
                let zg = b.z_centre + (p.z - b.z_centre) / b.m(s);
                let z = (zg - b.z_offset).clamp(0.0, b.half.width);
                b.truth(s, z)
            }
            Body::Fusiform(f) => {
                let pp = (2.0 * p.z / f.width.values[0]).clamp(-1.0, 1.0);
                let r = (2.0 * p.y / f.thickness.values[0]).clamp(-1.0, 1.0);
                Some(f.truth(pp, r))
            }
        }
    }

    /// Volume (m³), closed form.
    pub fn volume(&self) -> Option<f64> {
        match &self.body {
            Body::Pennate(b) => b.volume(),
            Body::Fusiform(f) => Some(f.volume()),
        }
    }

    /// Digitizes the compartment: `layers` equally spaced layers (in the order that makes
    /// the fitted solid right-handed), `fibres` equally spaced fibres each, `points`
    /// points at equal fractions of each fibre, Gaussian noise `noise` on every coordinate.
    pub fn digitise(&self, d: &DigitiseSpec, rng: &mut SplitMix64) -> FibreSet {
        let mut layers = Vec::with_capacity(d.layers);
        for k in 0..d.layers {
            let mut w = k as f64 / (d.layers - 1) as f64;
            if self.w_reversed {
                w = 1.0 - w;
            }
            let fibres = (0..d.fibres)
                .map(|j| {
                    let v = j as f64 / (d.fibres - 1) as f64;
                    let pts = (0..d.points)
                        .map(|i| {
                            let u = i as f64 / (d.points - 1) as f64;
                            self.point(v, w, u)
                                + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * d.noise
                        })
                        .collect();
                    Fibre::from_points(j as i64, pts)
                })
                .collect();
            layers.push(Layer {
                id: k as i64,
                fibres,
            });
        }
        FibreSet {
            region: self.region.clone(),
            layers,
        }
    }

    /// Derived architecture at the proximal and distal ends (v = 0, 1) at mid-width, and
    /// the aponeurosis and belly dimensions.
    pub fn summary(&self) -> CompartmentSummary {
        let at: &[(&str, f64, f64)] = match self.body {
            Body::Pennate(_) => &[
                ("proximal, mid-width", 0.0, 0.5),
                ("middle", 0.5, 0.5),
                ("distal, mid-width", 1.0, 0.5),
            ],
            Body::Fusiform(_) => &[
                ("centre", 0.5, 0.5),
                ("edge of the width", 1.0, 0.5),
                ("corner", 1.0, 1.0),
            ],
        };
        let fibres = at
            .iter()
            .filter_map(|&(label, v, w)| {
                self.truth_at(v, w).map(|truth| NamedFibre {
                    label: label.into(),
                    v,
                    w,
                    truth,
                })
            })
            .collect();
        let (deep_length, superficial_length, belly_length, thickness) = match &self.body {
            Body::Pennate(b) => {
                let h = &b.half;
                let end = |s: f64| {
                    let t = h.fibre_length(s, 0.5 * h.width).unwrap_or(0.0);
                    b.point(s, t, 0.5 * h.width)
                };
                let (e0, e1) = (end(0.0), end(h.extent));
                // arc length of the superficial aponeurosis along x at mid-width
                let sl = integrate_adaptive(
                    |x| (1.0 + (b.phi(0.5 * h.width) * b.dh(x)).powi(2)).sqrt(),
                    e0.x,
                    e1.x,
                    &[],
                    1e-12,
                );
                (
                    Some(h.extent),
                    Some(sl),
                    e1.x.max(h.extent) - e0.x.min(0.0),
                    [e0.y.abs(), e1.y.abs()],
                )
            }
            Body::Fusiform(f) => (
                None,
                None,
                f.length,
                [f.thickness.values[0], f.thickness.values[2]],
            ),
        };
        CompartmentSummary {
            region: self.region.clone(),
            volume_m3: self.volume(),
            fibres,
            deep_aponeurosis_length_m: deep_length,
            superficial_aponeurosis_length_m: superficial_length,
            belly_length_m: belly_length,
            thickness_m: thickness,
            w_reversed: self.w_reversed,
            attachments: self.attachments.clone(),
        }
    }
}

/// Derived figures of one compartment (written to `architecture.json` by `make`).
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// let s = MuscleSpec::example(ArchitectureKind::Unipennate);
/// let c = &s.build().unwrap().compartments[0];
/// let sum = c.summary();
/// let f = s.fibres.as_ref().unwrap();
/// // the proximal and distal mid-width fibres have the requested lengths and pennations
/// for (named, i) in [(&sum.fibres[0], 0), (&sum.fibres[2], 1)] {
///     assert!((named.truth.length - f.length[i]).abs() < 1e-12);
///     assert!((named.truth.start.to_degrees() - f.pennation_deg[i]).abs() < 1e-9);
/// }
/// // the proximal thickness is the first fibre's rise, ℓ₀ sin α₀
/// assert!((sum.thickness_m[0] - f.length[0] * f.pennation_deg[0].to_radians().sin()).abs() < 1e-12);
/// assert_eq!(sum.deep_aponeurosis_length_m, s.aponeurosis.as_ref().unwrap().length);
/// assert_eq!(sum.volume_m3, c.volume());
/// // what `make` writes to architecture.json
/// let json = serde_json::to_value(&sum).unwrap();
/// assert_eq!(json["region"], "unipennate");
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompartmentSummary {
    /// Region name.
    pub region: String,
    /// Closed-form volume (m³).
    pub volume_m3: Option<f64>,
    /// Truths of named fibres: pennate the proximal (v = 0), middle and distal (v = 1)
    /// fibres at mid-width; fusiform the central, an edge and a corner fibre.
    pub fibres: Vec<NamedFibre>,
    /// Deep aponeurosis length S (pennate).
    pub deep_aponeurosis_length_m: Option<f64>,
    /// Arc length of the superficial aponeurosis at mid-width (pennate).
    pub superficial_aponeurosis_length_m: Option<f64>,
    /// Extent of the belly along the muscle (m).
    pub belly_length_m: f64,
    /// Thickness at the proximal and distal ends (pennate: of the mid-width section's end
    /// fibres, perpendicular to the deep aponeurosis).
    pub thickness_m: [f64; 2],
    /// Whether the model's w is 1 − the spec's.
    pub w_reversed: bool,
    /// Attachments in the model's faces.
    pub attachments: ResolvedAttachments,
}

/// A named fibre of a [`CompartmentSummary`] and its truth.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// let m = MuscleSpec::example(ArchitectureKind::Fusiform).build().unwrap();
/// let c = &m.compartments[0];
/// let fibres = c.summary().fibres;
/// for nf in &fibres {
///     assert_eq!(Some(nf.truth), c.truth_at(nf.v, nf.w), "{}", nf.label);
/// }
/// // the edge fibre also runs out across the width, so it is longer than the central one
/// assert_eq!((fibres[0].label.as_str(), fibres[1].label.as_str()), ("centre", "edge of the width"));
/// assert!(fibres[1].truth.length > fibres[0].truth.length);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NamedFibre {
    /// Which fibre.
    pub label: String,
    /// Spec fraction v.
    pub v: f64,
    /// Spec fraction w.
    pub w: f64,
    /// Its truth.
    pub truth: FibreTruth,
}

/// A built muscle: its compartments and how to digitize and fit them.
///
/// # Examples
/// ```
/// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
/// let m = MuscleSpec::example(ArchitectureKind::Bipennate).build().unwrap();
/// assert_eq!(m.kind, ArchitectureKind::Bipennate);
/// let regions: Vec<_> = m.compartments.iter().map(|c| c.region.as_str()).collect();
/// assert_eq!(regions, ["bipennate_0", "bipennate_1"]);
/// // two mirror images: equal volumes, the total twice one of them
/// let (v0, v1) = (m.compartments[0].volume().unwrap(), m.compartments[1].volume().unwrap());
/// assert!((v0 - v1).abs() < 1e-12 * v0);
/// assert!((m.volume().unwrap() - 2.0 * v0).abs() < 1e-12 * v0);
/// assert_eq!(m.summaries().len(), m.compartments.len());
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ParametricMuscle {
    /// Muscle name.
    pub name: String,
    /// Architecture kind.
    pub kind: ArchitectureKind,
    /// The compartments (one fibre set and one model each).
    pub compartments: Vec<Compartment>,
    /// Digitization options.
    pub digitise: DigitiseSpec,
    /// Fit options.
    pub fit: FitSpec,
}

impl ParametricMuscle {
    /// One fibre set per compartment (region = the compartment's region).
    ///
    /// # Examples
    /// ```
    /// use myolattice::architecture::parametric::{ArchitectureKind, MuscleSpec};
    /// let m = MuscleSpec::example(ArchitectureKind::Unipennate).build().unwrap();
    /// let sets = m.digitised();
    /// assert_eq!(sets[0].layers.len(), m.digitise.layers);
    /// ```
    pub fn digitised(&self) -> Vec<FibreSet> {
        let mut rng = SplitMix64::new(self.digitise.seed);
        self.compartments
            .iter()
            .map(|c| c.digitise(&self.digitise, &mut rng))
            .collect()
    }

    /// Total closed-form volume (m³).
    pub fn volume(&self) -> Option<f64> {
        self.compartments.iter().map(|c| c.volume()).sum()
    }

    /// Per-compartment summaries.
    pub fn summaries(&self) -> Vec<CompartmentSummary> {
        self.compartments.iter().map(|c| c.summary()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn deg(x: f64) -> f64 {
        x.to_degrees()
    }

    #[test]
    fn requested_values_are_the_closed_form_at_the_ends() {
        // no curvature, no taper: the spec's numbers exactly
        let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
        s.curvature = CurvatureSpec::default();
        s.aponeurosis.as_mut().unwrap().width = vec![0.03];
        let m = s.build().unwrap();
        let c = &m.compartments[0];
        for (v, l, a) in [(0.0, 0.045, 20.0), (1.0, 0.035, 28.0)] {
            let t = c.truth_at(v, 0.5).unwrap();
            assert!((t.length - l).abs() < 1e-12, "{v}: {}", t.length);
            assert!((deg(t.start) - a).abs() < 1e-9, "{v}: {}", deg(t.start));
        }
        // with curvature and taper, the mid-width fibres still have the requested
        // lengths (the taper does not lengthen the centre line's fibres)
        let m = MuscleSpec::example(ArchitectureKind::Unipennate)
            .build()
            .unwrap();
        let c = &m.compartments[0];
        assert!((c.truth_at(0.0, 0.5).unwrap().length - 0.045).abs() < 1e-12);
        assert!((c.truth_at(1.0, 0.5).unwrap().length - 0.035).abs() < 1e-12);
    }

    /// Finite differences of the closed-form points against the truth formulas.
    fn numeric_truth(c: &Compartment, v: f64, w: f64) -> FibreTruth {
        let n = 4000;
        let mut len = 0.0;
        for i in 0..n {
            let (a, b) = (i as f64 / n as f64, (i + 1) as f64 / n as f64);
            len += (c.point(v, w, b) - c.point(v, w, a)).norm();
        }
        let e = 1e-6;
        let ang = |u: f64| {
            let t = if u == 0.0 {
                c.point(v, w, e) - c.point(v, w, 0.0)
            } else {
                c.point(v, w, 1.0) - c.point(v, w, 1.0 - e)
            };
            let dv = c.point(v + e, w, u) - c.point(v - e, w, u);
            let dw = c.point(v, w + e, u) - c.point(v, w - e, u);
            super::super::angle_to_plane(&t, &dv, &dw).unwrap()
        };
        FibreTruth {
            length: len,
            start: ang(0.0),
            end: ang(1.0),
        }
    }

    #[test]
    fn truths_match_finite_differences_of_the_geometry() {
        for kind in [
            ArchitectureKind::Fusiform,
            ArchitectureKind::Unipennate,
            ArchitectureKind::Bipennate,
            ArchitectureKind::Multipennate,
        ] {
            let m = MuscleSpec::example(kind).build().unwrap();
            for c in &m.compartments {
                for (v, w) in [(0.3, 0.6), (0.8, 0.2), (0.5, 0.5)] {
                    let a = c.truth_at(v, w).unwrap();
                    let b = numeric_truth(c, v, w);
                    assert!(
                        (a.length - b.length).abs() < 1e-6 * a.length,
                        "{kind:?} {}: {a:?} {b:?}",
                        c.region
                    );
                    assert!(
                        (a.start - b.start).abs() < 1e-4,
                        "{kind:?} {}: {a:?} {b:?}",
                        c.region
                    );
                    assert!(
                        (a.end - b.end).abs() < 1e-4,
                        "{kind:?} {}: {a:?} {b:?}",
                        c.region
                    );
                    // the start-point inversion finds the same fibre
                    let t = c.truth_at_start(&c.point(v, w, 0.0)).unwrap();
                    assert!((t.length - a.length).abs() < 1e-9 * a.length);
                }
            }
        }
    }

    #[test]
    fn volumes_match_a_brute_force_integral() {
        for kind in [
            ArchitectureKind::Fusiform,
            ArchitectureKind::Unipennate,
            ArchitectureKind::Bipennate,
        ] {
            let m = MuscleSpec::example(kind).build().unwrap();
            let c = &m.compartments[m.compartments.len() - 1];
            // midpoint rule on det of the (v, w, u) map
            let n = 40;
            let e = 1e-6;
            let mut vol = 0.0;
            for i in 0..n {
                for j in 0..n {
                    for k in 0..n {
                        let (u, v, w) = (
                            (i as f64 + 0.5) / n as f64,
                            (j as f64 + 0.5) / n as f64,
                            (k as f64 + 0.5) / n as f64,
                        );
                        let du = (c.point(v, w, u + e) - c.point(v, w, u - e)) / (2.0 * e);
                        let dv = (c.point(v + e, w, u) - c.point(v - e, w, u)) / (2.0 * e);
                        let dw = (c.point(v, w + e, u) - c.point(v, w - e, u)) / (2.0 * e);
                        vol += du.dot(&dv.cross(&dw)).abs();
                    }
                }
            }
            vol /= (n * n * n) as f64;
            let exact = c.volume().unwrap();
            assert!(
                (vol - exact).abs() < 2e-3 * exact,
                "{kind:?}: {vol} vs {exact}"
            );
        }
    }

    #[test]
    fn absurd_values_name_the_field() {
        type Edit = Box<dyn Fn(&mut MuscleSpec)>;
        let cases: Vec<(Edit, &str)> = vec![
            (
                Box::new(|s| s.fibres.as_mut().unwrap().length[0] = -0.01),
                "fibres.length[0] = -0.01",
            ),
            (
                Box::new(|s| s.fibres.as_mut().unwrap().pennation_deg[0] = 90.0),
                "fibres.pennation_deg[0] = 90",
            ),
            (
                Box::new(|s| s.aponeurosis.as_mut().unwrap().width[1] = 0.0),
                "aponeurosis.width[1] = 0",
            ),
            (
                Box::new(|s| s.belly.thickness_across = Some([0.0, 1.0])),
                "belly.thickness_across[0] = 0",
            ),
            (Box::new(|s| s.version = 2), "version = 2"),
            (Box::new(|s| s.digitise.layers = 1), "digitise.layers = 1"),
        ];
        for (f, want) in cases {
            let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
            f(&mut s);
            let e = s.build().unwrap_err().to_string();
            assert!(e.contains(want), "{e}");
        }
        let mut s = MuscleSpec::example(ArchitectureKind::Fusiform);
        s.belly.thickness = Some(vec![0.01, 0.0]);
        let e = s.build().unwrap_err().to_string();
        assert!(e.contains("belly.thickness[1] = 0"), "{e}");
        // a fibre too flat for its superficial aponeurosis
        let mut s = MuscleSpec::example(ArchitectureKind::Unipennate);
        s.fibres.as_mut().unwrap().pennation_deg = vec![5.0, 60.0];
        s.fibres.as_mut().unwrap().length = vec![0.2, 0.01];
        assert!(matches!(s.build(), Err(SpecError::Geometry { .. })));
    }
}
