//! A stand-in muscle for tests of the node plumbing (and `myolattice node --synthetic`):
//! not a muscle model.

use super::backend::{BackendInfo, BackendStepError, MuscleBackend};
use crate::mechanics::{FibreState, MuscleState};
use crate::model::MuscleModel;
use nalgebra::Vector3;

/// Synthetic stand-in muscle: the model's rest lattice, one fibre per lattice
/// column, first-order activation (τ 15 ms up, 60 ms down) and a force of
/// `f_max · mean activation` along the model's long axis. For tests of the node
/// plumbing only.
///
/// # Examples
/// ```
/// use myolattice::model::MuscleModel;
/// use myolattice::ros::{MuscleBackend, SyntheticMuscle};
/// let dt = 1e-3;
/// let mut m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled:soleus".into(), dt);
/// m.set_group_excitations(&[1.0, 1.0]).unwrap();
/// for _ in 0..10 {
///     m.step().unwrap();
/// }
/// // first order, τ = 15 ms rising: a = 1 − (1 − dt/τ)^n
/// let a = 1.0 - (1.0 - dt / 0.015_f64).powi(10);
/// assert!((m.state().fibres[0].activation - a).abs() < 1e-12);
/// // force f_max · mean activation
/// assert!((m.state().force.norm() - m.f_max * a).abs() < 1e-9 * m.f_max);
/// ```
#[derive(Debug, Clone)]
pub struct SyntheticMuscle {
    model: MuscleModel,
    source: String,
    dt: f64,
    groups: Vec<String>,
    fibre_group: Vec<usize>,
    excitation: Vec<f64>,
    rest_points: Vec<Vector3<f64>>,
    rest_volume: f64,
    state: MuscleState,
    /// Maximum force (N).
    pub f_max: f64,
}

impl SyntheticMuscle {
    /// Builds the stand-in from a model (`source`: its file path or `bundled:soleus`).
    ///
    /// # Examples
    /// ```
    /// use myolattice::model::MuscleModel;
    /// use myolattice::ros::{MuscleBackend, SyntheticMuscle};
    /// let mut m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled:soleus".into(), 1e-3);
    /// m.set_group_excitations(&[1.0, 1.0]).unwrap();
    /// for _ in 0..100 {
    ///     m.step().unwrap();
    /// }
    /// assert!(m.state().force.norm() > 0.9 * m.f_max);
    /// ```
    pub fn from_model(model: MuscleModel, source: String, dt: f64) -> Self {
        let size = model.solid.size();
        let points = model.solid.points().to_vec();
        let rest_volume = model.solid.volume();
        let n_fibres = (size[1] * size[2]).max(1);
        let groups = vec!["anterior".to_string(), "posterior".to_string()];
        let fibre_group = (0..n_fibres)
            .map(|f| usize::from(f >= n_fibres / 2))
            .collect();
        let mut s = Self {
            model,
            source,
            dt,
            groups,
            fibre_group,
            excitation: vec![0.0; 2],
            rest_points: points,
            rest_volume,
            state: MuscleState::default(),
            f_max: 3000.0,
        };
        s.reset();
        s
    }
}

fn column_length(size: [usize; 3], f: usize, pts: &[Vector3<f64>]) -> f64 {
    let [nu, nv, _] = size;
    let (j, k) = (f % nv.max(1), f / nv.max(1));
    let idx = |i: usize| i + nu * (j + nv * k);
    (1..nu)
        .map(|i| (pts[idx(i)] - pts[idx(i - 1)]).norm())
        .sum()
}

impl MuscleBackend for SyntheticMuscle {
    fn dt(&self) -> f64 {
        self.dt
    }
    fn group_names(&self) -> &[String] {
        &self.groups
    }
    fn fibre_group(&self, fibre: usize) -> usize {
        self.fibre_group.get(fibre).copied().unwrap_or(0)
    }
    fn set_group_excitations(&mut self, values: &[f64]) -> Result<(), BackendStepError> {
        if values.len() != self.groups.len() {
            return Err(BackendStepError::GroupCount {
                expected: self.groups.len(),
                got: values.len(),
                names: self.groups.join(", "),
            });
        }
        for (e, v) in self.excitation.iter_mut().zip(values) {
            *e = v.clamp(0.0, 1.0);
        }
        Ok(())
    }
    fn step(&mut self) -> Result<(), BackendStepError> {
        let dt = self.dt;
        let mut sum_a = 0.0;
        let n = self.state.fibres.len();
        for (f, fs) in self.state.fibres.iter_mut().enumerate() {
            let e = self.excitation[self.fibre_group[f]];
            let tau = if e > fs.activation { 0.015 } else { 0.060 };
            fs.excitation = e;
            fs.activation += (e - fs.activation) * (dt / tau).min(1.0);
            sum_a += fs.activation;
        }
        let a = if n > 0 { sum_a / n as f64 } else { 0.0 };
        // Shorten up to 10 % along u with activation, keeping the u = 0 face fixed.
        let [nu, _, _] = self.state.lattice_size;
        let c0 = self.rest_points[0];
        for (idx, (p, r)) in self
            .state
            .control_points
            .iter_mut()
            .zip(&self.rest_points)
            .enumerate()
        {
            let i = idx % nu.max(1);
            let s = 1.0 - 0.1 * a * (i as f64 / (nu.max(2) - 1) as f64);
            *p = c0 + (r - c0) * s;
        }
        let size = self.state.lattice_size;
        let f_max = self.f_max;
        let (pts, fibres) = (&self.state.control_points, &mut self.state.fibres);
        for (f, fs) in fibres.iter_mut().enumerate() {
            let len = column_length(size, f, pts);
            let old = fs.length;
            fs.length = len;
            fs.velocity = (len - old) / dt;
            fs.pennation = 0.5 + 0.1 * fs.activation;
            fs.active_force = f_max * fs.activation / n.max(1) as f64;
            fs.passive_force = 0.0;
        }
        let axis = (self.rest_points[self.rest_points.len() - 1] - c0)
            .try_normalize(1e-12)
            .unwrap_or(Vector3::z());
        self.state.force = -axis * (self.f_max * a);
        self.state.step += 1;
        self.state.time = self.state.step as f64 * dt;
        self.state.volume = self.rest_volume;
        self.state.volume_error = 0.0;
        Ok(())
    }
    fn state(&self) -> &MuscleState {
        &self.state
    }
    fn reset(&mut self) {
        let size = self.model.solid.size();
        let n_fibres = self.fibre_group.len();
        self.excitation.iter_mut().for_each(|e| *e = 0.0);
        self.state = MuscleState {
            step: 0,
            time: 0.0,
            lattice_size: size,
            degrees: self.model.solid.degrees(),
            control_points: self.rest_points.clone(),
            fibres: vec![FibreState::default(); n_fibres],
            force: Vector3::zeros(),
            muscle_tendon_length: (self.rest_points[self.rest_points.len() - 1]
                - self.rest_points[0])
                .norm(),
            volume: self.rest_volume,
            rest_volume: self.rest_volume,
            volume_error: 0.0,
            kinetic_energy: 0.0,
            potential_energy: 0.0,
        };
        for f in 0..n_fibres {
            self.state.fibres[f].length = column_length(size, f, &self.rest_points);
            self.state.fibres[f].pennation = 0.5;
        }
    }
    fn fibre_polyline(&self, fibre: usize, samples: usize, out: &mut Vec<Vector3<f64>>) {
        out.clear();
        let [nu, nv, _] = self.state.lattice_size;
        let (j, k) = (fibre % nv.max(1), fibre / nv.max(1));
        let _ = samples;
        for i in 0..nu {
            if let Some(p) = self.state.control_points.get(i + nu * (j + nv * k)) {
                out.push(*p);
            }
        }
    }
    fn info(&self) -> BackendInfo {
        let k = self.model.solid.knots();
        BackendInfo {
            name: format!("{} (synthetic)", self.model.name),
            format_version: crate::io::model::FORMAT_VERSION.to_string(),
            source: self.source.clone(),
            knots: [
                k[0].knots().to_vec(),
                k[1].knots().to_vec(),
                k[2].knots().to_vec(),
            ],
            aponeuroses: self
                .model
                .aponeuroses
                .iter()
                .map(|f| format!("{f:?}"))
                .collect(),
            rest_volume: self.rest_volume,
            rest_muscle_tendon_length: (self.rest_points[self.rest_points.len() - 1]
                - self.rest_points[0])
                .norm(),
            model_hash: 0x5e17_e71c,
        }
    }
    fn model(&self) -> Option<&MuscleModel> {
        Some(&self.model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros::model_info;

    #[test]
    fn synthetic_force_rises_with_excitation() {
        let mut m =
            SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled".into(), 1e-3);
        m.step().unwrap();
        assert_eq!(m.state().force.norm(), 0.0);
        m.set_group_excitations(&[1.0, 1.0]).unwrap();
        for _ in 0..100 {
            m.step().unwrap();
        }
        assert!(m.state().force.norm() > 2000.0);
        assert!(m
            .state()
            .fibres
            .iter()
            .all(|f| f.activation > 0.9 && f.length.is_finite()));
        let info = model_info(&m, 1000.0, 10.0);
        assert_eq!(info.fibre_group.len(), m.state().fibres.len());
        m.reset();
        assert_eq!(m.state().step, 0);
    }

    #[test]
    fn wrong_group_count_names_the_groups() {
        let mut m =
            SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled".into(), 1e-3);
        let e = m.set_group_excitations(&[0.5, 0.5, 0.5]).unwrap_err();
        assert!(matches!(
            e,
            BackendStepError::GroupCount {
                expected: 2,
                got: 3,
                ..
            }
        ));
        assert_eq!(
            e.to_string(),
            "3 excitation values for 2 groups (anterior, posterior)"
        );
    }
}
