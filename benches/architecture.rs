//! Fibre-architecture benchmarks on the bundled soleus (posterior region).
//!
//! * `architecture/cvsf_build`: CVSF of the 207-fibre, ~2 300-point posterior set.
//! * `architecture/fit_6x6x10`: CVSF + collocation fit + fit error at every point.
//! * `architecture/measure_fibre`: length (adaptive Gauss–Legendre, 1e-9) and both
//!   pennation angles of one fibre of the bundled model.
//! * `architecture/sobol_1000`: 1000 seeds.
//!
//! `cargo bench --bench architecture` (needs `[[bench]] name = "architecture" harness = false`).

use criterion::{criterion_group, criterion_main, Criterion};
use myolattice::architecture::{
    fit_fibre_set, measure_fibres, sobol_seeds, Cvsf, FibreSet, LengthUnit,
};
use myolattice::model::MuscleModel;

fn benches(c: &mut Criterion) {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/soleus_posterior_fibres.csv"
    );
    let set = FibreSet::read_csv(path, LengthUnit::Metre)
        .unwrap()
        .remove(0);
    let mut g = c.benchmark_group("architecture");
    g.sample_size(20);
    g.bench_function("cvsf_build", |b| b.iter(|| Cvsf::new(&set).unwrap()));
    g.bench_function("fit_6x6x10", |b| {
        b.iter(|| fit_fibre_set(&set, [6, 6, 10], [3, 3, 3]).unwrap())
    });
    let model = MuscleModel::bundled_soleus();
    let seeds = sobol_seeds(1);
    g.bench_function("measure_fibre", |b| {
        b.iter(|| measure_fibres(&model.solid, &seeds).unwrap())
    });
    g.bench_function("sobol_1000", |b| b.iter(|| sobol_seeds(1000)));
    g.finish();
}

criterion_group!(arch, benches);
criterion_main!(arch);
