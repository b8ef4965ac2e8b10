//! `Muscle::step` allocates nothing (counting global allocator), in every insertion mode,
//! and neither do the readers a node calls each step (state, tension, thickness).

use std::sync::atomic::Ordering;

use myolattice::mechanics::{InsertionMode, MechanicsConfig, Muscle, StepTangent};
use myolattice::model::MuscleModel;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{ALLOCS, COUNTING};

#[test]
fn stepping_allocates_nothing() {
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
