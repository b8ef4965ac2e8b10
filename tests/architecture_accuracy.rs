//! Issue 3 point 7: fit and measure a digitized analytic pennate muscle with
//! known fibre lengths, pennation angles and volume (not the bundled one).
//!
//! The muscle (`architecture::synthetic::PennateMuscle`) is digitized with
//! irregular point spacing (1–5 mm), 0.2 mm Gaussian noise on every coordinate
//! and shuffled rows written in millimetres; it is then read back, fitted and
//! measured. Mean fibre length must be within 2 %, mean pennation at each end
//! within 1.5° and the volume within 2 % of the closed-form truth. Several
//! geometries (planar and bent, different angles and tapers) and noise seeds are
//! checked so that a lucky draw cannot pass.

use myolattice::architecture::synthetic::{shuffled_csv, DigitiseOptions, PennateMuscle};
use myolattice::architecture::{fit_fibre_set, measure_fibres, sobol_seeds, FibreSet, LengthUnit};

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = v.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// CSV text in metres → the same rows in millimetres.
fn to_mm(csv: &str) -> String {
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
}

struct Outcome {
    length: (f64, f64),
    start: (f64, f64),
    end: (f64, f64),
    volume: (f64, f64),
}

fn run(muscle: &PennateMuscle, seed: u64) -> Outcome {
    let opts = DigitiseOptions {
        seed,
        ..Default::default()
    };
    assert_eq!(opts.noise_sd, 0.0002);
    let set = muscle.digitise(&opts);
    // Irregular spacing: the gaps along a fibre really differ.
    let f = &set.layers[0].fibres[0].points;
    let gaps: Vec<f64> = f.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let (gmin, gmax) = gaps
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &g| (a.min(g), b.max(g)));
    assert!(gmax > 2.0 * gmin, "spacing not irregular: {gmin} .. {gmax}");
    // Shuffled rows, millimetres, read back through the CSV reader.
    let csv = to_mm(&shuffled_csv(std::slice::from_ref(&set), seed + 1000));
    let first_data = csv.lines().nth(1).unwrap();
    assert!(
        !first_data.starts_with("synthetic,0,0,0,"),
        "rows not shuffled"
    );
    let read = FibreSet::parse_csv(&csv, "synthetic.csv", LengthUnit::Millimetre).unwrap();
    assert_eq!(read.len(), 1);
    let read = &read[0];
    assert_eq!(read.fibre_count(), set.fibre_count());
    assert_eq!(read.point_count(), set.point_count());

    let fit = fit_fibre_set(read, [6, 6, 8], [3, 3, 3]).unwrap();
    assert!(fit.residual.rms < 1e-3, "{:?}", fit.residual);
    let seeds = sobol_seeds(256);
    let m = measure_fibres(&fit.solid, &seeds).unwrap();
    let truth: Vec<(f64, f64, f64)> = seeds.iter().map(|s| muscle.truth_at(s[0], s[1])).collect();
    Outcome {
        length: (
            mean(m.iter().map(|f| f.length)),
            mean(truth.iter().map(|t| t.0)),
        ),
        start: (
            mean(m.iter().map(|f| f.pennation_start.to_degrees())),
            mean(truth.iter().map(|t| t.1.to_degrees())),
        ),
        end: (
            mean(m.iter().map(|f| f.pennation_end.to_degrees())),
            mean(truth.iter().map(|t| t.2.to_degrees())),
        ),
        volume: (fit.solid.volume(), muscle.volume()),
    }
}

#[test]
fn noisy_shuffled_digitisation_recovers_length_pennation_volume() {
    let bent = PennateMuscle::default();
    let planar = PennateMuscle {
        bend_radius: f64::INFINITY,
        alpha: 18f64.to_radians(),
        slope: 0.05,
        ..Default::default()
    };
    let steep = PennateMuscle {
        alpha: 35f64.to_radians(),
        slope: 0.2,
        bend_radius: 0.06,
        ..Default::default()
    };
    let mut worst = [0.0f64; 4];
    for (name, muscle) in [("bent", bent), ("planar", planar), ("steep", steep)] {
        for seed in [7u64, 8, 9] {
            let o = run(&muscle, seed);
            let e = [
                (o.length.0 - o.length.1).abs() / o.length.1,
                (o.start.0 - o.start.1).abs(),
                (o.end.0 - o.end.1).abs(),
                (o.volume.0 - o.volume.1).abs() / o.volume.1,
            ];
            eprintln!(
                "{name} seed {seed}: length {:.3} vs {:.3} mm ({:.2} %), U0 {:.2} vs {:.2}°, U1 {:.2} vs {:.2}°, volume {:.3} vs {:.3} cm3 ({:.2} %)",
                o.length.0 * 1e3, o.length.1 * 1e3, e[0] * 100.0,
                o.start.0, o.start.1, o.end.0, o.end.1,
                o.volume.0 * 1e6, o.volume.1 * 1e6, e[3] * 100.0
            );
            assert!(
                e[0] < 0.02,
                "{name}/{seed}: mean length off by {:.2} %",
                e[0] * 100.0
            );
            assert!(
                e[1] < 1.5,
                "{name}/{seed}: mean pennation at U0 off by {:.2}°",
                e[1]
            );
            assert!(
                e[2] < 1.5,
                "{name}/{seed}: mean pennation at U1 off by {:.2}°",
                e[2]
            );
            assert!(
                e[3] < 0.02,
                "{name}/{seed}: volume off by {:.2} %",
                e[3] * 100.0
            );
            // The truth is not trivial: the two ends differ.
            assert!((o.start.1 - o.end.1).abs() > 1.0);
            for k in 0..4 {
                worst[k] = worst[k].max(e[k]);
            }
        }
    }
    eprintln!(
        "worst: length {:.2} %, U0 {:.2}°, U1 {:.2}°, volume {:.2} %",
        worst[0] * 100.0,
        worst[1],
        worst[2],
        worst[3] * 100.0
    );
}
