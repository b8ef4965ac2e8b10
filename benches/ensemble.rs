//! Several soleus-sized muscles per node: the time of one 1 ms tick of N bundled soleus
//! muscles (tendon mode, one ankle joint each, full activation) on one and on two threads.
//!
//! A tick must finish in 1 ms for real time at 1 kHz, so the number of muscles that run in
//! real time is the largest N whose tick time stays under 1 ms (with margin for the node's
//! publishing). Read it off the `ensemble/tick/<threads>t/<N>` times.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use myolattice::mechanics::{JointConfig, MechanicsConfig, Muscle, MuscleEnsemble};
use myolattice::model::MuscleModel;

fn tendon_soleus() -> Muscle {
    let mut cfg = MechanicsConfig::default();
    cfg.insertion.mode = myolattice::mechanics::InsertionMode::Tendon;
    cfg.joints = vec![JointConfig {
        name: "ankle".into(),
        moment_arm: vec![0.05],
        reference_angle: 0.0,
        valid_range: None,
    }];
    Muscle::new(&MuscleModel::bundled_soleus(), &cfg).unwrap()
}

fn ensemble(c: &mut Criterion) {
    let template = {
        let mut m = tendon_soleus();
        m.set_excitation(1.0);
        for _ in 0..300 {
            m.step().unwrap(); // settle into the contracted state
        }
        m
    };
    let mut g = c.benchmark_group("ensemble");
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    for threads in [1usize, 2] {
        if threads > cores {
            eprintln!("skipping {threads} threads: only {cores} core(s)");
            continue;
        }
        for n in [1usize, 2, 4, 6, 8, 12] {
            let mut e = MuscleEnsemble::new(vec![template.clone(); n], threads).unwrap();
            let mut t = 0.0f64;
            g.throughput(Throughput::Elements(n as u64));
            g.bench_with_input(
                BenchmarkId::new(format!("tick/{threads}t"), n),
                &n,
                |b, _| {
                    b.iter(|| {
                        // a slowly moving joint, dorsiflexed (the muscle stretched; see
                        // docs/kinematics.md on shortening)
                        t += 1e-3;
                        for i in 0..n {
                            e.muscle_mut(i)
                                .set_joint_angles(&[-0.08 + 0.05 * (t * 6.0).sin()]);
                        }
                        for f in e.step() {
                            assert!(f.is_none());
                        }
                    })
                },
            );
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(4));
    targets = ensemble
}
criterion_main!(benches);
