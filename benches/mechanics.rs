//! Steps per second of the mechanics: the bundled soleus at 1 ms steps with everything on
//! (volume preservation, matrix, aponeurosis, Hill fibres, activation dynamics), the same in
//! the legacy link configuration (`MechanicsConfig::legacy`), and scaling with lattice size on
//! a pennate block.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use myolattice::mechanics::{MechanicsConfig, Muscle};
use myolattice::model::MuscleModel;
use myolattice::spline::BSplineSolid;
use nalgebra::Vector3;

fn soleus(c: &mut Criterion) {
    let mut m = Muscle::bundled_soleus();
    m.set_excitation(1.0);
    for _ in 0..300 {
        m.step().unwrap(); // settle into the contracted state
    }
    let mut g = c.benchmark_group("mechanics");
    g.throughput(Throughput::Elements(1));
    g.bench_function("soleus_step_1ms_full_activation", |b| {
        b.iter(|| {
            m.step().unwrap();
        })
    });
    // the same with the cells' exact bulk tangent in a 3n x 3n sparse step matrix
    // (`integrator.tangent: exact_cells`), measured in the same run
    let mut cfg = MechanicsConfig::default();
    cfg.integrator.tangent = myolattice::mechanics::StepTangent::ExactCells;
    let mut m = Muscle::new(&MuscleModel::bundled_soleus(), &cfg).unwrap();
    m.set_excitation(1.0);
    for _ in 0..300 {
        m.step().unwrap();
    }
    g.bench_function("soleus_step_1ms_full_activation_exact_cells", |b| {
        b.iter(|| {
            m.step().unwrap();
        })
    });
    // the legacy configuration without the cells' local volume term: what that term costs per
    // step (the soft default matrix needs it: without it the lattice inverts at full activation)
    let mut cfg = MechanicsConfig::legacy();
    cfg.tissue.bulk_modulus = 0.0;
    let mut m = Muscle::new(&MuscleModel::bundled_soleus(), &cfg).unwrap();
    m.set_excitation(1.0);
    for _ in 0..300 {
        m.step().unwrap();
    }
    g.bench_function("soleus_step_1ms_full_activation_no_cell_volume", |b| {
        b.iter(|| {
            m.step().unwrap();
        })
    });
    // the configuration before issue 17 (stiff tissue links, rigid origin face), measured in
    // the same run: the new default may cost at most 1.5x this
    let mut m = Muscle::new(&MuscleModel::bundled_soleus(), &MechanicsConfig::legacy()).unwrap();
    m.set_excitation(1.0);
    for _ in 0..300 {
        m.step().unwrap();
    }
    g.bench_function("soleus_step_1ms_full_activation_legacy_links", |b| {
        b.iter(|| {
            m.step().unwrap();
        })
    });
    g.finish();
}

fn scaling(c: &mut Criterion) {
    let mut g = c.benchmark_group("mechanics_scaling");
    g.throughput(Throughput::Elements(1));
    for size in [[4, 4, 6], [5, 5, 8], [6, 6, 10], [8, 8, 14]] {
        let solid = BSplineSolid::from_box(
            size,
            [3, 3, 3],
            Vector3::zeros(),
            Vector3::new(1.0, 1.0, 1.0),
        );
        let tilt = 30f64.to_radians();
        let solid = solid.map_points(|p| {
            Vector3::new(
                p.x * 0.018,
                p.y * 0.06,
                p.z * 0.25 + p.x * 0.018 / tilt.tan(),
            )
        });
        let model = MuscleModel::new("block", "posterior", solid);
        let mut cfg = MechanicsConfig::default();
        cfg.insertion.fixed_faces.clear();
        let mut m = Muscle::new(&model, &cfg).unwrap();
        m.set_excitation(0.5);
        let label = format!("{}x{}x{}", size[0], size[1], size[2]);
        g.bench_with_input(BenchmarkId::new("block_step", label), &size, |b, _| {
            b.iter(|| {
                m.step().unwrap();
            })
        });
    }
    g.finish();
}

criterion_group!(benches, soleus, scaling);
criterion_main!(benches);
