//! Attachments and the kinematic drive: which lattice points are fixed to bone, driven, pulled
//! by the tendon, sliding or free.
//!
//! * **Origin**: a patch of the origin face (`origin`, a face or (v, w) ranges of it) is fixed
//!   to bone; the rest of that face is free and carries its aponeurosis. A sliding origin
//!   (`origin.sliding`) holds only along the line of action; the point nearest the patch's
//!   centre stays pinned so the block cannot drift sideways as a rigid body.
//! * **Fixed faces** (`insertion.fixed_faces`): every point on them is held.
//! * **Insertion**: the insertion face's tendon edge (or the whole face) is held (isometric),
//!   moved along the line of action to follow a muscle–tendon length (prescribed), or pulled by
//!   the tendon ([`super::elements::tendon`]). A sliding insertion (`insertion.sliding`) is
//!   solved as free and projected onto its prescribed position along the line of action.
//! * **Drive**: the prescribed muscle–tendon length change comes from the trajectory, or from
//!   [`super::Muscle::set_muscle_tendon_length`] / joint angles once set.

use super::config::{ConfigError, InsertionMode, MechanicsConfig};
use super::lattice::Lattice;
use super::muscle::MechanicsError;
use crate::model::MuscleModel;
use crate::spline::Face;
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// What a lattice point's motion is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Dof {
    /// Solved for; the index among the free points.
    Free(usize),
    /// Held at its rest position.
    Fixed,
    /// Moved by the kinematic drive.
    Driven,
}

/// Checks that origin and insertion are the fibre-end faces and that the tendon edge is an
/// edge of the insertion face or the face itself.
///
/// # Failures
/// [`MechanicsError::AttachmentFaces`] or [`MechanicsError::Config`] naming the face or field.
pub(crate) fn check_ends(
    model: &MuscleModel,
    config: &MechanicsConfig,
) -> Result<(), MechanicsError> {
    if !matches!(
        (model.origin, model.insertion),
        (Face::U0, Face::U1) | (Face::U1, Face::U0)
    ) {
        return Err(MechanicsError::AttachmentFaces {
            origin: model.origin,
            insertion: model.insertion,
        });
    }
    let edge = config.insertion.tendon_edge;
    if edge.axis() == 0 && edge != model.insertion {
        return Err(MechanicsError::Config(ConfigError {
            field: "insertion.tendon_edge".into(),
            value: format!("{edge:?}"),
            requirement:
                "must be a V or W face (an edge of the insertion face) or the insertion face itself"
                    .into(),
        }));
    }
    Ok(())
}

/// Whether the whole origin face is fixed rigidly (not sliding): it never moves.
pub(crate) fn frozen_origin(config: &MechanicsConfig, lattice: &Lattice) -> bool {
    let [_, nv, nw] = lattice.size;
    let params = &lattice.params;
    let whole_origin =
        (0..nv).all(|j| (0..nw).all(|k| config.origin.contains(params[1][j], params[2][k])));
    whole_origin && !config.origin.sliding
}

/// The points' roles and the kinematic drive's state.
#[derive(Debug, Clone)]
pub(crate) struct Attachments {
    /// Per point.
    pub(crate) dof: Vec<Dof>,
    /// The free points in order (Free(f) is `free[f]`).
    pub(crate) free: Vec<usize>,
    /// The tendon-edge points (driven, or pulled by the tendon).
    pub(crate) driven: Vec<usize>,
    /// Origin points that slide in the face plane (`origin.sliding`), held along the line of action.
    pub(crate) slide_origin: Vec<usize>,
    /// The origin patch.
    pub(crate) origin_points: Vec<usize>,
    /// Per point: 0 not sliding, 1 sliding origin (held at 0 along the line), 2 sliding insertion.
    pub(crate) slide_kind: Vec<u8>,
    /// Unit vector from the origin patch's centroid to the tendon edge's at rest.
    pub(crate) line_of_action: V3,
    /// Rest muscle–tendon length (m).
    pub(crate) rest_mtl: f64,
    mode: InsertionMode,
    insertion_sliding: bool,
    /// Muscle–tendon length set from outside, overriding the trajectory.
    length_override: Option<f64>,
    /// The drive's current length change (m).
    offset: f64,
}

impl Attachments {
    /// The roles of the lattice points.
    ///
    /// # Failures
    /// [`MechanicsError::Config`] when the origin patch holds no sampling point.
    pub(crate) fn new(
        model: &MuscleModel,
        config: &MechanicsConfig,
        lattice: &Lattice,
    ) -> Result<Self, MechanicsError> {
        let size = lattice.size;
        let [nu, nv, nw] = size;
        let n = lattice.len();
        let (params, rest_x) = (&lattice.params, &lattice.rest_x);
        let edge = config.insertion.tendon_edge;
        // the tendon leaves an edge of the insertion face, or (a parallel-fibred muscle) the
        // whole insertion face
        let whole_face_tendon = edge == model.insertion;
        let origin_layer = model.origin.layer(size);
        let insertion_layer = model.insertion.layer(size);
        let edge_layer = edge.layer(size);
        let mut dof = vec![Dof::Fixed; n];
        let mut driven = Vec::new();
        let mut origin_points = Vec::new();
        for k in 0..nw {
            for j in 0..nv {
                for i in 0..nu {
                    let p = lattice.idx(i, j, k);
                    let on_edge = i == insertion_layer
                        && (whole_face_tendon || [j, k][edge.axis() - 1] == edge_layer);
                    let on_fixed_face = config
                        .insertion
                        .fixed_faces
                        .iter()
                        .any(|f| [i, j, k][f.axis()] == f.layer(size));
                    dof[p] = if i == origin_layer
                        && config.origin.contains(params[1][j], params[2][k])
                    {
                        origin_points.push(p);
                        Dof::Fixed
                    } else if on_fixed_face && !on_edge {
                        Dof::Fixed
                    } else if on_edge && config.insertion.mode != InsertionMode::Tendon {
                        driven.push(p);
                        // a sliding insertion is solved as free and projected onto its
                        // prescribed position along the line of action after the solve
                        if config.insertion.sliding {
                            Dof::Free(0)
                        } else {
                            Dof::Driven
                        }
                    } else {
                        Dof::Free(0)
                    };
                    if on_edge && config.insertion.mode == InsertionMode::Tendon {
                        driven.push(p);
                    }
                }
            }
        }
        // a sliding origin holds only along the line of action (projected after the solve);
        // the point nearest the patch's centre stays pinned in all directions so the block
        // cannot drift sideways as a rigid body
        let mut slide_origin = Vec::new();
        if config.origin.sliding && !origin_points.is_empty() {
            let c =
                origin_points.iter().map(|&p| rest_x[p]).sum::<V3>() / origin_points.len() as f64;
            let pin = origin_points
                .iter()
                .copied()
                .min_by(|&a, &b| (rest_x[a] - c).norm().total_cmp(&(rest_x[b] - c).norm()))
                .unwrap_or(origin_points[0]);
            for &p in &origin_points {
                if p != pin {
                    dof[p] = Dof::Free(0);
                    slide_origin.push(p);
                }
            }
        }
        let mut free = Vec::new();
        for (p, d) in dof.iter_mut().enumerate() {
            if let Dof::Free(f) = d {
                *f = free.len();
                free.push(p);
            }
        }
        if origin_points.is_empty() {
            return Err(MechanicsError::Config(ConfigError {
                field: "origin".into(),
                value: format!("v {:?}, w {:?}", config.origin.v, config.origin.w),
                requirement: "must contain at least one sampling point of the origin face".into(),
            }));
        }
        let centroid =
            |pts: &[usize]| pts.iter().map(|&p| rest_x[p]).sum::<V3>() / pts.len() as f64;
        let axis = centroid(&driven) - centroid(&origin_points);
        let rest_mtl = axis.norm();
        let line_of_action = axis / rest_mtl;
        // sliding attachments: their component along the line of action is known (0 at the
        // origin, the prescribed velocity at the insertion), the two across it are free
        let mut slide_kind = vec![0u8; n];
        for &p in &slide_origin {
            slide_kind[p] = 1;
        }
        if config.insertion.sliding && config.insertion.mode != InsertionMode::Tendon {
            for &p in &driven {
                slide_kind[p] = 2;
            }
        }
        Ok(Self {
            dof,
            free,
            driven,
            slide_origin,
            origin_points,
            slide_kind,
            line_of_action,
            rest_mtl,
            mode: config.insertion.mode,
            insertion_sliding: config.insertion.sliding,
            length_override: None,
            offset: 0.0,
        })
    }

    /// The free index of point `p`, if it is free.
    pub(crate) fn free_of(&self, p: usize) -> Option<usize> {
        if let Dof::Free(f) = self.dof[p] {
            Some(f)
        } else {
            None
        }
    }

    /// Whether the insertion is moved kinematically (isometric or prescribed, not tendon).
    pub(crate) fn kinematic(&self) -> bool {
        self.mode != InsertionMode::Tendon
    }

    /// Back to rest: no length override, no length change.
    pub(crate) fn reset(&mut self) {
        self.length_override = None;
        self.offset = 0.0;
    }

    /// The drive's state: the length set from outside, and the current length change.
    pub(crate) fn drive_state(&self) -> (Option<f64>, f64) {
        (self.length_override, self.offset)
    }

    /// Puts back a state from [`Attachments::drive_state`].
    pub(crate) fn set_drive_state(&mut self, (length_override, offset): (Option<f64>, f64)) {
        self.length_override = length_override;
        self.offset = offset;
    }

    /// Prescribes the muscle–tendon length (m) from now on.
    pub(crate) fn set_length(&mut self, length: f64) {
        self.length_override = Some(length);
    }

    /// The drive's muscle–tendon length change (m) at time `t`: 0 when isometric, else the
    /// set length's or the trajectory's.
    pub(crate) fn target_offset(&self, config: &MechanicsConfig, t: f64) -> f64 {
        match self.mode {
            InsertionMode::Isometric => 0.0,
            _ => match self.length_override {
                Some(l) => l - self.rest_mtl,
                None => config.length_change_at(t),
            },
        }
    }

    /// The drive over a step of `h` from time `t`: the length change at t + h and the driven
    /// points' velocity.
    pub(crate) fn drive(&self, config: &MechanicsConfig, t: f64, h: f64) -> (f64, V3) {
        let new_offset = self.target_offset(config, t + h);
        let driven_velocity = self.line_of_action * ((new_offset - self.offset) / h);
        (new_offset, driven_velocity)
    }

    /// After the solve: the driven points (or a sliding insertion's component along the line
    /// of action) take the prescribed kinematics, a sliding origin its zero motion along the
    /// line; the drive moves on to `new_offset`.
    pub(crate) fn constrain(
        &mut self,
        rest_x: &[V3],
        x: &mut [V3],
        v: &mut [V3],
        new_offset: f64,
        driven_velocity: V3,
    ) {
        let e = self.line_of_action;
        let driven_kinematic = self.kinematic();
        if driven_kinematic && self.insertion_sliding {
            // project out the constrained component: lateral motion as solved, along the
            // line of action exactly the prescribed kinematics
            for &p in &self.driven {
                let vp = v[p];
                v[p] = vp + e * (driven_velocity.dot(&e) - vp.dot(&e));
                let along = (x[p] - rest_x[p]).dot(&e);
                x[p] += e * (new_offset - along);
            }
        } else if driven_kinematic {
            for &p in &self.driven {
                v[p] = driven_velocity;
                x[p] = rest_x[p] + e * new_offset;
            }
        }
        for &p in &self.slide_origin {
            let vp = v[p];
            v[p] = vp - e * vp.dot(&e);
            let along = (x[p] - rest_x[p]).dot(&e);
            x[p] -= e * along;
        }
        self.offset = new_offset;
    }

    /// Current muscle–tendon length (m): origin-patch centroid to tendon-edge centroid.
    pub(crate) fn muscle_tendon_length(&self, x: &[V3]) -> f64 {
        let origin_c =
            self.origin_points.iter().map(|&p| x[p]).sum::<V3>() / self.origin_points.len() as f64;
        let edge_c = self.driven.iter().map(|&p| x[p]).sum::<V3>() / self.driven.len() as f64;
        (edge_c - origin_c).norm()
    }

    /// The force the muscle exerts on its kinematically driven insertion: the sum of the
    /// forces on the tendon-edge points.
    pub(crate) fn insertion_force(&self, force: &[V3]) -> V3 {
        self.driven.iter().map(|&p| force[p]).sum()
    }
}
