//! RViz markers: fibres as line strips coloured by activation or pennation, and the lattice points.

use super::backend::MuscleBackend;
use super::settings::{MarkerColor, Settings};
use crate::interfaces::builtin_interfaces::Time;
use crate::interfaces::geometry_msgs::{Point, Vector3};
use crate::interfaces::std_msgs::ColorRGBA;
use crate::interfaces::visualization_msgs::{Marker, MarkerArray};

/// Blue (0) → red (1) colour ramp; the input is clamped to [0, 1], NaN gives grey.
///
/// # Examples
/// ```
/// use myolattice::ros::markers::ramp;
/// let (lo, hi) = (ramp(0.0), ramp(1.0));
/// assert_eq!((lo.r, lo.b, hi.r, hi.b), (0.0, 1.0, 1.0, 0.0));
/// // clamped outside [0, 1]; opaque everywhere; mid-way is symmetric in red and blue
/// assert_eq!(ramp(-3.0), lo);
/// assert_eq!(ramp(7.0), hi);
/// assert_eq!(ramp(0.5).r, ramp(0.5).b);
/// assert!([0.0, 0.3, 1.0, f64::NAN].iter().all(|&x| ramp(x).a == 1.0));
/// let grey = ramp(f64::NAN);
/// assert!(grey.r == grey.g && grey.g == grey.b);
/// ```
pub fn ramp(x: f64) -> ColorRGBA {
    if !x.is_finite() {
        return ColorRGBA {
            r: 0.5,
            g: 0.5,
            b: 0.5,
            a: 1.0,
        };
    }
    let x = x.clamp(0.0, 1.0) as f32;
    ColorRGBA {
        r: x,
        g: 0.15 + 0.5 * (1.0 - (2.0 * x - 1.0).abs()),
        b: 1.0 - x,
        a: 1.0,
    }
}

/// Indices of up to `max` fibres spread evenly over `count`.
///
/// # Examples
/// ```
/// use myolattice::ros::markers::chosen_fibres;
/// let ids: Vec<usize> = chosen_fibres(100, 4).collect();
/// // the first and the last fibre, evenly spaced (99 / 3 = 33) in between
/// assert_eq!(ids, [0, 33, 66, 99]);
/// // never more than there are, each once
/// assert_eq!(chosen_fibres(3, 10).collect::<Vec<_>>(), [0, 1, 2]);
/// assert_eq!(chosen_fibres(0, 10).count(), 0);
/// ```
pub fn chosen_fibres(count: usize, max: usize) -> impl Iterator<Item = usize> {
    let n = count.min(max.max(1));
    (0..n).map(move |k| if n <= 1 { 0 } else { k * (count - 1) / (n - 1) })
}

/// Builds the marker array (namespace `fibres`: one LINE_STRIP per drawn fibre,
/// id = fibre index; namespace `lattice`: one POINTS marker, id 0).
///
/// # Examples
/// ```
/// use myolattice::interfaces::{builtin_interfaces::Time, visualization_msgs::MarkerArray};
/// use myolattice::model::MuscleModel;
/// use myolattice::ros::settings::Settings;
/// use myolattice::ros::{markers, MuscleBackend, SyntheticMuscle};
/// let m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled:soleus".into(), 1e-3);
/// let settings = Settings { marker_max_fibres: 4, ..Settings::default() };
/// let (mut out, mut scratch) = (MarkerArray::default(), Vec::new());
/// markers::build(&m, &settings, Time::default(), &mut out, &mut scratch);
/// let fibres: Vec<_> = out.markers.iter().filter(|k| k.ns == "fibres").collect();
/// assert_eq!(fibres.len(), 4.min(m.state().fibres.len()));
/// // one point per lattice control point, all in the node's frame
/// let lattice = out.markers.iter().find(|k| k.ns == "lattice").unwrap();
/// assert_eq!(lattice.points.len(), m.state().control_points.len());
/// assert!(out.markers.iter().all(|k| k.header.frame_id == settings.frame_id));
/// ```
pub fn build(
    b: &dyn MuscleBackend,
    settings: &Settings,
    stamp: Time,
    out: &mut MarkerArray,
    scratch: &mut Vec<nalgebra::Vector3<f64>>,
) {
    let s = b.state();
    out.markers.clear();
    let mut header = crate::interfaces::std_msgs::Header::default();
    header.set(stamp, &settings.frame_id);
    for f in chosen_fibres(s.fibres.len(), settings.marker_max_fibres) {
        b.fibre_polyline(f, settings.marker_samples, scratch);
        let fs = &s.fibres[f];
        let value = match settings.marker_color {
            MarkerColor::Activation => fs.activation,
            MarkerColor::Pennation => fs.pennation / std::f64::consts::FRAC_PI_4,
        };
        let c = ramp(value);
        let points: Vec<Point> = scratch
            .iter()
            .filter(|p| p.iter().all(|x| x.is_finite()))
            .map(|p| Point {
                x: p.x,
                y: p.y,
                z: p.z,
            })
            .collect();
        if points.len() < 2 {
            continue;
        }
        out.markers.push(Marker {
            header: header.clone(),
            ns: "fibres".into(),
            id: f as i32,
            type_: Marker::LINE_STRIP,
            action: Marker::ADD,
            scale: Vector3 {
                x: 0.0008,
                y: 0.0,
                z: 0.0,
            },
            color: c,
            colors: vec![c; points.len()],
            points,
            ..Default::default()
        });
    }
    let points: Vec<Point> = s
        .control_points
        .iter()
        .filter(|p| p.iter().all(|x| x.is_finite()))
        .map(|p| Point {
            x: p.x,
            y: p.y,
            z: p.z,
        })
        .collect();
    out.markers.push(Marker {
        header,
        ns: "lattice".into(),
        id: 0,
        type_: Marker::POINTS,
        action: Marker::ADD,
        scale: Vector3 {
            x: 0.002,
            y: 0.002,
            z: 0.0,
        },
        color: ColorRGBA {
            r: 0.9,
            g: 0.9,
            b: 0.9,
            a: 1.0,
        },
        points,
        ..Default::default()
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::MuscleModel;
    use crate::ros::SyntheticMuscle;

    #[test]
    fn markers_cover_fibres_and_lattice() {
        let m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "b".into(), 1e-3);
        let settings = Settings {
            marker_max_fibres: 5,
            ..Settings::default()
        };
        let mut out = MarkerArray::default();
        let mut scratch = Vec::new();
        build(&m, &settings, Time::default(), &mut out, &mut scratch);
        let fibres = out.markers.iter().filter(|m| m.ns == "fibres").count();
        assert_eq!(fibres, 5.min(m.state().fibres.len()));
        let lattice = out.markers.iter().find(|m| m.ns == "lattice").unwrap();
        assert_eq!(lattice.points.len(), m.state().control_points.len());
        assert!(out.markers.iter().all(|m| m.header.frame_id == "muscle"));
        let ids: Vec<usize> = chosen_fibres(100, 4).collect();
        assert_eq!(ids, vec![0, 33, 66, 99]);
        assert_eq!(chosen_fibres(3, 10).count(), 3);
        assert_eq!(ramp(0.0).b, 1.0);
        assert_eq!(ramp(2.0).r, 1.0);
    }
}
