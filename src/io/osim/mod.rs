//! OpenSim model import: a muscle's architecture and its path, read from a `.osim` file,
//! and the joint kinematics that evaluate the path's length and moment arms.
//!
//! [`OsimModel::parse`] (or [`OsimModel::load`]) reads an OpenSim 4 model file (document
//! version 40000 or later) with `roxmltree`. [`OsimModel::muscle`] returns an
//! [`OsimMuscle`]: a plain struct with the muscle's maximum isometric force, optimal fibre
//! length, pennation at optimal fibre length, tendon slack length, tendon strain at one
//! normalised force, its path points and the coordinates the path spans. This is the seam
//! to the volumetric muscle builder: it needs nothing else from the file.
//!
//! [`OsimModel::path_length`] and [`OsimModel::moment_arm`] evaluate the path at given
//! coordinate values: each path point's position in ground goes through the frames and
//! joints between its body and ground; the length is the sum of the straight segments
//! between the active points, and the moment arm is r = −dL/dq by a central difference
//! (with coupled coordinates following their `CoordinateCouplerConstraint`, as OpenSim's
//! `computeMomentArm` does).
//!
//! # What is read
//! - Muscles: any `ForceSet` element whose tag ends in `Muscle` (or `Muscle_Deprecated`)
//!   and that has a `GeometryPath`: `Millard2012EquilibriumMuscle`,
//!   `Millard2012AccelerationMuscle`, `DeGrooteFregly2016Muscle`, `Thelen2003Muscle`,
//!   `RigidTendonMuscle` and the others. Tendon strain at one normalised force: De Groote's
//!   `tendon_strain_at_one_norm_force`, Thelen's `FmaxTendonStrain`, Millard's
//!   `TendonForceLengthCurve/strain_at_one_norm_force`; each type's OpenSim default when the
//!   field is absent, and 0.049 for types without one ([`OsimMuscle::tendon_strain_source`]
//!   says which).
//! - Path points: `PathPoint`, `ConditionalPathPoint` (active while its coordinate is in
//!   `range`) and `MovingPathPoint` (x, y, z locations as functions of a coordinate each).
//! - Functions ([`OsimFunction`]): `Constant`, `LinearFunction`, `SimmSpline`,
//!   `NaturalCubicSpline`, `PiecewiseLinearFunction`, `MultiplierFunction`.
//! - Frames: ground, bodies, `PhysicalOffsetFrame`s under joints (`<frames>`) and under
//!   bodies (`<components>`); socket paths absolute or relative.
//! - Joints: `CustomJoint` (a `SpatialTransform` of three body-fixed rotations and three
//!   translations in the parent frame, each a function of a coordinate), `PinJoint`,
//!   `WeldJoint`, `SliderJoint`, `UniversalJoint`. Other joint types are read as
//!   unsupported and refused only if a muscle's path crosses them.
//! - `CoordinateCouplerConstraint`s of one independent coordinate.
//!
//! # Agreement with OpenSim 4.6
//! On tests/data/osim/leg2d.osim and on the 38 muscles of Rajagopal et al. (2016) without
//! wrapping surfaces, lengths agree with OpenSim's to 1.5e-5 (relative) and moment arms with
//! `computeMomentArm` to 5e-6 (scripts/osim_compare.py). For a `MovingPathPoint` between two
//! other points, OpenSim's `computeMomentArm` departs from the derivative of its own path
//! length (by 16 % to several times on the test model's `tib_ant` and `ext_hal`); the
//! moment arm here is −dL/dq of the length, which matches OpenSim's lengths.
//!
//! # Wrapping surfaces
//! A `PathWrap` is **refused** by default ([`WrapPolicy::Refuse`]): the error names the
//! muscle, the `PathWrap` and its wrap object (type and body). With
//! [`WrapPolicy::Ignore`] the path is evaluated as if the wrap were absent (straight
//! segments between the points) and [`OsimMuscle::warnings`] says so, naming each wrap.
//!
//! # Units and checks
//! OpenSim lengths are metres: a model whose `<length_units>` is anything else is refused
//! (no conversion), and so is one whose `<force_units>` is not newtons. Absurd values are
//! refused with the muscle and field: a maximum isometric force that is not positive, a
//! non-positive optimal fibre length, a negative tendon slack length, a pennation outside
//! [0°, 90°), a tendon strain outside (0, 1), a length over 2 m (a file in millimetres), a
//! path with fewer than two points.
//!
//! # Examples
//! ```
//! use myolattice::io::osim::{OsimModel, WrapPolicy};
//! let xml = r#"<OpenSimDocument Version="40000"><Model name="m">
//!   <Ground name="ground"/>
//!   <BodySet><objects><Body name="shank"/></objects></BodySet>
//!   <JointSet><objects>
//!     <PinJoint name="ankle">
//!       <socket_parent_frame>/ground</socket_parent_frame>
//!       <socket_child_frame>/bodyset/shank</socket_child_frame>
//!       <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
//!     </PinJoint>
//!   </objects></JointSet>
//!   <ForceSet><objects>
//!     <DeGrooteFregly2016Muscle name="m1">
//!       <max_isometric_force>1000</max_isometric_force>
//!       <optimal_fiber_length>0.05</optimal_fiber_length>
//!       <tendon_slack_length>0.2</tendon_slack_length>
//!       <pennation_angle_at_optimal>0.2</pennation_angle_at_optimal>
//!       <GeometryPath><PathPointSet><objects>
//!         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame>
//!           <location>0.05 0 0</location></PathPoint>
//!         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame>
//!           <location>0 -0.3 0</location></PathPoint>
//!       </objects></PathPointSet></GeometryPath>
//!     </DeGrooteFregly2016Muscle>
//!   </objects></ForceSet>
//! </Model></OpenSimDocument>"#;
//! let model = OsimModel::parse(xml, "inline.osim").unwrap();
//! let m = model.muscle("m1", WrapPolicy::Refuse).unwrap();
//! assert_eq!(m.max_isometric_force, 1000.0);
//! assert_eq!(m.tendon_strain_at_one_norm_force, 0.049); // DeGroote's default
//! assert_eq!(m.coordinates[0].name, "ankle_angle");
//! // at q = 0 the points are 0.05 m apart in x and 0.3 m in y
//! let l = model.path_length(&m, &[]).unwrap();
//! assert!((l - (0.05f64.powi(2) + 0.09).sqrt()).abs() < 1e-12);
//! // the insertion swings about z through the origin's level: r = −dL/dq
//! let r = model.moment_arm(&m, "ankle_angle", &[("ankle_angle", 0.0)]).unwrap();
//! assert!((r - 0.05 * 0.3 / l).abs() < 1e-6);
//! assert!(model.muscle("m2", WrapPolicy::Refuse).unwrap_err().to_string().contains("m1"));
//! ```

mod function;
mod kinematics;

use std::collections::{BTreeSet, HashMap};
use std::path::Path;

use nalgebra::Vector3;
use roxmltree::{Document, Node};

pub use function::{CubicSpline, OsimFunction};
use kinematics::{
    Coordinate, Coupler, Frame, FrameKind, Joint, JointKind, Kinematics, Pose, PoseError,
    SpatialTransform, TransformAxis,
};

/// Tendon strain at one normalised force when a muscle type has no such field: 0.049, the
/// default of OpenSim's `Millard2012EquilibriumMuscle` tendon curve (Millard et al. 2013,
/// J Biomech Eng 135:021005) and of `DeGrooteFregly2016Muscle` (De Groote et al. 2016, Ann
/// Biomed Eng 44:2922).
pub const DEFAULT_TENDON_STRAIN: f64 = 0.049;

/// Thelen2003Muscle's `FmaxTendonStrain` when the field is absent: 0.04, the default of
/// OpenSim 4.6's `Thelen2003Muscle` (checked with the opensim 4.6 wheel).
pub const THELEN_DEFAULT_TENDON_STRAIN: f64 = 0.04;

/// Step of the central difference r = −(L(q+h) − L(q−h))/(2h), in the coordinate's unit
/// (radians or metres): the truncation error is O(h²) ≈ 1e-12 and the rounding error of a
/// path of 0.5 m about 1e-16·0.5/h ≈ 1e-10 m.
pub const MOMENT_ARM_STEP: f64 = 1e-6;

/// An error reading a `.osim` file or importing a muscle; each names the file, the element
/// (with its line) and the field.
///
/// # Examples
/// ```
/// use myolattice::io::osim::{OsimError, OsimModel, WrapPolicy};
/// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
/// #   <Ground name="ground"/>
/// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
/// #   <JointSet><objects><PinJoint name="ankle">
/// #     <socket_parent_frame>/ground</socket_parent_frame>
/// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
/// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
/// #   </PinJoint></objects></JointSet>
/// #   <ForceSet><objects>
/// #     <Thelen2003Muscle name="soleus">
/// #       <max_isometric_force>3000</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #     <Thelen2003Muscle name="bad">
/// #       <max_isometric_force>-5</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #   </objects></ForceSet>
/// # </Model></OpenSimDocument>"#;
/// let model = OsimModel::parse(xml, "leg.osim").unwrap();
/// // a muscle that is not there: the error lists those that are
/// let e = model.muscle("tib_ant", WrapPolicy::Refuse).unwrap_err();
/// assert!(matches!(&e, OsimError::MissingMuscle { available, .. } if available == "soleus, bad"));
/// assert!(e.to_string().starts_with("leg.osim: ") && e.to_string().contains("tib_ant"));
/// // an absurd value does not fail the model, only its muscle, naming the muscle and field
/// match model.muscle("bad", WrapPolicy::Refuse).unwrap_err() {
///     OsimError::BadField { file, element, field, problem } => {
///         assert_eq!((file.as_str(), field.as_str()), ("leg.osim", "max_isometric_force"));
///         assert!(element.contains("'bad'") && problem.contains("-5"));
///     }
///     other => panic!("{other}"),
/// }
/// // text that is not XML
/// let e = OsimModel::parse("<OpenSimDocument", "cut.osim").unwrap_err();
/// assert!(matches!(e, OsimError::Xml { ref file, .. } if file == "cut.osim"));
/// ```
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OsimError {
    /// The file could not be read.
    #[error("{file}: cannot read")]
    Io {
        /// The file.
        file: String,
        /// The read's error.
        #[source]
        source: std::io::Error,
    },
    /// The text is not well-formed XML.
    #[error("{file}: not well-formed XML: {message}")]
    Xml {
        /// The file.
        file: String,
        /// The parser's message (with line and column).
        message: String,
    },
    /// A required field is absent.
    #[error("{file}: {element}: missing <{field}>{hint}")]
    MissingField {
        /// The file.
        file: String,
        /// The element (line, kind and name).
        element: String,
        /// The missing field.
        field: String,
        /// What the field is for or what OpenSim would assume.
        hint: String,
    },
    /// A field holds a value that cannot be used.
    #[error("{file}: {element}: <{field}> {problem}")]
    BadField {
        /// The file.
        file: String,
        /// The element (line, kind and name).
        element: String,
        /// The field.
        field: String,
        /// What is wrong with it.
        problem: String,
    },
    /// No muscle of that name.
    #[error("{file}: no muscle named '{name}' in the ForceSet (available: {available})")]
    MissingMuscle {
        /// The file.
        file: String,
        /// The name asked for.
        name: String,
        /// The muscles there are, comma-separated.
        available: String,
    },
    /// An element this reader does not evaluate (a wrapping surface, a joint or function type).
    #[error("{file}: {element}: unsupported {what}")]
    Unsupported {
        /// The file.
        file: String,
        /// The element (line, kind and name).
        element: String,
        /// What is not supported, and what to do.
        what: String,
    },
    /// A model whose units are not OpenSim's metres and newtons.
    #[error("{file}: <{field}> is '{units}': only {expected} are read (convert the model in OpenSim first)")]
    Units {
        /// The file.
        file: String,
        /// `length_units` or `force_units`.
        field: String,
        /// What the file says.
        units: String,
        /// What is accepted.
        expected: String,
    },
    /// A reference (frame, coordinate) to something that is not in the model.
    #[error("{file}: {element}: <{field}> names '{target}', which is not in the model")]
    Dangling {
        /// The file.
        file: String,
        /// The element (line, kind and name).
        element: String,
        /// The field holding the reference.
        field: String,
        /// The reference.
        target: String,
    },
}

/// What to do with a muscle's `PathWrap`s.
///
/// # Examples
/// ```
/// use myolattice::io::osim::WrapPolicy;
/// assert_eq!(WrapPolicy::default(), WrapPolicy::Refuse);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WrapPolicy {
    /// Refuse the muscle, naming the `PathWrap` and its wrap object.
    #[default]
    Refuse,
    /// Evaluate the path without the wrapping surfaces and say so in the muscle's warnings.
    Ignore,
}

/// How a path point moves with the coordinates.
///
/// # Examples
/// ```
/// use myolattice::io::osim::{OsimModel, PathPointKind, WrapPolicy};
/// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
/// #   <Ground name="ground"/>
/// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
/// #   <JointSet><objects><PinJoint name="ankle">
/// #     <socket_parent_frame>/ground</socket_parent_frame>
/// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
/// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
/// #   </PinJoint></objects></JointSet>
/// #   <ForceSet><objects>
/// #     <Thelen2003Muscle name="m">
/// #       <max_isometric_force>3000</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <ConditionalPathPoint name="via"><socket_parent_frame>/ground</socket_parent_frame><location>0.1 -0.1 0</location>
/// #           <socket_coordinate>/jointset/ankle/ankle_angle</socket_coordinate><range>0.5 1</range></ConditionalPathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #   </objects></ForceSet>
/// # </Model></OpenSimDocument>"#;
/// let model = OsimModel::parse(xml, "via.osim").unwrap();
/// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
/// assert_eq!(m.path[0].kind, PathPointKind::Fixed);
/// assert_eq!(
///     m.path[1].kind,
///     PathPointKind::Conditional { coordinate: "ankle_angle".into(), range: [0.5, 1.0] }
/// );
/// // the via point is part of the path only while the angle is within its range
/// let dist = |a: [f64; 3], b: [f64; 3]| (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
/// for (q, active) in [(0.0, 2), (0.7, 3)] {
///     let pts = model.point_positions(&m, &[("ankle_angle", q)]).unwrap();
///     assert_eq!(pts.len(), active);
///     let along: f64 = pts.windows(2).map(|w| dist(w[0].1, w[1].1)).sum();
///     let l = model.path_length(&m, &[("ankle_angle", q)]).unwrap();
///     assert!((l - along).abs() < 1e-12);
/// }
/// ```
#[derive(Debug, Clone, PartialEq)]
pub enum PathPointKind {
    /// `PathPoint`: fixed in its frame.
    Fixed,
    /// `ConditionalPathPoint`: part of the path while `coordinate` is within `range`.
    Conditional {
        /// The coordinate's name.
        coordinate: String,
        /// Lower and upper bound (inclusive).
        range: [f64; 2],
    },
    /// `MovingPathPoint`: each location component a function of a coordinate.
    Moving {
        /// x, y and z: the coordinate (None: the function is evaluated at 0) and the function.
        axes: Box<[(Option<String>, OsimFunction); 3]>,
    },
}

/// One point of a muscle's path.
///
/// # Examples
/// ```
/// use myolattice::io::osim::{OsimModel, WrapPolicy};
/// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
/// #   <Ground name="ground"/>
/// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
/// #   <JointSet><objects><PinJoint name="ankle">
/// #     <socket_parent_frame>/ground</socket_parent_frame>
/// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
/// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
/// #   </PinJoint></objects></JointSet>
/// #   <ForceSet><objects>
/// #     <Thelen2003Muscle name="m">
/// #       <max_isometric_force>3000</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #   </objects></ForceSet>
/// # </Model></OpenSimDocument>"#;
/// let model = OsimModel::parse(xml, "pin.osim").unwrap();
/// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
/// let (o, i) = (&m.path[0], &m.path[1]);
/// assert_eq!((o.frame.as_str(), i.frame.as_str()), ("/ground", "/bodyset/shank"));
/// assert_eq!((o.location, i.location), ([0.05, 0.0, 0.0], [0.0, -0.3, 0.0]));
/// // the pin turns the shank's frame about z: at q the insertion is at (b sin q, −b cos q, 0)
/// let q = 0.5f64;
/// let pts = model.point_positions(&m, &[("ankle_angle", q)]).unwrap();
/// assert_eq!(pts[0], ("origin".to_string(), o.location));
/// let p = pts[1].1;
/// assert!((p[0] - 0.3 * q.sin()).abs() < 1e-12 && (p[1] + 0.3 * q.cos()).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct OsimPathPoint {
    /// The point's name.
    pub name: String,
    /// The frame it is fixed in (absolute component path, e.g. `/bodyset/tibia`).
    pub frame: String,
    /// Its location in that frame (m); for a moving point, its value at the default pose.
    pub location: [f64; 3],
    /// Fixed, conditional or moving.
    pub kind: PathPointKind,
}

/// A wrapping surface on a muscle's path (`PathWrap`), not evaluated by this reader.
///
/// # Examples
/// ```
/// use myolattice::io::osim::{OsimModel, OsimPathWrap, WrapPolicy};
/// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
/// #   <Ground name="ground"/>
/// #   <BodySet><objects><Body name="shank"><WrapObjectSet><objects><WrapCylinder name="cyl"><radius>0.02</radius><length>0.1</length></WrapCylinder></objects></WrapObjectSet></Body></objects></BodySet>
/// #   <JointSet><objects><PinJoint name="ankle">
/// #     <socket_parent_frame>/ground</socket_parent_frame>
/// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
/// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
/// #   </PinJoint></objects></JointSet>
/// #   <ForceSet><objects>
/// #     <Thelen2003Muscle name="m">
/// #       <max_isometric_force>3000</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       <PathWrapSet><objects><PathWrap name="over_cyl"><wrap_object>cyl</wrap_object></PathWrap></objects></PathWrapSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #   </objects></ForceSet>
/// # </Model></OpenSimDocument>"#;
/// let model = OsimModel::parse(xml, "wrap.osim").unwrap();
/// // refused by default, naming the PathWrap and its surface
/// let e = model.muscle("m", WrapPolicy::Refuse).unwrap_err().to_string();
/// assert!(e.contains("over_cyl") && e.contains("WrapCylinder on /bodyset/shank"));
/// // let through on request: the wrap is listed and the warnings say it was ignored
/// let m = model.muscle("m", WrapPolicy::Ignore).unwrap();
/// assert_eq!(m.wrapping, vec![OsimPathWrap {
///     name: "over_cyl".into(),
///     wrap_object: "cyl".into(),
///     surface: Some("WrapCylinder on /bodyset/shank".into()),
/// }]);
/// assert!(m.warnings.iter().any(|w| w.contains("over_cyl") && w.contains("ignored")));
/// // and the path runs straight: at q = 0 the points are 0.05 m and 0.3 m apart in x and y
/// let l = model.path_length(&m, &[]).unwrap();
/// assert!((l - 0.05f64.hypot(0.3)).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct OsimPathWrap {
    /// The `PathWrap`'s name.
    pub name: String,
    /// The wrap object it names.
    pub wrap_object: String,
    /// The wrap object's type and body (e.g. `WrapCylinder on /bodyset/femur_r`), if found.
    pub surface: Option<String>,
}

/// A coordinate a muscle's path spans.
///
/// # Examples
/// ```
/// use myolattice::io::osim::{OsimModel, SpannedCoordinate, WrapPolicy};
/// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
/// #   <Ground name="ground"/>
/// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
/// #   <JointSet><objects><PinJoint name="ankle">
/// #     <socket_parent_frame>/ground</socket_parent_frame>
/// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
/// #     <coordinates><Coordinate name="ankle_angle"><default_value>0.2</default_value><range>-0.5 0.5</range><clamped>true</clamped></Coordinate></coordinates>
/// #   </PinJoint></objects></JointSet>
/// #   <ForceSet><objects>
/// #     <Thelen2003Muscle name="m">
/// #       <max_isometric_force>3000</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #   </objects></ForceSet>
/// # </Model></OpenSimDocument>"#;
/// let model = OsimModel::parse(xml, "pin.osim").unwrap();
/// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
/// assert_eq!(m.coordinates, vec![SpannedCoordinate {
///     name: "ankle_angle".into(),
///     joint: "ankle".into(),
///     range: [-0.5, 0.5],
///     default: 0.2,
///     locked: false,
///     clamped: true,
/// }]);
/// // a coordinate not given is at its default: L² = a² + b² − 2ab sin q at q = 0.2
/// let (a, b, q) = (0.05f64, 0.3f64, 0.2f64);
/// let l = model.path_length(&m, &[]).unwrap();
/// assert!((l - (a * a + b * b - 2.0 * a * b * q.sin()).sqrt()).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct SpannedCoordinate {
    /// The coordinate's name.
    pub name: String,
    /// The joint it belongs to.
    pub joint: String,
    /// Its range (rad or m).
    pub range: [f64; 2],
    /// Its default value.
    pub default: f64,
    /// True if the model locks it.
    pub locked: bool,
    /// True if the model clamps it to its range.
    pub clamped: bool,
}

/// What an OpenSim muscle is: its architecture and its path, the input of the volumetric
/// muscle builder.
///
/// # Examples
/// ```
/// use myolattice::io::osim::OsimModel;
/// let model = OsimModel::load(std::path::Path::new("tests/data/osim/leg2d.osim")).unwrap();
/// let m = model.muscle("soleus", Default::default()).unwrap();
/// assert_eq!(m.kind, "Millard2012EquilibriumMuscle");
/// assert!(m.max_isometric_force > 0.0 && m.pennation_angle_at_optimal < 1.5);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct OsimMuscle {
    /// The muscle's name.
    pub name: String,
    /// Its OpenSim type (the XML tag).
    pub kind: String,
    /// F_max: maximum isometric force (N).
    pub max_isometric_force: f64,
    /// L_opt: optimal fibre length (m).
    pub optimal_fiber_length: f64,
    /// α_opt: pennation angle at optimal fibre length (rad).
    pub pennation_angle_at_optimal: f64,
    /// L_ts: tendon slack length (m).
    pub tendon_slack_length: f64,
    /// Tendon strain at one normalised force (dimensionless).
    pub tendon_strain_at_one_norm_force: f64,
    /// Where the tendon strain comes from (a field, or which default).
    pub tendon_strain_source: String,
    /// The path points, in order.
    pub path: Vec<OsimPathPoint>,
    /// The path's wrapping surfaces (empty unless [`WrapPolicy::Ignore`] let them through).
    pub wrapping: Vec<OsimPathWrap>,
    /// The independent coordinates the path spans, in the model's order.
    pub coordinates: Vec<SpannedCoordinate>,
    /// What was assumed or left out (ignored wraps, defaults).
    pub warnings: Vec<String>,
}

/// One sample of a path over a coordinate.
///
/// # Examples
/// ```
/// use myolattice::io::osim::{OsimModel, WrapPolicy};
/// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
/// #   <Ground name="ground"/>
/// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
/// #   <JointSet><objects><PinJoint name="ankle">
/// #     <socket_parent_frame>/ground</socket_parent_frame>
/// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
/// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
/// #   </PinJoint></objects></JointSet>
/// #   <ForceSet><objects>
/// #     <Thelen2003Muscle name="m">
/// #       <max_isometric_force>3000</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #   </objects></ForceSet>
/// # </Model></OpenSimDocument>"#;
/// let model = OsimModel::parse(xml, "pin.osim").unwrap();
/// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
/// // A pin joint about z at the ground origin: the origin is fixed in ground at (a, 0, 0), the
/// // insertion fixed on the shank at (0, −b, 0), so at angle q it is at (b sin q, −b cos q, 0),
/// // L² = a² + b² − 2ab sin q and r = −dL/dq = ab cos q / L.
/// let (a, b) = (0.05f64, 0.3f64);
/// let s = model.sample(&m, "ankle_angle", 5).unwrap();
/// // five samples spread over the range [−1, 1], ends included
/// assert_eq!(s.iter().map(|p| p.q).collect::<Vec<_>>(), [-1.0, -0.5, 0.0, 0.5, 1.0]);
/// for p in &s {
///     let l = (a * a + b * b - 2.0 * a * b * p.q.sin()).sqrt();
///     assert!((p.length - l).abs() < 1e-12);
///     assert!((p.moment_arm - a * b * p.q.cos() / l).abs() < 1e-8);
/// }
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathSample {
    /// The coordinate's value.
    pub q: f64,
    /// The path length (m).
    pub length: f64,
    /// The moment arm −dL/dq (m, or dimensionless for a translational coordinate).
    pub moment_arm: f64,
}

/// A parsed OpenSim model: kinematics and muscles.
///
/// # Examples
/// ```
/// use myolattice::io::osim::{OsimModel, WrapPolicy};
/// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
/// #   <Ground name="ground"/>
/// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
/// #   <JointSet><objects><PinJoint name="ankle">
/// #     <socket_parent_frame>/ground</socket_parent_frame>
/// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
/// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
/// #   </PinJoint></objects></JointSet>
/// #   <ForceSet><objects>
/// #     <Thelen2003Muscle name="soleus">
/// #       <max_isometric_force>3000</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #     <Thelen2003Muscle name="gastroc">
/// #       <max_isometric_force>3000</max_isometric_force>
/// #       <optimal_fiber_length>0.05</optimal_fiber_length>
/// #       <tendon_slack_length>0.25</tendon_slack_length>
/// #       <GeometryPath><PathPointSet><objects>
/// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
/// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
/// #       </objects></PathPointSet>
/// #       </GeometryPath>
/// #     </Thelen2003Muscle>
/// #   </objects></ForceSet>
/// # </Model></OpenSimDocument>"#;
/// let model = OsimModel::parse(xml, "pin.osim").unwrap();
/// assert_eq!((model.name(), model.file()), ("ankle", "pin.osim"));
/// assert_eq!(model.muscle_names(), ["soleus", "gastroc"]);
/// let m = model.muscle("soleus", WrapPolicy::Refuse).unwrap();
/// // A pin joint about z at the ground origin: the origin is fixed in ground at (a, 0, 0), the
/// // insertion fixed on the shank at (0, −b, 0), so at angle q it is at (b sin q, −b cos q, 0),
/// // L² = a² + b² − 2ab sin q and r = −dL/dq = ab cos q / L.
/// let (a, b, q) = (0.05f64, 0.3f64, -0.4f64);
/// let l = model.path_length(&m, &[("ankle_angle", q)]).unwrap();
/// assert!((l - (a * a + b * b - 2.0 * a * b * q.sin()).sqrt()).abs() < 1e-12);
/// let r = model.moment_arm(&m, "ankle_angle", &[("ankle_angle", q)]).unwrap();
/// assert!((r - a * b * q.cos() / l).abs() < 1e-8);
/// ```
#[derive(Debug)]
pub struct OsimModel {
    file: String,
    name: String,
    kin: Kinematics,
    muscles: Vec<(String, Result<OsimMuscle, OsimError>)>,
}

// ---------------------------------------------------------------------------------------
// XML helpers

struct Cx<'a, 'i> {
    file: &'a str,
    doc: &'a Document<'i>,
}

impl<'a, 'i> Cx<'a, 'i> {
    fn line(&self, n: Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }

    /// "line N, Tag 'name'" for a node.
    fn el(&self, n: Node) -> String {
        match n.attribute("name") {
            Some(name) => format!("line {}, {} '{}'", self.line(n), n.tag_name().name(), name),
            None => format!("line {}, <{}>", self.line(n), n.tag_name().name()),
        }
    }

    fn missing(&self, element: String, field: &str, hint: &str) -> OsimError {
        OsimError::MissingField {
            file: self.file.into(),
            element,
            field: field.into(),
            hint: hint.into(),
        }
    }

    fn bad(&self, element: String, field: &str, problem: impl Into<String>) -> OsimError {
        OsimError::BadField {
            file: self.file.into(),
            element,
            field: field.into(),
            problem: problem.into(),
        }
    }

    fn unsupported(&self, element: String, what: impl Into<String>) -> OsimError {
        OsimError::Unsupported {
            file: self.file.into(),
            element,
            what: what.into(),
        }
    }

    fn dangling(&self, element: String, field: &str, target: &str) -> OsimError {
        OsimError::Dangling {
            file: self.file.into(),
            element,
            field: field.into(),
            target: target.into(),
        }
    }

    fn numbers(&self, owner: &str, n: Node, field: &str) -> Result<Vec<f64>, OsimError> {
        let text = n.text().unwrap_or("");
        text.split_whitespace()
            .map(|t| {
                t.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        self.bad(
                            format!("{owner}, line {}", self.line(n)),
                            field,
                            format!("holds '{t}', not a finite number"),
                        )
                    })
            })
            .collect()
    }

    /// The numbers of child `<field>` of `parent`, or None if absent.
    fn opt_numbers(
        &self,
        owner: &str,
        parent: Node,
        field: &str,
        count: Option<usize>,
    ) -> Result<Option<Vec<f64>>, OsimError> {
        let Some(c) = child(parent, field) else {
            return Ok(None);
        };
        let v = self.numbers(owner, c, field)?;
        if let Some(k) = count {
            if v.len() != k {
                return Err(self.bad(
                    owner.into(),
                    field,
                    format!("holds {} numbers, {k} expected", v.len()),
                ));
            }
        }
        Ok(Some(v))
    }

    fn opt_f64(&self, owner: &str, parent: Node, field: &str) -> Result<Option<f64>, OsimError> {
        Ok(self
            .opt_numbers(owner, parent, field, Some(1))?
            .map(|v| v[0]))
    }

    fn req_f64(
        &self,
        owner: &str,
        parent: Node,
        field: &str,
        hint: &str,
    ) -> Result<f64, OsimError> {
        self.opt_f64(owner, parent, field)?
            .ok_or_else(|| self.missing(owner.into(), field, hint))
    }

    fn vec3(&self, owner: &str, parent: Node, field: &str) -> Result<Option<[f64; 3]>, OsimError> {
        Ok(self
            .opt_numbers(owner, parent, field, Some(3))?
            .map(|v| [v[0], v[1], v[2]]))
    }
}

fn child<'a, 'i>(n: Node<'a, 'i>, tag: &str) -> Option<Node<'a, 'i>> {
    n.children()
        .find(|c| c.is_element() && c.tag_name().name() == tag)
}

fn elements<'a, 'i>(n: Node<'a, 'i>) -> impl Iterator<Item = Node<'a, 'i>> {
    n.children().filter(|c| c.is_element())
}

/// The element children of `<Set><objects>`.
fn objects<'a, 'i>(set: Option<Node<'a, 'i>>) -> Vec<Node<'a, 'i>> {
    set.and_then(|s| child(s, "objects"))
        .map(|o| elements(o).collect())
        .unwrap_or_default()
}

fn text<'a>(n: Node<'a, '_>, tag: &str) -> Option<&'a str> {
    child(n, tag)
        .and_then(|c| c.text())
        .map(str::trim)
        .filter(|t| !t.is_empty())
}

fn name_of(n: Node) -> String {
    n.attribute("name").unwrap_or("").to_string()
}

/// Resolves an OpenSim component path: absolute, or relative to `base`.
fn resolve(base: &str, path: &str) -> String {
    let mut parts: Vec<&str> = if path.starts_with('/') {
        Vec::new()
    } else {
        base.split('/').filter(|s| !s.is_empty()).collect()
    };
    for seg in path.split('/').filter(|s| !s.is_empty()) {
        match seg {
            "." => {}
            ".." => {
                parts.pop();
            }
            s => parts.push(s),
        }
    }
    format!("/{}", parts.join("/"))
}

const FUNCTION_TAGS: [&str; 6] = [
    "Constant",
    "LinearFunction",
    "SimmSpline",
    "NaturalCubicSpline",
    "PiecewiseLinearFunction",
    "MultiplierFunction",
];

/// Function-like tags this reader knows of but does not evaluate.
const OTHER_FUNCTION_TAGS: [&str; 8] = [
    "GCVSpline",
    "StepFunction",
    "PiecewiseConstantFunction",
    "PolynomialFunction",
    "Sine",
    "SmoothSegmentedFunction",
    "FunctionSet",
    "ExpressionBasedFunction",
];

/// The function element of a property: a child whose tag is a function type, directly or
/// inside a `<function>` wrapper.
fn function_node<'a, 'i>(n: Node<'a, 'i>) -> Option<Node<'a, 'i>> {
    let is_fn = |c: &Node| {
        let t = c.tag_name().name();
        FUNCTION_TAGS.contains(&t) || OTHER_FUNCTION_TAGS.contains(&t)
    };
    if let Some(f) = elements(n).find(is_fn) {
        return Some(f);
    }
    child(n, "function").and_then(|w| elements(w).find(is_fn))
}

fn parse_function(cx: &Cx, owner: &str, f: Node) -> Result<OsimFunction, OsimError> {
    let el = format!("{owner}, {}", cx.el(f));
    let tag = f.tag_name().name();
    Ok(match tag {
        "Constant" => OsimFunction::Constant(cx.req_f64(&el, f, "value", "")?),
        "LinearFunction" => {
            let c = cx
                .opt_numbers(&el, f, "coefficients", Some(2))?
                .ok_or_else(|| cx.missing(el.clone(), "coefficients", " (slope, intercept)"))?;
            OsimFunction::Linear {
                slope: c[0],
                intercept: c[1],
            }
        }
        "SimmSpline" | "NaturalCubicSpline" | "PiecewiseLinearFunction" => {
            let x = cx
                .opt_numbers(&el, f, "x", None)?
                .ok_or_else(|| cx.missing(el.clone(), "x", ""))?;
            let y = cx
                .opt_numbers(&el, f, "y", None)?
                .ok_or_else(|| cx.missing(el.clone(), "y", ""))?;
            if x.len() != y.len() || x.len() < 2 {
                return Err(cx.bad(
                    el,
                    "y",
                    format!(
                        "has {} values for {} in <x>; at least 2 each, as many",
                        y.len(),
                        x.len()
                    ),
                ));
            }
            if x.windows(2).any(|w| w[1] <= w[0]) {
                return Err(cx.bad(el, "x", "is not strictly increasing"));
            }
            if tag == "PiecewiseLinearFunction" {
                OsimFunction::PiecewiseLinear { x, y }
            } else {
                OsimFunction::spline(x, y).ok_or_else(|| cx.bad(el, "x", "cannot be splined"))?
            }
        }
        "MultiplierFunction" => {
            let scale = cx.opt_f64(&el, f, "scale")?.unwrap_or(1.0);
            let inner = function_node(f)
                .ok_or_else(|| cx.missing(el.clone(), "function", " (the function scaled)"))?;
            OsimFunction::Multiplier {
                scale,
                inner: Box::new(parse_function(cx, &el, inner)?),
            }
        }
        other => {
            return Err(cx.unsupported(
                el,
                format!("function type {other} (read: {})", FUNCTION_TAGS.join(", ")),
            ))
        }
    })
}

// ---------------------------------------------------------------------------------------
// Model

/// A frame before its parent is resolved.
struct RawFrame {
    path: String,
    kind: RawKind,
}

enum RawKind {
    Ground,
    Body,
    Offset {
        parent: String,
        offset: Pose,
        element: String,
    },
}

impl OsimModel {
    /// Reads and parses a `.osim` file (at most [`crate::io::files::MAX_INPUT_BYTES`]).
    ///
    /// # Failures
    /// [`OsimError::Io`] if the file cannot be read, else as [`OsimModel::parse`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::io::osim::OsimModel;
    /// let err = OsimModel::load(std::path::Path::new("no/such.osim")).unwrap_err();
    /// assert!(err.to_string().contains("no/such.osim"));
    /// ```
    pub fn load(path: &Path) -> Result<OsimModel, OsimError> {
        let file = path.display().to_string();
        let text = crate::io::files::read_text(path).map_err(|source| OsimError::Io {
            file: file.clone(),
            source,
        })?;
        Self::parse(&text, &file)
    }

    /// Parses the text of a `.osim` file; `file` names it in errors.
    ///
    /// Muscles are read here too; one that cannot be imported does not fail the model (its
    /// error comes from [`OsimModel::muscle`]).
    ///
    /// # Failures
    /// Malformed XML, a document version before OpenSim 4 (40000), lengths not in metres or
    /// forces not in newtons, a joint or frame that names a frame not in the model, a
    /// coordinate without a name.
    ///
    /// # Examples
    /// ```
    /// use myolattice::io::osim::OsimModel;
    /// let mm = r#"<OpenSimDocument Version="40000"><Model><length_units>millimeters</length_units></Model></OpenSimDocument>"#;
    /// let e = OsimModel::parse(mm, "mm.osim").unwrap_err().to_string();
    /// assert!(e.contains("mm.osim") && e.contains("length_units") && e.contains("millimeters"));
    /// ```
    pub fn parse(xml: &str, file: &str) -> Result<OsimModel, OsimError> {
        let doc = Document::parse(xml).map_err(|e| OsimError::Xml {
            file: file.into(),
            message: e.to_string(),
        })?;
        let cx = Cx { file, doc: &doc };
        let root = doc.root_element();
        if root.tag_name().name() != "OpenSimDocument" {
            return Err(cx.unsupported(
                cx.el(root),
                "root element: an OpenSim model file starts with <OpenSimDocument>",
            ));
        }
        let version = root.attribute("Version").unwrap_or("");
        match version.trim().parse::<u32>() {
            Ok(v) if v >= 40000 => {}
            _ => {
                return Err(cx.unsupported(
                    cx.el(root),
                    format!(
                        "document Version '{version}': only OpenSim 4 files (40000 or later) are read; \
                         open and save the model in OpenSim 4 to convert it"
                    ),
                ))
            }
        }
        let model = child(root, "Model").ok_or_else(|| cx.missing(cx.el(root), "Model", ""))?;
        for (field, accepted, expected) in [
            (
                "length_units",
                &["meters", "meter", "metres", "metre", "m"][..],
                "metres (meters, m)",
            ),
            (
                "force_units",
                &["N", "newtons", "newton"][..],
                "newtons (N)",
            ),
        ] {
            if let Some(u) = text(model, field) {
                if !accepted.iter().any(|a| a.eq_ignore_ascii_case(u)) {
                    return Err(OsimError::Units {
                        file: file.into(),
                        field: field.into(),
                        units: u.into(),
                        expected: expected.into(),
                    });
                }
            }
        }

        let mut kin = Kinematics::default();
        let mut raw: Vec<RawFrame> = vec![RawFrame {
            path: "/ground".into(),
            kind: RawKind::Ground,
        }];
        // wrap object name -> "Type on /bodyset/B"
        let mut wraps: HashMap<String, String> = HashMap::new();
        let mut collect_wraps = |owner: Node, owner_path: &str| {
            for w in objects(child(owner, "WrapObjectSet")) {
                wraps.insert(
                    name_of(w),
                    format!("{} on {owner_path}", w.tag_name().name()),
                );
            }
        };
        if let Some(g) = child(model, "Ground") {
            collect_wraps(g, "/ground");
        }
        let offset_frame = |cx: &Cx, f: Node, base: &str| -> Result<RawFrame, OsimError> {
            let el = cx.el(f);
            let parent = text(f, "socket_parent").ok_or_else(|| {
                cx.missing(
                    el.clone(),
                    "socket_parent",
                    " (the frame it is offset from)",
                )
            })?;
            let t = cx.vec3(&el, f, "translation")?.unwrap_or([0.0; 3]);
            let o = cx.vec3(&el, f, "orientation")?.unwrap_or([0.0; 3]);
            let path = format!("{base}/{}", name_of(f));
            Ok(RawFrame {
                path: path.clone(),
                kind: RawKind::Offset {
                    parent: resolve(&path, parent),
                    offset: Pose::from_xyz_body_fixed(o, t),
                    element: el,
                },
            })
        };
        for b in objects(child(model, "BodySet")) {
            let path = format!("/bodyset/{}", name_of(b));
            collect_wraps(b, &path);
            raw.push(RawFrame {
                path: path.clone(),
                kind: RawKind::Body,
            });
            if let Some(comps) = child(b, "components") {
                for f in elements(comps).filter(|c| c.tag_name().name() == "PhysicalOffsetFrame") {
                    raw.push(offset_frame(&cx, f, &path)?);
                }
            }
        }
        // joints: their frames first, the sockets resolved once every frame is known
        let mut joint_nodes = Vec::new();
        for j in objects(child(model, "JointSet")) {
            let path = format!("/jointset/{}", name_of(j));
            if let Some(frames) = child(j, "frames") {
                for f in elements(frames).filter(|c| c.tag_name().name() == "PhysicalOffsetFrame") {
                    raw.push(offset_frame(&cx, f, &path)?);
                }
            }
            joint_nodes.push((j, path));
        }
        for (i, f) in raw.iter().enumerate() {
            kin.frame_index.insert(f.path.clone(), i);
        }
        for f in &raw {
            let kind = match &f.kind {
                RawKind::Ground => FrameKind::Ground,
                RawKind::Body => FrameKind::Body,
                RawKind::Offset {
                    parent,
                    offset,
                    element,
                } => FrameKind::Offset {
                    parent: *kin
                        .frame_index
                        .get(parent)
                        .ok_or_else(|| cx.dangling(element.clone(), "socket_parent", parent))?,
                    offset: *offset,
                },
            };
            kin.frames.push(Frame {
                path: f.path.clone(),
                kind,
            });
        }

        // coordinates, then the joints' kinds (which refer to coordinates by name)
        for (ji, (j, _)) in joint_nodes.iter().enumerate() {
            if let Some(cs) = child(*j, "coordinates") {
                for c in elements(cs).filter(|c| c.tag_name().name() == "Coordinate") {
                    let el = format!("{}, {}", cx.el(*j), cx.el(c));
                    let name = name_of(c);
                    if name.is_empty() {
                        return Err(cx.missing(el, "name", " (attribute)"));
                    }
                    let range = cx
                        .opt_numbers(&el, c, "range", Some(2))?
                        .map(|v| [v[0], v[1]])
                        // OpenSim 4.6's Coordinate default range (checked with the wheel)
                        .unwrap_or([-10.0, 10.0]);
                    if range[1] < range[0] {
                        return Err(cx.bad(el, "range", "has its upper bound below the lower"));
                    }
                    let parse_bool = |field: &str| text(c, field).is_some_and(|t| t == "true");
                    kin.coordinate_index
                        .insert(name.clone(), kin.coordinates.len());
                    kin.coordinates.push(Coordinate {
                        name,
                        joint: ji,
                        default: cx.opt_f64(&el, c, "default_value")?.unwrap_or(0.0),
                        range,
                        locked: parse_bool("locked"),
                        clamped: parse_bool("clamped"),
                    });
                }
            }
        }
        for (ji, (j, path)) in joint_nodes.iter().enumerate() {
            let el = cx.el(*j);
            let socket = |field: &str| -> Result<usize, OsimError> {
                let s = text(*j, field).ok_or_else(|| cx.missing(el.clone(), field, ""))?;
                let p = resolve(path, s);
                kin.frame_index
                    .get(&p)
                    .copied()
                    .ok_or_else(|| cx.dangling(el.clone(), field, s))
            };
            let parent = socket("socket_parent_frame")?;
            let child_frame = socket("socket_child_frame")?;
            let coordinates: Vec<usize> = kin
                .coordinates
                .iter()
                .enumerate()
                .filter(|(_, c)| c.joint == ji)
                .map(|(i, _)| i)
                .collect();
            let tag = j.tag_name().name();
            let need = |n: usize| -> Result<(), OsimError> {
                if coordinates.len() != n {
                    Err(cx.bad(
                        el.clone(),
                        "coordinates",
                        format!("holds {} coordinates; a {tag} has {n}", coordinates.len()),
                    ))
                } else {
                    Ok(())
                }
            };
            let kind = match tag {
                "WeldJoint" => JointKind::Weld,
                "PinJoint" => {
                    need(1)?;
                    JointKind::Pin
                }
                "SliderJoint" => {
                    need(1)?;
                    JointKind::Slider
                }
                "UniversalJoint" => {
                    need(2)?;
                    JointKind::Universal
                }
                "CustomJoint" => match parse_spatial_transform(&cx, *j, &el, &kin) {
                    Ok(k) => k,
                    Err(e) => JointKind::Unsupported(e.to_string()),
                },
                other => JointKind::Unsupported(format!(
                    "joint type {other} (read: CustomJoint, PinJoint, WeldJoint, SliderJoint, UniversalJoint)"
                )),
            };
            let (child_body, _) = kin.base(child_frame).map_err(|_| {
                cx.bad(
                    el.clone(),
                    "socket_child_frame",
                    "is not attached to a body (its frames loop)",
                )
            })?;
            if matches!(kin.frames[child_body].kind, FrameKind::Ground) {
                return Err(cx.bad(
                    el.clone(),
                    "socket_child_frame",
                    "is on ground: ground is no joint's child",
                ));
            }
            if let Some(&other) = kin.body_joint.get(&child_body) {
                return Err(cx.bad(
                    el.clone(),
                    "socket_child_frame",
                    format!(
                        "puts {} under a second joint (also '{}'): closed loops are not read",
                        kin.frames[child_body].path, kin.joints[other].name
                    ),
                ));
            }
            kin.body_joint.insert(child_body, ji);
            kin.joints.push(Joint {
                name: name_of(*j),
                kind,
                parent,
                child: child_frame,
                coordinates,
            });
        }
        for c in objects(child(model, "ConstraintSet")) {
            if c.tag_name().name() != "CoordinateCouplerConstraint" {
                continue;
            }
            let el = cx.el(c);
            if text(c, "isEnforced").is_some_and(|t| t == "false") {
                continue;
            }
            let names: Vec<&str> = text(c, "independent_coordinate_names")
                .unwrap_or("")
                .split_whitespace()
                .collect();
            let [ind] = names[..] else {
                return Err(cx.bad(
                    el,
                    "independent_coordinate_names",
                    format!("names {} coordinates; one is read", names.len()),
                ));
            };
            let dep = text(c, "dependent_coordinate_name")
                .ok_or_else(|| cx.missing(el.clone(), "dependent_coordinate_name", ""))?;
            let index = |n: &str, field: &str| {
                kin.coordinate_index
                    .get(n)
                    .copied()
                    .ok_or_else(|| cx.dangling(el.clone(), field, n))
            };
            let f = child(c, "coupled_coordinates_function")
                .and_then(function_node)
                .ok_or_else(|| cx.missing(el.clone(), "coupled_coordinates_function", ""))?;
            kin.couplers.push(Coupler {
                dependent: index(dep, "dependent_coordinate_name")?,
                independent: index(ind, "independent_coordinate_names")?,
                function: parse_function(&cx, &el, f)?,
                scale: cx.opt_f64(&el, c, "scale_factor")?.unwrap_or(1.0),
            });
        }

        let mut out = OsimModel {
            file: file.into(),
            name: model.attribute("name").unwrap_or("").into(),
            kin,
            muscles: Vec::new(),
        };
        for f in objects(child(model, "ForceSet")) {
            let tag = f.tag_name().name();
            let is_muscle = (tag.ends_with("Muscle") || tag.ends_with("Muscle_Deprecated"))
                && path_node(f).is_some();
            if !is_muscle {
                continue;
            }
            let name = name_of(f);
            let m = parse_muscle(&cx, &out.kin, &wraps, f);
            out.muscles.push((name, m));
        }
        Ok(out)
    }

    /// The file name given to [`OsimModel::parse`].
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The model's name attribute.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The names of the model's muscles, in file order.
    pub fn muscle_names(&self) -> Vec<&str> {
        self.muscles.iter().map(|(n, _)| n.as_str()).collect()
    }

    /// The named muscle.
    ///
    /// # Failures
    /// [`OsimError::MissingMuscle`] (listing the muscles there are), the muscle's own read
    /// error (missing or absurd field, unsupported path element, a joint its path crosses
    /// that is not evaluated), or [`OsimError::Unsupported`] for a `PathWrap` under
    /// [`WrapPolicy::Refuse`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::io::osim::{OsimModel, WrapPolicy};
    /// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
    /// #   <Ground name="ground"/>
    /// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
    /// #   <JointSet><objects><PinJoint name="ankle">
    /// #     <socket_parent_frame>/ground</socket_parent_frame>
    /// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
    /// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
    /// #   </PinJoint></objects></JointSet>
    /// #   <ForceSet><objects>
    /// #     <Thelen2003Muscle name="m">
    /// #       <max_isometric_force>3000</max_isometric_force>
    /// #       <optimal_fiber_length>0.05</optimal_fiber_length>
    /// #       <tendon_slack_length>0.25</tendon_slack_length>
    /// #       <GeometryPath><PathPointSet><objects>
    /// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
    /// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
    /// #       </objects></PathPointSet>
    /// #       </GeometryPath>
    /// #     </Thelen2003Muscle>
    /// #   </objects></ForceSet>
    /// # </Model></OpenSimDocument>"#;
    /// let model = OsimModel::parse(xml, "pin.osim").unwrap();
    /// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
    /// // a Thelen2003Muscle without <FmaxTendonStrain> takes OpenSim's default
    /// use myolattice::io::osim::THELEN_DEFAULT_TENDON_STRAIN;
    /// assert_eq!((m.kind.as_str(), m.max_isometric_force), ("Thelen2003Muscle", 3000.0));
    /// assert_eq!(m.tendon_strain_at_one_norm_force, THELEN_DEFAULT_TENDON_STRAIN);
    /// let e = model.muscle("soleus", WrapPolicy::Refuse).unwrap_err().to_string();
    /// assert!(e.contains("'soleus'") && e.contains("available: m"));
    /// ```
    pub fn muscle(&self, name: &str, wrap: WrapPolicy) -> Result<OsimMuscle, OsimError> {
        let Some((_, m)) = self.muscles.iter().find(|(n, _)| n == name) else {
            return Err(OsimError::MissingMuscle {
                file: self.file.clone(),
                name: name.into(),
                available: self.muscle_names().join(", "),
            });
        };
        let m = match m {
            Ok(m) => m,
            Err(e) => return Err(e.clone_error()),
        };
        let mut m = m.clone();
        if !m.wrapping.is_empty() {
            match wrap {
                WrapPolicy::Refuse => {
                    let w = &m.wrapping[0];
                    return Err(OsimError::Unsupported {
                        file: self.file.clone(),
                        element: format!("muscle '{}', PathWrap '{}'", m.name, w.name),
                        what: format!(
                            "wrapping surface '{}' ({}){}: wrapping is not evaluated; import with \
                             wrapping ignored (--ignore-wrapping) to use the straight-line path",
                            w.wrap_object,
                            w.surface.as_deref().unwrap_or("not found in the model"),
                            if m.wrapping.len() > 1 {
                                format!(", and {} more", m.wrapping.len() - 1)
                            } else {
                                String::new()
                            }
                        ),
                    });
                }
                WrapPolicy::Ignore => {
                    for w in &m.wrapping {
                        m.warnings.push(format!(
                            "PathWrap '{}' over '{}' ({}) ignored: the path runs straight between its points",
                            w.name,
                            w.wrap_object,
                            w.surface.as_deref().unwrap_or("not found in the model")
                        ));
                    }
                }
            }
        }
        Ok(m)
    }

    /// Coordinate values: the defaults, `values` set by name, couplers applied.
    fn q(&self, values: &[(&str, f64)]) -> Result<Vec<f64>, OsimError> {
        let mut q: Vec<f64> = self.kin.coordinates.iter().map(|c| c.default).collect();
        for (n, v) in values {
            let i = self.coordinate(n)?;
            q[i] = *v;
        }
        self.kin.apply_couplers(&mut q);
        Ok(q)
    }

    fn coordinate(&self, name: &str) -> Result<usize, OsimError> {
        self.kin
            .coordinate_index
            .get(name)
            .copied()
            .ok_or_else(|| OsimError::Dangling {
                file: self.file.clone(),
                element: format!("model '{}'", self.name),
                field: "coordinate".into(),
                target: name.into(),
            })
    }

    fn pose_error(&self, m: &OsimMuscle, point: &str, e: PoseError) -> OsimError {
        let element = format!("muscle '{}', path point '{point}'", m.name);
        match e {
            PoseError::Unsupported(j, what) => OsimError::Unsupported {
                file: self.file.clone(),
                element: format!("{element}, joint '{j}'"),
                what,
            },
            PoseError::Floating(b) => OsimError::BadField {
                file: self.file.clone(),
                element,
                field: "socket_parent_frame".into(),
                problem: format!("is on {b}, which no joint connects to ground"),
            },
            PoseError::Cycle(f) => OsimError::BadField {
                file: self.file.clone(),
                element,
                field: "socket_parent_frame".into(),
                problem: format!("is on {f}, whose chain of frames loops"),
            },
        }
    }

    /// The ground positions of the path points active at `values` (other coordinates at
    /// their defaults): (name, position in m).
    ///
    /// # Failures
    /// An unknown coordinate name, or a frame or joint the path cannot be evaluated through.
    ///
    /// # Examples
    /// ```
    /// use myolattice::io::osim::{OsimModel, WrapPolicy};
    /// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
    /// #   <Ground name="ground"/>
    /// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
    /// #   <JointSet><objects><PinJoint name="ankle">
    /// #     <socket_parent_frame>/ground</socket_parent_frame>
    /// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
    /// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
    /// #   </PinJoint></objects></JointSet>
    /// #   <ForceSet><objects>
    /// #     <Thelen2003Muscle name="m">
    /// #       <max_isometric_force>3000</max_isometric_force>
    /// #       <optimal_fiber_length>0.05</optimal_fiber_length>
    /// #       <tendon_slack_length>0.25</tendon_slack_length>
    /// #       <GeometryPath><PathPointSet><objects>
    /// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
    /// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
    /// #       </objects></PathPointSet>
    /// #       </GeometryPath>
    /// #     </Thelen2003Muscle>
    /// #   </objects></ForceSet>
    /// # </Model></OpenSimDocument>"#;
    /// let model = OsimModel::parse(xml, "pin.osim").unwrap();
    /// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
    /// // the pin turns the shank about z: the insertion mirrors in x between q and −q
    /// let at = |q: f64| model.point_positions(&m, &[("ankle_angle", q)]).unwrap();
    /// let (p, n) = (at(0.3), at(-0.3));
    /// assert_eq!((p[0].0.as_str(), p[1].0.as_str()), ("origin", "insertion"));
    /// assert_eq!(p[0].1, n[0].1);
    /// assert!((p[1].1[0] + n[1].1[0]).abs() < 1e-15 && (p[1].1[1] - n[1].1[1]).abs() < 1e-15);
    /// ```
    pub fn point_positions(
        &self,
        m: &OsimMuscle,
        values: &[(&str, f64)],
    ) -> Result<Vec<(String, [f64; 3])>, OsimError> {
        let q = self.q(values)?;
        self.positions(m, &q).map(|v| {
            v.into_iter()
                .map(|(n, p)| (n.to_string(), [p.x, p.y, p.z]))
                .collect()
        })
    }

    fn positions<'m>(
        &self,
        m: &'m OsimMuscle,
        q: &[f64],
    ) -> Result<Vec<(&'m str, Vector3<f64>)>, OsimError> {
        let mut out = Vec::with_capacity(m.path.len());
        for p in &m.path {
            let frame = *self
                .kin
                .frame_index
                .get(&p.frame)
                .ok_or_else(|| OsimError::Dangling {
                    file: self.file.clone(),
                    element: format!("muscle '{}', path point '{}'", m.name, p.name),
                    field: "socket_parent_frame".into(),
                    target: p.frame.clone(),
                })?;
            let local = match &p.kind {
                PathPointKind::Fixed => Vector3::from(p.location),
                PathPointKind::Conditional { coordinate, range } => {
                    let v = q[self.coordinate(coordinate)?];
                    if v < range[0] || v > range[1] {
                        continue;
                    }
                    Vector3::from(p.location)
                }
                PathPointKind::Moving { axes } => {
                    let mut l = [0.0; 3];
                    for (k, (c, f)) in axes.iter().enumerate() {
                        let x = match c {
                            Some(c) => q[self.coordinate(c)?],
                            None => 0.0,
                        };
                        l[k] = f.eval(x);
                    }
                    Vector3::from(l)
                }
            };
            let pose = self
                .kin
                .pose(frame, q)
                .map_err(|e| self.pose_error(m, &p.name, e))?;
            out.push((p.name.as_str(), pose.apply(&local)));
        }
        Ok(out)
    }

    fn length_at(&self, m: &OsimMuscle, q: &[f64]) -> Result<f64, OsimError> {
        let pts = self.positions(m, q)?;
        Ok(pts.windows(2).map(|w| (w[1].1 - w[0].1).norm()).sum())
    }

    /// The path length (m) at `values` (name, value) with every other coordinate at its
    /// default, coupled coordinates following their couplers.
    ///
    /// # Failures
    /// As [`OsimModel::point_positions`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::io::osim::{OsimModel, WrapPolicy};
    /// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
    /// #   <Ground name="ground"/>
    /// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
    /// #   <JointSet><objects><PinJoint name="ankle">
    /// #     <socket_parent_frame>/ground</socket_parent_frame>
    /// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
    /// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
    /// #   </PinJoint></objects></JointSet>
    /// #   <ForceSet><objects>
    /// #     <Thelen2003Muscle name="m">
    /// #       <max_isometric_force>3000</max_isometric_force>
    /// #       <optimal_fiber_length>0.05</optimal_fiber_length>
    /// #       <tendon_slack_length>0.25</tendon_slack_length>
    /// #       <GeometryPath><PathPointSet><objects>
    /// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
    /// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
    /// #       </objects></PathPointSet>
    /// #       </GeometryPath>
    /// #     </Thelen2003Muscle>
    /// #   </objects></ForceSet>
    /// # </Model></OpenSimDocument>"#;
    /// let model = OsimModel::parse(xml, "pin.osim").unwrap();
    /// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
    /// // A pin joint about z at the ground origin: the origin is fixed in ground at (a, 0, 0), the
    /// // insertion fixed on the shank at (0, −b, 0), so at angle q it is at (b sin q, −b cos q, 0),
    /// // L² = a² + b² − 2ab sin q and r = −dL/dq = ab cos q / L.
    /// let (a, b) = (0.05f64, 0.3f64);
    /// for q in [-0.8f64, 0.0, 0.6] {
    ///     let l = model.path_length(&m, &[("ankle_angle", q)]).unwrap();
    ///     assert!((l - (a * a + b * b - 2.0 * a * b * q.sin()).sqrt()).abs() < 1e-12);
    /// }
    /// // a coordinate that is not in the model
    /// let e = model.path_length(&m, &[("knee_angle", 0.0)]).unwrap_err().to_string();
    /// assert!(e.contains("knee_angle"));
    /// ```
    pub fn path_length(&self, m: &OsimMuscle, values: &[(&str, f64)]) -> Result<f64, OsimError> {
        let q = self.q(values)?;
        self.length_at(m, &q)
    }

    /// The moment arm r = −dL/dq about `coordinate` at `values` (a central difference of
    /// step [`MOMENT_ARM_STEP`]; coupled coordinates follow).
    ///
    /// # Failures
    /// As [`OsimModel::point_positions`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::io::osim::{OsimModel, WrapPolicy};
    /// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
    /// #   <Ground name="ground"/>
    /// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
    /// #   <JointSet><objects><PinJoint name="ankle">
    /// #     <socket_parent_frame>/ground</socket_parent_frame>
    /// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
    /// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
    /// #   </PinJoint></objects></JointSet>
    /// #   <ForceSet><objects>
    /// #     <Thelen2003Muscle name="m">
    /// #       <max_isometric_force>3000</max_isometric_force>
    /// #       <optimal_fiber_length>0.05</optimal_fiber_length>
    /// #       <tendon_slack_length>0.25</tendon_slack_length>
    /// #       <GeometryPath><PathPointSet><objects>
    /// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
    /// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
    /// #       </objects></PathPointSet>
    /// #       </GeometryPath>
    /// #     </Thelen2003Muscle>
    /// #   </objects></ForceSet>
    /// # </Model></OpenSimDocument>"#;
    /// let model = OsimModel::parse(xml, "pin.osim").unwrap();
    /// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
    /// // A pin joint about z at the ground origin: the origin is fixed in ground at (a, 0, 0), the
    /// // insertion fixed on the shank at (0, −b, 0), so at angle q it is at (b sin q, −b cos q, 0),
    /// // L² = a² + b² − 2ab sin q and r = −dL/dq = ab cos q / L.
    /// let (a, b, q) = (0.05f64, 0.3f64, 0.7f64);
    /// let l = (a * a + b * b - 2.0 * a * b * q.sin()).sqrt();
    /// let r = model.moment_arm(&m, "ankle_angle", &[("ankle_angle", q)]).unwrap();
    /// assert!((r - a * b * q.cos() / l).abs() < 1e-8);
    /// ```
    pub fn moment_arm(
        &self,
        m: &OsimMuscle,
        coordinate: &str,
        values: &[(&str, f64)],
    ) -> Result<f64, OsimError> {
        let i = self.coordinate(coordinate)?;
        let q0 = self.q(values)?;
        let h = MOMENT_ARM_STEP;
        let mut qp = q0.clone();
        qp[i] += h;
        self.kin.apply_couplers(&mut qp);
        let mut qm = q0;
        qm[i] -= h;
        self.kin.apply_couplers(&mut qm);
        Ok(-(self.length_at(m, &qp)? - self.length_at(m, &qm)?) / (2.0 * h))
    }

    /// `n` samples of length and moment arm with `coordinate` spread evenly over its range
    /// (end points included), every other coordinate at its default.
    ///
    /// # Failures
    /// As [`OsimModel::point_positions`].
    ///
    /// # Examples
    /// ```
    /// use myolattice::io::osim::{OsimModel, WrapPolicy};
    /// # let xml = r#"<OpenSimDocument Version="40000"><Model name="ankle">
    /// #   <Ground name="ground"/>
    /// #   <BodySet><objects><Body name="shank"></Body></objects></BodySet>
    /// #   <JointSet><objects><PinJoint name="ankle">
    /// #     <socket_parent_frame>/ground</socket_parent_frame>
    /// #     <socket_child_frame>/bodyset/shank</socket_child_frame>
    /// #     <coordinates><Coordinate name="ankle_angle"><range>-1 1</range></Coordinate></coordinates>
    /// #   </PinJoint></objects></JointSet>
    /// #   <ForceSet><objects>
    /// #     <Thelen2003Muscle name="m">
    /// #       <max_isometric_force>3000</max_isometric_force>
    /// #       <optimal_fiber_length>0.05</optimal_fiber_length>
    /// #       <tendon_slack_length>0.25</tendon_slack_length>
    /// #       <GeometryPath><PathPointSet><objects>
    /// #         <PathPoint name="origin"><socket_parent_frame>/ground</socket_parent_frame><location>0.05 0 0</location></PathPoint>
    /// #         <PathPoint name="insertion"><socket_parent_frame>/bodyset/shank</socket_parent_frame><location>0 -0.3 0</location></PathPoint>
    /// #       </objects></PathPointSet>
    /// #       </GeometryPath>
    /// #     </Thelen2003Muscle>
    /// #   </objects></ForceSet>
    /// # </Model></OpenSimDocument>"#;
    /// let model = OsimModel::parse(xml, "pin.osim").unwrap();
    /// let m = model.muscle("m", WrapPolicy::Refuse).unwrap();
    /// // one sample sits mid-range; three span it, ends included
    /// let mid = model.sample(&m, "ankle_angle", 1).unwrap();
    /// assert_eq!(mid[0].q, 0.0);
    /// let s = model.sample(&m, "ankle_angle", 3).unwrap();
    /// assert_eq!(s.iter().map(|p| p.q).collect::<Vec<_>>(), [-1.0, 0.0, 1.0]);
    /// // L² = a² + b² − 2ab sin q is longer at q = −1 than at 1, but r·L = ab cos q is even
    /// let rl = |p: &myolattice::io::osim::PathSample| p.moment_arm * p.length;
    /// assert!(s[0].length > s[2].length && (rl(&s[0]) - rl(&s[2])).abs() < 1e-9);
    /// ```
    pub fn sample(
        &self,
        m: &OsimMuscle,
        coordinate: &str,
        n: usize,
    ) -> Result<Vec<PathSample>, OsimError> {
        let c = &self.kin.coordinates[self.coordinate(coordinate)?];
        let [lo, hi] = c.range;
        (0..n)
            .map(|k| {
                let q = if n == 1 {
                    0.5 * (lo + hi)
                } else {
                    lo + (hi - lo) * k as f64 / (n - 1) as f64
                };
                let v = [(coordinate, q)];
                Ok(PathSample {
                    q,
                    length: self.path_length(m, &v)?,
                    moment_arm: self.moment_arm(m, coordinate, &v)?,
                })
            })
            .collect()
    }
}

impl OsimError {
    /// A copy (io errors keep their kind and message).
    fn clone_error(&self) -> OsimError {
        use OsimError::*;
        match self {
            Io { file, source } => Io {
                file: file.clone(),
                source: std::io::Error::new(source.kind(), source.to_string()),
            },
            Xml { file, message } => Xml {
                file: file.clone(),
                message: message.clone(),
            },
            MissingField {
                file,
                element,
                field,
                hint,
            } => MissingField {
                file: file.clone(),
                element: element.clone(),
                field: field.clone(),
                hint: hint.clone(),
            },
            BadField {
                file,
                element,
                field,
                problem,
            } => BadField {
                file: file.clone(),
                element: element.clone(),
                field: field.clone(),
                problem: problem.clone(),
            },
            MissingMuscle {
                file,
                name,
                available,
            } => MissingMuscle {
                file: file.clone(),
                name: name.clone(),
                available: available.clone(),
            },
            Unsupported {
                file,
                element,
                what,
            } => Unsupported {
                file: file.clone(),
                element: element.clone(),
                what: what.clone(),
            },
            Units {
                file,
                field,
                units,
                expected,
            } => Units {
                file: file.clone(),
                field: field.clone(),
                units: units.clone(),
                expected: expected.clone(),
            },
            Dangling {
                file,
                element,
                field,
                target,
            } => Dangling {
                file: file.clone(),
                element: element.clone(),
                field: field.clone(),
                target: target.clone(),
            },
        }
    }
}

fn parse_spatial_transform(
    cx: &Cx,
    j: Node,
    el: &str,
    kin: &Kinematics,
) -> Result<JointKind, OsimError> {
    let st = child(j, "SpatialTransform")
        .ok_or_else(|| cx.missing(el.into(), "SpatialTransform", " (a CustomJoint's six axes)"))?;
    let axes: Vec<Node> = elements(st)
        .filter(|a| a.tag_name().name() == "TransformAxis")
        .collect();
    let get = |name: &str| -> Result<TransformAxis, OsimError> {
        let Some(a) = axes.iter().find(|a| a.attribute("name") == Some(name)) else {
            // an absent axis does not move (OpenSim's default TransformAxis is a zero Constant)
            return Ok(TransformAxis {
                axis: Vector3::zeros(),
                coordinate: None,
                function: OsimFunction::Constant(0.0),
            });
        };
        let ael = format!("{el}, {}", cx.el(*a));
        let axis = cx
            .vec3(&ael, *a, "axis")?
            .ok_or_else(|| cx.missing(ael.clone(), "axis", ""))?;
        let names: Vec<&str> = text(*a, "coordinates")
            .unwrap_or("")
            .split_whitespace()
            .collect();
        let coordinate = match names[..] {
            [] => None,
            [n] => Some(
                kin.coordinate_index
                    .get(n)
                    .copied()
                    .ok_or_else(|| cx.dangling(ael.clone(), "coordinates", n))?,
            ),
            _ => {
                return Err(cx.unsupported(
                    ael,
                    format!("axis function of {} coordinates (one is read)", names.len()),
                ))
            }
        };
        let function = match function_node(*a) {
            Some(f) => parse_function(cx, &ael, f)?,
            None if coordinate.is_none() => OsimFunction::Constant(0.0),
            None => {
                return Err(cx.missing(ael, "function", " (the axis's function of its coordinate)"))
            }
        };
        Ok(TransformAxis {
            axis: Vector3::from(axis),
            coordinate,
            function,
        })
    };
    Ok(JointKind::Custom(Box::new(SpatialTransform {
        rotations: [get("rotation1")?, get("rotation2")?, get("rotation3")?],
        translations: [
            get("translation1")?,
            get("translation2")?,
            get("translation3")?,
        ],
    })))
}

/// The muscle's `GeometryPath` (directly, or inside a `<path>` property).
fn path_node<'a, 'i>(m: Node<'a, 'i>) -> Option<Node<'a, 'i>> {
    child(m, "GeometryPath").or_else(|| child(m, "path").and_then(|p| child(p, "GeometryPath")))
}

fn parse_muscle(
    cx: &Cx,
    kin: &Kinematics,
    wraps: &HashMap<String, String>,
    m: Node,
) -> Result<OsimMuscle, OsimError> {
    let name = name_of(m);
    let tag = m.tag_name().name().to_string();
    let el = format!("{}, muscle", cx.el(m));
    let mut warnings = Vec::new();
    let fmax = cx.req_f64(
        &el,
        m,
        "max_isometric_force",
        " (OpenSim would assume 1000 N; set it explicitly)",
    )?;
    let lopt = cx.req_f64(
        &el,
        m,
        "optimal_fiber_length",
        " (OpenSim would assume 0.1 m; set it explicitly)",
    )?;
    let lts = cx.req_f64(
        &el,
        m,
        "tendon_slack_length",
        " (OpenSim would assume 0.2 m; set it explicitly)",
    )?;
    let alpha = match cx.opt_f64(&el, m, "pennation_angle_at_optimal")? {
        Some(a) => a,
        None => {
            warnings.push("no <pennation_angle_at_optimal>: OpenSim's default 0 used".to_string());
            0.0
        }
    };
    if fmax <= 0.0 || fmax > 1e6 {
        return Err(cx.bad(
            el,
            "max_isometric_force",
            format!("is {fmax} N: a positive force up to 1e6 N expected"),
        ));
    }
    if lopt <= 0.0 || lopt > 2.0 {
        return Err(cx.bad(
            el,
            "optimal_fiber_length",
            format!("is {lopt} m: (0, 2] m expected (OpenSim lengths are metres)"),
        ));
    }
    if !(0.0..=2.0).contains(&lts) {
        return Err(cx.bad(
            el,
            "tendon_slack_length",
            format!("is {lts} m: [0, 2] m expected (OpenSim lengths are metres)"),
        ));
    }
    if !(0.0..std::f64::consts::FRAC_PI_2).contains(&alpha) {
        return Err(cx.bad(
            el,
            "pennation_angle_at_optimal",
            format!(
                "is {alpha} rad ({:.1}°): [0°, 90°) expected, in radians",
                alpha.to_degrees()
            ),
        ));
    }
    let (strain, strain_field, source) = match tag.as_str() {
        "DeGrooteFregly2016Muscle" => (
            cx.opt_f64(&el, m, "tendon_strain_at_one_norm_force")?,
            "tendon_strain_at_one_norm_force",
            DEFAULT_TENDON_STRAIN,
        ),
        "Thelen2003Muscle" => (
            cx.opt_f64(&el, m, "FmaxTendonStrain")?,
            "FmaxTendonStrain",
            THELEN_DEFAULT_TENDON_STRAIN,
        ),
        t if t.starts_with("Millard2012") => {
            let curve = m
                .descendants()
                .find(|d| d.is_element() && d.tag_name().name() == "TendonForceLengthCurve");
            let v = match curve {
                Some(c) => {
                    // the property element, or the curve object inside it
                    let obj = child(c, "TendonForceLengthCurve").unwrap_or(c);
                    cx.opt_f64(&el, obj, "strain_at_one_norm_force")?
                }
                None => None,
            };
            (
                v,
                "TendonForceLengthCurve/strain_at_one_norm_force",
                DEFAULT_TENDON_STRAIN,
            )
        }
        _ => (None, "", DEFAULT_TENDON_STRAIN),
    };
    let (strain, strain_source) = match strain {
        Some(s) => (s, format!("<{strain_field}>")),
        None if strain_field.is_empty() => (
            source,
            format!("{tag} has no tendon strain field: 0.049 (Millard et al. 2013; De Groote et al. 2016)"),
        ),
        None => (
            source,
            format!("<{strain_field}> absent: {tag}'s OpenSim default {source}"),
        ),
    };
    if !(strain > 0.0 && strain < 1.0) {
        let field = strain_field.rsplit('/').next().unwrap_or(strain_field);
        return Err(cx.bad(
            el,
            field,
            format!("is {strain}: a strain in (0, 1) expected"),
        ));
    }
    if strain_field.is_empty() {
        warnings.push(format!("tendon strain: {strain_source}"));
    }

    let gp = path_node(m).ok_or_else(|| cx.missing(el.clone(), "GeometryPath", ""))?;
    if let Some(p) = child(m, "path") {
        if let Some(other) = elements(p).find(|c| c.tag_name().name() != "GeometryPath") {
            return Err(cx.unsupported(
                format!("{el}, {}", cx.el(other)),
                format!(
                    "path type {} (GeometryPath is read)",
                    other.tag_name().name()
                ),
            ));
        }
    }
    let mut path = Vec::new();
    let gp_path = format!(
        "/forceset/{name}/{}",
        gp.attribute("name").unwrap_or("path")
    );
    let coordinate_ref =
        |pel: &str, p: Node, field: &str, old: &str| -> Result<Option<String>, OsimError> {
            let Some(s) = text(p, field).or_else(|| text(p, old)) else {
                return Ok(None);
            };
            let n = s.rsplit('/').next().unwrap_or(s);
            if kin.coordinate_index.contains_key(n) {
                Ok(Some(n.to_string()))
            } else {
                Err(cx.dangling(pel.into(), field, s))
            }
        };
    for p in objects(child(gp, "PathPointSet")) {
        let kind_tag = p.tag_name().name();
        let pel = format!("{el} '{name}', {}", cx.el(p));
        let frame_ref = text(p, "socket_parent_frame")
            .map(|s| resolve(&format!("{gp_path}/{}", name_of(p)), s))
            .or_else(|| {
                text(p, "body").map(|b| {
                    if b == "ground" {
                        "/ground".to_string()
                    } else {
                        format!("/bodyset/{b}")
                    }
                })
            })
            .ok_or_else(|| {
                cx.missing(
                    pel.clone(),
                    "socket_parent_frame",
                    " (the frame the point is fixed in)",
                )
            })?;
        if !kin.frame_index.contains_key(&frame_ref) {
            return Err(cx.dangling(
                pel,
                "socket_parent_frame",
                text(p, "socket_parent_frame").unwrap_or(&frame_ref),
            ));
        }
        let location = cx.vec3(&pel, p, "location")?;
        let (kind, location) = match kind_tag {
            "PathPoint" => (
                PathPointKind::Fixed,
                location.ok_or_else(|| cx.missing(pel.clone(), "location", ""))?,
            ),
            "ConditionalPathPoint" => {
                let coordinate = coordinate_ref(&pel, p, "socket_coordinate", "coordinate")?
                    .ok_or_else(|| cx.missing(pel.clone(), "socket_coordinate", " (the coordinate whose range activates the point)"))?;
                let range = cx
                    .opt_numbers(&pel, p, "range", Some(2))?
                    .ok_or_else(|| cx.missing(pel.clone(), "range", ""))?;
                if range[1] < range[0] {
                    return Err(cx.bad(pel, "range", "has its upper bound below the lower"));
                }
                (
                    PathPointKind::Conditional {
                        coordinate,
                        range: [range[0], range[1]],
                    },
                    location.ok_or_else(|| cx.missing(pel.clone(), "location", ""))?,
                )
            }
            "MovingPathPoint" => {
                let mut axes = Vec::new();
                for (axis, fld, old) in [
                    ("x", "socket_x_coordinate", "x_coordinate"),
                    ("y", "socket_y_coordinate", "y_coordinate"),
                    ("z", "socket_z_coordinate", "z_coordinate"),
                ] {
                    let lf = format!("{axis}_location");
                    let c = coordinate_ref(&pel, p, fld, old)?;
                    let f = match child(p, &lf) {
                        Some(n) => match function_node(n) {
                            Some(f) => parse_function(cx, &pel, f)?,
                            None => return Err(cx.missing(pel.clone(), &format!("{lf}> function <"), "")),
                        },
                        // an absent location function keeps the component of <location>
                        None => match location {
                            Some(l) => OsimFunction::Constant(l[axes.len()]),
                            None => return Err(cx.missing(pel.clone(), &lf, "")),
                        },
                    };
                    if c.is_none() && !f.is_constant() {
                        return Err(cx.missing(pel.clone(), fld, " (the coordinate the location function takes)"));
                    }
                    axes.push((c, f));
                }
                let axes: [(Option<String>, OsimFunction); 3] = axes.try_into().expect("three axes");
                let at_default = |(c, f): &(Option<String>, OsimFunction)| {
                    let x = c
                        .as_ref()
                        .and_then(|c| kin.coordinate_index.get(c))
                        .map_or(0.0, |&i| kin.default_q()[i]);
                    f.eval(x)
                };
                let loc = [at_default(&axes[0]), at_default(&axes[1]), at_default(&axes[2])];
                (PathPointKind::Moving { axes: Box::new(axes) }, loc)
            }
            other => {
                return Err(cx.unsupported(
                    pel,
                    format!("path point type {other} (read: PathPoint, ConditionalPathPoint, MovingPathPoint)"),
                ))
            }
        };
        if location.iter().any(|v| v.abs() > 2.0) {
            return Err(cx.bad(
                pel,
                "location",
                format!("is {location:?}: over 2 m from its frame (OpenSim lengths are metres)"),
            ));
        }
        path.push(OsimPathPoint {
            name: name_of(p),
            frame: frame_ref,
            location,
            kind,
        });
    }
    if path.len() < 2 {
        return Err(cx.bad(
            format!("{el} '{name}', {}", cx.el(gp)),
            "PathPointSet",
            format!("holds {} path points; a path needs at least 2", path.len()),
        ));
    }
    let wrapping: Vec<OsimPathWrap> = objects(child(gp, "PathWrapSet"))
        .into_iter()
        .map(|w| {
            let obj = text(w, "wrap_object").unwrap_or("").to_string();
            OsimPathWrap {
                name: name_of(w),
                surface: wraps.get(&obj).cloned(),
                wrap_object: obj,
            }
        })
        .collect();

    // the spanned coordinates: joints between the points' bodies, and the coordinates that
    // move or switch points; a coupled coordinate is replaced by the one it follows
    let mut chains = Vec::new();
    for (pp, p) in path.iter().zip(objects(child(gp, "PathPointSet"))) {
        let frame = kin.frame_index[&pp.frame];
        let chain = kin.chain(frame).map_err(|e| {
            let pel = format!("{el} '{name}', {}", cx.el(p));
            match e {
                PoseError::Floating(b) => cx.bad(
                    pel,
                    "socket_parent_frame",
                    format!("is on {b}, which no joint connects to ground"),
                ),
                PoseError::Cycle(f) => cx.bad(
                    pel,
                    "socket_parent_frame",
                    format!("is on {f}, whose frames loop"),
                ),
                PoseError::Unsupported(j, w) => cx.unsupported(format!("{pel}, joint '{j}'"), w),
            }
        })?;
        chains.push(chain);
    }
    let union: BTreeSet<usize> = chains.iter().flatten().copied().collect();
    let spanned_joints: Vec<usize> = union
        .into_iter()
        .filter(|j| !chains.iter().all(|c| c.contains(j)))
        .collect();
    let mut coords: BTreeSet<usize> = BTreeSet::new();
    for &j in &spanned_joints {
        if let JointKind::Unsupported(what) = &kin.joints[j].kind {
            return Err(cx.unsupported(
                format!("{el} '{name}', joint '{}'", kin.joints[j].name),
                format!("{what}; the muscle's path crosses it"),
            ));
        }
        for &c in &kin.joints[j].coordinates {
            if kin.joint_uses(j, c) {
                coords.insert(kin.independent_of(c));
            }
        }
    }
    for p in &path {
        let names: Vec<&String> = match &p.kind {
            PathPointKind::Fixed => vec![],
            PathPointKind::Conditional { coordinate, .. } => vec![coordinate],
            PathPointKind::Moving { axes } => axes
                .iter()
                .filter(|(_, f)| !f.is_constant())
                .filter_map(|(c, _)| c.as_ref())
                .collect(),
        };
        for n in names {
            coords.insert(kin.independent_of(kin.coordinate_index[n]));
        }
    }
    let coordinates = coords
        .into_iter()
        .map(|c| {
            let k = &kin.coordinates[c];
            SpannedCoordinate {
                name: k.name.clone(),
                joint: kin
                    .joints
                    .get(k.joint)
                    .map_or_else(String::new, |j| j.name.clone()),
                range: k.range,
                default: k.default,
                locked: k.locked,
                clamped: k.clamped,
            }
        })
        .collect();
    Ok(OsimMuscle {
        name,
        kind: tag,
        max_isometric_force: fmax,
        optimal_fiber_length: lopt,
        pennation_angle_at_optimal: alpha,
        tendon_slack_length: lts,
        tendon_strain_at_one_norm_force: strain,
        tendon_strain_source: strain_source,
        path,
        wrapping,
        coordinates,
        warnings,
    })
}

#[cfg(test)]
mod tests {
    use super::resolve;

    #[test]
    fn component_paths_resolve() {
        assert_eq!(
            resolve("/jointset/knee", "femur_offset"),
            "/jointset/knee/femur_offset"
        );
        assert_eq!(
            resolve("/jointset/knee/f", "/bodyset/femur"),
            "/bodyset/femur"
        );
        assert_eq!(
            resolve("/jointset/knee/f", "../../../bodyset/femur"),
            "/bodyset/femur"
        );
        assert_eq!(resolve("/a/b", "./c"), "/a/b/c");
    }
}
