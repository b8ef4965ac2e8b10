//! Issue 3 points 2–4: CVSF interpolation and smoothness, fit error under
//! refinement, streamlines, arc length, pennation and Sobol seeds.

use myolattice::architecture::synthetic::{DigitiseOptions, PennateMuscle};
use myolattice::architecture::{
    fibre_length, fit_fibre_set, pennation, sobol_seeds, streamline, Cvsf, FibreEnd,
    ParametricVolume,
};
use myolattice::spline::{BSplineSolid, KnotVector};
use nalgebra::{Matrix3, Vector3};

fn clean_set() -> myolattice::architecture::FibreSet {
    PennateMuscle::default().digitise(&DigitiseOptions {
        noise_sd: 0.0,
        ..Default::default()
    })
}

#[test]
fn cvsf_interpolates_every_digitised_point() {
    for noise in [0.0, 0.0002] {
        let set = PennateMuscle::default().digitise(&DigitiseOptions {
            noise_sd: noise,
            ..Default::default()
        });
        let cvsf = Cvsf::new(&set).unwrap();
        let pts = cvsf.digitised_points(&set);
        assert_eq!(pts.len(), set.point_count());
        let worst = pts
            .iter()
            .map(|d| (cvsf.point(d.params[0], d.params[1], d.params[2]) - d.point).norm())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-9,
            "noise {noise}: CVSF misses a digitised point by {worst} m"
        );
        // ends of every fibre at ũ = 0 and 1
        assert!(pts.iter().all(|d| (0.0..=1.0).contains(&d.params[0])));
    }
}

#[test]
fn cvsf_is_c1() {
    // Finite-difference Jacobian agrees with the analytic one, and the Jacobian is
    // continuous across the digitised nodes (no jumps between neighbouring samples).
    let set = PennateMuscle::default().digitise(&Default::default());
    let cvsf = Cvsf::new(&set).unwrap();
    let h = 1e-6;
    for &(u, v, w) in &[(0.3, 0.4, 0.55), (0.05, 0.93, 0.12), (0.77, 0.21, 0.8)] {
        let (_, j) = cvsf.point_jacobian(u, v, w);
        let fd = Matrix3::from_columns(&[
            (cvsf.point(u + h, v, w) - cvsf.point(u - h, v, w)) / (2.0 * h),
            (cvsf.point(u, v + h, w) - cvsf.point(u, v - h, w)) / (2.0 * h),
            (cvsf.point(u, v, w + h) - cvsf.point(u, v, w - h)) / (2.0 * h),
        ]);
        assert!(
            (j - fd).norm() < 1e-5 * j.norm(),
            "at ({u},{v},{w}): {j} vs {fd}"
        );
    }
    // Sweep each direction: the largest change of J between neighbouring samples
    // halves when the step halves (a jump in J, i.e. a C¹ break, would not).
    let sweep = |dir: usize, n: usize| {
        let mut prev: Option<Matrix3<f64>> = None;
        let mut worst = 0.0f64;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let p = [[t, 0.37, 0.61], [0.42, t, 0.61], [0.42, 0.37, t]][dir];
            let j = cvsf.point_jacobian(p[0], p[1], p[2]).1;
            if let Some(q) = prev {
                worst = worst.max((j - q).norm() / j.norm());
            }
            prev = Some(j);
        }
        worst
    };
    for dir in 0..3 {
        let (a, b) = (sweep(dir, 2000), sweep(dir, 4000));
        assert!(
            b < 0.6 * a,
            "direction {dir}: Jacobian jump does not shrink ({a} -> {b})"
        );
    }
}

#[test]
fn fit_error_falls_with_lattice_refinement() {
    let set = clean_set();
    let mut rms = Vec::new();
    for n in [4usize, 6, 9, 14] {
        let fit = fit_fibre_set(&set, [n, n, n], [3, 3, 3]).unwrap();
        eprintln!(
            "lattice {n}^3: rms {:.3e} m, max {:.3e} m",
            fit.residual.rms, fit.residual.max
        );
        assert!(fit.residual.max >= fit.residual.rms);
        rms.push(fit.residual.rms);
    }
    for w in rms.windows(2) {
        assert!(w[1] < 0.6 * w[0], "no convergence: {rms:?}");
    }
    assert!(rms[3] < 2e-6, "{rms:?}");
}

#[test]
fn fitted_faces_u0_u1_are_fibre_ends() {
    let m = PennateMuscle::default();
    let set = clean_set();
    let fit = fit_fibre_set(&set, [6, 6, 8], [3, 3, 3]).unwrap();
    // every fibre starts on the deep aponeurosis y = 0
    for s in sobol_seeds(50) {
        let p0 = fit.solid.eval(0.0, s[0], s[1]);
        assert!(p0.y.abs() < 2e-5, "start off the deep aponeurosis: {p0}");
        let line = streamline(&fit.solid, s[0], s[1], 11);
        assert_eq!(line.len(), 11);
        assert_eq!(line[0], p0);
        assert_eq!(line[10], fit.solid.eval(1.0, s[0], s[1]));
    }
    assert!(fit.solid.orientation() > 0.0);
    let _ = m;
}

/// An affinely sheared block: fibres of length `l` at angle `alpha` to both faces.
fn sheared_block(alpha: f64, l: f64) -> BSplineSolid {
    let b = BSplineSolid::from_box(
        [4, 5, 3],
        [3, 3, 2],
        Vector3::zeros(),
        Vector3::new(1.0, 1.0, 1.0),
    );
    let a = Matrix3::from_columns(&[
        Vector3::new(l * alpha.cos(), l * alpha.sin(), 0.0),
        Vector3::new(0.03, 0.0, 0.0),
        Vector3::new(0.0, 0.0, 0.02),
    ]);
    b.map_points(|p| a * p)
}

#[test]
fn pennation_and_length_of_sheared_block_are_exact() {
    for deg in [5.0f64, 27.5, 60.0, 89.0] {
        let alpha = deg.to_radians();
        let solid = sheared_block(alpha, 0.04);
        for s in sobol_seeds(20) {
            let ps = pennation(&solid, s[0], s[1], FibreEnd::Start).unwrap();
            let pe = pennation(&solid, s[0], s[1], FibreEnd::End).unwrap();
            assert!(
                (ps - alpha).abs() < 1e-12 && (pe - alpha).abs() < 1e-12,
                "{deg}: {ps} {pe}"
            );
            assert!((fibre_length(&solid, s[0], s[1]) - 0.04).abs() < 1e-14);
        }
    }
}

#[test]
fn arc_length_meets_1e9_relative() {
    // u-curves are curved cubics (non-uniform knots): compare against an
    // independent composite Simpson rule on 400 000 panels.
    let ku =
        KnotVector::try_new(vec![0.0, 0.0, 0.0, 0.0, 0.2, 0.7, 1.0, 1.0, 1.0, 1.0], 3).unwrap();
    let kv = KnotVector::uniform(3, 2);
    let kw = KnotVector::uniform(2, 1);
    let mut pts = Vec::new();
    for k in 0..2 {
        for j in 0..3 {
            for i in 0..6 {
                let t = i as f64;
                pts.push(Vector3::new(
                    0.01 * t + 0.002 * j as f64,
                    0.004 * (t * 1.3).sin() + 0.01 * j as f64,
                    0.003 * (t * t * 0.2) + 0.01 * k as f64,
                ));
            }
        }
    }
    let solid = BSplineSolid::new([ku, kv, kw], pts);
    for &(v, w) in &[(0.3, 0.4), (0.9, 0.1)] {
        let got = fibre_length(&solid, v, w);
        let n = 400_000;
        let h = 1.0 / n as f64;
        let speed = |u: f64| solid.eval_jacobian(u, v, w).1.column(0).norm();
        let mut s = speed(0.0) + speed(1.0);
        for i in 1..n {
            s += speed(i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        let reference = s * h / 3.0;
        let rel = (got - reference).abs() / reference;
        assert!(rel < 1e-9, "relative error {rel:e} ({got} vs {reference})");
    }
}

#[test]
fn sobol_seeds_known_values_and_interior() {
    let s = sobol_seeds(7);
    let expected = [
        [0.5, 0.5],
        [0.75, 0.25],
        [0.25, 0.75],
        [0.375, 0.375],
        [0.875, 0.875],
        [0.625, 0.125],
        [0.125, 0.625],
    ];
    assert_eq!(s, expected);
    for n in [1usize, 2, 13, 1000, 4097] {
        let s = sobol_seeds(n);
        assert_eq!(s.len(), n);
        assert!(s.iter().all(|p| p.iter().all(|&x| x > 0.0 && x < 1.0)));
    }
    // low discrepancy: each quarter of the square gets a quarter of 1024 points ± 1
    let s = sobol_seeds(1023);
    for (qa, qb) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
        let c = s
            .iter()
            .filter(|p| ((p[0] >= 0.5) as usize, (p[1] >= 0.5) as usize) == (qa, qb))
            .count();
        assert!((255..=256).contains(&c), "{c}");
    }
}

#[test]
fn cvsf_and_fit_agree_on_measures() {
    let set = clean_set();
    let cvsf = Cvsf::new(&set).unwrap();
    let fit = fit_fibre_set(&set, [8, 8, 10], [3, 3, 3]).unwrap();
    for s in sobol_seeds(16) {
        let lc = fibre_length(&cvsf, s[0], s[1]);
        let lf = fibre_length(&fit.solid, s[0], s[1]);
        assert!((lc - lf).abs() < 1e-3 * lc, "{lc} vs {lf}");
        let pc = pennation(&cvsf, s[0], s[1], FibreEnd::Start).unwrap();
        let pf = pennation(&fit.solid, s[0], s[1], FibreEnd::Start).unwrap();
        assert!(
            (pc - pf).abs() < 0.3f64.to_radians(),
            "{} vs {}",
            pc.to_degrees(),
            pf.to_degrees()
        );
    }
}
