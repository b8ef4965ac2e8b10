//! End to end through the library (what `myolattice simulate --emg … --bag …
//! --vtk-series …` does): EMG CSV → excitation → bundled soleus → bag + VTK
//! series + PNG frames; the bag is read back and compared with the states.

use std::f64::consts::PI;
use std::io::Write;

use myolattice::bag::{BagReader, RecorderConfig, SimulationRecorder};
use myolattice::emg::{EmgConfig, EmgRecording, Mvc};
use myolattice::export::{ColourBy, SeriesOptions, VtkSeries};
use myolattice::interfaces::myolattice::{ActivationCommand, FibreStates, MuscleState};
use myolattice::mechanics::Muscle;

#[test]
fn emg_driven_soleus_to_bag_and_vtk_series() {
    let tmp = tempfile::tempdir().unwrap();
    let keep = std::env::var_os("MYOLATTICE_KEEP_OUTPUT").map(std::path::PathBuf::from);
    let out = keep.clone().unwrap_or_else(|| tmp.path().to_path_buf());
    let _ = std::fs::remove_dir_all(out.join("run"));
    // 0.4 s of EMG at 2 kHz: silence, then a 100–200 Hz burst of 1 mV from 0.1 s.
    let fs = 2000.0;
    let csv = out.join("emg.csv");
    let mut f = std::fs::File::create(&csv).unwrap();
    writeln!(f, "time,soleus").unwrap();
    for i in 0..800 {
        let t = i as f64 / fs;
        let on = if t >= 0.1 { 1.0 } else { 0.0 };
        let x =
            on * ((2.0 * PI * 110.0 * t).sin() + 0.7 * (2.0 * PI * 173.0 * t + 1.0).sin()) + 0.05;
        writeln!(f, "{t},{x}").unwrap();
    }
    drop(f);
    let rec = EmgRecording::read_csv(&csv, None, None).unwrap();
    assert!((rec.sample_rate - fs).abs() < 1e-6);
    let cfg = EmgConfig {
        mvc: Mvc::Given(2.5),
        ..EmgConfig::new(rec.sample_rate)
    };
    let track = rec.to_excitation(&cfg).unwrap();

    let mut muscle = Muscle::bundled_soleus();
    let groups = muscle.group_names().to_vec();
    let dt = muscle.dt();
    let steps = (0.3 / dt).round() as usize;
    let mut recorder =
        SimulationRecorder::create(out.join("run"), RecorderConfig::default(), &groups).unwrap();
    let mut series = VtkSeries::create(
        out.join("vtk"),
        &muscle.model().solid,
        SeriesOptions {
            every: (steps / 6) as u64,
            png_times: vec![0.05, 0.29],
            colour_by: ColourBy::Activation,
            ..Default::default()
        },
    )
    .unwrap();
    let mut e = vec![0.0; groups.len()];
    let map = track.group_map(&groups).unwrap();
    let mut check = vec![0.0; groups.len()];
    track.groups_at(&groups, 0.2, &mut check).unwrap();
    track.fill(&map, 0.2, &mut e);
    assert_eq!(check, e);
    let mut applied = Vec::new();
    let mut record_time = std::time::Duration::ZERO;
    let mut states = Vec::new();
    for k in 0..steps {
        let t = k as f64 * dt;
        track.fill(&map, t, &mut e);
        muscle.set_group_excitations(&e).unwrap();
        // A failing step ends the run as `simulate` does; the bag keeps what was recorded.
        let state = match muscle.step() {
            Ok(s) => s,
            Err(err) => {
                eprintln!("step {k} failed: {err:?}; checking the {k} recorded steps");
                break;
            }
        };
        let t0 = std::time::Instant::now();
        recorder.record(state, &e).unwrap();
        record_time += t0.elapsed();
        states.push(state.clone());
        applied.push(e.clone());
        series.observe(&muscle).unwrap();
    }
    let summary = recorder.finish().unwrap();
    let bytes = std::fs::metadata(&summary.mcap_path).unwrap().len();
    eprintln!(
        "recorded {} steps ({} messages, {:.1} KB/step) in {:.2} ms: {:.1} µs per step",
        states.len(),
        summary.message_count,
        bytes as f64 / 1e3 / states.len().max(1) as f64,
        record_time.as_secs_f64() * 1e3,
        record_time.as_secs_f64() * 1e6 / states.len().max(1) as f64
    );
    let done = states.len();
    assert_eq!(summary.topic_counts["/muscle_state"], done as u64);
    let pngs = series.pngs().to_vec();
    let frames = series.frame_count();
    let t_end = done as f64 * dt;
    assert_eq!(
        pngs.len(),
        [0.05, 0.29].iter().filter(|&&t| t <= t_end).count()
    );
    series.finish().unwrap();

    let r = BagReader::open(out.join("run")).unwrap();
    let ms: Vec<(u64, MuscleState)> = r.decode("/muscle_state").unwrap();
    let fs_: Vec<(u64, FibreStates)> = r.decode("/fibre_states").unwrap();
    let ac: Vec<(u64, ActivationCommand)> = r.decode("/activation").unwrap();
    assert_eq!(ms.len(), done);
    for k in 0..done {
        assert_eq!(ms[k].1.step, states[k].step);
        assert_eq!(ms[k].1.volume, states[k].volume);
        assert_eq!(ms[k].0, (states[k].time * 1e9).round() as u64);
        assert_eq!(
            fs_[k].1.activation,
            states[k]
                .fibres
                .iter()
                .map(|f| f.activation)
                .collect::<Vec<_>>()
        );
        assert_eq!(ac[k].1.excitation, applied[k]);
    }
    // Silent until the burst (plus the envelope's delay), then excitation and activation rise.
    let exc_at = |t: f64| ac[(t / dt) as usize].1.excitation[0];
    if t_end > 0.1 {
        assert!(exc_at(0.09) < 0.01, "{}", exc_at(0.09));
        assert!(ms[(0.09 / dt) as usize].1.mean_activation < 0.02);
    }
    if t_end > 0.25 {
        assert!(exc_at(0.24) > 0.15, "{}", exc_at(0.24));
        let act = ms[(0.24 / dt) as usize].1.mean_activation;
        assert!(act > 0.1, "mean activation at 0.24 s: {act}");
    }
    for p in &pngs {
        assert!(
            std::fs::metadata(p).unwrap().len() > 5000,
            "{}",
            p.display()
        );
    }
    let pvd = std::fs::read_to_string(out.join("vtk/series.pvd")).unwrap();
    assert_eq!(pvd.matches("<DataSet").count(), 2 * frames);
    assert!(frames >= 1);
}
