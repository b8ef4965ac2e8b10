//! Viscoelastic two-point links: the building block of the legacy matrix link network
//! (`matrix::tissue_links`) and of the aponeurosis sheets ([`super::aponeurosis`]).
//!
//! A link of rest length L₀, stiffness k and damping c pulls its two points together with
//! tension t = k (|d| − L₀) + c ḋ·d/|d| along d = x_b − x_a and stores ½ k (|d| − L₀)².
//! A *family* of links shares an energy volume evenly: each of its n links gets the modulus
//! times volume/n over L₀², so a family's stiffness does not depend on how finely it is cut.

use super::{ForceElement, StepMatrix, STIFFNESS_BOUND};
use nalgebra::Vector3;

type V3 = Vector3<f64>;

#[derive(Debug, Clone, Copy)]
struct Link {
    a: usize,
    b: usize,
    rest: f64,
    k: f64,
    c: f64,
}

/// A set of viscoelastic links between lattice points.
#[derive(Debug, Clone, Default)]
pub(crate) struct LinkNetwork {
    links: Vec<Link>,
}

impl LinkNetwork {
    /// Adds a family of links between `pairs` of rest points `rest_x` sharing `energy_volume`
    /// (m³) of material of Young's modulus `modulus` (Pa), with damping time `tau` (s).
    pub(crate) fn push_family(
        &mut self,
        rest_x: &[V3],
        pairs: Vec<(usize, usize)>,
        energy_volume: f64,
        modulus: f64,
        tau: f64,
    ) {
        let share = energy_volume / pairs.len().max(1) as f64;
        for (a, b) in pairs {
            let rest = (rest_x[b] - rest_x[a]).norm();
            let k = modulus * share / (rest * rest);
            self.links.push(Link {
                a,
                b,
                rest,
                k,
                c: k * tau,
            });
        }
    }
}

impl ForceElement for LinkNetwork {
    fn add_forces(&mut self, x: &[V3], v: &[V3], force: &mut [V3], energy: &mut f64) {
        for l in &self.links {
            let d = x[l.b] - x[l.a];
            let len = d.norm();
            let e = d / len;
            let stretch = len - l.rest;
            let rate = e.dot(&(v[l.b] - v[l.a]));
            let t = l.k * stretch + l.c * rate;
            force[l.a] += e * t;
            force[l.b] -= e * t;
            *energy += 0.5 * l.k * stretch * stretch;
        }
    }

    /// Each link: stiffness bound `STIFFNESS_BOUND` k, damping bound c.
    fn add_to_step_matrix(&self, matrix: &mut StepMatrix) {
        for l in &self.links {
            matrix.couple(l.a, l.b, STIFFNESS_BOUND * l.k, l.c);
        }
    }
}
