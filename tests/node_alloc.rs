//! The node's per-step path allocates nothing after warm-up (counting global allocator):
//! excitations in, the real muscle's step, the fault policy's bookkeeping, the joint torques,
//! the reused output messages and the counters, at the default 1 kHz state rate with every
//! topic due. (The DDS write itself copies each message: ros2-client's `publish` takes it by
//! value. It is outside this path.)

use std::sync::atomic::Ordering;

use myolattice::interfaces::builtin_interfaces::Time;
use myolattice::ros::node::{FaultPolicy, MuscleCore, StepOutcome};
use myolattice::ros::settings::Settings;
use myolattice::ros::{load_backend, BackendSpec};

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::{ALLOCS, COUNTING};

#[test]
fn per_step_path_allocates_nothing() {
    // the soleus with its ankle joint (shipped config): torques are on the path
    let config = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/soleus_ankle.yaml");
    let mut b = load_backend(&BackendSpec {
        config: Some(config),
        ..Default::default()
    })
    .unwrap();
    // every per-step topic due on every step, demo excitation on
    let s = Settings {
        demo: true,
        state_rate: 1000.0,
        fibre_rate: 1000.0,
        lattice_rate: 1000.0,
        ..Settings::default()
    };
    let dt = b.dt();
    let mut core = MuscleCore::new("soleus".into(), b.as_ref(), &s);
    assert!(
        !core.joint_names().is_empty(),
        "soleus_ankle.yaml names the ankle: torques are on the path"
    );
    let policy = FaultPolicy::new(s.max_consecutive_faults, dt);
    // a command, so the activation input holds its values too
    let groups = b.group_names().len();
    core.input
        .apply_values(0.0, &[], &vec![0.5; groups])
        .expect("one value per group");
    let mut step = 0u64;
    let mut run = |core: &mut MuscleCore, n: u64| {
        let mut good = 0;
        for _ in 0..n {
            step += 1;
            let now = step as f64 * dt;
            core.prepare(b.as_mut(), &s, now, now);
            let r = b.step();
            let stamp = Time::from_nanos((now * 1e9) as i64);
            if let StepOutcome::Good(due) =
                core.finish(b.as_mut(), r, step, stamp, &s, &policy, now)
            {
                assert!(due.state && due.fibres && due.lattice);
                core.stats.published.muscle_state += 1;
                good += 1;
            }
        }
        good
    };
    // warm-up: the messages get their sizes, the good state is saved once (step 100)
    assert_eq!(run(&mut core, 150), 150);
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    let good = run(&mut core, 250); // crosses two saves of the good state (steps 200, 300)
    COUNTING.store(false, Ordering::Relaxed);
    let n = ALLOCS.load(Ordering::Relaxed);
    assert_eq!(good, 250);
    assert_eq!(n, 0, "{n} allocations in 250 node steps");
    assert_eq!(core.messages.state.step, 400);
    assert_eq!(
        core.messages.fibres.activation.len(),
        b.state().fibres.len()
    );
    assert_eq!(core.messages.torques.effort.len(), core.joint_names().len());
    assert_eq!(core.stats.published.muscle_state, 400);
    assert_eq!(core.stats.step_errors, 0);
}
