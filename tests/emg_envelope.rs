//! EMG → excitation on a synthetic burst: envelope delay and level, and a
//! cross-check of coefficients and outputs against scipy.signal when a Python
//! with scipy is available (MYOLATTICE_PYTHON, else .venv/bin/python).

#[path = "support/require.rs"]
mod require;

use std::f64::consts::PI;
use std::io::Write;

use myolattice::emg::filter::{Kind, Sos};
use myolattice::emg::{process_offline, EmgConfig, EmgProcessor, EmgRecording, Mvc};

/// Counts allocations per thread, to check that processing a sample allocates nothing.
struct Counting;
thread_local! {
    static ALLOCS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}
unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: std::alloc::Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn streaming_processing_does_not_allocate() {
    let cfg = EmgConfig {
        mvc: Mvc::Given(0.5),
        bandlimit_hz: Some(450.0),
        ..EmgConfig::new(2000.0)
    };
    let mut p = EmgProcessor::new(&cfg).unwrap();
    let x = carrier(20_000, 2000.0, 7);
    let mut acc = 0.0;
    let start = std::time::Instant::now();
    let before = ALLOCS.with(|c| c.get());
    for &v in &x {
        acc += p.process(v);
    }
    let after = ALLOCS.with(|c| c.get());
    let ns = start.elapsed().as_nanos() as f64 / x.len() as f64;
    eprintln!("EmgProcessor::process: {ns:.1} ns/sample (12 biquad sections), acc {acc:.3}");
    assert_eq!(after, before, "allocations while processing");
    assert!(acc.is_finite());
    // The counter works: building a processor allocates.
    let b = ALLOCS.with(|c| c.get());
    let _q = EmgProcessor::new(&cfg).unwrap();
    assert!(ALLOCS.with(|c| c.get()) > b);
}

/// Deterministic xorshift noise in [-1, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Band-limited noise (sum of 2000 sinusoids, 30–400 Hz, random phases) with unit
/// RMS, so it is close to Gaussian: E|x| = √(2/π).
fn carrier(n: usize, fs: f64, seed: u64) -> Vec<f64> {
    let mut rng = Rng(seed);
    let comps: Vec<(f64, f64)> = (0..2000)
        .map(|_| (30.0 + 370.0 * (0.5 + 0.5 * rng.next()), PI * rng.next()))
        .collect();
    let amp = (2.0 / comps.len() as f64).sqrt();
    (0..n)
        .map(|i| {
            let t = i as f64 / fs;
            comps
                .iter()
                .map(|(f, p)| amp * (2.0 * PI * f * t + p).sin())
                .sum()
        })
        .collect()
}

/// Known envelope: 0 until 1 s, raised-cosine rise over 0.4 s to 1, hold, fall at 5 s.
fn envelope(t: f64) -> f64 {
    let ramp = |x: f64| 0.5 - 0.5 * (PI * x.clamp(0.0, 1.0)).cos();
    ramp((t - 1.0) / 0.4) - ramp((t - 5.0) / 0.4)
}

#[test]
fn synthetic_burst_envelope_level_and_delay() {
    let fs = 2000.0;
    let n = (6.5 * fs) as usize;
    let c = carrier(n, fs, 0x9e3779b97f4a7c15);
    let amp = 0.8; // mV
    let emg: Vec<f64> = (0..n)
        .map(|i| amp * envelope(i as f64 / fs) * c[i] + 0.3)
        .collect(); // + DC offset
    let mean_abs = (2.0 / PI).sqrt() * amp;
    let cfg = EmgConfig {
        mvc: Mvc::Given(mean_abs),
        ..EmgConfig::new(fs)
    };
    let mut p = EmgProcessor::new(&cfg).unwrap();
    let e: Vec<f64> = emg.iter().map(|&x| p.process(x)).collect();
    // Level: plateau (2.0–4.9 s) mean excitation ≈ 1 within 5 %; before the burst ≈ 0
    // once the high-pass has removed the 0.3 mV offset.
    let mean = |a: f64, b: f64| {
        let (i, j) = ((a * fs) as usize, (b * fs) as usize);
        e[i..j].iter().sum::<f64>() / (j - i) as f64
    };
    let plateau = mean(2.0, 4.9);
    assert!((plateau - 1.0).abs() < 0.05, "plateau {plateau}");
    let rest = mean(0.6, 0.95);
    assert!(rest < 0.01, "rest {rest}");
    let after = mean(6.2, 6.5);
    assert!(after < 0.03, "after {after}");
    assert!(e.iter().all(|x| (0.0..=1.0).contains(x)));
    // Delay: the shift d that best fits e(t) ≈ L·envelope(t − d) over the burst
    // (least squares, L fitted) equals the envelope filter's DC group delay
    // (analog 4th-order Butterworth: 2.613/ω_c = 69 ms at 6 Hz) within 10 ms.
    let fit = |d: f64| {
        let g: Vec<f64> = (0..n).map(|i| envelope(i as f64 / fs - d)).collect();
        let l = g.iter().zip(&e).map(|(a, b)| a * b).sum::<f64>()
            / g.iter().map(|a| a * a).sum::<f64>();
        (
            g.iter()
                .zip(&e)
                .map(|(a, b)| (b - l * a).powi(2))
                .sum::<f64>(),
            l,
        )
    };
    let (mut best, mut best_d, mut best_l) = (f64::INFINITY, 0.0, 0.0);
    for k in 0..400 {
        let d = k as f64 / fs;
        let (r, l) = fit(d);
        if r < best {
            (best, best_d, best_l) = (r, d, l);
        }
    }
    let expected = cfg.envelope_delay().unwrap();
    let analog = 2.0 * ((PI / 8.0).sin() + (3.0 * PI / 8.0).sin()) / (2.0 * PI * 6.0);
    assert!((expected - analog).abs() < 1e-3, "{expected} vs {analog}");
    eprintln!("plateau {plateau:.4}, fitted level {best_l:.4}, delay {best_d:.4} s (group delay {expected:.4} s)");
    assert!(
        (best_d - expected).abs() < 0.010,
        "delay {best_d} expected {expected}"
    );
    assert!((best_l - 1.0).abs() < 0.05, "level {best_l}");
    // Causal, and no start-up transient from the 0.3 mV offset: nothing moves
    // before the burst starts.
    let before = e[..(1.0 * fs) as usize].iter().cloned().fold(0.0, f64::max);
    assert!(before < 0.02, "before burst {before}");
    // Offline with the recording maximum peaks at exactly 1.
    let off = process_offline(&emg, &EmgConfig::new(fs)).unwrap();
    assert!((off.excitation.iter().cloned().fold(0.0, f64::max) - 1.0).abs() < 1e-12);
    assert!(
        off.mvc > mean_abs && off.mvc < 1.5 * mean_abs,
        "mvc {}",
        off.mvc
    );
    // Offline with a given MVC equals the streaming output sample for sample.
    let off = process_offline(&emg, &cfg).unwrap();
    assert_eq!(off.excitation, e);
}

#[test]
fn non_finite_samples_are_rejected_not_propagated() {
    let cfg = EmgConfig {
        mvc: Mvc::Given(1.0),
        ..EmgConfig::new(1000.0)
    };
    let mut p = EmgProcessor::new(&cfg).unwrap();
    for i in 0..1000 {
        let x = if i % 7 == 0 {
            f64::NAN
        } else if i % 11 == 0 {
            f64::INFINITY
        } else {
            0.1
        };
        let y = p.process(x);
        assert!(y.is_finite() && (0.0..=1.0).contains(&y));
    }
    assert_eq!(p.rejected(), 143 + 91 - 13);
    assert!(
        EmgProcessor::new(&EmgConfig::new(1000.0)).is_err(),
        "online needs a given MVC"
    );
    let bad = EmgConfig {
        envelope_hz: 600.0,
        ..EmgConfig::new(1000.0)
    };
    assert!(bad
        .validate()
        .unwrap_err()
        .to_string()
        .contains("envelope_hz"));
}

#[test]
fn csv_reading_names_rows_and_infers_rate() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("emg.csv");
    let mut f = std::fs::File::create(&p).unwrap();
    writeln!(f, "time,soleus_lat,soleus_med").unwrap();
    for i in 0..100 {
        writeln!(f, "{},{},{}", i as f64 / 500.0, (i as f64).sin(), 0.5).unwrap();
    }
    drop(f);
    let r = EmgRecording::read_csv(&p, None, None).unwrap();
    assert_eq!(r.names, vec!["soleus_lat", "soleus_med"]);
    assert!((r.sample_rate - 500.0).abs() < 1e-9);
    assert_eq!(r.channels[1].len(), 100);
    let r = EmgRecording::read_csv(&p, Some(1000.0), Some(&["soleus_med".to_string()])).unwrap();
    assert_eq!(r.channels.len(), 1);
    assert_eq!(r.sample_rate, 1000.0);
    let track = r.to_excitation(&EmgConfig::default()).unwrap();
    assert_eq!(
        track.group_map(&["a".into(), "b".into()]).unwrap(),
        vec![0, 0]
    );
    let err = EmgRecording::read_csv(&p, None, Some(&["nope".to_string()])).unwrap_err();
    assert!(err.to_string().contains("\"nope\""), "{err}");
    std::fs::write(&p, "t,a\n0,1\n0.001,x\n").unwrap();
    let err = EmgRecording::read_csv(&p, None, None)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("row 3") && err.contains("\"a\"") && err.contains("not a number"),
        "{err}"
    );
}

fn python() -> Option<std::path::PathBuf> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let cands = [
        std::env::var_os("MYOLATTICE_PYTHON").map(Into::into),
        Some(root.join(".venv/bin/python")),
    ];
    cands.into_iter().flatten().find(|p: &std::path::PathBuf| {
        p.exists()
            && std::process::Command::new(p)
                .args(["-c", "import scipy.signal"])
                .output()
                .is_ok_and(|o| o.status.success())
    })
}

#[test]
fn matches_scipy_butter_and_sosfilt() {
    let Some(py) = python() else {
        require::missing(
            "matches_scipy_butter_and_sosfilt",
            "no Python with scipy (set MYOLATTICE_PYTHON or create .venv)",
        );
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let fs = 1500.0;
    let n = 3000;
    let c = carrier(n, fs, 42);
    let x: Vec<f64> = (0..n)
        .map(|i| c[i] * envelope(i as f64 * 3.0 / n as f64 + 0.8) + 0.05)
        .collect();
    let input = dir.path().join("x.txt");
    std::fs::write(
        &input,
        x.iter().map(|v| format!("{v:e}\n")).collect::<String>(),
    )
    .unwrap();
    let script = r#"
import sys, json, numpy as np
from scipy import signal
fs = float(sys.argv[2]); x = np.loadtxt(sys.argv[1])
out = {}
for kind, btype in (("lp", "lowpass"), ("hp", "highpass")):
    for order in (1, 2, 3, 4, 6):
        for fc in (6.0, 25.0, 300.0):
            b, a = signal.butter(order, fc, btype=btype, fs=fs)
            out[f"{kind}{order}_{fc}"] = [list(b), list(a)]
hp = signal.butter(4, 20.0, "highpass", fs=fs, output="sos")
lp = signal.butter(4, 6.0, "lowpass", fs=fs, output="sos")
zi = signal.sosfilt_zi(hp) * x[0]
env = signal.sosfilt(lp, np.abs(signal.sosfilt(hp, x, zi=zi)[0]))
out["env"] = list(env)
print(json.dumps(out))
"#;
    let o = std::process::Command::new(&py)
        .args(["-c", script, input.to_str().unwrap(), &fs.to_string()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut worst: f64 = 0.0;
    for (kind, k) in [("lp", Kind::LowPass), ("hp", Kind::HighPass)] {
        for order in [1usize, 2, 3, 4, 6] {
            for fc in [6.0, 25.0, 300.0] {
                let key = format!("{kind}{order}_{fc:?}");
                let (b, a) = Sos::butterworth(k, order, fc, fs)
                    .unwrap()
                    .transfer_function();
                let sb: Vec<f64> = serde_json::from_value(v[&key][0].clone()).unwrap();
                let sa: Vec<f64> = serde_json::from_value(v[&key][1].clone()).unwrap();
                assert_eq!(b.len(), sb.len(), "{key}");
                let scale = sb.iter().chain(&sa).fold(0.0f64, |m, x| m.max(x.abs()));
                for (p, q) in b.iter().zip(&sb).chain(a.iter().zip(&sa)) {
                    worst = worst.max((p - q).abs() / scale);
                    assert!(
                        (p - q).abs() <= 1e-9 * scale,
                        "{key}: {b:?} {a:?} vs {sb:?} {sa:?}"
                    );
                }
            }
        }
    }
    let env: Vec<f64> = serde_json::from_value(v["env"].clone()).unwrap();
    let cfg = EmgConfig {
        mvc: Mvc::Given(1.0),
        ..EmgConfig::new(fs)
    };
    let mut p = EmgProcessor::new(&cfg).unwrap();
    let peak = env.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    for (i, (&xi, &ei)) in x.iter().zip(&env).enumerate() {
        let ours = p.process_envelope(xi);
        // ours is clipped at 0 (envelope of a magnitude); scipy's is not.
        assert!(
            (ours - ei.max(0.0)).abs() < 1e-9 * peak,
            "sample {i}: {ours} vs {ei}"
        );
    }
    eprintln!("worst relative coefficient difference vs scipy: {worst:e}");
}
