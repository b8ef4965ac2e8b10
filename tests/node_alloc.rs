//! The node's per-step path allocates nothing after warm-up (counting global allocator),
//! including the steps that save the muscle's good state (every `SAVE_EVERY_STEPS`) and the
//! return to it after a fault:
//! excitations in, the real muscle's step, the fault policy's bookkeeping, the joint torques,
//! the reused output messages and the counters, at the default 1 kHz state rate with every
//! topic due. (The DDS write itself copies each message: ros2-client's `publish` takes it by
//! value. It is outside this path.)

use std::sync::atomic::Ordering;

use myolattice::interfaces::builtin_interfaces::Time;
use myolattice::ros::node::{FaultPolicy, MuscleCore, StepOutcome, SAVE_EVERY_STEPS};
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
    // allocations of the steps that save the good state (every SAVE_EVERY_STEPS), and of all others
    let (mut on_saves, mut others) = (0usize, 0usize);
    let mut run = |core: &mut MuscleCore, n: u64, count: bool| {
        let mut good = 0;
        for _ in 0..n {
            step += 1;
            let now = step as f64 * dt;
            ALLOCS.store(0, Ordering::Relaxed);
            COUNTING.store(count, Ordering::Relaxed);
            core.prepare(b.as_mut(), &s, now, now);
            let r = b.step();
            let stamp = Time::from_nanos((now * 1e9) as i64);
            let out = core.finish(b.as_mut(), r, step, stamp, &s, &policy, now);
            if let StepOutcome::Good(due) = out {
                core.stats.published.muscle_state += 1;
                if due.state && due.fibres && due.lattice {
                    good += 1;
                }
            }
            COUNTING.store(false, Ordering::Relaxed);
            let n = ALLOCS.load(Ordering::Relaxed);
            if step % SAVE_EVERY_STEPS == 0 {
                on_saves += n;
            } else {
                others += n;
            }
        }
        good
    };
    // warm-up: the messages get their sizes, the good state is saved once (step 100)
    assert_eq!(run(&mut core, 150, false), 150);
    // crosses two saves of the good state (steps 200, 300)
    assert_eq!(run(&mut core, 250, true), 250);
    assert_eq!(
        others, 0,
        "{others} allocations in the 248 node steps that do not save the good state"
    );
    // the saves refill a checkpoint made at start-up (Muscle::save_checkpoint)
    assert_eq!(
        on_saves, 0,
        "{on_saves} allocations in the 2 good-state saves"
    );
    assert_eq!(core.messages.state.step, 400);
    assert_eq!(
        core.messages.fibres.activation.len(),
        b.state().fibres.len()
    );
    assert_eq!(core.messages.torques.effort.len(), core.joint_names().len());
    assert_eq!(core.stats.published.muscle_state, 400);
    assert_eq!(core.stats.step_errors, 0);

    // Going back to the good state (what the fault policy does) allocates nothing either, and
    // lands on the state saved at step 400.
    let saved = b.state().clone();
    for _ in 0..7 {
        b.step().unwrap();
    }
    assert!(b.state().time > saved.time);
    ALLOCS.store(0, Ordering::Relaxed);
    COUNTING.store(true, Ordering::Relaxed);
    let restored = b.restore_good();
    COUNTING.store(false, Ordering::Relaxed);
    let n = ALLOCS.load(Ordering::Relaxed);
    assert!(restored);
    assert_eq!(n, 0, "{n} allocations going back to the good state");
    assert_eq!(b.state().time, saved.time);
    assert_eq!(b.state().force, saved.force);
    assert_eq!(b.state().fibres, saved.fibres);
}
