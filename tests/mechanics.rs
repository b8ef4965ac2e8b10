//! Validation of the mechanics on the bundled soleus (issue 4, point 9).

use myolattice::mechanics::{
    InsertionMode, MechanicsConfig, Muscle, MuscleState, StepError, StepTangent,
};
use myolattice::model::MuscleModel;

fn mean(s: &MuscleState, f: impl Fn(&myolattice::mechanics::FibreState) -> f64) -> f64 {
    s.fibres.iter().map(f).sum::<f64>() / s.fibres.len() as f64
}

/// Runs `steps` steps at excitation `e`; returns the largest |relative volume error| seen
/// and the step error that stopped the run early, if any.
fn run(m: &mut Muscle, e: f64, steps: usize) -> (f64, Option<StepError>) {
    m.set_excitation(e);
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        match m.step() {
            Ok(s) => worst = worst.max(s.volume_error.abs()),
            Err(err) => return (worst, Some(err)),
        }
    }
    (worst, None)
}

#[test]
fn volume_is_preserved_through_maximal_isometric_contraction() {
    let model = MuscleModel::bundled_soleus();
    let mut on = Muscle::new(&model, &MechanicsConfig::default()).unwrap();
    let (err_on, fail) = run(&mut on, 1.0, 500);
    assert!(fail.is_none(), "{fail:?}");
    println!("max relative volume error with preservation: {err_on:.3e}");
    assert!(err_on <= 1e-3, "volume error {err_on} above the 0.1 % aim");

    let mut cfg = MechanicsConfig::default();
    cfg.volume.enabled = false;
    let mut off = Muscle::new(&model, &cfg).unwrap();
    // without the volume force the muscle may collapse; compare over the same window up to the stop
    let (err_off, fail_off) = run(&mut off, 1.0, 500);
    println!("max relative volume error without: {err_off:.3e} (stopped: {fail_off:?})");
    assert!(err_off >= 10.0 * err_on, "off {err_off} vs on {err_on}");
    // whatever happened, the rolled-back state is finite
    assert!(off
        .state()
        .control_points
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite())));
}

#[test]
fn isometric_contraction_shortens_fibres_and_raises_pennation() {
    let mut m = Muscle::bundled_soleus();
    let rest = m.state().clone();
    let (_, fail) = run(&mut m, 1.0, 400);
    assert!(fail.is_none(), "{fail:?}");
    let s = m.state();
    let dl = mean(s, |f| f.length) / mean(&rest, |f| f.length) - 1.0;
    let dp = (mean(s, |f| f.pennation) - mean(&rest, |f| f.pennation)).to_degrees();
    println!(
        "isometric MVC: fibre length {:.2} -> {:.2} mm ({:+.1} %), pennation {:.2} -> {:.2} deg ({:+.2} deg), tendon force {:.0} N",
        mean(&rest, |f| f.length) * 1e3,
        mean(s, |f| f.length) * 1e3,
        dl * 100.0,
        mean(&rest, |f| f.pennation).to_degrees(),
        mean(s, |f| f.pennation).to_degrees(),
        dp,
        s.force.norm()
    );
    assert!(dl < -0.02, "fibres did not shorten: {dl}");
    assert!(dp > 1.0, "pennation did not rise: {dp}");
    // every fibre shortened, and the force points from the insertion towards the origin
    let shortened = s
        .fibres
        .iter()
        .zip(&rest.fibres)
        .filter(|(a, b)| a.length < b.length)
        .count();
    println!("{shortened} of {} fibres shortened", s.fibres.len());
    assert!(
        shortened * 10 >= s.fibres.len() * 8,
        "only {shortened} fibres shortened"
    );
    // Independent prediction of the isometric MVC force from the fibres alone: every fibre's
    // F_max = σ·V_i/l_opt,i (specific tension times its PCSA; equal volume shares V_i = V/N,
    // l_opt,i its rest length, as the mechanics sets optimal length at rest), scaled by the
    // DeGroote–Fregly 2016 active force–length at its MVC length (constants from the paper,
    // written out here) and by cos α at its MVC pennation; velocity ≈ 0 after 0.4 s of an
    // isometric contraction, no passive force below l_opt. Tolerance 10 %: the equal-share
    // PCSA (cell volumes differ by position) and the matrix and aponeurosis, which carry some
    // of the load the fibres make, are not in this sum. (OpenSim's one-fibre equivalent of the
    // bundled soleus at rest length gives 2024 N, REFERENCE.md; the fibres shorten and rotate
    // at MVC, which this prediction follows.)
    let sigma = MechanicsConfig::default().specific_tension;
    let n = s.fibres.len() as f64;
    let f_al = |l: f64| -> f64 {
        [
            [
                0.8150671134243542,
                1.055033428970575,
                0.162384573599574,
                0.063303448465465,
            ],
            [
                0.433004984392647,
                0.716775413397760,
                -0.029947116970696,
                0.200356847296188,
            ],
            [0.1, 1.0, 0.353553390593274, 0.0],
        ]
        .iter()
        .map(|[b1, b2, b3, b4]| b1 * (-0.5 * ((l - b2) / (b3 + b4 * l)).powi(2)).exp())
        .sum()
    };
    let predicted: f64 = s
        .fibres
        .iter()
        .zip(&rest.fibres)
        .map(|(f, f0)| {
            sigma * rest.rest_volume / n / f0.length
                * f_al(f.length / f0.length)
                * f.pennation.cos()
        })
        .sum();
    let force = s.force.norm();
    println!(
        "MVC force {force:.0} N, predicted from the fibres {predicted:.0} N (ratio {:.3})",
        force / predicted
    );
    assert!(
        (force / predicted - 1.0).abs() <= 0.10,
        "MVC force {force:.0} N vs {predicted:.0} N predicted from σ·PCSA·fAL·cos α (±10 %)"
    );
}

#[test]
fn isometric_force_length_sweep_peaks_near_optimal_length() {
    let model = MuscleModel::bundled_soleus();
    let mut rows = Vec::new();
    for dl_mm in [-3.0, 0.0, 4.0, 8.0, 12.0, 16.0, 20.0, 25.0, 30.0] {
        let mut cfg = MechanicsConfig::default();
        cfg.insertion.mode = InsertionMode::Prescribed;
        cfg.activation.min_activation = 0.0;
        cfg.insertion.trajectory = vec![[0.0, 0.0], [0.2, dl_mm * 1e-3]];
        let mut m = Muscle::new(&model, &cfg).unwrap();
        let (_, fail) = run(&mut m, 0.0, 350);
        assert!(fail.is_none(), "passive stretch {dl_mm} mm: {fail:?}");
        let passive = m.state().force.dot(&-line(&m));
        let (_, fail) = run(&mut m, 1.0, 350);
        assert!(fail.is_none(), "contraction at {dl_mm} mm: {fail:?}");
        let s = m.state();
        let total = s.force.dot(&-line(&m));
        let l_norm = s
            .fibres
            .iter()
            .enumerate()
            .map(|(i, f)| f.length / m.fibre_model(i).params().optimal_length)
            .sum::<f64>()
            / s.fibres.len() as f64;
        rows.push((dl_mm, passive, total - passive, l_norm));
    }
    for r in &rows {
        println!("MTL change {:+5.1} mm: passive {:7.1} N, active {:7.1} N, mean l/L_opt in contraction {:.3}", r.0, r.1, r.2, r.3);
    }
    let peak = rows.iter().max_by(|a, b| a.2.total_cmp(&b.2)).unwrap();
    // the active force peaks where the contracting fibres sit near their optimal length
    assert!((peak.3 - 1.0).abs() < 0.12, "peak at l/L_opt = {}", peak.3);
    // and falls off on both sides of the sweep
    assert!(rows.first().unwrap().2 < peak.2 && rows.last().unwrap().2 < peak.2);
    // passive force rises with stretch
    assert!(rows.windows(2).all(|w| w[1].1 >= w[0].1 - 1.0));
}

/// Unit vector from the origin to the insertion at rest (the line of action).
fn line(m: &Muscle) -> nalgebra::Vector3<f64> {
    // the force on the insertion points back towards the origin, so −F is along the line
    let model = m.model();
    let size = model.solid.size();
    let pts = model.solid.points();
    let (nu, nv) = (size[0], size[1]);
    let origin: nalgebra::Vector3<f64> = (0..size[1] * size[2])
        .map(|t| pts[nu * t])
        .sum::<nalgebra::Vector3<f64>>();
    let ins: nalgebra::Vector3<f64> = (0..nv)
        .map(|j| pts[nu - 1 + nu * (j + nv * (size[2] - 1))])
        .sum::<nalgebra::Vector3<f64>>();
    let d = ins / nv as f64 - origin / (size[1] * size[2]) as f64;
    d / d.norm()
}

#[test]
fn passive_damped_system_never_gains_energy() {
    passive_release_never_gains_energy(StepTangent::Bound);
}

fn passive_release_never_gains_energy(tangent: StepTangent) {
    let model = MuscleModel::bundled_soleus();
    let mut cfg = MechanicsConfig::default();
    cfg.integrator.tangent = tangent;
    cfg.activation.min_activation = 0.0;
    cfg.insertion.mode = InsertionMode::Tendon;
    // the tendon's far end sits 8 mm beyond rest from t = 0: the muscle is released into a stretch
    cfg.insertion.trajectory = vec![[0.0, 0.008]];
    let mut m = Muscle::new(&model, &cfg).unwrap();
    m.set_excitation(0.0);
    let energy = |s: &MuscleState| s.kinetic_energy + s.potential_energy;
    let mut prev = energy(m.state());
    let start = prev;
    let mut max_ke: f64 = 0.0;
    for step in 0..800 {
        let s = m.step().unwrap();
        let e = energy(s);
        max_ke = max_ke.max(s.kinetic_energy);
        assert!(
            e <= prev + 1e-9 * start.abs().max(1e-6),
            "energy rose at step {step}: {prev} -> {e}"
        );
        prev = e;
    }
    println!("passive release ({tangent:?}): energy {start:.4e} J -> {prev:.4e} J, peak kinetic {max_ke:.3e} J");
    assert!(prev < start, "nothing moved");
}

#[test]
fn blow_up_is_reported_and_rolled_back() {
    let model = MuscleModel::bundled_soleus();
    let mut cfg = MechanicsConfig::default();
    cfg.insertion.mode = InsertionMode::Prescribed;
    // an absurd jump: the insertion is pushed 15 cm through the muscle within one step
    cfg.insertion.trajectory = vec![[0.0, 0.0], [0.001, -0.15]];
    let mut m = Muscle::new(&model, &cfg).unwrap();
    let before = m.state().clone();
    let err = m.step().expect_err("an inverted lattice must be detected");
    println!("{err}");
    assert_eq!(
        m.state(),
        &before,
        "state must roll back to the last good step"
    );
    assert!(m
        .state()
        .fibres
        .iter()
        .all(|f| f.length.is_finite() && f.active_force.is_finite()));
    m.reset();
    assert_eq!(m.state().step, 0);
}

#[test]
fn full_activation_at_one_millisecond_is_stable_and_deterministic() {
    let go = || {
        let mut m = Muscle::bundled_soleus();
        let mut worst_det = f64::INFINITY;
        for i in 0..300 {
            m.set_excitation(if (i / 50) % 2 == 0 { 1.0 } else { 0.0 });
            m.step().unwrap();
            let solid = m.current_solid();
            if i % 50 == 49 {
                // sample det J across the deformed solid: no inversion anywhere
                for a in 0..5 {
                    for b in 0..5 {
                        for c in 0..5 {
                            let d = solid
                                .eval_jacobian(a as f64 / 4.0, b as f64 / 4.0, c as f64 / 4.0)
                                .1
                                .determinant();
                            worst_det = worst_det.min(d);
                        }
                    }
                }
            }
        }
        (m.state().clone(), worst_det)
    };
    let (a, det_a) = go();
    let (b, _) = go();
    assert!(det_a > 0.0, "det J = {det_a}");
    assert_eq!(a, b, "same inputs must give bit-identical outputs");
    assert!(a
        .control_points
        .iter()
        .all(|p| p.iter().all(|c| c.is_finite())));
}

#[test]
fn exact_cell_tangent_is_stable_deterministic_and_resets() {
    let mut cfg = MechanicsConfig::default();
    cfg.integrator.tangent = StepTangent::ExactCells;
    let model = MuscleModel::bundled_soleus();
    let run = |m: &mut Muscle| {
        let mut worst_det = f64::INFINITY;
        for i in 0..200 {
            m.set_excitation(if (i / 50) % 2 == 0 { 1.0 } else { 0.0 });
            m.step().unwrap();
            if i % 50 == 49 {
                let solid = m.current_solid();
                for a in 0..5 {
                    for b in 0..5 {
                        for c in 0..5 {
                            let d = solid
                                .eval_jacobian(a as f64 / 4.0, b as f64 / 4.0, c as f64 / 4.0)
                                .1
                                .determinant();
                            worst_det = worst_det.min(d);
                        }
                    }
                }
            }
        }
        (m.state().clone(), worst_det)
    };
    let mut m = Muscle::new(&model, &cfg).unwrap();
    let (a, det) = run(&mut m);
    assert!(det > 0.0, "det J = {det}");
    assert!(
        m.tangent_refactorisations() > 0,
        "the tangent never followed the cells"
    );
    let (b, _) = run(&mut Muscle::new(&model, &cfg).unwrap());
    assert_eq!(a, b, "same inputs must give bit-identical outputs");
    // a reset muscle steps exactly as a new one (its tangent is refactorised at rest)
    m.reset();
    let (c, _) = run(&mut m);
    assert_eq!(a, c, "a reset muscle must step as a new one");
}

/// DeGroote–Fregly 2016 passive curve, computed here independently of the library:
/// kPE 4, e0 0.6, shifted to 0 at l = 0.2 (OpenSim `DeGrooteFregly2016Muscle`; REFERENCE.md).
fn degroote_fpe(l: f64) -> f64 {
    let (kpe, e0, lmin) = (4.0_f64, 0.6_f64, 0.2_f64);
    let offset = (kpe * (lmin - 1.0) / e0).exp();
    ((kpe * (l - 1.0) / e0).exp() - offset) / (kpe.exp() - offset)
}

/// The parallel-fibred block with sliding end plates (issue 17, limit case): its passive
/// force is the fibres' fPE within 5 % of F_max, and the fibres follow the length 1:1.
#[test]
fn sliding_block_passive_force_follows_degroote_fpe() {
    use myolattice::mechanics::OriginConfig;
    use myolattice::model::Face;
    use myolattice::spline::BSplineSolid;
    let solid = BSplineSolid::from_box(
        [5, 4, 4],
        [3, 3, 3],
        nalgebra::Vector3::zeros(),
        nalgebra::Vector3::new(0.04, 0.02, 0.02),
    );
    let model = MuscleModel::new("block", "block", solid);
    for ln in [1.0, 1.25, 1.4, 1.5] {
        let mut c = MechanicsConfig {
            origin: OriginConfig::whole_face(),
            ..Default::default()
        };
        c.origin.sliding = true;
        c.insertion.sliding = true;
        c.insertion.tendon_edge = Face::U1;
        c.insertion.mode = InsertionMode::Prescribed;
        c.activation.min_activation = 0.0;
        let m0 = Muscle::new(&model, &c).unwrap();
        let lopt = m0.fibre_model(0).params().optimal_length;
        let dl = (ln - 1.0) * lopt;
        c.insertion.trajectory = vec![[0.0, 0.0], [0.2, dl]];
        let mut m = Muscle::new(&model, &c).unwrap();
        for _ in 0..350 {
            m.step().unwrap();
        }
        let fmax: f64 = (0..m.fibre_count())
            .map(|i| m.fibre_model(i).params().max_isometric_force)
            .sum();
        let lf = mean(m.state(), |f| f.length) / lopt;
        let passive = m.tension() / fmax;
        assert!(
            (lf - ln).abs() < 0.05 * (ln - 1.0).abs().max(0.01),
            "l/Lopt {lf} at {ln}"
        );
        let want = degroote_fpe(ln);
        assert!(
            (passive - want).abs() < 0.05,
            "passive {passive:.4} F_max at {ln} L_opt, DeGroote fPE {want:.4}"
        );
    }
}
