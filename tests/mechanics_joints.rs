//! The moment-arm coupling through the whole mechanics: joint angles move the insertion by
//! the documented length, torques are r × tension, and a toy ankle driven in-process by the
//! soleus settles where statics predict.
use myolattice::mechanics::{InsertionMode, JointConfig, MechanicsConfig, Muscle};
use myolattice::model::MuscleModel;

const R: f64 = 0.05;

fn soleus(mode: InsertionMode) -> Muscle {
    soleus_with(mode, MechanicsConfig::default())
}

fn soleus_with(mode: InsertionMode, mut cfg: MechanicsConfig) -> Muscle {
    cfg.insertion.mode = mode;
    cfg.joints = vec![JointConfig {
        name: "ankle".into(),
        moment_arm: vec![R],
        reference_angle: 0.0,
        valid_range: None,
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

/// The root of `f` in [lo, hi] by bisection, given f(lo) > 0 > f(hi).
fn bisect(f: impl Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    assert!(
        f(lo) > 0.0 && f(hi) < 0.0,
        "the equilibrium lies inside the bracket"
    );
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

/// Closes the loop for `steps` ms from θ = 0 at rest: the soleus (tendon mode, excitation
/// `e`) drives one joint, I θ'' = τ_muscle + `load`(θ) − b θ' (semi-implicit Euler), and the
/// joint angle is fed back every step. Returns the final angle (rad), its peak-to-peak over
/// the last 0.3 s (rad), and the muscle.
fn toy_ankle(
    e: f64,
    steps: usize,
    inertia: f64,
    damping: f64,
    load: impl Fn(f64) -> f64,
) -> (f64, f64, Muscle) {
    let mut m = soleus(InsertionMode::Tendon);
    m.set_excitation(e);
    let (mut theta, mut omega) = (0.0f64, 0.0f64);
    let h = m.dt();
    let mut tau = [0.0];
    let mut history = Vec::new();
    for i in 0..steps {
        m.set_joint_angles(&[theta]);
        if let Err(err) = m.step() {
            panic!("step {i}: {err} at θ {theta} rad");
        }
        m.joint_torques(&[theta], &mut tau);
        omega += h * (tau[0] + load(theta) - damping * omega) / inertia;
        theta += h * omega;
        assert!(theta.is_finite() && tau[0].is_finite());
        history.push(theta);
    }
    let (min, max) = history[history.len() - 300..]
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    (theta, max - min, m)
}

/// A toy ankle I θ'' = r F(θ) − m g l sin(θ + θ_g) − b θ' driven by the simulated soleus.
///
/// θ is plantarflexion; gravity alone would hang the foot at θ = −θ_g (dorsiflexed), so the
/// soleus holds it against a dorsiflexing load and settles lengthened (the regime of a
/// plantarflexor holding a body).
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
    // the load is sized from the open-loop characterisation so that the static equilibrium
    // falls mid-chord: m g l sin(θ_m + θ_g) = r (F_a + F_b)/2 at θ_m = −0.075 rad
    let theta_g = 0.3;
    let mgl = R * 0.5 * (fa + fb) / (-0.075f64 + theta_g).sin();
    let f_chord = |t: f64| fa + (fb - fa) * (t - ta) / (tb - ta);
    let g = |t: f64| R * f_chord(t) - mgl * (t + theta_g).sin();
    let predicted = bisect(g, tb, ta);
    let (theta, range, _) = toy_ankle(e, 2000, 0.5, 15.0, |t| -mgl * (t + theta_g).sin());
    eprintln!(
        "toy ankle: F(0) {fa:.1} N, F(-0.15) {fb:.1} N; predicted {:.3}°, settled {:.3}°, last 0.3 s range {:.4}°",
        predicted.to_degrees(),
        theta.to_degrees(),
        range.to_degrees()
    );
    // stable: no oscillation left
    assert!(range.to_degrees() < 0.05, "still moving: range {range} rad");
    // the chord is exact at θ_a and θ_b; the force–angle curve bends a little in between
    assert!(
        (theta - predicted).abs() < 0.05 * predicted.abs(),
        "settled at {theta} rad, statics predict {predicted} rad"
    );
}

/// Mean fibre length (m) of the current state.
fn mean_fibre_length(m: &Muscle) -> f64 {
    let f = &m.state().fibres;
    f.iter().map(|f| f.length).sum::<f64>() / f.len() as f64
}

/// Plantarflexing the ankle shortens the muscle–tendon unit. At full activation the fibres
/// shorten with it, the tendon stays taut while they can follow, and once the unit is shorter
/// than the muscle can pull itself, the tendon goes slack: no tension, never a push. The
/// cells' local volume stiffness keeps the thin distal tip from folding on the way.
#[test]
fn concentric_contraction_shortens_the_fibres_and_a_slack_tendon_never_pushes() {
    let mut m = soleus(InsertionMode::Tendon);
    let rest_fibre = mean_fibre_length(&m);
    let rest_mtl = m.rest_muscle_tendon_length();
    m.set_excitation(1.0);
    let steps = 1300;
    let mut taut_steps = 0;
    // 0.6 rad/s for 1 s (3 cm of shortening at r = 5 cm), then hold: more than the fibres can
    // take up (at 0.45 L_opt their active force is gone; 3 cm of belly shortening would need
    // fibres below that at the soleus's pennation)
    let total = 0.6;
    for i in 1..=steps {
        let theta = total * (i.min(1000) as f64 / 1000.0);
        m.set_joint_angles(&[theta]);
        if let Err(err) = m.step() {
            panic!("step {i}: {err} at θ {theta} rad");
        }
        let t = m.tension();
        assert!(t >= 0.0, "step {i}: tension {t} N: the tendon pushed");
        if t > 0.0 {
            taut_steps += 1;
        }
    }
    let target = rest_mtl - R * total;
    let s = m.state();
    eprintln!(
        "concentric: fibres {:.2} → {:.2} mm, MTL {:.2} mm (tendon target {:.2} mm), taut for {taut_steps} steps",
        rest_fibre * 1e3,
        mean_fibre_length(&m) * 1e3,
        s.muscle_tendon_length * 1e3,
        target * 1e3
    );
    assert!(
        mean_fibre_length(&m) < 0.9 * rest_fibre,
        "the fibres shortened"
    );
    assert!(
        taut_steps > 100,
        "the tendon carried load while the fibres shortened"
    );
    // the muscle could not follow the last millimetres: the tendon is slack and pulls nothing
    assert!(s.muscle_tendon_length > target);
    assert!(
        m.tension() < 1e-6,
        "slack tendon, tension {} N",
        m.tension()
    );
}

/// A passive muscle cannot be pushed by its tendon: shortening the unit by 2 cm leaves the
/// lattice where it goes by itself when nothing holds it, and the tendon slack. With the soft
/// matrix the fibres' passive tension at rest (DeGroote's f_PE(1) ≈ 0.018) is balanced by the
/// tendon only, so an unloaded muscle shortens a few millimetres on its own; the reference is
/// the same muscle whose tendon is dropped 4 cm at once (slack from the first step).
#[test]
fn passive_shortening_leaves_the_muscle_at_rest_length() {
    let mut cfg = MechanicsConfig::default();
    cfg.activation.min_activation = 0.0;
    let mut m = soleus_with(InsertionMode::Tendon, cfg.clone());
    let rest_mtl = m.rest_muscle_tendon_length();
    for i in 1..=500 {
        m.set_joint_angles(&[0.4 * (i.min(250) as f64 / 250.0)]);
        m.step().unwrap();
        assert!(m.tension() >= 0.0);
    }
    let mut free = soleus_with(InsertionMode::Tendon, cfg);
    for _ in 0..500 {
        free.set_muscle_tendon_length(rest_mtl - 0.04);
        free.step().unwrap();
        assert!(free.tension() < 1e-6);
    }
    // 0.4 rad × 5 cm = 2 cm imposed
    let (l, imposed) = (m.state().muscle_tendon_length, R * 0.4);
    let l_free = free.state().muscle_tendon_length;
    eprintln!(
        "passive shortening: rest {:.2} mm, ramped {:.2} mm, unloaded {:.2} mm",
        rest_mtl * 1e3,
        l * 1e3,
        l_free * 1e3
    );
    assert!(
        (l_free - l).abs() < 0.05 * imposed,
        "MTL {l} m, unloaded {l_free} m: the tendon pushed the muscle"
    );
    assert!(
        rest_mtl - l < 0.25 * imposed,
        "MTL {l} m: the muscle followed the tendon"
    );
    assert!(
        m.tension() < 1e-6,
        "slack tendon, tension {} N",
        m.tension()
    );
}

/// The concentric regime in closed loop: the soleus at full activation lifts a constant load
/// torque τ_L (a weight on a pulley) and settles plantarflexed, i.e. shortened, where its
/// torque equals the load: I θ'' = r F(θ) − τ_L − b θ'.
///
/// Hand calculation: F(θ) is measured open loop at four clamped angles (0, 0.04, 0.08 and
/// 0.12 rad; F falls as the unit shortens, down the force–length curve and with the tendon
/// unloading) and interpolated linearly between them; r F(θ*) = τ_L is then solved by
/// bisection. τ_L = 10 N·m is about 40 % of the isometric torque, so θ* lies inside the
/// samples. Dynamics: −d(rF)/dθ ≈ 0.05 m × 3.5 kN/rad ≈ 170 N·m/rad with I = 0.5 kg·m² and
/// b = 15 N·m·s gives a damping ratio ≈ 0.8.
#[test]
fn toy_ankle_lifts_a_load_and_settles_shortened() {
    let e = 1.0;
    let samples: Vec<(f64, f64)> = [0.0, 0.04, 0.08, 0.12]
        .iter()
        .map(|&t| (t, hold(t, e, 800)))
        .collect();
    // the load is sized from the open-loop samples: the mean torque of the middle two, so
    // that θ* lies inside them
    let load = R * 0.5 * (samples[1].1 + samples[2].1);
    assert!(
        samples.windows(2).all(|w| w[1].1 < w[0].1),
        "tension falls as the ankle plantarflexes: {samples:?}"
    );
    let torque = |t: f64| {
        let i = samples
            .windows(2)
            .position(|w| t <= w[1].0)
            .unwrap_or(samples.len() - 2);
        let ((ta, fa), (tb, fb)) = (samples[i], samples[i + 1]);
        R * (fa + (fb - fa) * (t - ta) / (tb - ta))
    };
    let predicted = bisect(
        |t| torque(t) - load,
        samples[0].0,
        samples[samples.len() - 1].0,
    );
    let (theta, range, m) = toy_ankle(e, 2500, 0.5, 15.0, |_| -load);
    eprintln!(
        "lifting ankle: F at {:?} rad = {:?} N; predicted {:.3}°, settled {:.3}°, last 0.3 s range {:.4}°, fibres {:.2} mm",
        samples.iter().map(|s| s.0).collect::<Vec<_>>(),
        samples.iter().map(|s| (s.1 * 10.0).round() / 10.0).collect::<Vec<_>>(),
        predicted.to_degrees(),
        theta.to_degrees(),
        range.to_degrees(),
        mean_fibre_length(&m) * 1e3
    );
    assert!(range.to_degrees() < 0.05, "still moving: range {range} rad");
    assert!(theta > 0.0, "settled plantarflexed (shortened)");
    assert!(
        (theta - predicted).abs() < 0.05 * predicted.abs(),
        "settled at {theta} rad, statics predict {predicted} rad"
    );
}
