//! Runs the random analytic-muscle family of issue 13 through `fit_robust` and prints
//! the accuracy distribution (`cargo run --release --example fit_family -- N [SIZE] [DEGREE]`).
use myolattice::architecture::synthetic::{AnalyticMuscle, SplitMix64};
use myolattice::architecture::FitOptions;

fn quantiles(mut v: Vec<f64>) -> String {
    v.sort_by(f64::total_cmp);
    let q = |p: f64| v[((v.len() - 1) as f64 * p).round() as usize];
    format!(
        "median {:.4}, p95 {:.4}, p99 {:.4}, max {:.4}",
        q(0.5),
        q(0.95),
        q(0.99),
        q(1.0)
    )
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(200);
    let size: Vec<usize> = args
        .get(2)
        .map(|s| s.split('x').map(|p| p.parse().unwrap()).collect())
        .unwrap_or(vec![6, 6, 6]);
    let degree: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(3);
    let opts = FitOptions::default();
    let (mut len, mut st, mut en, mut vol) = (vec![], vec![], vec![], vec![]);
    let (mut fails, mut smoothed, mut approx, mut halves, mut bad) = (0, 0, 0, 0, 0);
    let t0 = std::time::Instant::now();
    for case in 0..n {
        let mut rng = SplitMix64::new(1000 + case as u64);
        let tc = std::time::Instant::now();
        let m = AnalyticMuscle::random(&mut rng);
        let r = m.fit_and_compare(case as u64, [size[0], size[1], size[2]], degree, &opts);
        if std::env::var("VERBOSE").is_ok() {
            eprintln!("case {case}: {:.2} s", tc.elapsed().as_secs_f64());
        }
        match r {
            Ok(errs) => {
                for e in errs {
                    halves += 1;
                    smoothed += e.smoothed as usize;
                    approx += e.approximating as usize;
                    let out = e.length.abs() > 0.02
                        || e.start_deg.abs() > 1.5
                        || e.end_deg.abs() > 1.5
                        || e.volume.abs() > 0.02;
                    if out {
                        bad += 1;
                        eprintln!(
                            "case {case}: out of tolerance: {e:?} (wedge {:.3}, noise {:.2} mm, bipennate {})",
                            m.wedge_ratio,
                            m.digitise[0].noise_sd * 1e3,
                            m.halves.len() == 2
                        );
                    }
                    len.push(e.length.abs() * 100.0);
                    st.push(e.start_deg.abs());
                    en.push(e.end_deg.abs());
                    vol.push(e.volume.abs() * 100.0);
                }
            }
            Err(e) => {
                fails += 1;
                eprintln!("case {case}: fit failed: {}", myolattice::error_chain(&e));
            }
        }
    }
    println!(
        "{n} muscles ({halves} halves) in {:.1} s: {fails} fits failed, {bad} halves out of tolerance; \
         smoothing CVSF in {smoothed}, approximating fit in {approx}",
        t0.elapsed().as_secs_f64()
    );
    println!("|mean length error| %: {}", quantiles(len));
    println!("|mean pennation error| at start deg: {}", quantiles(st));
    println!("|mean pennation error| at end deg: {}", quantiles(en));
    println!("|volume error| %: {}", quantiles(vol));
}
