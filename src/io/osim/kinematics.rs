//! The rigid-body kinematics of an OpenSim model, as far as a muscle path needs them:
//! frames (ground, bodies, offset frames), joints with their coordinates, and coordinate
//! couplers.

use std::collections::HashMap;

use nalgebra::{Matrix3, Rotation3, Unit, Vector3};

use super::OsimFunction;

/// A rigid transform: `x ↦ r·x + p`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pose {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        r: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        p: Vector3::new(0.0, 0.0, 0.0),
    };

    /// `self ∘ other`: first `other`, then `self`.
    pub fn then(&self, other: &Pose) -> Pose {
        Pose {
            r: self.r * other.r,
            p: self.r * other.p + self.p,
        }
    }

    pub fn inverse(&self) -> Pose {
        let rt = self.r.transpose();
        Pose {
            r: rt,
            p: -(rt * self.p),
        }
    }

    pub fn apply(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.r * x + self.p
    }

    /// OpenSim's frame orientation: body-fixed X-Y-Z rotations by the three angles.
    pub fn from_xyz_body_fixed(angles: [f64; 3], translation: [f64; 3]) -> Pose {
        let r = rot(&Vector3::x(), angles[0])
            * rot(&Vector3::y(), angles[1])
            * rot(&Vector3::z(), angles[2]);
        Pose {
            r,
            p: Vector3::from(translation),
        }
    }
}

/// Rotation by `angle` about `axis` (normalised here; a zero axis gives the identity).
pub(crate) fn rot(axis: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    match Unit::try_new(*axis, 1e-12) {
        Some(a) => *Rotation3::from_axis_angle(&a, angle).matrix(),
        None => Matrix3::identity(),
    }
}

/// What a frame is attached to.
#[derive(Debug, Clone)]
pub(crate) enum FrameKind {
    Ground,
    /// A body; its pose comes from the joint whose child frame sits on it.
    Body,
    /// A `PhysicalOffsetFrame`: a fixed transform in its parent frame.
    Offset {
        parent: usize,
        offset: Pose,
    },
}

/// A frame of the model, by its absolute component path (`/ground`, `/bodyset/femur`,
/// `/jointset/knee/femur_offset`).
#[derive(Debug, Clone)]
pub(crate) struct Frame {
    pub path: String,
    pub kind: FrameKind,
}

/// One of the six axes of a `CustomJoint`'s `SpatialTransform`.
#[derive(Debug, Clone)]
pub(crate) struct TransformAxis {
    pub axis: Vector3<f64>,
    /// The coordinate the function takes (None: evaluated at 0, e.g. a `Constant`).
    pub coordinate: Option<usize>,
    pub function: OsimFunction,
}

/// A `CustomJoint`'s six axes.
#[derive(Debug, Clone)]
pub(crate) struct SpatialTransform {
    pub rotations: [TransformAxis; 3],
    pub translations: [TransformAxis; 3],
}

/// The joint types a path can be evaluated through.
#[derive(Debug, Clone)]
pub(crate) enum JointKind {
    Weld,
    /// Rotation about the parent frame's z axis.
    Pin,
    /// Translation along the parent frame's x axis.
    Slider,
    /// Body-fixed rotations about x, then y.
    Universal,
    /// Three rotations (body-fixed, in order), then translations in the parent frame.
    Custom(Box<SpatialTransform>),
    /// A joint type this reader does not evaluate (its tag); an error only if a path needs it.
    Unsupported(String),
}

/// A joint: parent and child frames, its kind and its coordinates.
#[derive(Debug, Clone)]
pub(crate) struct Joint {
    pub name: String,
    pub kind: JointKind,
    pub parent: usize,
    pub child: usize,
    pub coordinates: Vec<usize>,
}

/// A generalised coordinate.
#[derive(Debug, Clone)]
pub(crate) struct Coordinate {
    pub name: String,
    pub joint: usize,
    pub default: f64,
    pub range: [f64; 2],
    pub locked: bool,
    pub clamped: bool,
}

/// A `CoordinateCouplerConstraint`: `q[dependent] = scale · f(q[independent])`.
#[derive(Debug, Clone)]
pub(crate) struct Coupler {
    pub dependent: usize,
    pub independent: usize,
    pub function: OsimFunction,
    pub scale: f64,
}

/// Frames, joints, coordinates and couplers of one model.
#[derive(Debug, Clone, Default)]
pub(crate) struct Kinematics {
    pub frames: Vec<Frame>,
    pub frame_index: HashMap<String, usize>,
    pub joints: Vec<Joint>,
    pub coordinates: Vec<Coordinate>,
    pub coordinate_index: HashMap<String, usize>,
    pub couplers: Vec<Coupler>,
    /// For each frame that is a body: the joint whose child frame is on it.
    pub body_joint: HashMap<usize, usize>,
}

/// Why a frame's pose cannot be computed.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum PoseError {
    /// A body that no joint connects to the rest of the model.
    Floating(String),
    /// A joint of a type this reader does not evaluate: (joint, type).
    Unsupported(String, String),
    /// The chain of frames loops.
    Cycle(String),
}

impl Kinematics {
    /// The body a frame is rigidly attached to, and the frame's pose in that body.
    pub fn base(&self, frame: usize) -> Result<(usize, Pose), PoseError> {
        let mut f = frame;
        let mut pose = Pose::IDENTITY;
        for _ in 0..=self.frames.len() {
            match &self.frames[f].kind {
                FrameKind::Ground | FrameKind::Body => return Ok((f, pose)),
                FrameKind::Offset { parent, offset } => {
                    pose = offset.then(&pose);
                    f = *parent;
                }
            }
        }
        Err(PoseError::Cycle(self.frames[frame].path.clone()))
    }

    /// The joint transform X_FM (child frame M in parent frame F) at coordinates `q`.
    fn joint_transform(&self, j: &Joint, q: &[f64]) -> Result<Pose, PoseError> {
        let c = |i: usize| q[j.coordinates[i]];
        Ok(match &j.kind {
            JointKind::Weld => Pose::IDENTITY,
            JointKind::Pin => Pose {
                r: rot(&Vector3::z(), c(0)),
                p: Vector3::zeros(),
            },
            JointKind::Slider => Pose {
                r: Matrix3::identity(),
                p: Vector3::new(c(0), 0.0, 0.0),
            },
            JointKind::Universal => Pose {
                r: rot(&Vector3::x(), c(0)) * rot(&Vector3::y(), c(1)),
                p: Vector3::zeros(),
            },
            JointKind::Custom(st) => {
                let SpatialTransform {
                    rotations,
                    translations,
                } = st.as_ref();
                let value = |a: &TransformAxis| a.function.eval(a.coordinate.map_or(0.0, |i| q[i]));
                let mut r = Matrix3::identity();
                for a in rotations {
                    r *= rot(&a.axis, value(a));
                }
                let mut p = Vector3::zeros();
                for a in translations {
                    if let Some(u) = Unit::try_new(a.axis, 1e-12) {
                        p += u.into_inner() * value(a);
                    }
                }
                Pose { r, p }
            }
            JointKind::Unsupported(t) => {
                return Err(PoseError::Unsupported(j.name.clone(), t.clone()))
            }
        })
    }

    /// The pose in ground of a frame at coordinates `q`.
    pub fn pose(&self, frame: usize, q: &[f64]) -> Result<Pose, PoseError> {
        let (mut body, mut in_body) = self.base(frame)?;
        // walk down to ground, composing: X_G_frame = X_G_parent · X_FM · X_BM⁻¹ · in_body
        for _ in 0..=self.joints.len() {
            if matches!(self.frames[body].kind, FrameKind::Ground) {
                return Ok(in_body);
            }
            let Some(&ji) = self.body_joint.get(&body) else {
                return Err(PoseError::Floating(self.frames[body].path.clone()));
            };
            let j = &self.joints[ji];
            let (_, child_in_body) = self.base(j.child)?;
            let (parent_body, parent_in_body) = self.base(j.parent)?;
            let x_fm = self.joint_transform(j, q)?;
            // pose of this body in the parent body
            let body_in_parent = parent_in_body.then(&x_fm).then(&child_in_body.inverse());
            in_body = body_in_parent.then(&in_body);
            body = parent_body;
        }
        Err(PoseError::Cycle(self.frames[frame].path.clone()))
    }

    /// The joints between a body and ground, nearest first.
    pub fn chain(&self, frame: usize) -> Result<Vec<usize>, PoseError> {
        let (mut body, _) = self.base(frame)?;
        let mut out = Vec::new();
        for _ in 0..=self.joints.len() {
            if matches!(self.frames[body].kind, FrameKind::Ground) {
                return Ok(out);
            }
            let Some(&ji) = self.body_joint.get(&body) else {
                return Err(PoseError::Floating(self.frames[body].path.clone()));
            };
            out.push(ji);
            body = self.base(self.joints[ji].parent)?.0;
        }
        Err(PoseError::Cycle(self.frames[frame].path.clone()))
    }

    /// The default coordinate values, couplers applied.
    pub fn default_q(&self) -> Vec<f64> {
        let mut q: Vec<f64> = self.coordinates.iter().map(|c| c.default).collect();
        self.apply_couplers(&mut q);
        q
    }

    /// Sets each coupled (dependent) coordinate from its independent one.
    pub fn apply_couplers(&self, q: &mut [f64]) {
        // a chain of couplers settles in as many passes as there are couplers
        for _ in 0..self.couplers.len().max(1) {
            for c in &self.couplers {
                q[c.dependent] = c.scale * c.function.eval(q[c.independent]);
            }
        }
    }

    /// The independent coordinate a dependent one follows (itself if it is independent).
    pub fn independent_of(&self, coordinate: usize) -> usize {
        let mut c = coordinate;
        for _ in 0..=self.couplers.len() {
            match self.couplers.iter().find(|k| k.dependent == c) {
                Some(k) => c = k.independent,
                None => return c,
            }
        }
        c
    }

    /// True if a joint's transform can change with coordinate `c`.
    pub fn joint_uses(&self, joint: usize, c: usize) -> bool {
        let j = &self.joints[joint];
        match &j.kind {
            JointKind::Custom(st) => st
                .rotations
                .iter()
                .chain(&st.translations)
                .any(|a| a.coordinate == Some(c) && !a.function.is_constant()),
            _ => j.coordinates.contains(&c),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn body_fixed_rotations_compose_in_order() {
        let p = Pose::from_xyz_body_fixed([0.3, 0.0, 0.0], [0.0; 3]);
        let q = Pose::from_xyz_body_fixed([0.0, 0.5, 0.0], [0.0; 3]);
        let pq = Pose::from_xyz_body_fixed([0.3, 0.5, 0.0], [0.0; 3]);
        assert!((p.then(&q).r - pq.r).norm() < 1e-14);
        let x = Vector3::new(0.1, -0.2, 0.3);
        let back = p.inverse().apply(&p.apply(&x));
        assert!((back - x).norm() < 1e-15);
    }
}
