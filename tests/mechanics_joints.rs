//! The moment-arm coupling through the whole mechanics: joint angles move the insertion by
//! the documented length, torques are r × tension, and a toy ankle driven in-process by the
//! soleus settles where statics predict.
use myolattice::mechanics::{InsertionMode, JointConfig, MechanicsConfig, Muscle};
use myolattice::model::MuscleModel;

const R: f64 = 0.05;

fn soleus(mode: InsertionMode) -> Muscle {
    let mut cfg = MechanicsConfig::default();
    cfg.insertion.mode = mode;
    cfg.joints = vec![JointConfig {
        name: "ankle".into(),
        moment_arm: vec![R],
        reference_angle: 0.0,
    }];
    Muscle::new(&MuscleModel::bundled_soleus(), &cfg).unwrap()
}

#[test]
fn prescribed_joint_angle_moves_the_insertion_by_the_moment_arm() {
    let mut m = soleus(InsertionMode::Prescribed);
    let l0 = m.state().muscle_tendon_length;
    assert!((l0 - m.rest_muscle_tendon_length()).abs() < 1e-12);
    // ramp to 0.1 rad over 100 ms, hold 100 ms
    for i in 1..=200 {
        let theta = 0.1 * (i.min(100) as f64 / 100.0);
        m.set_joint_angles(&[theta]);
        m.step().unwrap();
    }
    // measured from the lattice: origin-face centroid to tendon-edge centroid
    let l = m.state().muscle_tendon_length;
    let expected = l0 - R * 0.1;
    assert!(
        (l - expected).abs() < 2e-4 * l0,
        "MTL {l:.6} m, the moment arm predicts {expected:.6} m"
    );
    let mut tau = [0.0];
    m.joint_torques(&[0.1], &mut tau);
    assert!((tau[0] - R * m.tension()).abs() < 1e-12);
}

/// Tension after holding `theta` at excitation `e` for `steps` ms.
fn hold(theta: f64, e: f64, steps: usize) -> f64 {
    let mut m = soleus(InsertionMode::Tendon);
    m.set_excitation(e);
    for _ in 0..steps {
        m.set_joint_angles(&[theta]);
        m.step().unwrap();
    }
    m.tension()
}

/// A toy ankle I θ'' = r F(θ) − m g l sin(θ + θ_g) − b θ' driven by the simulated soleus.
///
/// θ is plantarflexion; gravity alone would hang the foot at θ = −θ_g (dorsiflexed), so the
/// soleus holds it against a dorsiflexing load and settles lengthened (the regime of a
/// plantarflexor holding a body; see docs/kinematics.md for the shortening limitation).
///
/// Hand calculation. The muscle is characterised open loop: the tension F_a, F_b after holding
/// θ_a = 0 and θ_b = −0.15 rad at the test's excitation. Between them F(θ) is taken as the
/// chord. Statics then give θ* from r·F(θ*) = m g l sin(θ* + θ_g), solved by bisection. With
/// m g l = 100 N·m, θ_g = 0.3 rad and r F ≈ 0.05 m × 400 N = 20 N·m, θ* ≈ −0.1 rad, inside
/// the chord. Dynamics: stiffness ≈ m g l cos(0.2) + r² k_mt ≈ 100 + 0.0025 × 1e5 N·m/rad,
/// I = 0.5 kg·m², b = 15 N·m·s gives a damping ratio ≈ 0.6: settled well within 1.5 s.
#[test]
fn toy_ankle_settles_at_the_static_equilibrium() {
    let e = 0.6;
    let (ta, tb) = (0.0, -0.15);
    let (fa, fb) = (hold(ta, e, 800), hold(tb, e, 800));
    assert!(
        fb > fa && fa > 0.0,
        "tension rises as the ankle dorsiflexes: {fa} {fb}"
    );
    let (mgl, theta_g) = (100.0, 0.3);
    let f_chord = |t: f64| fa + (fb - fa) * (t - ta) / (tb - ta);
    let g = |t: f64| R * f_chord(t) - mgl * (t + theta_g).sin();
    let (mut lo, mut hi) = (tb, ta);
    assert!(
        g(lo) > 0.0 && g(hi) < 0.0,
        "the equilibrium lies inside the chord"
    );
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    let predicted = 0.5 * (lo + hi);

    let (inertia, damping) = (0.5, 15.0);
    let mut m = soleus(InsertionMode::Tendon);
    m.set_excitation(e);
    let (mut theta, mut omega) = (0.0f64, 0.0f64);
    let h = m.dt();
    let mut tau = [0.0];
    let mut history = Vec::new();
    for i in 0..2000 {
        m.set_joint_angles(&[theta]);
        if let Err(err) = m.step() {
            panic!("step {i}: {err} at θ {theta} rad");
        }
        m.joint_torques(&[theta], &mut tau);
        let acc = (tau[0] - mgl * (theta + theta_g).sin() - damping * omega) / inertia;
        omega += h * acc; // semi-implicit Euler
        theta += h * omega;
        assert!(theta.is_finite() && tau[0].is_finite());
        history.push(theta);
    }
    let last = &history[history.len() - 300..];
    let (min, max) = last
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    eprintln!(
        "toy ankle: F(0) {fa:.1} N, F(-0.15) {fb:.1} N; predicted {:.3}°, settled {:.3}°, last 0.3 s range {:.4}°",
        predicted.to_degrees(),
        theta.to_degrees(),
        (max - min).to_degrees()
    );
    // stable: no oscillation left
    assert!(
        (max - min).to_degrees() < 0.05,
        "still moving: {min} .. {max}"
    );
    // the chord is exact at θ_a and θ_b; the force–angle curve bends a little in between
    assert!(
        (theta - predicted).abs() < 0.05 * predicted.abs(),
        "settled at {theta} rad, statics predict {predicted} rad"
    );
}
