//! `myolattice simulate`: run the mechanics offline and write CSV, plots and (optionally) a bag,
//! a VTK time series and PNG frames; `myolattice emg`: EMG CSV → envelope and excitation CSV.
use anyhow::{bail, Context, Result};
use clap::Args;
use myolattice::export::ColourBy;
use myolattice::mechanics::{MechanicsConfig, Muscle, MuscleState};
use myolattice::model::MuscleModel;
use myolattice::{bag, emg, export};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Arguments of `myolattice simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Model file (.yaml/.json); the bundled soleus when omitted.
    pub model: Option<PathBuf>,
    /// Excitation CSV: header `time` plus one column per excitation group (by name), or a single
    /// column `excitation` for all groups; values in [0,1], linearly interpolated in time.
    /// Exactly one input source is needed: --excitation, --constant, --input-bag, --emg or --emg-bag.
    #[arg(long)]
    pub excitation: Option<PathBuf>,
    /// Constant excitation in [0,1] for every group.
    #[arg(long)]
    pub constant: Option<f64>,
    /// Simulated duration (s).
    #[arg(long)]
    pub duration: f64,
    /// Mechanics configuration (YAML, see config/mechanics.yaml); defaults otherwise.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Output directory for CSV files and PNG plots.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Write the control points every N steps to lattice.csv (0 = never).
    #[arg(long, default_value_t = 10)]
    pub lattice_every: u64,
    /// Write the per-fibre rows every N steps to fibres.csv (0 = never; state.csv has a row
    /// every step regardless).
    #[arg(long, default_value_t = 1)]
    pub fibres_every: u64,
    /// Also record a rosbag2 (MCAP) bag with the node's topics into this directory.
    #[arg(long)]
    pub bag: Option<PathBuf>,
    /// Drive the model from activation commands in a rosbag2 (MCAP) bag (zero-order hold,
    /// t = 0 at the bag's first message).
    #[arg(long)]
    pub input_bag: Option<PathBuf>,
    /// Topic of --input-bag: myolattice/msg/ActivationCommand or std_msgs/msg/Float64MultiArray.
    #[arg(long, default_value = "/activation")]
    pub input_topic: String,
    /// Drive the model from raw EMG in a CSV (header row, one column per channel, optional
    /// `t`/`time`/`time_s` column): high-pass, rectification, envelope, MVC normalisation.
    #[arg(long)]
    pub emg: Option<PathBuf>,
    /// Drive the model from raw EMG in a bag topic (std_msgs/msg/Float64MultiArray blocks).
    #[arg(long)]
    pub emg_bag: Option<PathBuf>,
    /// Topic of --emg-bag.
    #[arg(long, default_value = "/emg")]
    pub emg_topic: String,
    /// EMG sample rate (Hz); from the time column (CSV) or the log times (bag) when omitted.
    #[arg(long)]
    pub emg_rate: Option<f64>,
    /// MVC envelope level in EMG units (excitation = envelope / MVC); the recording's maximum
    /// envelope when omitted.
    #[arg(long)]
    pub mvc: Option<f64>,
    /// Write a ParaView time series (series.pvd, frames/*.vtu, frames/*.vtp) into this directory.
    #[arg(long)]
    pub vtk_series: Option<PathBuf>,
    /// Write a VTK frame every N steps (with --vtk-series; 0 = PNG renders only).
    #[arg(long, default_value_t = 10)]
    pub vtk_every: u64,
    /// Times (s, comma separated) at which to render PNG frames into the --vtk-series directory.
    #[arg(long, value_delimiter = ',')]
    pub frames: Vec<f64>,
    /// Fibre quantity colouring the PNG frames: activation, pennation, excitation, length or
    /// active_force.
    #[arg(long, value_parser = parse_colour_by)]
    pub colour_by: Option<ColourBy>,
    /// Run even when the estimated output does not fit on the disk.
    #[arg(long)]
    pub force: bool,
}

/// Estimated bytes `simulate` writes: a generous per-step figure for each output (CSV rows
/// of about 20 characters per number, bag messages of 8 bytes per number plus headers).
fn estimate_output_bytes(a: &SimulateArgs, steps: u64, fibres: usize, points: usize) -> f64 {
    let steps = steps as f64 + 1.0;
    let (nf, np) = (fibres as f64, points as f64);
    let mut per_step = 16.0 * 20.0;
    if a.fibres_every > 0 {
        per_step += nf * 10.0 * 16.0 / a.fibres_every as f64;
    }
    if a.lattice_every > 0 {
        per_step += np * 8.0 * 14.0 / a.lattice_every as f64;
    }
    if a.bag.is_some() {
        per_step += nf * 8.0 * 8.0 + np * 3.0 * 8.0 + 512.0;
    }
    if a.vtk_series.is_some() && a.vtk_every > 0 {
        // lattice + sampled solid + fibre polylines, ASCII
        per_step += (np * 3.0 * 20.0 + 17.0f64.powi(3) * 4.0 * 20.0 + nf * 32.0 * 3.0 * 20.0)
            / a.vtk_every as f64;
    }
    per_step * steps
}

/// An output file whose write errors name it.
struct Named {
    w: std::io::BufWriter<std::fs::File>,
    path: PathBuf,
}

impl Named {
    fn err(&self, e: std::io::Error) -> std::io::Error {
        std::io::Error::new(e.kind(), format!("writing {}: {e}", self.path.display()))
    }
}

impl Write for Named {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.w.write(buf).map_err(|e| self.err(e))
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush().map_err(|e| self.err(e))
    }
}

fn parse_colour_by(s: &str) -> Result<ColourBy, String> {
    ColourBy::parse(s).ok_or_else(|| {
        format!("`{s}`: expected activation, pennation, excitation, length or active_force")
    })
}

/// Arguments of `myolattice emg`.
#[derive(Debug, Args)]
pub struct EmgArgs {
    /// EMG CSV: header row, one numeric column per channel, optional `t`/`time`/`time_s` column.
    pub input: PathBuf,
    /// Sample rate (Hz); from the time column when omitted.
    #[arg(long)]
    pub rate: Option<f64>,
    /// MVC envelope level in EMG units; the recording's maximum envelope when omitted.
    #[arg(long)]
    pub mvc: Option<f64>,
    /// High-pass cutoff (Hz).
    #[arg(long, default_value_t = 20.0)]
    pub highpass: f64,
    /// Envelope low-pass cutoff (Hz).
    #[arg(long, default_value_t = 6.0)]
    pub envelope: f64,
    /// Output CSV: `time`, then `<channel>_envelope` and `<channel>_excitation` per channel.
    #[arg(short, long)]
    pub output: PathBuf,
}

/// Runs `myolattice emg`: the same causal chain `simulate --emg` and the node use.
pub fn run_emg(a: EmgArgs) -> Result<()> {
    crate::limits::check_file(&a.input, "EMG CSV")?;
    let rec = emg::EmgRecording::read_csv(&a.input, a.rate, None)?;
    let mut cfg = emg::EmgConfig::new(rec.sample_rate);
    cfg.highpass_hz = a.highpass;
    cfg.envelope_hz = a.envelope;
    if let Some(m) = a.mvc {
        cfg.mvc = emg::Mvc::Given(m);
    }
    cfg.validate()?;
    let mvc = emg::write_excitation_csv(&rec, &cfg, &a.output)?;
    let delay = cfg.envelope_delay()?;
    println!(
        "{}: {} channel(s), {} samples at {} Hz; MVC {:?}; envelope delay {:.1} ms",
        a.output.display(),
        rec.names.len(),
        rec.channels.first().map_or(0, Vec::len),
        rec.sample_rate,
        mvc,
        delay * 1e3
    );
    Ok(())
}

/// Where the excitation comes from (exactly one per run).
enum Input<'a> {
    Schedule(Schedule),
    Replay(bag::replay::ActivationReplay<'a>),
    Emg(emg::ExcitationTrack, Vec<usize>),
}

fn emg_track(rec: emg::EmgRecording, mvc: Option<f64>) -> Result<emg::ExcitationTrack> {
    let mut cfg = emg::EmgConfig::new(rec.sample_rate);
    if let Some(m) = mvc {
        cfg.mvc = emg::Mvc::Given(m);
    }
    Ok(rec.to_excitation(&cfg)?)
}

/// Excitation schedule: times and one value per group at each time.
struct Schedule {
    times: Vec<f64>,
    values: Vec<Vec<f64>>,
}

impl Schedule {
    fn at(&self, t: f64, out: &mut [f64]) {
        let n = self.times.len();
        let i = self.times.partition_point(|&x| x <= t);
        if i == 0 {
            out.copy_from_slice(&self.values[0]);
        } else if i == n {
            out.copy_from_slice(&self.values[n - 1]);
        } else {
            let (t0, t1) = (self.times[i - 1], self.times[i]);
            let s = (t - t0) / (t1 - t0);
            for (g, o) in out.iter_mut().enumerate() {
                *o = self.values[i - 1][g] + s * (self.values[i][g] - self.values[i - 1][g]);
            }
        }
    }
}

fn read_schedule(path: &Path, groups: &[String]) -> Result<Schedule> {
    let (mut rdr, headers) = crate::limits::open_csv(path, "excitation CSV")?;
    let col = |name: &str| headers.iter().position(|h| h == name);
    let time_col =
        col("time").with_context(|| format!("{}: missing column `time`", path.display()))?;
    let cols: Vec<usize> = if let Some(c) = col("excitation") {
        vec![c; groups.len()]
    } else {
        groups
            .iter()
            .map(|g| {
                col(g).with_context(|| {
                    format!(
                        "{}: missing column `{g}` (give `excitation`, or one column per group: {})",
                        path.display(),
                        groups.join(", ")
                    )
                })
            })
            .collect::<Result<_>>()?
    };
    let mut s = Schedule {
        times: Vec::new(),
        values: Vec::new(),
    };
    for (r, rec) in rdr.records().enumerate() {
        let row = r + 2;
        let rec = rec.with_context(|| format!("{}: row {row}: malformed CSV", path.display()))?;
        let num = |c: usize, name: &str| -> Result<f64> {
            let text = rec.get(c).with_context(|| {
                format!("{}: row {row}: missing field `{name}`", path.display())
            })?;
            let v: f64 = text.parse().with_context(|| {
                format!(
                    "{}: row {row}, column `{name}`: `{text}` is not a number",
                    path.display()
                )
            })?;
            if !v.is_finite() {
                bail!(
                    "{}: row {row}, column `{name}`: {v} is not finite",
                    path.display()
                );
            }
            Ok(v)
        };
        let t = num(time_col, "time")?;
        if let Some(&last) = s.times.last() {
            if t <= last {
                bail!(
                    "{}: row {row}, column `time`: {t} is not after the previous row's {last}",
                    path.display()
                );
            }
        }
        let mut vals = Vec::with_capacity(groups.len());
        for (g, &c) in cols.iter().enumerate() {
            let name = headers.get(c).unwrap_or(&groups[g]);
            let v = num(c, name)?;
            if !(0.0..=1.0).contains(&v) {
                bail!(
                    "{}: row {row}, column `{name}`: excitation {v} is outside [0, 1]",
                    path.display()
                );
            }
            vals.push(v);
        }
        s.times.push(t);
        s.values.push(vals);
    }
    if s.times.is_empty() {
        bail!("{}: no data rows", path.display());
    }
    Ok(s)
}

fn mean(s: &MuscleState, f: impl Fn(&myolattice::mechanics::FibreState) -> f64) -> f64 {
    s.fibres.iter().map(f).sum::<f64>() / s.fibres.len().max(1) as f64
}

/// Runs `myolattice simulate`.
pub fn run(a: SimulateArgs) -> Result<()> {
    let output = a.output.clone();
    let r = run_inner(a);
    if let Err(e) = &r {
        let full = e
            .chain()
            .filter_map(|c| c.downcast_ref::<std::io::Error>())
            .any(|io| io.kind() == std::io::ErrorKind::StorageFull);
        if full {
            // a full disk: the partial CSVs of this run only keep it full
            let removed: Vec<String> = ["state.csv", "fibres.csv", "lattice.csv"]
                .iter()
                .map(|f| output.join(f))
                .filter(|p| std::fs::remove_file(p).is_ok())
                .map(|p| p.display().to_string())
                .collect();
            return Err(anyhow::anyhow!(
                "{e:#}; the disk is full: removed the partial outputs {}",
                removed.join(", ")
            ));
        }
    }
    r
}

fn run_inner(a: SimulateArgs) -> Result<()> {
    // Ctrl-C / SIGTERM set `stop`: the loop is left and every output closed; a second
    // signal while `stop` is already set exits at once.
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&stop))
            .context("cannot install signal handler")?;
        signal_hook::flag::register(sig, Arc::clone(&stop))
            .context("cannot install signal handler")?;
    }
    const SOURCES: &str =
        "--excitation FILE.csv, --constant A, --input-bag BAG, --emg FILE.csv or --emg-bag BAG";
    let given: Vec<&str> = [
        ("--excitation", a.excitation.is_some()),
        ("--constant", a.constant.is_some()),
        ("--input-bag", a.input_bag.is_some()),
        ("--emg", a.emg.is_some()),
        ("--emg-bag", a.emg_bag.is_some()),
    ]
    .iter()
    .filter(|(_, on)| *on)
    .map(|(name, _)| *name)
    .collect();
    match given.len() {
        0 => bail!("no input source: give exactly one of {SOURCES}"),
        1 => {}
        _ => bail!(
            "several input sources ({}): give exactly one of {SOURCES}",
            given.join(", ")
        ),
    }
    if a.emg.is_none() && a.emg_bag.is_none() && (a.emg_rate.is_some() || a.mvc.is_some()) {
        bail!("--emg-rate and --mvc apply only with --emg FILE.csv or --emg-bag BAG");
    }
    if a.vtk_series.is_none() && (!a.frames.is_empty() || a.colour_by.is_some()) {
        bail!("--frames and --colour-by need --vtk-series DIR");
    }
    if let Some(t) = a.frames.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
        bail!("--frames: {t} is not a time >= 0 s");
    }
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        bail!(
            "--duration must be a positive number of seconds, got {}",
            a.duration
        );
    }
    crate::limits::check_duration(a.duration)?;
    for (flag, p) in [("--emg", &a.emg), ("--excitation", &a.excitation)] {
        if let Some(p) = p {
            crate::limits::check_file(p, flag)?;
        }
    }
    let model = match &a.model {
        Some(p) => crate::limits::load_model(p)?,
        None => MuscleModel::bundled_soleus(),
    };
    let config = match &a.config {
        Some(p) => {
            let text = crate::limits::read_text(p, "mechanics config")?;
            MechanicsConfig::from_yaml_str(&text, &p.display().to_string())?
        }
        None => MechanicsConfig::default(),
    };
    let mut muscle = Muscle::new(&model, &config)?;
    let groups = muscle.group_names().to_vec();
    let input_track = match &a.input_bag {
        Some(p) => {
            let reader = bag::BagReader::open(p)
                .with_context(|| format!("cannot open input bag {}", p.display()))?;
            Some(bag::ActivationTrack::from_bag(
                &reader,
                &a.input_topic,
                bag::replay::TimeBase::BagStart,
            )?)
        }
        None => None,
    };
    let mut input = if let Some(track) = &input_track {
        Input::Replay(track.replay(&groups)?)
    } else if let Some(csv) = &a.emg {
        let track = emg_track(emg::EmgRecording::read_csv(csv, a.emg_rate, None)?, a.mvc)?;
        let map = track.group_map(&groups)?;
        Input::Emg(track, map)
    } else if let Some(p) = &a.emg_bag {
        let reader = bag::BagReader::open(p)
            .with_context(|| format!("cannot open EMG bag {}", p.display()))?;
        let track = emg_track(bag::emg_from_bag(&reader, &a.emg_topic, a.emg_rate)?, a.mvc)?;
        let map = track.group_map(&groups)?;
        Input::Emg(track, map)
    } else if let Some(p) = &a.excitation {
        Input::Schedule(read_schedule(p, &groups)?)
    } else {
        let c = a.constant.unwrap_or_default();
        if !(0.0..=1.0).contains(&c) {
            bail!("--constant must be in [0, 1], got {c}");
        }
        Input::Schedule(Schedule {
            times: vec![0.0],
            values: vec![vec![c; groups.len()]],
        })
    };
    std::fs::create_dir_all(&a.output)
        .with_context(|| format!("cannot create {}", a.output.display()))?;
    let steps = (a.duration / muscle.dt()).round() as u64;
    let estimate = estimate_output_bytes(
        &a,
        steps,
        muscle.state().fibres.len(),
        muscle.state().control_points.len(),
    );
    let mut dirs = vec![a.output.clone()];
    if let Some(b) = &a.bag {
        dirs.push(b.parent().map(Path::to_path_buf).unwrap_or_default());
    }
    // the tightest of the output directory and the bag's directory decides, and is named
    if let Some((free, dir)) = dirs
        .iter()
        .map(|d| {
            if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d.as_path()
            }
        })
        .filter_map(|d| crate::limits::free_bytes(d).map(|f| (f, d)))
        .min_by_key(|(f, _)| *f)
    {
        if estimate > free as f64 && !a.force {
            bail!(
                "simulate would write about {:.1} MB (to {}{}), but only {:.1} MB are free in {} (a shorter --duration, a larger --lattice-every, or --force to try anyway)",
                estimate / 1e6,
                a.output.display(),
                a.bag.as_ref().map(|b| format!(" and {}", b.display())).unwrap_or_default(),
                free as f64 / 1e6,
                dir.display()
            );
        }
    }
    // The bag before any output file: an unwritable bag path stops the run
    // before anything is written or overwritten.
    let mut recorder = match &a.bag {
        Some(dir) => Some(
            myolattice::bag::SimulationRecorder::create(
                dir,
                myolattice::bag::RecorderConfig::default(),
                &groups,
            )
            .map_err(|e| {
                anyhow::anyhow!(
                    "cannot create bag {}: {}",
                    dir.display(),
                    myolattice::error_chain(&e)
                )
            })?,
        ),
        None => None,
    };
    // The bag describes itself: one `model_info` at its start, the message the node
    // latches (every step is recorded, so the state rate is 1/dt; a bag has no markers).
    if let Some(r) = recorder.as_mut() {
        let source = a
            .model
            .as_ref()
            .map_or_else(|| "bundled:soleus".to_string(), |p| p.display().to_string());
        let info = myolattice::ros::model_info_of(&model, &muscle, source, 1.0 / muscle.dt(), 0.0);
        r.record_model_info(&info).map_err(|e| {
            anyhow::anyhow!(
                "cannot write model_info to the bag: {}",
                myolattice::error_chain(&e)
            )
        })?;
    }
    let create = |name: &str| -> Result<Named> {
        let p = a.output.join(name);
        Ok(Named {
            w: std::io::BufWriter::new(
                std::fs::File::create(&p)
                    .with_context(|| format!("cannot create {}", p.display()))?,
            ),
            path: p,
        })
    };
    let mut state_csv = create("state.csv")?;
    writeln!(
        state_csv,
        "time,force_x,force_y,force_z,force,muscle_tendon_length,volume,volume_error,kinetic_energy,potential_energy,mean_length,mean_velocity,mean_pennation_deg,mean_activation,total_active_force,total_passive_force"
    )?;
    let mut fibre_csv = create("fibres.csv")?;
    writeln!(fibre_csv, "time,fibre,group,length,velocity,pennation_deg,excitation,activation,active_force,passive_force")?;
    let mut lattice_csv = if a.lattice_every > 0 {
        let mut w = create("lattice.csv")?;
        writeln!(w, "time,index,i,j,k,x,y,z")?;
        Some(w)
    } else {
        None
    };
    let mut vtk_series = match &a.vtk_series {
        Some(dir) => {
            let options = export::SeriesOptions {
                every: a.vtk_every,
                png_times: a.frames.clone(),
                colour_by: a.colour_by.unwrap_or_default(),
                ..Default::default()
            };
            let mut s = export::VtkSeries::create(dir, &model.solid, options)?;
            s.observe(&muscle)?;
            Some(s)
        }
        None => None,
    };
    let progress = if std::io::stderr().is_terminal() {
        let pb = indicatif::ProgressBar::new(steps);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{wide_bar} {pos}/{len} steps ({percent}%) {elapsed_precise} ETA {eta}",
        ) {
            pb.set_style(style);
        }
        pb
    } else {
        indicatif::ProgressBar::hidden()
    };
    // Reserved up front so the loop does not reallocate (capped for very long runs).
    let mut series: [Vec<(f64, f64)>; 4] =
        std::array::from_fn(|_| Vec::with_capacity(steps.min(1 << 22) as usize));
    let mut exc = vec![0.0; groups.len()];
    let [nu, nv, _] = model.solid.size();
    let group_of: Vec<String> = (0..muscle.fibre_count())
        .map(|i| muscle.group_names()[muscle.fibre_group(i)].clone())
        .collect();
    let fibres_every = a.fibres_every;
    let mut row = crate::csv_row::Row::default();
    let mut write_step =
        |s: &MuscleState, state_csv: &mut dyn Write, fibre_csv: &mut dyn Write| -> Result<()> {
            row.f(s.time)
                .f(s.force.x)
                .f(s.force.y)
                .f(s.force.z)
                .f(s.force.norm())
                .f(s.muscle_tendon_length)
                .f(s.volume)
                .f(s.volume_error)
                .f(s.kinetic_energy)
                .f(s.potential_energy)
                .f(mean(s, |f| f.length))
                .f(mean(s, |f| f.velocity))
                .f(mean(s, |f| f.pennation).to_degrees())
                .f(mean(s, |f| f.activation))
                .f(s.fibres.iter().map(|f| f.active_force).sum::<f64>())
                .f(s.fibres.iter().map(|f| f.passive_force).sum::<f64>())
                .end(state_csv)?;
            if fibres_every > 0 && s.step % fibres_every == 0 {
                for (i, f) in s.fibres.iter().enumerate() {
                    row.f(s.time)
                        .u(i as u64)
                        .s(&group_of[i])
                        .f(f.length)
                        .f(f.velocity)
                        .f(f.pennation.to_degrees())
                        .f(f.excitation)
                        .f(f.activation)
                        .f(f.active_force)
                        .f(f.passive_force)
                        .end(fibre_csv)?;
                }
            }
            Ok(())
        };
    write_step(muscle.state(), &mut state_csv, &mut fibre_csv)?;
    let mut failure = None;
    let mut bag_failure = None;
    let mut interrupted = false;
    // wall time of the loop, and of the part of it spent writing outputs
    let started = std::time::Instant::now();
    let mut writing = std::time::Duration::ZERO;
    let mut lattice_row = crate::csv_row::Row::default();
    for _ in 0..steps {
        if stop.load(Ordering::Relaxed) {
            interrupted = true;
            break;
        }
        // The excitation of a step is the input at the step's start time.
        let t = muscle.state().time;
        match &mut input {
            Input::Schedule(s) => s.at(t, &mut exc),
            Input::Replay(r) => exc.copy_from_slice(r.advance(t)),
            Input::Emg(track, map) => track.fill(map, t, &mut exc),
        }
        muscle.set_group_excitations(&exc)?;
        if let Err(e) = muscle.step() {
            failure = Some(e);
            break;
        }
        let s = muscle.state();
        let write_start = std::time::Instant::now();
        write_step(s, &mut state_csv, &mut fibre_csv)?;
        if let Some(w) = lattice_csv.as_mut() {
            if s.step % a.lattice_every == 0 {
                for (idx, p) in s.control_points.iter().enumerate() {
                    lattice_row
                        .f(s.time)
                        .u(idx as u64)
                        .u((idx % nu) as u64)
                        .u(((idx / nu) % nv) as u64)
                        .u((idx / (nu * nv)) as u64)
                        .f(p.x)
                        .f(p.y)
                        .f(p.z)
                        .end(w)?;
                }
            }
        }
        if let Some(r) = recorder.as_mut() {
            if let Err(e) = r.record(s, &exc) {
                // The recorder has closed the bag at its last complete chunk;
                // the other outputs are finished below as after an interrupt.
                bag_failure = Some(e);
                break;
            }
        }
        if let Some(v) = vtk_series.as_mut() {
            v.observe(&muscle)?;
        }
        writing += write_start.elapsed();
        progress.inc(1);
        series[0].push((s.time, s.force.norm()));
        series[1].push((s.time, s.volume_error * 100.0));
        series[2].push((s.time, mean(s, |f| f.pennation).to_degrees()));
        series[3].push((s.time, mean(s, |f| f.length) * 1e3));
    }
    progress.finish_and_clear();
    let flush_start = std::time::Instant::now();
    state_csv.flush()?;
    fibre_csv.flush()?;
    if let Some(mut w) = lattice_csv {
        w.flush()?;
    }
    writing += flush_start.elapsed();
    let wall = started.elapsed().as_secs_f64();
    if let Some(r) = recorder {
        if bag_failure.is_none() {
            match r.finish() {
                Ok(summary) => eprintln!("bag: {} messages", summary.message_count),
                Err(e) => bag_failure = Some(e),
            }
        }
    }
    if let Some(v) = vtk_series {
        let pngs = v.pngs().to_vec();
        let frames = v.frame_count();
        let pvd = v.finish()?;
        eprintln!("vtk series: {} ({frames} frames)", pvd.display());
        for p in &pngs {
            eprintln!("frame: {}", p.display());
        }
        if pngs.len() < a.frames.len() {
            eprintln!(
                "warning: {} of the --frames times lie after the end of the run",
                a.frames.len() - pngs.len()
            );
        }
    }
    use myolattice::plot::{line_chart, Series};
    let plots = [
        ("force.png", "Muscle force at the insertion", "|F| (N)"),
        (
            "volume_error.png",
            "Relative volume error",
            "(V - V0)/V0 (%)",
        ),
        ("pennation.png", "Mean pennation angle", "pennation (deg)"),
        ("fibre_length.png", "Mean fibre length", "length (mm)"),
    ];
    for (k, (file, title, y)) in plots.iter().enumerate() {
        if !series[k].is_empty() {
            line_chart(
                a.output.join(file),
                title,
                "time (s)",
                y,
                &[Series {
                    name: title,
                    points: &series[k],
                }],
            )?;
        }
    }
    let s = muscle.state();
    println!(
        "simulated {:.3} s ({} steps): force {:.1} N, volume error {:.3e}, mean fibre length {:.2} mm, mean pennation {:.2} deg",
        s.time,
        s.step,
        s.force.norm(),
        s.volume_error,
        mean(s, |f| f.length) * 1e3,
        mean(s, |f| f.pennation).to_degrees()
    );
    if wall > 0.0 {
        println!(
            "wall time {wall:.2} s in the step loop ({:.1}x real time); writing outputs took {:.0} % of it",
            s.time / wall,
            100.0 * writing.as_secs_f64() / wall
        );
    }
    if let Some(e) = bag_failure {
        bail!(
            "{}; the other outputs up to t = {:.4} s were written to {}",
            myolattice::error_chain(&e),
            s.time,
            a.output.display()
        );
    }
    if interrupted {
        bail!(
            "interrupted at t = {:.4} s; outputs up to then were written to {} (and closed)",
            s.time,
            a.output.display()
        );
    }
    if let Some(e) = failure {
        bail!(
            "simulation stopped: {}; outputs up to t = {:.4} s were written to {}",
            myolattice::error_chain(&e),
            s.time,
            a.output.display()
        );
    }
    Ok(())
}
