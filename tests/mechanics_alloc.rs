//! `Muscle::step` allocates nothing (counting global allocator), in every insertion mode,
//! and neither do the readers a node calls each step (state, tension, thickness).

use std::sync::atomic::Ordering;

use myolattice::mechanics::{InsertionMode, MechanicsConfig, Muscle, StepTangent};
use myolattice::model::MuscleModel;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{ALLOCS, COUNTING};

/// The count is process-wide: the tests of this file take turns.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn stepping_allocates_nothing() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let model = MuscleModel::bundled_soleus();
    for (mode, tangent) in [
        (InsertionMode::Isometric, StepTangent::Bound),
        (InsertionMode::Prescribed, StepTangent::Bound),
        (InsertionMode::Tendon, StepTangent::Bound),
        // the exact tangent refactorises into preallocated storage as the cells turn
        (InsertionMode::Isometric, StepTangent::ExactCells),
        (InsertionMode::Prescribed, StepTangent::ExactCells),
        (InsertionMode::Tendon, StepTangent::ExactCells),
    ] {
        let mut cfg = MechanicsConfig::default();
        cfg.insertion.mode = mode;
        cfg.integrator.tangent = tangent;
        cfg.insertion.trajectory = vec![[0.0, 0.0], [0.05, 0.003]];
        let mut m = Muscle::new(&model, &cfg).unwrap();
        m.step().unwrap(); // first step outside the count
        ALLOCS.store(0, Ordering::Relaxed);
        COUNTING.store(true, Ordering::Relaxed);
        let mut sink = 0.0;
        // the exact tangent refactorises a few times on the way from rest to MVC: count
        // through one
        let exact = tangent == StepTangent::ExactCells;
        let steps = if exact { 400 } else { 60 };
        for i in 0..steps {
            m.set_excitation(if exact || (i / 20) % 2 == 0 { 1.0 } else { 0.0 });
            let s = m.step().unwrap();
            sink += s.force.norm();
            sink += m.tension() + m.thickness();
        }
        COUNTING.store(false, Ordering::Relaxed);
        let n = ALLOCS.load(Ordering::Relaxed);
        assert!(sink.is_finite());
        assert_eq!(
            n, 0,
            "{mode:?} {tangent:?}: {n} allocations in {steps} steps"
        );
        if tangent == StepTangent::ExactCells {
            // the count covered refactorisations, not only steady steps
            assert!(
                m.tangent_refactorisations() > 0,
                "{mode:?}: never refactorised"
            );
        }
    }
}

/// Saving into a checkpoint and going back to it allocate nothing, and going back gives the
/// saved state bit for bit: the steps after it repeat exactly.
#[test]
fn checkpoints_allocate_nothing_and_restore_exactly() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let model = MuscleModel::bundled_soleus();
    let mut cfg = MechanicsConfig::default();
    cfg.insertion.mode = InsertionMode::Prescribed;
    cfg.insertion.trajectory = vec![[0.0, 0.0], [0.05, 0.003]];
    let mut m = Muscle::new(&model, &cfg).unwrap();
    let mut good = m.checkpoint();
    m.set_excitation(1.0);
    for _ in 0..10 {
        m.step().unwrap();
    }
    m.set_muscle_tendon_length(m.rest_muscle_tendon_length() + 0.002);
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    m.save_checkpoint(&mut good).unwrap();
    COUNTING.store(false, Ordering::Relaxed);
    assert_eq!(ALLOCS.load(Ordering::Relaxed), 0, "saving allocated");
    let mut first = Vec::new();
    for i in 0..15 {
        m.set_excitation(if i < 7 { 1.0 } else { 0.2 });
        first.push(m.step().unwrap().clone());
    }
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    m.restore_checkpoint(&good).unwrap();
    COUNTING.store(false, Ordering::Relaxed);
    assert_eq!(ALLOCS.load(Ordering::Relaxed), 0, "restoring allocated");
    for (i, want) in first.iter().enumerate() {
        m.set_excitation(if i < 7 { 1.0 } else { 0.2 });
        let got = m.step().unwrap();
        assert_eq!(got, want, "step {i} after the restore differs");
    }
    // a checkpoint of another muscle is refused by name, and changes nothing
    let block = myolattice::spline::BSplineSolid::from_box(
        [4, 4, 5],
        [3, 3, 3],
        nalgebra::Vector3::zeros(),
        nalgebra::Vector3::new(0.02, 0.04, 0.08),
    );
    let other = Muscle::new(
        &MuscleModel::new("block", "posterior", block),
        &MechanicsConfig::default(),
    )
    .unwrap();
    let before = m.state().clone();
    let e = m.restore_checkpoint(&other.checkpoint()).unwrap_err();
    assert!(e.to_string().contains("checkpoint"), "{e}");
    assert_eq!(m.state(), &before);
}
