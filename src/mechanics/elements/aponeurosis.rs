//! Aponeuroses: elastic link sheets on the aponeurosis faces the model lists, with a
//! tendon-like modulus (`aponeurosis.youngs_modulus`) and a sheet thickness
//! (`aponeurosis.thickness`). They carry force from the fibres to the tendon.
//!
//! Each sheet is three link families (along v, along w, and both face diagonals) that share
//! the sheet's volume, area × thickness (see [`super::links`]). A rigid whole origin face needs
//! no sheet, and a sliding end face (the Hill limit case's end plate) carries none: it holds
//! along the fibres only, and a sheet would stop it narrowing.

use super::links::LinkNetwork;
use crate::mechanics::config::MechanicsConfig;
use crate::mechanics::lattice::Lattice;
use crate::mechanics::muscle::MechanicsError;
use crate::model::MuscleModel;

/// The link sheets of every aponeurosis face (none when `aponeurosis.enabled` is off).
/// `frozen_origin`: the whole origin face is fixed rigidly.
///
/// # Failures
/// [`MechanicsError::AponeurosisFace`] for an aponeurosis on a face other than U0/U1.
pub(crate) fn sheets(
    model: &MuscleModel,
    config: &MechanicsConfig,
    lattice: &Lattice,
    frozen_origin: bool,
) -> Result<LinkNetwork, MechanicsError> {
    let mut links = LinkNetwork::default();
    if !config.aponeurosis.enabled {
        return Ok(links);
    }
    let size = lattice.size;
    let [_, nv, nw] = size;
    let rest_x = &lattice.rest_x;
    let idx = |i: usize, j: usize, k: usize| lattice.idx(i, j, k);
    let origin_layer = model.origin.layer(size);
    let insertion_layer = model.insertion.layer(size);
    for face in &model.aponeuroses {
        if face.axis() != 0 {
            return Err(MechanicsError::AponeurosisFace { face: *face });
        }
        let layer = face.layer(size);
        if layer == origin_layer && frozen_origin {
            continue; // a rigid origin face needs no sheet
        }
        // a sliding end face is the Hill limit case's end plate: it holds along the
        // fibres only, so it carries no in-plane sheet (which would stop it narrowing)
        if (layer == origin_layer && config.origin.sliding)
            || (layer == insertion_layer && config.insertion.sliding)
        {
            continue;
        }
        let mut area = 0.0;
        for k in 0..nw - 1 {
            for j in 0..nv - 1 {
                let (a, b, c, d) = (
                    idx(layer, j, k),
                    idx(layer, j + 1, k),
                    idx(layer, j, k + 1),
                    idx(layer, j + 1, k + 1),
                );
                area += 0.5
                    * ((rest_x[b] - rest_x[a])
                        .cross(&(rest_x[c] - rest_x[a]))
                        .norm()
                        + (rest_x[b] - rest_x[d])
                            .cross(&(rest_x[c] - rest_x[d]))
                            .norm());
            }
        }
        let sheet = area * config.aponeurosis.thickness;
        let mut along_v = Vec::new();
        let mut along_w = Vec::new();
        let mut diag = Vec::new();
        for k in 0..nw {
            for j in 0..nv {
                if j + 1 < nv {
                    along_v.push((idx(layer, j, k), idx(layer, j + 1, k)));
                }
                if k + 1 < nw {
                    along_w.push((idx(layer, j, k), idx(layer, j, k + 1)));
                }
                if j + 1 < nv && k + 1 < nw {
                    diag.push((idx(layer, j, k), idx(layer, j + 1, k + 1)));
                    diag.push((idx(layer, j + 1, k), idx(layer, j, k + 1)));
                }
            }
        }
        for fam in [along_v, along_w, diag] {
            links.push_family(
                rest_x,
                fam,
                sheet,
                config.aponeurosis.youngs_modulus,
                config.aponeurosis.damping_time,
            );
        }
    }
    Ok(links)
}
