//! Issue 3 point 7: fit and measure a digitized analytic pennate muscle with known answers.

use myolattice::architecture::synthetic::{shuffled_csv, DigitiseOptions, PennateMuscle};
use myolattice::architecture::{
    fit_fibre_set, measure_fibres, sobol_seeds, FibreSet, LengthUnit, ParametricVolume,
};

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn noisy_shuffled_digitisation_recovers_length_pennation_volume() {
    let muscle = PennateMuscle::default();
    let opts = DigitiseOptions::default();
    assert_eq!(opts.noise_sd, 0.0002);
    let set = muscle.digitise(&opts);
    // Irregular spacing: the gaps along a fibre really differ.
    let f = &set.layers[0].fibres[0].points;
    let gaps: Vec<f64> = f.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let (gmin, gmax) = gaps
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &g| (a.min(g), b.max(g)));
    assert!(gmax > 2.0 * gmin, "spacing not irregular: {gmin} .. {gmax}");
    // Round trip through shuffled CSV rows, in millimetres.
    let csv = shuffled_csv(std::slice::from_ref(&set), 99);
    let first_data = csv.lines().nth(1).unwrap();
    assert!(!first_data.starts_with("synthetic,0,0,0,"), "rows not shuffled");
    let mm: String = {
        let mut out = String::new();
        for (i, line) in csv.lines().enumerate() {
            if i == 0 {
                out += line;
            } else {
                let c: Vec<&str> = line.split(',').collect();
                let x: Vec<String> = c[4..]
                    .iter()
                    .map(|v| format!("{}", v.parse::<f64>().unwrap() * 1000.0))
                    .collect();
                out += &format!("{},{},{},{},{}", c[0], c[1], c[2], c[3], x.join(","));
            }
            out.push('\n');
        }
        out
    };
    let read = FibreSet::parse_csv(&mm, "synthetic.csv", LengthUnit::Millimetre).unwrap();
    assert_eq!(read.len(), 1);
    let read = &read[0];
    assert_eq!(read.fibre_count(), set.fibre_count());
    assert_eq!(read.point_count(), set.point_count());

    let fit = fit_fibre_set(read, [6, 6, 8], [3, 3, 3]).unwrap();
    eprintln!("fit residual {:?}", fit.residual);
    assert!(fit.residual.rms < 1e-3, "{:?}", fit.residual);

    let seeds = sobol_seeds(256);
    let m = measure_fibres(&fit.solid, &seeds).unwrap();
    let truth: Vec<(f64, f64, f64)> = seeds.iter().map(|s| muscle.truth_at(s[0], s[1])).collect();
    let (ml, tl) = (mean(m.iter().map(|f| f.length)), mean(truth.iter().map(|t| t.0)));
    let (ms, ts) = (
        mean(m.iter().map(|f| f.pennation_start.to_degrees())),
        mean(truth.iter().map(|t| t.1.to_degrees())),
    );
    let (me, te) = (
        mean(m.iter().map(|f| f.pennation_end.to_degrees())),
        mean(truth.iter().map(|t| t.2.to_degrees())),
    );
    let (vol, tv) = (fit.solid.volume(), muscle.volume());
    eprintln!("length {ml:.6} vs {tl:.6}; start {ms:.3} vs {ts:.3}; end {me:.3} vs {te:.3}; volume {vol:.4e} vs {tv:.4e}");
    assert!((ml - tl).abs() < 0.02 * tl);
    assert!((ms - ts).abs() < 1.5);
    assert!((me - te).abs() < 1.5);
    assert!((vol - tv).abs() < 0.02 * tv);
    // The truth really varies: both ends differ and lengths spread.
    assert!((ts - te).abs() > 3.0);
    let _ = fit.solid.point(0.5, 0.5, 0.5);
}
