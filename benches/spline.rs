//! Kernel throughput: points evaluated per second (with Jacobian) and volume + gradient
//! time for a cubic 6×6×10 lattice.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use myolattice::spline::{BSplineSolid, VolumeIntegrator};
use nalgebra::{Matrix3, Vector3};
use std::hint::black_box;

fn lattice() -> BSplineSolid {
    let b = BSplineSolid::from_box(
        [6, 6, 10],
        [3, 3, 3],
        Vector3::zeros(),
        Vector3::new(0.04, 0.06, 0.25),
    );
    b.map_points(|p| {
        p + Vector3::new(
            0.003 * (30.0 * p.z).sin(),
            0.002 * (50.0 * p.x).cos(),
            0.001 * (40.0 * p.y).sin(),
        )
    })
}

fn eval(c: &mut Criterion) {
    let solid = lattice();
    let n = 10_000;
    let params: Vec<[f64; 3]> = (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            [t, (t * 7.3).fract(), (t * 13.1).fract()]
        })
        .collect();
    let mut out = vec![(Vector3::zeros(), Matrix3::zeros()); n];
    let mut g = c.benchmark_group("eval");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function(
        BenchmarkId::new("point_and_jacobian", "cubic_6x6x10"),
        |b| b.iter(|| solid.eval_batch(black_box(&params), &mut out)),
    );
    g.bench_function(BenchmarkId::new("point", "cubic_6x6x10"), |b| {
        b.iter(|| {
            params
                .iter()
                .map(|p| solid.eval(p[0], p[1], p[2]).x)
                .sum::<f64>()
        })
    });
    g.finish();
}

fn volume(c: &mut Criterion) {
    let solid = lattice();
    let vi = VolumeIntegrator::new(&solid);
    let mut grad = vec![Vector3::zeros(); solid.points().len()];
    let mut g = c.benchmark_group("volume");
    g.bench_function("boundary_volume_and_gradient_cubic_6x6x10", |b| {
        b.iter(|| vi.volume_gradient(black_box(solid.points()), &mut grad))
    });
    g.bench_function("boundary_volume_only_cubic_6x6x10", |b| {
        b.iter(|| vi.volume(black_box(solid.points())))
    });
    g.bench_function("jacobian_volume_and_gradient_cubic_6x6x10", |b| {
        b.iter(|| vi.gradient_by_jacobian(black_box(solid.points()), &mut grad))
    });
    g.finish();
}

criterion_group!(benches, eval, volume);
criterion_main!(benches);
