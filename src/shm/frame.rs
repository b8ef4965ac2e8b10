//! The shared-memory frame layout (version 1).
//!
//! A frame is one iceoryx2 sample of a publish-subscribe service whose payload is a
//! dynamic slice of [`ShmWord`] (8-byte `f64` words) and whose user header is a
//! fixed 264-byte [`ShmFrameHeader`]. The header carries the version, the sizes
//! and a model hash, so a consumer can check the payload before reading it:
//!
//! | words                                  | content                                             |
//! |----------------------------------------|-----------------------------------------------------|
//! | `[points_offset, +3·n_points)`          | control points, `x, y, z` each, index `i + n_u·(j + n_v·k)` (m) |
//! | `[fibres_offset, +7·n_fibres)`          | per fibre a [`FibreState`] (`repr(C)`): length, velocity, pennation, excitation, activation, active force, passive force |
//!
//! Both iceoryx2 type names carry the layout version
//! ([`HEADER_TYPE_NAME`], [`WORD_TYPE_NAME`]): a consumer built for another
//! version cannot even open the service.

use iceoryx2::prelude::*;
use nalgebra::Vector3;
use serde::Serialize;

use crate::mechanics::{FibreState, MuscleState};

/// Layout version carried in [`ShmFrameHeader::layout_version`] and in both type names.
pub const LAYOUT_VERSION: u32 = 1;
/// Magic number at the start of every header: the bytes `MYOL` read as a little-endian `u32`.
pub const MAGIC: u32 = u32::from_le_bytes(*b"MYOL");
/// iceoryx2 type name of the user header (version 1).
pub const HEADER_TYPE_NAME: &str = "myolattice::ShmFrameHeader_v1";
/// iceoryx2 type name of the payload slice element (version 1).
pub const WORD_TYPE_NAME: &str = "myolattice::ShmWord_v1";
/// Number of `f64` words per fibre in the payload.
pub const FIBRE_STRIDE: usize = 7;
/// Number of `f64` words per control point in the payload.
pub const POINT_STRIDE: usize = 3;
/// Capacity of the joint torque array in the header.
pub const MAX_JOINT_TORQUES: usize = 8;

/// One 8-byte payload word (an `f64`); the payload is a slice of them.
///
/// # Examples
/// ```
/// use myolattice::shm::{ShmFrameHeader, ShmLayout, ShmWord};
/// assert_eq!(std::mem::size_of::<ShmWord>(), std::mem::size_of::<f64>());
/// assert_eq!(ShmWord(0.25).0, 0.25);
/// // a frame is the header plus one word per payload value
/// let l = ShmLayout { lattice_size: [2, 2, 2], degrees: [1, 1, 1], n_fibres: 3, model_hash: 0 };
/// let words = l.payload_len() * std::mem::size_of::<ShmWord>();
/// assert_eq!(l.frame_bytes(), std::mem::size_of::<ShmFrameHeader>() + words);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("myolattice::ShmWord_v1")]
#[repr(C)]
pub struct ShmWord(pub f64);

/// Fixed user header of every frame (layout version 1, 264 bytes, no implicit padding).
///
/// Field offsets are fixed and mirrored by `python/myolattice_shm.py`; see
/// `docs/shm-layout.md`.
///
/// # Examples
/// ```
/// use myolattice::shm::{check_header, ShmFrameHeader, ShmLayout, MAGIC};
/// assert_eq!(std::mem::size_of::<ShmFrameHeader>(), 264);
/// let layout = ShmLayout { lattice_size: [4, 3, 2], degrees: [3, 2, 1], n_fibres: 10, model_hash: 7 };
/// let mut h = ShmFrameHeader::default();
/// layout.write_header(&mut h);
/// assert_eq!(h.magic.to_le_bytes(), *b"MYOL");
/// assert_eq!(h.magic, MAGIC);
/// assert_eq!(h.n_points, 4 * 3 * 2);
/// // the header describes the layout it was written from, and checks
/// assert_eq!(ShmLayout::from_header(&h), layout);
/// assert_eq!(check_header(&h, layout.payload_len()).unwrap(), layout);
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("myolattice::ShmFrameHeader_v1")]
#[repr(C)]
pub struct ShmFrameHeader {
    /// [`MAGIC`].
    pub magic: u32,
    /// [`LAYOUT_VERSION`].
    pub layout_version: u32,
    /// `size_of::<ShmFrameHeader>()` (264).
    pub header_size: u32,
    /// Reserved, 0.
    pub flags: u32,
    /// Hash of the muscle model the publisher simulates (see [`model_hash_of`]).
    pub model_hash: u64,
    /// Hash of the layout: version, lattice size, degrees, fibre count, model hash.
    pub layout_hash: u64,
    /// Random id of the publisher instance: changes when the publisher restarts.
    pub session_id: u64,
    /// Publisher sequence number: 0 for the first frame of a session, +1 per frame.
    pub sequence: u64,
    /// [`MuscleState::step`].
    pub step: u64,
    /// [`MuscleState::time`] (s).
    pub time: f64,
    /// Wall clock at publish, nanoseconds since the Unix epoch (for latency measurement).
    pub publish_time_ns: u64,
    /// Control lattice size (n_u, n_v, n_w).
    pub lattice_size: [u32; 3],
    /// B-spline degrees (p_u, p_v, p_w).
    pub degrees: [u32; 3],
    /// Number of control points, n_u·n_v·n_w.
    pub n_points: u32,
    /// Number of fibres.
    pub n_fibres: u32,
    /// Words per fibre ([`FIBRE_STRIDE`]).
    pub fibre_stride: u32,
    /// Word offset of the control points in the payload.
    pub points_offset: u32,
    /// Word offset of the fibre states in the payload.
    pub fibres_offset: u32,
    /// Number of payload words that are valid.
    pub payload_len: u32,
    /// Net force on the insertion (N, model frame).
    pub force: [f64; 3],
    /// Muscle–tendon length (m).
    pub muscle_tendon_length: f64,
    /// Volume V(q) (m³).
    pub volume: f64,
    /// Rest volume V0 (m³).
    pub rest_volume: f64,
    /// Relative volume error (V − V0) / V0.
    pub volume_error: f64,
    /// Kinetic energy (J).
    pub kinetic_energy: f64,
    /// Potential energy (J).
    pub potential_energy: f64,
    /// Number of valid entries in [`Self::joint_torques`] (0 until joint torques exist).
    pub joint_torque_count: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// Joint torques (N·m), first [`Self::joint_torque_count`] valid.
    pub joint_torques: [f64; MAX_JOINT_TORQUES],
}

/// A control point as stored in the payload.
///
/// # Examples
/// ```
/// use myolattice::shm::{ShmPoint, POINT_STRIDE};
/// use nalgebra::Vector3;
/// // three f64 words, in x, y, z order
/// assert_eq!(std::mem::size_of::<ShmPoint>(), POINT_STRIDE * 8);
/// let p = ShmPoint { x: 0.01, y: -0.02, z: 0.3 };
/// assert_eq!(Vector3::from(&p), Vector3::new(0.01, -0.02, 0.3));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
#[repr(C)]
pub struct ShmPoint {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// z (m).
    pub z: f64,
}

const _: () = {
    assert!(core::mem::size_of::<ShmFrameHeader>() == 264);
    assert!(core::mem::align_of::<ShmFrameHeader>() == 8);
    assert!(core::mem::size_of::<ShmWord>() == 8);
    assert!(core::mem::size_of::<ShmPoint>() == POINT_STRIDE * 8);
    // A fibre record is a `FibreState` as it is: seven f64 in the documented order.
    assert!(core::mem::size_of::<FibreState>() == FIBRE_STRIDE * 8);
    assert!(core::mem::align_of::<FibreState>() == 8);
    assert!(core::mem::offset_of!(FibreState, length) == 0);
    assert!(core::mem::offset_of!(FibreState, velocity) == 8);
    assert!(core::mem::offset_of!(FibreState, pennation) == 16);
    assert!(core::mem::offset_of!(FibreState, excitation) == 24);
    assert!(core::mem::offset_of!(FibreState, activation) == 32);
    assert!(core::mem::offset_of!(FibreState, active_force) == 40);
    assert!(core::mem::offset_of!(FibreState, passive_force) == 48);
};

impl From<&ShmPoint> for Vector3<f64> {
    fn from(p: &ShmPoint) -> Self {
        Vector3::new(p.x, p.y, p.z)
    }
}

/// What a frame's shape depends on: sizes and the model. Two frames with equal
/// layouts can be read with the same code and mean the same thing.
///
/// # Examples
/// ```
/// use myolattice::shm::ShmLayout;
/// let l = ShmLayout { lattice_size: [6, 6, 10], degrees: [3, 3, 3], n_fibres: 60, model_hash: 0xab };
/// assert_eq!(l.to_string(), format!("v{} lattice 6x6x10 degrees 3/3/3 fibres 60 model 00000000000000ab", myolattice::shm::LAYOUT_VERSION));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ShmLayout {
    /// Control lattice size (n_u, n_v, n_w).
    pub lattice_size: [u32; 3],
    /// B-spline degrees (p_u, p_v, p_w).
    pub degrees: [u32; 3],
    /// Number of fibres.
    pub n_fibres: u32,
    /// Hash of the model (see [`model_hash_of`]); 0 if unknown.
    pub model_hash: u64,
}

impl core::fmt::Display for ShmLayout {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "v{} lattice {}x{}x{} degrees {}/{}/{} fibres {} model {:016x}",
            LAYOUT_VERSION,
            self.lattice_size[0],
            self.lattice_size[1],
            self.lattice_size[2],
            self.degrees[0],
            self.degrees[1],
            self.degrees[2],
            self.n_fibres,
            self.model_hash
        )
    }
}

impl ShmLayout {
    /// Layout of frames carrying `state`, for a model whose hash is `model_hash`.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::{FibreState, MuscleState};
    /// use myolattice::shm::ShmLayout;
    /// let mut s = MuscleState::default();
    /// s.lattice_size = [4, 3, 2];
    /// s.degrees = [3, 2, 1];
    /// s.control_points = vec![Default::default(); 24];
    /// s.fibres = vec![FibreState::default(); 10];
    /// let layout = ShmLayout::for_state(&s, 42);
    /// assert_eq!(layout.n_points(), 24);
    /// assert_eq!(layout.payload_len(), 24 * 3 + 10 * 7);
    /// ```
    pub fn for_state(state: &MuscleState, model_hash: u64) -> Self {
        ShmLayout {
            lattice_size: state.lattice_size.map(|n| n as u32),
            degrees: state.degrees.map(|n| n as u32),
            n_fibres: state.fibres.len() as u32,
            model_hash,
        }
    }

    /// Layout of the frames of `muscle` (its state's sizes and [`model_hash`] of its model).
    pub fn for_muscle(muscle: &crate::mechanics::Muscle) -> Self {
        Self::for_state(muscle.state(), model_hash(muscle.model()))
    }

    /// Number of control points.
    pub fn n_points(&self) -> usize {
        self.lattice_size.iter().map(|&n| n as usize).product()
    }

    /// Word offset of the control points.
    pub fn points_offset(&self) -> usize {
        0
    }

    /// Word offset of the fibre states.
    pub fn fibres_offset(&self) -> usize {
        self.n_points() * POINT_STRIDE
    }

    /// Number of payload words of one frame.
    pub fn payload_len(&self) -> usize {
        self.fibres_offset() + self.n_fibres as usize * FIBRE_STRIDE
    }

    /// Bytes of one frame (header + payload), without iceoryx2's own header.
    pub fn frame_bytes(&self) -> usize {
        core::mem::size_of::<ShmFrameHeader>() + 8 * self.payload_len()
    }

    /// Hash of version, sizes and model hash (FNV-1a 64).
    pub fn layout_hash(&self) -> u64 {
        let mut h = Fnv1a::new();
        h.write(&MAGIC.to_le_bytes());
        h.write(&LAYOUT_VERSION.to_le_bytes());
        for v in self.lattice_size.iter().chain(self.degrees.iter()) {
            h.write(&v.to_le_bytes());
        }
        h.write(&self.n_fibres.to_le_bytes());
        h.write(&(FIBRE_STRIDE as u32).to_le_bytes());
        h.write(&self.model_hash.to_le_bytes());
        h.finish()
    }

    /// Whether `state` has the sizes of this layout.
    ///
    /// # Examples
    /// ```
    /// use myolattice::shm::demo::demo_state;
    /// use myolattice::shm::ShmLayout;
    /// let s = demo_state([4, 3, 2], 5);
    /// let layout = ShmLayout::for_state(&s, 0);
    /// assert!(layout.matches_state(&s));
    /// // one fibre more, or another lattice, is another layout
    /// assert!(!layout.matches_state(&demo_state([4, 3, 2], 6)));
    /// assert!(!layout.matches_state(&demo_state([3, 4, 2], 5)));
    /// ```
    pub fn matches_state(&self, state: &MuscleState) -> bool {
        state.lattice_size.map(|n| n as u32) == self.lattice_size
            && state.degrees.map(|n| n as u32) == self.degrees
            && state.fibres.len() == self.n_fibres as usize
            && state.control_points.len() == self.n_points()
    }

    /// The layout a received header describes.
    pub fn from_header(h: &ShmFrameHeader) -> Self {
        ShmLayout {
            lattice_size: h.lattice_size,
            degrees: h.degrees,
            n_fibres: h.n_fibres,
            model_hash: h.model_hash,
        }
    }

    /// Fills the layout fields of a header (magic, version, sizes, offsets, hashes).
    pub fn write_header(&self, h: &mut ShmFrameHeader) {
        h.magic = MAGIC;
        h.layout_version = LAYOUT_VERSION;
        h.header_size = core::mem::size_of::<ShmFrameHeader>() as u32;
        h.flags = 0;
        h.model_hash = self.model_hash;
        h.layout_hash = self.layout_hash();
        h.lattice_size = self.lattice_size;
        h.degrees = self.degrees;
        h.n_points = self.n_points() as u32;
        h.n_fibres = self.n_fibres;
        h.fibre_stride = FIBRE_STRIDE as u32;
        h.points_offset = self.points_offset() as u32;
        h.fibres_offset = self.fibres_offset() as u32;
        h.payload_len = self.payload_len() as u32;
    }
}

/// What makes a received frame header inconsistent (each names the header field).
///
/// # Examples
/// ```
/// use myolattice::shm::{check_header, FrameError, ShmFrameHeader};
/// let e = check_header(&ShmFrameHeader::default(), 0).unwrap_err();
/// assert!(matches!(e, FrameError::Magic { found: 0 }));
/// assert!(e.to_string().starts_with("header.magic is 0x00000000"));
/// ```
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    /// `header.magic` is not "MYOL".
    #[error("header.magic is {found:#010x}, expected {MAGIC:#010x} (\"MYOL\")")]
    Magic {
        /// The value found.
        found: u32,
    },
    /// `header.layout_version` is not the one this reader understands.
    #[error("header.layout_version is {found}, this reader understands {LAYOUT_VERSION}")]
    LayoutVersion {
        /// The value found.
        found: u32,
    },
    /// `header.header_size` is not the size of [`ShmFrameHeader`].
    #[error("header.header_size is {found}, expected {expected}")]
    HeaderSize {
        /// The value found.
        found: u32,
        /// `size_of::<ShmFrameHeader>()`.
        expected: usize,
    },
    /// A derived header field disagrees with the header's sizes.
    #[error("header.{field} is {found}, expected {expected} from the header's sizes")]
    Field {
        /// The field.
        field: &'static str,
        /// The value found.
        found: u64,
        /// The value the sizes give.
        expected: u64,
    },
    /// The payload is shorter than `header.payload_len`.
    #[error("payload holds {found} words, header.payload_len says {expected}")]
    ShortPayload {
        /// Words in the payload.
        found: usize,
        /// Words the layout needs.
        expected: usize,
    },
    /// `header.joint_torque_count` is above [`MAX_JOINT_TORQUES`].
    #[error("header.joint_torque_count is {found}, at most {MAX_JOINT_TORQUES}")]
    JointTorqueCount {
        /// The value found.
        found: u32,
    },
}

/// Checks that a received header is a self-consistent version-1 header and
/// returns its layout.
///
/// # Failures
/// [`FrameError`] naming the first inconsistent field.
///
/// # Examples
/// ```
/// use myolattice::shm::{check_header, FrameError, ShmFrameHeader, ShmLayout};
/// let layout = ShmLayout { lattice_size: [2, 2, 2], degrees: [1, 1, 1], n_fibres: 3, model_hash: 1 };
/// let mut h = ShmFrameHeader::default();
/// layout.write_header(&mut h);
/// assert_eq!(check_header(&h, layout.payload_len()), Ok(layout));
/// // a payload shorter than the header says
/// let e = check_header(&h, layout.payload_len() - 1).unwrap_err();
/// assert_eq!(e, FrameError::ShortPayload { found: layout.payload_len() - 1, expected: layout.payload_len() });
/// // a size that disagrees with the layout hash is caught, naming the field
/// h.n_fibres += 1;
/// h.payload_len += 7;
/// let e = check_header(&h, 1000).unwrap_err();
/// assert!(matches!(e, FrameError::Field { field: "layout_hash", .. }));
/// ```
pub fn check_header(h: &ShmFrameHeader, slice_len: usize) -> Result<ShmLayout, FrameError> {
    if h.magic != MAGIC {
        return Err(FrameError::Magic { found: h.magic });
    }
    if h.layout_version != LAYOUT_VERSION {
        return Err(FrameError::LayoutVersion {
            found: h.layout_version,
        });
    }
    if h.header_size as usize != core::mem::size_of::<ShmFrameHeader>() {
        return Err(FrameError::HeaderSize {
            found: h.header_size,
            expected: core::mem::size_of::<ShmFrameHeader>(),
        });
    }
    let layout = ShmLayout::from_header(h);
    let checks: [(&str, u64, u64); 6] = [
        ("n_points", h.n_points as u64, layout.n_points() as u64),
        ("fibre_stride", h.fibre_stride as u64, FIBRE_STRIDE as u64),
        (
            "points_offset",
            h.points_offset as u64,
            layout.points_offset() as u64,
        ),
        (
            "fibres_offset",
            h.fibres_offset as u64,
            layout.fibres_offset() as u64,
        ),
        (
            "payload_len",
            h.payload_len as u64,
            layout.payload_len() as u64,
        ),
        ("layout_hash", h.layout_hash, layout.layout_hash()),
    ];
    for (field, found, expected) in checks {
        if found != expected {
            return Err(FrameError::Field {
                field,
                found,
                expected,
            });
        }
    }
    if slice_len < layout.payload_len() {
        return Err(FrameError::ShortPayload {
            found: slice_len,
            expected: layout.payload_len(),
        });
    }
    if h.joint_torque_count as usize > MAX_JOINT_TORQUES {
        return Err(FrameError::JointTorqueCount {
            found: h.joint_torque_count,
        });
    }
    Ok(layout)
}

/// FNV-1a 64-bit hash of `bytes`.
///
/// # Examples
/// ```
/// use myolattice::shm::fnv1a64;
/// // test vectors of the FNV reference: the empty input gives the offset basis
/// assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
/// assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
/// assert_ne!(fnv1a64(b"ab"), fnv1a64(b"ba"));
/// ```
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a::new();
    h.write(bytes);
    h.finish()
}

/// Hash of a muscle model: FNV-1a 64 of its YAML form (name, labels, solid).
///
/// # Examples
/// ```
/// use myolattice::model::MuscleModel;
/// use myolattice::shm::{fnv1a64, model_hash};
/// let a = MuscleModel::bundled_soleus();
/// let mut b = a.clone();
/// assert_eq!(model_hash(&a), model_hash(&b));
/// assert_eq!(model_hash(&a), fnv1a64(a.to_yaml_string().as_bytes()));
/// // moving one control point makes it another model
/// b.solid.points_mut()[0].x += 1e-3;
/// assert_ne!(model_hash(&a), model_hash(&b));
/// ```
pub fn model_hash(model: &crate::model::MuscleModel) -> u64 {
    fnv1a64(model.to_yaml_string().as_bytes())
}

/// Hash of a model (or anything serialisable that identifies it): FNV-1a 64 of
/// its JSON serialisation. Equal models give equal hashes across processes and runs.
///
/// # Examples
/// ```
/// use myolattice::shm::{fnv1a64, model_hash_of};
/// let spec = vec![("lattice", 6), ("fibres", 60)];
/// assert_eq!(model_hash_of(&spec), fnv1a64(serde_json::to_string(&spec).unwrap().as_bytes()));
/// assert_ne!(model_hash_of(&spec), model_hash_of(&vec![("lattice", 6), ("fibres", 61)]));
/// ```
pub fn model_hash_of<T: Serialize + ?Sized>(model: &T) -> u64 {
    match serde_json::to_vec(model) {
        Ok(bytes) => fnv1a64(&bytes),
        Err(_) => 0,
    }
}

struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn finish(&self) -> u64 {
        self.0
    }
}

/// Views payload words as control points. `words.len()` must be a multiple of 3.
pub(crate) fn as_points(words: &[ShmWord]) -> &[ShmPoint] {
    debug_assert_eq!(words.len() % POINT_STRIDE, 0);
    // SAFETY: ShmWord and ShmPoint are repr(C) sequences of f64 with the same
    // alignment; ShmPoint is exactly 3 words.
    unsafe {
        core::slice::from_raw_parts(
            words.as_ptr().cast::<ShmPoint>(),
            words.len() / POINT_STRIDE,
        )
    }
}

/// Views payload words as fibre states. `words.len()` must be a multiple of 7.
pub(crate) fn as_fibres(words: &[ShmWord]) -> &[FibreState] {
    debug_assert_eq!(words.len() % FIBRE_STRIDE, 0);
    // SAFETY: as in `as_points`; FibreState is repr(C), exactly 7 f64 words (asserted above).
    unsafe {
        core::slice::from_raw_parts(
            words.as_ptr().cast::<FibreState>(),
            words.len() / FIBRE_STRIDE,
        )
    }
}

/// Views uninitialised payload words as fibre-state slots to write. `words.len()` must be
/// a multiple of 7.
pub(crate) fn as_fibres_uninit_mut(
    words: &mut [core::mem::MaybeUninit<ShmWord>],
) -> &mut [core::mem::MaybeUninit<FibreState>] {
    debug_assert_eq!(words.len() % FIBRE_STRIDE, 0);
    // SAFETY: FibreState is repr(C), exactly 7 f64 words with the alignment of ShmWord
    // (asserted above), and MaybeUninit<T> has the layout of T; the borrow is unique.
    unsafe {
        core::slice::from_raw_parts_mut(
            words
                .as_mut_ptr()
                .cast::<core::mem::MaybeUninit<FibreState>>(),
            words.len() / FIBRE_STRIDE,
        )
    }
}

/// Header field names with their byte offsets and sizes, in order (for layout
/// cross-checks by other languages).
///
/// # Examples
/// ```
/// use myolattice::shm::{header_field_offsets, ShmFrameHeader};
/// let fields = header_field_offsets();
/// assert_eq!(fields[0], ("magic", 0, 4));
/// // the fields tile the header: each starts where the previous ends, no padding
/// for w in fields.windows(2) {
///     assert_eq!(w[0].1 + w[0].2, w[1].1, "gap before {}", w[1].0);
/// }
/// let (_, off, size) = fields[fields.len() - 1];
/// assert_eq!(off + size, std::mem::size_of::<ShmFrameHeader>());
/// ```
pub fn header_field_offsets() -> Vec<(&'static str, usize, usize)> {
    use core::mem::{offset_of, size_of_val};
    let h = ShmFrameHeader::default();
    macro_rules! f {
        ($name:ident) => {
            (
                stringify!($name),
                offset_of!(ShmFrameHeader, $name),
                size_of_val(&h.$name),
            )
        };
    }
    vec![
        f!(magic),
        f!(layout_version),
        f!(header_size),
        f!(flags),
        f!(model_hash),
        f!(layout_hash),
        f!(session_id),
        f!(sequence),
        f!(step),
        f!(time),
        f!(publish_time_ns),
        f!(lattice_size),
        f!(degrees),
        f!(n_points),
        f!(n_fibres),
        f!(fibre_stride),
        f!(points_offset),
        f!(fibres_offset),
        f!(payload_len),
        f!(force),
        f!(muscle_tendon_length),
        f!(volume),
        f!(rest_volume),
        f!(volume_error),
        f!(kinetic_energy),
        f!(potential_energy),
        f!(joint_torque_count),
        f!(reserved),
        f!(joint_torques),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_has_no_implicit_padding() {
        let fields = header_field_offsets();
        let mut end = 0;
        for (name, off, size) in &fields {
            assert_eq!(*off, end, "field {name} does not follow the previous one");
            end = off + size;
        }
        assert_eq!(end, core::mem::size_of::<ShmFrameHeader>());
    }

    #[test]
    fn type_names_are_versioned() {
        unsafe {
            assert_eq!(ShmFrameHeader::type_name(), HEADER_TYPE_NAME);
            assert_eq!(ShmWord::type_name(), WORD_TYPE_NAME);
        }
        assert!(HEADER_TYPE_NAME.ends_with(&format!("_v{LAYOUT_VERSION}")));
    }

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn check_header_rejects_inconsistent_sizes() {
        let layout = ShmLayout {
            lattice_size: [4, 3, 2],
            degrees: [3, 2, 1],
            n_fibres: 5,
            model_hash: 7,
        };
        let mut h = ShmFrameHeader::default();
        layout.write_header(&mut h);
        assert_eq!(check_header(&h, layout.payload_len()), Ok(layout));
        let mut bad = h;
        bad.n_fibres = 6;
        assert_eq!(
            check_header(&bad, 1000),
            Err(FrameError::Field {
                field: "payload_len",
                found: layout.payload_len() as u64,
                expected: ShmLayout {
                    n_fibres: 6,
                    ..layout
                }
                .payload_len() as u64,
            })
        );
        let mut bad = h;
        bad.layout_version = 2;
        let e = check_header(&bad, 1000).unwrap_err();
        assert_eq!(e, FrameError::LayoutVersion { found: 2 });
        assert!(e.to_string().contains("header.layout_version is 2"), "{e}");
        let e = check_header(&h, 3).unwrap_err();
        assert!(matches!(e, FrameError::ShortPayload { found: 3, .. }));
        assert!(e.to_string().contains("payload holds 3"), "{e}");
    }
}
