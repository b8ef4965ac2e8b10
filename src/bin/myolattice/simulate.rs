//! `myolattice simulate`: run the mechanics offline and write CSV, plots and (optionally) a bag.
use anyhow::{bail, Context, Result};
use clap::Args;
use myolattice::mechanics::{MechanicsConfig, Muscle, MuscleState};
use myolattice::model::MuscleModel;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `myolattice simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Model file (.yaml/.json); the bundled soleus when omitted.
    pub model: Option<PathBuf>,
    /// Excitation CSV: header `time` plus one column per excitation group (by name), or a single
    /// column `excitation` for all groups; values in [0,1], linearly interpolated in time.
    #[arg(long, conflicts_with = "constant")]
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
    /// Also record a rosbag2 (MCAP) bag with the node's topics into this directory.
    #[arg(long)]
    pub bag: Option<PathBuf>,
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
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("cannot open {}", path.display()))?;
    let headers = rdr.headers().with_context(|| format!("{}: cannot read header", path.display()))?.clone();
    let col = |name: &str| headers.iter().position(|h| h == name);
    let time_col = col("time").with_context(|| format!("{}: missing column `time`", path.display()))?;
    let cols: Vec<usize> = if let Some(c) = col("excitation") {
        vec![c; groups.len()]
    } else {
        groups
            .iter()
            .map(|g| {
                col(g).with_context(|| {
                    format!("{}: missing column `{g}` (give `excitation`, or one column per group: {})", path.display(), groups.join(", "))
                })
            })
            .collect::<Result<_>>()?
    };
    let mut s = Schedule { times: Vec::new(), values: Vec::new() };
    for (r, rec) in rdr.records().enumerate() {
        let row = r + 2;
        let rec = rec.with_context(|| format!("{}: row {row}: malformed CSV", path.display()))?;
        let num = |c: usize, name: &str| -> Result<f64> {
            let text = rec.get(c).with_context(|| format!("{}: row {row}: missing field `{name}`", path.display()))?;
            let v: f64 = text.parse().with_context(|| format!("{}: row {row}, column `{name}`: `{text}` is not a number", path.display()))?;
            if !v.is_finite() {
                bail!("{}: row {row}, column `{name}`: {v} is not finite", path.display());
            }
            Ok(v)
        };
        let t = num(time_col, "time")?;
        if let Some(&last) = s.times.last() {
            if t <= last {
                bail!("{}: row {row}, column `time`: {t} is not after the previous row's {last}", path.display());
            }
        }
        let mut vals = Vec::with_capacity(groups.len());
        for (g, &c) in cols.iter().enumerate() {
            let name = headers.get(c).unwrap_or(&groups[g]);
            let v = num(c, name)?;
            if !(0.0..=1.0).contains(&v) {
                bail!("{}: row {row}, column `{name}`: excitation {v} is outside [0, 1]", path.display());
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
    let model = match &a.model {
        Some(p) => MuscleModel::load(p)?,
        None => MuscleModel::bundled_soleus(),
    };
    let config = match &a.config {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
            MechanicsConfig::from_yaml_str(&text, &p.display().to_string())?
        }
        None => MechanicsConfig::default(),
    };
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        bail!("--duration must be a positive number of seconds, got {}", a.duration);
    }
    let mut muscle = Muscle::new(&model, &config)?;
    let groups = muscle.group_names().to_vec();
    let schedule = match (&a.excitation, a.constant) {
        (Some(p), _) => read_schedule(p, &groups)?,
        (None, Some(c)) => {
            if !(0.0..=1.0).contains(&c) {
                bail!("--constant must be in [0, 1], got {c}");
            }
            Schedule { times: vec![0.0], values: vec![vec![c; groups.len()]] }
        }
        (None, None) => bail!("give --excitation FILE.csv or --constant A"),
    };
    std::fs::create_dir_all(&a.output).with_context(|| format!("cannot create {}", a.output.display()))?;
    let create = |name: &str| -> Result<std::io::BufWriter<std::fs::File>> {
        let p = a.output.join(name);
        Ok(std::io::BufWriter::new(std::fs::File::create(&p).with_context(|| format!("cannot create {}", p.display()))?))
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
    let mut recorder = match &a.bag {
        Some(dir) => Some(
            myolattice::bag::SimulationRecorder::create(dir, myolattice::bag::RecorderConfig::default(), &groups)
                .with_context(|| format!("cannot create bag {}", dir.display()))?,
        ),
        None => None,
    };
    let steps = (a.duration / muscle.dt()).round() as u64;
    let mut series: [Vec<(f64, f64)>; 4] = Default::default();
    let mut exc = vec![0.0; groups.len()];
    let [nu, nv, _] = model.solid.size();
    let write_step = |s: &MuscleState, muscle: &Muscle, state_csv: &mut dyn Write, fibre_csv: &mut dyn Write| -> Result<()> {
        writeln!(
            state_csv,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.time,
            s.force.x,
            s.force.y,
            s.force.z,
            s.force.norm(),
            s.muscle_tendon_length,
            s.volume,
            s.volume_error,
            s.kinetic_energy,
            s.potential_energy,
            mean(s, |f| f.length),
            mean(s, |f| f.velocity),
            mean(s, |f| f.pennation).to_degrees(),
            mean(s, |f| f.activation),
            s.fibres.iter().map(|f| f.active_force).sum::<f64>(),
            s.fibres.iter().map(|f| f.passive_force).sum::<f64>(),
        )?;
        for (i, f) in s.fibres.iter().enumerate() {
            writeln!(
                fibre_csv,
                "{},{},{},{},{},{},{},{},{},{}",
                s.time,
                i,
                muscle.group_names()[muscle.fibre_group(i)],
                f.length,
                f.velocity,
                f.pennation.to_degrees(),
                f.excitation,
                f.activation,
                f.active_force,
                f.passive_force
            )?;
        }
        Ok(())
    };
    write_step(muscle.state(), &muscle, &mut state_csv, &mut fibre_csv)?;
    let mut failure = None;
    for _ in 0..steps {
        schedule.at(muscle.state().time, &mut exc);
        muscle.set_group_excitations(&exc)?;
        if let Err(e) = muscle.step() {
            failure = Some(e);
            break;
        }
        let s = muscle.state();
        write_step(s, &muscle, &mut state_csv, &mut fibre_csv)?;
        if let Some(w) = lattice_csv.as_mut() {
            if s.step % a.lattice_every == 0 {
                for (idx, p) in s.control_points.iter().enumerate() {
                    writeln!(w, "{},{},{},{},{},{},{},{}", s.time, idx, idx % nu, (idx / nu) % nv, idx / (nu * nv), p.x, p.y, p.z)?;
                }
            }
        }
        if let Some(r) = recorder.as_mut() {
            r.record(s, &exc)?;
        }
        series[0].push((s.time, s.force.norm()));
        series[1].push((s.time, s.volume_error * 100.0));
        series[2].push((s.time, mean(s, |f| f.pennation).to_degrees()));
        series[3].push((s.time, mean(s, |f| f.length) * 1e3));
    }
    state_csv.flush()?;
    fibre_csv.flush()?;
    if let Some(mut w) = lattice_csv {
        w.flush()?;
    }
    if let Some(r) = recorder {
        let summary = r.finish()?;
        eprintln!("bag: {} messages", summary.message_count);
    }
    use myolattice::plot::{line_chart, Series};
    let plots = [
        ("force.png", "Muscle force at the insertion", "|F| (N)"),
        ("volume_error.png", "Relative volume error", "(V - V0)/V0 (%)"),
        ("pennation.png", "Mean pennation angle", "pennation (deg)"),
        ("fibre_length.png", "Mean fibre length", "length (mm)"),
    ];
    for (k, (file, title, y)) in plots.iter().enumerate() {
        if !series[k].is_empty() {
            line_chart(a.output.join(file), title, "time (s)", y, &[Series { name: title, points: &series[k] }])?;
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
    if let Some(e) = failure {
        bail!("simulation stopped: {e}; outputs up to t = {:.4} s were written to {}", s.time, a.output.display());
    }
    Ok(())
}
