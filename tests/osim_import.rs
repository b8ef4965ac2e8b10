//! The `.osim` reader on the hand-written model tests/data/osim/leg2d.osim: what it reads,
//! and the errors for bad input (each names the file, the element and the field). The
//! path evaluation is cross-checked against OpenSim 4.6 in tests/python/test_osim_opensim.py.

use std::path::Path;

use myolattice::io::osim::{OsimError, OsimModel, PathPointKind, WrapPolicy};

const FILE: &str = "tests/data/osim/leg2d.osim";

fn text() -> String {
    std::fs::read_to_string(FILE).unwrap()
}

fn model() -> OsimModel {
    OsimModel::load(Path::new(FILE)).unwrap()
}

/// `text` with the first `from` replaced by `to` (which must occur).
fn edit(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from} not in the test model");
    text.replacen(from, to, 1)
}

fn muscle_error(xml: &str, muscle: &str) -> String {
    let m = OsimModel::parse(xml, "edited.osim").unwrap();
    m.muscle(muscle, WrapPolicy::Refuse)
        .unwrap_err()
        .to_string()
}

#[test]
fn reads_every_muscle_with_its_architecture_and_tendon_strain_source() {
    let m = model();
    assert_eq!(
        m.muscle_names(),
        [
            "vas_int",
            "bifem_lh",
            "gas_med",
            "soleus",
            "tib_ant",
            "ext_hal",
            "semimem_wrapped"
        ]
    );
    let v = m.muscle("vas_int", WrapPolicy::Refuse).unwrap();
    assert_eq!(v.kind, "DeGrooteFregly2016Muscle");
    assert_eq!(v.max_isometric_force, 1365.0);
    assert_eq!(v.optimal_fiber_length, 0.087);
    assert_eq!(v.pennation_angle_at_optimal, 0.0523599);
    assert_eq!(v.tendon_slack_length, 0.136);
    assert_eq!(v.tendon_strain_at_one_norm_force, 0.045);
    assert!(v
        .tendon_strain_source
        .contains("tendon_strain_at_one_norm_force"));
    let strain = |n: &str| {
        let mu = m.muscle(n, WrapPolicy::Refuse).unwrap();
        (mu.tendon_strain_at_one_norm_force, mu.tendon_strain_source)
    };
    assert_eq!(strain("bifem_lh").0, 0.033); // Thelen FmaxTendonStrain
    assert_eq!(strain("soleus").0, 0.06); // Millard TendonForceLengthCurve
    let (g, src) = strain("gas_med"); // Millard, no curve given: the type's default
    assert_eq!(g, 0.049);
    assert!(src.contains("default"), "{src}");
    assert_eq!(strain("tib_ant").0, 0.049); // DeGroote without the field
}

#[test]
fn reads_path_points_of_each_kind_and_the_spanned_coordinates() {
    let m = model();
    let v = m.muscle("vas_int", WrapPolicy::Refuse).unwrap();
    assert_eq!(v.path.len(), 3);
    assert_eq!(v.path[0].frame, "/bodyset/femur");
    assert_eq!(v.path[0].location, [0.029, -0.192, 0.031]);
    match &v.path[1].kind {
        PathPointKind::Conditional { coordinate, range } => {
            assert_eq!(coordinate, "knee_angle");
            assert_eq!(*range, [-2.6, -1.2]);
        }
        k => panic!("{k:?}"),
    }
    // the patella moves with knee_angle_beta, which a coupler ties to knee_angle
    let names = |n: &str| -> Vec<String> {
        m.muscle(n, WrapPolicy::Refuse)
            .unwrap()
            .coordinates
            .into_iter()
            .map(|c| c.name)
            .collect()
    };
    assert_eq!(names("vas_int"), ["knee_angle"]);
    assert_eq!(names("bifem_lh"), ["hip_flexion", "knee_angle"]);
    assert_eq!(names("gas_med"), ["knee_angle", "ankle_angle"]);
    assert_eq!(names("soleus"), ["ankle_angle"]);
    assert_eq!(names("tib_ant"), ["ankle_angle"]);
    let b = m.muscle("bifem_lh", WrapPolicy::Refuse).unwrap();
    assert!(matches!(b.path[2].kind, PathPointKind::Moving { .. }));
    let knee = &m.muscle("vas_int", WrapPolicy::Refuse).unwrap().coordinates[0];
    assert_eq!(
        (knee.range, knee.default, knee.joint.as_str()),
        ([-2.0, 0.1], -0.3, "knee")
    );
}

#[test]
fn conditional_points_switch_with_their_coordinate() {
    let m = model();
    let v = m.muscle("vas_int", WrapPolicy::Refuse).unwrap();
    let active = |q: f64| m.point_positions(&v, &[("knee_angle", q)]).unwrap().len();
    assert_eq!(active(-1.5), 3);
    assert_eq!(active(-0.3), 2);
    // dropping the middle point never lengthens a path (triangle inequality): at the switch
    // the length falls
    let l_in = m.path_length(&v, &[("knee_angle", -1.2)]).unwrap();
    let l_out = m.path_length(&v, &[("knee_angle", -1.2 + 1e-9)]).unwrap();
    assert!(l_out < l_in);
}

#[test]
fn moment_arm_is_minus_the_slope_of_the_length() {
    // independent of the central difference inside moment_arm: a secant over ±1e-3 agrees
    // to O(h²) wherever the path is smooth
    let m = model();
    for (muscle, coordinate, q) in [
        ("soleus", "ankle_angle", 0.1),
        ("gas_med", "knee_angle", -0.3),
        ("vas_int", "knee_angle", -1.6),
        ("tib_ant", "ankle_angle", -0.1),
    ] {
        let mu = m.muscle(muscle, WrapPolicy::Refuse).unwrap();
        let l = |x: f64| m.path_length(&mu, &[(coordinate, x)]).unwrap();
        let secant = -(l(q + 1e-3) - l(q - 1e-3)) / 2e-3;
        let r = m.moment_arm(&mu, coordinate, &[(coordinate, q)]).unwrap();
        assert!(
            (r - secant).abs() < 1e-5 * r.abs().max(1e-3),
            "{muscle}: {r} vs {secant}"
        );
        assert!(r.abs() > 1e-3, "{muscle}: a moment arm of more than 1 mm");
    }
}

#[test]
fn wrapping_is_refused_by_name_or_ignored_with_a_warning() {
    let m = model();
    let e = m.muscle("semimem_wrapped", WrapPolicy::Refuse).unwrap_err();
    assert!(matches!(e, OsimError::Unsupported { .. }));
    let e = e.to_string();
    for w in [
        FILE,
        "semimem_wrapped",
        "semimem-wrap",
        "femur_condyles",
        "WrapCylinder on /bodyset/femur",
    ] {
        assert!(e.contains(w), "{w} not in: {e}");
    }
    let ok = m.muscle("semimem_wrapped", WrapPolicy::Ignore).unwrap();
    assert_eq!(ok.wrapping.len(), 1);
    assert!(ok
        .warnings
        .iter()
        .any(|w| w.contains("semimem-wrap") && w.contains("ignored")));
}

#[test]
fn a_missing_muscle_lists_the_available_ones() {
    let e = model()
        .muscle("soleus_r", WrapPolicy::Refuse)
        .unwrap_err()
        .to_string();
    assert!(e.contains(FILE) && e.contains("soleus_r"), "{e}");
    assert!(
        e.contains("vas_int, bifem_lh, gas_med, soleus, tib_ant"),
        "{e}"
    );
}

#[test]
fn absurd_values_name_the_muscle_and_field() {
    let t = text();
    let e = muscle_error(
        &edit(
            &t,
            "<pennation_angle_at_optimal>0.436332<",
            "<pennation_angle_at_optimal>1.6<",
        ),
        "soleus",
    );
    assert!(
        e.contains("edited.osim")
            && e.contains("soleus")
            && e.contains("pennation_angle_at_optimal")
            && e.contains("90°"),
        "{e}"
    );
    assert!(e.contains("line "), "{e}");
    let e = muscle_error(
        &edit(
            &t,
            "<max_isometric_force>1227<",
            "<max_isometric_force>-1227<",
        ),
        "tib_ant",
    );
    assert!(
        e.contains("tib_ant") && e.contains("max_isometric_force") && e.contains("-1227"),
        "{e}"
    );
    let e = muscle_error(
        &edit(
            &t,
            "<optimal_fiber_length>0.044<",
            "<optimal_fiber_length>44<",
        ),
        "soleus",
    );
    assert!(
        e.contains("optimal_fiber_length") && e.contains("metres"),
        "{e}"
    );
    let e = muscle_error(
        &edit(&t, "<FmaxTendonStrain>0.033<", "<FmaxTendonStrain>3.3<"),
        "bifem_lh",
    );
    assert!(e.contains("FmaxTendonStrain"), "{e}");
    let e = muscle_error(
        &edit(
            &t,
            "<location>0 0.031 -0.005</location>",
            "<location>0 31 -5</location>",
        ),
        "gas_med",
    );
    assert!(
        e.contains("gas_med-P4") && e.contains("location") && e.contains("metres"),
        "{e}"
    );
    // a bad muscle does not stop the others
    let edited = edit(
        &t,
        "<max_isometric_force>1227<",
        "<max_isometric_force>-1227<",
    );
    let m = OsimModel::parse(&edited, "edited.osim").unwrap();
    assert!(m.muscle("soleus", WrapPolicy::Refuse).is_ok());
}

#[test]
fn missing_fields_and_references_name_the_element() {
    let t = text();
    let e = muscle_error(
        &edit(&t, "<optimal_fiber_length>0.044</optimal_fiber_length>", ""),
        "soleus",
    );
    assert!(
        e.contains("soleus") && e.contains("missing <optimal_fiber_length>"),
        "{e}"
    );
    let e = muscle_error(
        &edit(&t, "<location>0 0.031 -0.005</location>", ""),
        "gas_med",
    );
    assert!(
        e.contains("gas_med-P4") && e.contains("missing <location>"),
        "{e}"
    );
    let moved = edit(
        &t,
        "<socket_parent_frame>/bodyset/calcn</socket_parent_frame>\n\t\t\t\t\t\t\t\t\t<location>0 0.031 -0.005</location>\n\t\t\t\t\t\t\t\t</PathPoint>\n\t\t\t\t\t\t\t</objects>\n\t\t\t\t\t\t</PathPointSet>\n\t\t\t\t\t</GeometryPath>\n\t\t\t\t\t<max_isometric_force>6195",
        "<socket_parent_frame>/bodyset/calcaneus</socket_parent_frame>\n\t\t\t\t\t\t\t\t\t<location>0 0.031 -0.005</location>\n\t\t\t\t\t\t\t\t</PathPoint>\n\t\t\t\t\t\t\t</objects>\n\t\t\t\t\t\t</PathPointSet>\n\t\t\t\t\t</GeometryPath>\n\t\t\t\t\t<max_isometric_force>6195",
    );
    let e = muscle_error(&moved, "soleus");
    assert!(
        e.contains("soleus-P3")
            && e.contains("socket_parent_frame")
            && e.contains("/bodyset/calcaneus"),
        "{e}"
    );
    let e = OsimModel::parse(
        &edit(
            &t,
            "<socket_parent>/bodyset/talus</socket_parent>",
            "<socket_parent>/bodyset/astragalus</socket_parent>",
        ),
        "edited.osim",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("talus_offset") && e.contains("socket_parent") && e.contains("astragalus"),
        "{e}"
    );
}

#[test]
fn unsupported_elements_are_named() {
    let t = text();
    // a function type not read, in a moving point
    // (tib_ant's y_location is the first NaturalCubicSpline without a name attribute)
    let at = t.find("<NaturalCubicSpline>").unwrap();
    let end = at + t[at..].find("</NaturalCubicSpline>").unwrap();
    let gcv = format!(
        "{}<GCVSpline>{}</GCVSpline>{}",
        &t[..at],
        &t[at + "<NaturalCubicSpline>".len()..end],
        &t[end + "</NaturalCubicSpline>".len()..]
    );
    let e = muscle_error(&gcv, "tib_ant");
    assert!(e.contains("tib_ant-P2") && e.contains("GCVSpline"), "{e}");
    // a joint type not read: refused for the muscles that cross it only
    let at = t.find("<PinJoint name=\"ankle\">").unwrap();
    let end = at + t[at..].find("</PinJoint>").unwrap();
    let ball = format!(
        "{}<BallJoint name=\"ankle\">{}</BallJoint>{}",
        &t[..at],
        &t[at + "<PinJoint name=\"ankle\">".len()..end],
        &t[end + "</PinJoint>".len()..]
    );
    let m = OsimModel::parse(&ball, "edited.osim").unwrap();
    let e = m
        .muscle("soleus", WrapPolicy::Refuse)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("soleus") && e.contains("joint 'ankle'") && e.contains("BallJoint"),
        "{e}"
    );
    assert!(m.muscle("vas_int", WrapPolicy::Refuse).is_ok());
    // an OpenSim 3 document
    let e = OsimModel::parse(
        &edit(&t, "Version=\"40000\"", "Version=\"30000\""),
        "old.osim",
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("old.osim") && e.contains("30000") && e.contains("OpenSim 4"),
        "{e}"
    );
}

#[test]
fn units_other_than_metres_and_malformed_xml_are_refused() {
    let t = text();
    let e = OsimModel::parse(
        &edit(&t, "<length_units>meters<", "<length_units>millimeters<"),
        "mm.osim",
    )
    .unwrap_err();
    assert!(matches!(e, OsimError::Units { .. }));
    let e = e.to_string();
    assert!(
        e.contains("mm.osim")
            && e.contains("length_units")
            && e.contains("millimeters")
            && e.contains("metres"),
        "{e}"
    );
    let e = OsimModel::parse(&edit(&t, "<force_units>N<", "<force_units>kN<"), "kn.osim")
        .unwrap_err()
        .to_string();
    assert!(e.contains("force_units") && e.contains("kN"), "{e}");
    let e = OsimModel::parse(&t[..t.len() / 2], "cut.osim").unwrap_err();
    assert!(
        matches!(e, OsimError::Xml { .. }) && e.to_string().contains("cut.osim"),
        "{e}"
    );
}
