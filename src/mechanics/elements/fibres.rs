//! Hill-type contractile fibres along the u-streamlines of the lattice.
//!
//! The fibres are the u-lines of the sampling grid (n_v × n_w of them), each an
//! iso-parametric streamline with its own Hill-type model (DeGroote–Fregly curves). Length
//! and velocity are Gauss–Legendre arc-length integrals of the streamline,
//! L = Σ_nodes w |x'(u)| with x'(u) = Σ_i G\[node\]\[i\] x_i and G = N'(u) B_u⁻¹; the tension F
//! acts through the exact virtual work −F ∂L/∂x = −F Σ w t G. F_max = specific tension × V_f /
//! L_opt (the fibre's share of the PCSA, V_f the lumped volume of its points), L_opt = rest
//! length. Pennation is measured at the origin aponeurosis: the angle between the fibre's
//! end tangent and the origin face.

use super::{ForceElement, StepMatrix, STIFFNESS_BOUND};
use crate::mechanics::config::{ConfigError, GroupConfig, MechanicsConfig};
use crate::mechanics::hill::{HillFibre, HillParameters};
use crate::mechanics::lattice::{flat_index, Lattice};
use crate::mechanics::muscle::MechanicsError;
use crate::mechanics::state::FibreState;
use crate::model::MuscleModel;
use crate::spline::{gauss_legendre, BSplineSolid};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

/// Largest slope of the force–velocity curve, max f_V'(ṽ) = |d1 d2|.
const FV_SLOPE_MAX: f64 = 2.62;

#[derive(Debug, Clone)]
struct Fibre {
    /// Index of the fibre's first spatial point (i = 0); points are `base + i`.
    base: usize,
    j: usize,
    k: usize,
    /// Seed parameters (v_j, w_k) of the streamline.
    params: (f64, f64),
    hill: HillFibre,
    group: usize,
}

/// All fibres, their quadrature and their current lengths, velocities and tensions.
#[derive(Debug, Clone)]
pub(crate) struct Fibres {
    fibres: Vec<Fibre>,
    group_names: Vec<String>,
    size: [usize; 3],
    /// Arc-length quadrature: (weight, row G[node] of x'(u) = Σ_i G[node][i] x_i)
    nodes: Vec<(f64, Vec<f64>)>,
    /// x'(u) at the origin end (pennation)
    end_row: Vec<f64>,
    origin_layer: usize,
    /// Face tangents ∂x/∂v, ∂x/∂w at the sampling grid, row-major per face axis
    face_dv: Vec<f64>,
    face_dw: Vec<f64>,
    // current values
    len: Vec<f64>,
    vel: Vec<f64>,
    tension: Vec<f64>,
    /// Passive energy of each fibre at `len`
    passive_energy: Vec<f64>,
    /// Unit tangent per fibre per quadrature node
    tangents: Vec<V3>,
}

impl Fibres {
    /// One fibre per (v, w) line of the lattice, each in the first group whose v and w ranges
    /// hold its seed (one group over everything when none is configured).
    ///
    /// # Failures
    /// [`MechanicsError::Config`] for a fibre in no group; [`MechanicsError::Hill`] for invalid
    /// Hill parameters.
    pub(crate) fn new(
        model: &MuscleModel,
        config: &MechanicsConfig,
        solid: &BSplineSolid,
        lattice: &Lattice,
        cell_volume: &[f64],
    ) -> Result<Self, MechanicsError> {
        let size = lattice.size;
        let [nu, nv, nw] = size;
        let (params, inv, rest_x) = (&lattice.params, &lattice.inv, &lattice.rest_x);
        let origin_layer = model.origin.layer(size);
        // fibre quadrature: x'(u) = Σ_i G[node][i] x_i with G = N'(u) B_u⁻¹
        let kv_u = &solid.knots()[0];
        let pu = kv_u.degree();
        let (fx, fw) = gauss_legendre(6);
        let br = kv_u.distinct_breakpoints();
        let mut nodes = Vec::new();
        let derivative_row = |u: f64| -> Vec<f64> {
            let b = kv_u.basis_ders(u, 1);
            let first = b.first(pu);
            let mut row = vec![0.0; nu];
            for a in 0..=pu {
                for (i, r) in row.iter_mut().enumerate() {
                    *r += b.values[1][a] * inv[0][(first + a) * nu + i];
                }
            }
            row
        };
        for s in 0..br.len() - 1 {
            let (m, r) = (0.5 * (br[s] + br[s + 1]), 0.5 * (br[s + 1] - br[s]));
            for (xi, wi) in fx.iter().zip(&fw) {
                nodes.push((wi * r, derivative_row(m + r * xi)));
            }
        }
        let end_row = derivative_row(if origin_layer == 0 { 0.0 } else { 1.0 });
        // face tangents at the sampling grid: P = N'(params) B⁻¹ per face axis
        let face_rows = |a: usize| -> Vec<f64> {
            let kv = &solid.knots()[a];
            let na = size[a];
            let mut out = vec![0.0; na * na];
            for (r, &t) in params[a].iter().enumerate() {
                let b = kv.basis_ders(t, 1);
                let first = b.first(kv.degree());
                for d in 0..=kv.degree() {
                    for c in 0..na {
                        out[r * na + c] += b.values[1][d] * inv[a][(first + d) * na + c];
                    }
                }
            }
            out
        };
        let (face_dv, face_dw) = (face_rows(1), face_rows(2));

        // groups
        let group_cfg = if config.groups.is_empty() {
            vec![GroupConfig {
                name: if model.region.is_empty() {
                    "all".into()
                } else {
                    model.region.clone()
                },
                v: [0.0, 1.0],
                w: [0.0, 1.0],
            }]
        } else {
            config.groups.clone()
        };
        let in_range = |r: [f64; 2], t: f64| t >= r[0] && (t < r[1] || (r[1] >= 1.0 && t <= 1.0));

        let mut fibres = Vec::with_capacity(nv * nw);
        let mut len = Vec::with_capacity(nv * nw);
        let mut scratch_tangents = vec![V3::zeros(); nodes.len()];
        for k in 0..nw {
            for j in 0..nv {
                let base = lattice.idx(0, j, k);
                let (l, _) = fibre_length(
                    &nodes,
                    &rest_x[base..base + nu],
                    &rest_x[base..base + nu],
                    &mut scratch_tangents,
                );
                let vol_share: f64 = (0..nu).map(|i| cell_volume[base + i]).sum();
                let group = group_cfg
                    .iter()
                    .position(|g| in_range(g.v, params[1][j]) && in_range(g.w, params[2][k]))
                    .ok_or_else(|| {
                        MechanicsError::Config(ConfigError {
                            field: "groups".into(),
                            value: format!(
                                "fibre (j={j}, k={k}) at (v,w) = ({:.3}, {:.3})",
                                params[1][j], params[2][k]
                            ),
                            requirement: "every fibre must fall in a group's v and w ranges".into(),
                        })
                    })?;
                let hill = HillFibre::new(HillParameters {
                    max_isometric_force: config.specific_tension * vol_share / l,
                    optimal_length: l,
                    max_contraction_velocity: config.max_contraction_velocity,
                    damping: config.fibre_damping,
                    ..Default::default()
                })?;
                fibres.push(Fibre {
                    base,
                    j,
                    k,
                    params: (params[1][j], params[2][k]),
                    hill,
                    group,
                });
                len.push(l);
            }
        }
        let nfib = fibres.len();
        Ok(Self {
            fibres,
            group_names: group_cfg.into_iter().map(|g| g.name).collect(),
            size,
            tangents: vec![V3::zeros(); nfib * nodes.len()],
            nodes,
            end_row,
            origin_layer,
            face_dv,
            face_dw,
            len,
            vel: vec![0.0; nfib],
            tension: vec![0.0; nfib],
            passive_energy: vec![0.0; nfib],
        })
    }

    /// Number of fibres.
    pub(crate) fn len(&self) -> usize {
        self.fibres.len()
    }
    /// Excitation group names.
    pub(crate) fn group_names(&self) -> &[String] {
        &self.group_names
    }
    /// Group of a fibre.
    pub(crate) fn group(&self, fibre: usize) -> usize {
        self.fibres[fibre].group
    }
    /// (v, w) seed parameters of a fibre.
    pub(crate) fn params(&self, fibre: usize) -> (f64, f64) {
        self.fibres[fibre].params
    }
    /// The Hill model of a fibre.
    pub(crate) fn hill(&self, fibre: usize) -> &HillFibre {
        &self.fibres[fibre].hill
    }
    /// Current lengths (m) with each fibre's Hill model.
    pub(crate) fn lengths(&self) -> impl Iterator<Item = (f64, &HillFibre)> {
        self.len
            .iter()
            .zip(&self.fibres)
            .map(|(&l, f)| (l, &f.hill))
    }

    /// Lengths, velocities, tangents and passive energies at positions `x`, velocities `v`.
    pub(crate) fn update_geometry(&mut self, x: &[V3], v: &[V3]) {
        let nu = self.size[0];
        let nodes = self.nodes.len();
        for (f, fib) in self.fibres.iter().enumerate() {
            let range = fib.base..fib.base + nu;
            let (l, ldot) = fibre_length(
                &self.nodes,
                &x[range.clone()],
                &v[range],
                &mut self.tangents[f * nodes..(f + 1) * nodes],
            );
            self.len[f] = l;
            self.vel[f] = ldot;
            self.passive_energy[f] = fib.hill.passive_energy(l);
        }
    }

    /// Tensions at the current lengths and velocities and `activation` (one per fibre); the
    /// active and passive forces into `state`.
    pub(crate) fn update_tensions(&mut self, activation: &[f64], state: &mut [FibreState]) {
        for (f, fib) in self.fibres.iter().enumerate() {
            let ff = fib.hill.forces(self.len[f], self.vel[f], activation[f]);
            self.tension[f] = ff.total();
            let st = &mut state[f];
            st.active_force = ff.active;
            st.passive_force = ff.passive();
        }
    }

    /// Length, velocity, excitation, activation and pennation of every fibre into `state`.
    pub(crate) fn write_state(
        &self,
        x: &[V3],
        activation: &[f64],
        excitation: &[f64],
        state: &mut [FibreState],
    ) {
        let [nu, nv, nw] = self.size;
        let io = self.origin_layer;
        for (f, fib) in self.fibres.iter().enumerate() {
            let st = &mut state[f];
            st.length = self.len[f];
            st.velocity = self.vel[f];
            st.excitation = excitation[fib.group];
            st.activation = activation[f];
            // pennation at the origin aponeurosis: angle between the fibre tangent and the face plane
            let mut t = V3::zeros();
            for i in 0..nu {
                t += x[fib.base + i] * self.end_row[i];
            }
            let (mut sv, mut sw) = (V3::zeros(), V3::zeros());
            let (j, k) = (fib.j, fib.k);
            for jj in 0..nv {
                sv += x[flat_index(self.size, io, jj, k)] * self.face_dv[j * nv + jj];
            }
            for kk in 0..nw {
                sw += x[flat_index(self.size, io, j, kk)] * self.face_dw[k * nw + kk];
            }
            let n = sv.cross(&sw);
            st.pennation = (t.dot(&n).abs() / (t.norm() * n.norm()))
                .clamp(0.0, 1.0)
                .asin();
        }
    }
}

impl ForceElement for Fibres {
    /// The tensions of the last [`Fibres::update_tensions`] through the arc-length quadrature
    /// (−F ∂L/∂x) and the passive energies of the last [`Fibres::update_geometry`].
    fn add_forces(&mut self, _x: &[V3], _v: &[V3], force: &mut [V3], energy: &mut f64) {
        let nu = self.size[0];
        let nodes = self.nodes.len();
        for (f, fib) in self.fibres.iter().enumerate() {
            let t = self.tension[f];
            for (n, (w, row)) in self.nodes.iter().enumerate() {
                let dir = self.tangents[f * nodes + n] * (-t * w);
                for i in 0..nu {
                    force[fib.base + i] += dir * row[i];
                }
            }
        }
        for e in &self.passive_energy {
            *energy += e;
        }
    }

    /// A chain along each fibre bounding its stiffness (4 F_max/L_opt, `STIFFNESS_BOUND` times)
    /// and its damping (the force–velocity curve's steepest slope plus the fibre damping).
    fn add_to_step_matrix(&self, matrix: &mut StepMatrix) {
        let nu = self.size[0];
        let kf = STIFFNESS_BOUND;
        for f in &self.fibres {
            let p = f.hill.params();
            let segs = (nu - 1) as f64;
            let k_max = 4.0 * p.max_isometric_force / p.optimal_length;
            let c_max = p.max_isometric_force * (FV_SLOPE_MAX + p.damping)
                / (p.max_contraction_velocity * p.optimal_length);
            for i in 0..nu - 1 {
                matrix.couple(f.base + i, f.base + i + 1, kf * segs * k_max, segs * c_max);
            }
        }
    }
}

/// Arc length and its rate of one fibre from its spatial points and velocities;
/// writes the unit tangent at each quadrature node.
fn fibre_length(nodes: &[(f64, Vec<f64>)], x: &[V3], v: &[V3], tangents: &mut [V3]) -> (f64, f64) {
    let mut len = 0.0;
    let mut rate = 0.0;
    for ((w, row), t) in nodes.iter().zip(tangents.iter_mut()) {
        let mut d = V3::zeros();
        let mut dv = V3::zeros();
        for (i, &g) in row.iter().enumerate() {
            d += x[i] * g;
            dv += v[i] * g;
        }
        let n = d.norm();
        *t = d / n;
        len += w * n;
        rate += w * t.dot(&dv);
    }
    (len, rate)
}
