//! The `model_info` message: the static facts a reader needs to interpret the lattice and
//! fibre topics, built the same way for the node's latched topic and for offline bags.

use super::backend::{BackendInfo, MuscleBackend};
use crate::interfaces::myolattice::ModelInfo;
use crate::mechanics::MuscleState;

/// Builds a [`ModelInfo`] message (header left default) from a backend.
///
/// # Examples
/// ```
/// use myolattice::model::MuscleModel;
/// use myolattice::ros::{model_info, SyntheticMuscle};
/// let m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled:soleus".into(), 1e-3);
/// let info = model_info(&m, 1000.0, 10.0);
/// assert_eq!(info.group_names, ["anterior", "posterior"]);
/// assert_eq!(info.state_rate, 1000.0);
/// ```
pub fn model_info(b: &dyn MuscleBackend, state_rate: f64, marker_rate: f64) -> ModelInfo {
    model_info_from(
        b.info(),
        b.state(),
        b.group_names(),
        |f| b.fibre_group(f),
        b.dt(),
        state_rate,
        marker_rate,
    )
}

/// Builds a [`ModelInfo`] message (header left default) from its parts: the static facts,
/// a state (for sizes, degrees and the fibre count), the group names, the group of each
/// fibre and the time step. [`model_info`] and offline recorders share it, so a bag's
/// `model_info` is the node's.
///
/// # Examples
/// ```
/// use myolattice::model::MuscleModel;
/// use myolattice::ros::{model_info, model_info_from, MuscleBackend, SyntheticMuscle};
/// let m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled:soleus".into(), 1e-3);
/// let parts = model_info_from(m.info(), m.state(), m.group_names(), |f| m.fibre_group(f), m.dt(), 1000.0, 10.0);
/// assert_eq!(parts, model_info(&m, 1000.0, 10.0));
/// assert_eq!(parts.dt, 1e-3);
/// ```
pub fn model_info_from(
    info: BackendInfo,
    s: &MuscleState,
    group_names: &[String],
    fibre_group: impl Fn(usize) -> usize,
    dt: f64,
    state_rate: f64,
    marker_rate: f64,
) -> ModelInfo {
    let u32_of = |n: usize| u32::try_from(n).unwrap_or(u32::MAX);
    let [ku, kv, kw] = info.knots;
    ModelInfo {
        header: Default::default(),
        name: info.name,
        format_version: info.format_version,
        source: info.source,
        sizes: s.lattice_size.map(u32_of),
        degrees: s.degrees.map(u32_of),
        knots_u: ku,
        knots_v: kv,
        knots_w: kw,
        group_names: group_names.to_vec(),
        fibre_group: (0..s.fibres.len())
            .map(|i| u32_of(fibre_group(i)))
            .collect(),
        aponeuroses: info.aponeuroses,
        rest_volume: info.rest_volume,
        rest_muscle_tendon_length: info.rest_muscle_tendon_length,
        dt,
        state_rate,
        marker_rate,
    }
}
