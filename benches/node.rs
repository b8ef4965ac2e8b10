//! Per-step cost of the node's own work, without DDS: input handling, filling the
//! messages from a muscle state and CDR-serializing them (what RustDDS does before
//! sending). Needs `[[bench]] name = "node" harness = false` in Cargo.toml.
//! The DDS latency (activation in → next force out) and rates are measured by
//! tests/python/test_ros_latency.py.

use criterion::{criterion_group, criterion_main, Criterion};
use myolattice::interfaces::builtin_interfaces::Time;
use myolattice::interfaces::geometry_msgs::WrenchStamped;
use myolattice::interfaces::myolattice::{ControlLattice, FibreStates, MuscleState};
use myolattice::interfaces::visualization_msgs::MarkerArray;
use myolattice::model::MuscleModel;
use myolattice::ros::input::{ActivationInput, InputConfig};
use myolattice::ros::settings::Settings;
use myolattice::ros::{MuscleBackend, SyntheticMuscle};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut m = SyntheticMuscle::from_model(MuscleModel::bundled_soleus(), "bundled".into(), 1e-3);
    m.set_group_excitations(&[0.5, 0.5]).unwrap();
    for _ in 0..50 {
        m.step().unwrap();
    }
    let state = m.state().clone();
    let t = Time::from_secs_f64(12.5);
    let mut input = ActivationInput::new(m.group_names().to_vec(), InputConfig::default());
    let mut k = 0u64;
    c.bench_function("node/input_apply_and_tick", |b| {
        b.iter(|| {
            k += 1;
            let now = k as f64 * 1e-3;
            input.apply_values(now, &[], black_box(&[0.3])).unwrap();
            black_box(input.tick(now, 1e-3)[0])
        })
    });
    let mut ms = MuscleState::default();
    let mut ws = WrenchStamped::default();
    c.bench_function("node/fill_and_serialize_muscle_state+wrench", |b| {
        b.iter(|| {
            ms.fill_from(&state, t, "muscle");
            ws.fill_from(&state, t, "muscle");
            let a = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&ms).unwrap();
            let w = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&ws).unwrap();
            black_box(a.len() + w.len())
        })
    });
    let mut fs = FibreStates::default();
    let mut lat = ControlLattice::default();
    c.bench_function("node/fill_and_serialize_fibres+lattice", |b| {
        b.iter(|| {
            fs.fill_from(&state, t, "muscle");
            lat.fill_from(&state, t, "muscle");
            let a = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&fs).unwrap();
            let l = cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&lat).unwrap();
            black_box(a.len() + l.len())
        })
    });
    let settings = Settings::default();
    let mut markers = MarkerArray::default();
    let mut scratch = Vec::new();
    c.bench_function("node/build_and_serialize_markers", |b| {
        b.iter(|| {
            myolattice::ros::markers::build(&m, &settings, t, &mut markers, &mut scratch);
            black_box(
                cdr_encoding::to_vec::<_, byteorder::LittleEndian>(&markers)
                    .unwrap()
                    .len(),
            )
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
