//! `myolattice curves -o DIR`: writes the DeGroote–Fregly 2016 Hill curves and the
//! activation dynamics in use as CSV and PNG.
//!
//! Files (CSV values are printed with Rust's shortest round-trip `f64` format, so
//! they carry full double precision):
//! - `force_length.csv`: `l_norm, f_al, df_al, f_pe, df_pe, int_f_pe` (the
//!   multipliers, their derivatives and ∫_{0.2}^{l̃} f_PE);
//! - `force_velocity.csv`: `v_norm, f_v, df_v, v_inverse` (`v_inverse` is the
//!   inverse curve evaluated at `f_v`, i.e. a round trip back to `v_norm`);
//! - `activation.csv`: `t, excitation, activation, da_dt`: a 1 ms-step response
//!   of the activation dynamics to an excitation pulse (1 from 10 ms to 200 ms,
//!   then 0, clamped to the minimum activation), `activation` at the start of
//!   the step that applies `excitation`, and the ODE's `ȧ(activation, excitation)`;
//! - `force_length.png`, `force_velocity.png`, `activation.png`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::{ensure, Context};
use clap::Args;
use myolattice::mechanics::{ActivationDynamics, DeGrooteFregly2016};
use plotters::prelude::*;

/// Arguments of `myolattice curves`.
#[derive(Debug, Args)]
pub struct CurvesArgs {
    /// Output directory (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Number of samples per curve.
    #[arg(long, default_value_t = 161, allow_negative_numbers = true)]
    pub samples: usize,
    /// Smallest normalised fibre length sampled.
    #[arg(long, default_value_t = 0.2, allow_negative_numbers = true)]
    pub l_min: f64,
    /// Largest normalised fibre length sampled.
    #[arg(long, default_value_t = 1.8, allow_negative_numbers = true)]
    pub l_max: f64,
    /// Smallest normalised fibre velocity sampled (−1 = maximum shortening velocity).
    #[arg(long, default_value_t = -1.0, allow_negative_numbers = true)]
    pub v_min: f64,
    /// Largest normalised fibre velocity sampled.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub v_max: f64,
    /// Passive fibre strain at one normalised force, e0 (OpenSim default 0.6).
    #[arg(long, default_value_t = 0.6, allow_negative_numbers = true)]
    pub passive_strain: f64,
    /// Width scale of the active force–length curve (≥ 1; OpenSim default 1).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub active_width_scale: f64,
    /// Activation time constant τa (s).
    #[arg(long, default_value_t = 0.015, allow_negative_numbers = true)]
    pub tau_activation: f64,
    /// Deactivation time constant τd (s).
    #[arg(long, default_value_t = 0.060, allow_negative_numbers = true)]
    pub tau_deactivation: f64,
    /// Smoothing b of the activation/deactivation switch (OpenSim: 0.1).
    #[arg(long, default_value_t = 0.1, allow_negative_numbers = true)]
    pub smoothing_b: f64,
    /// Minimum activation.
    #[arg(long, default_value_t = 0.01, allow_negative_numbers = true)]
    pub min_activation: f64,
    /// Longest RK4 sub-step of the activation dynamics (s).
    #[arg(long, default_value_t = 1e-3, allow_negative_numbers = true)]
    pub max_substep: f64,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
}

fn linspace(lo: f64, hi: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| {
        if n == 1 {
            lo
        } else if i + 1 == n {
            hi
        } else {
            lo + (hi - lo) * i as f64 / (n - 1) as f64
        }
    })
}

fn create(path: &Path) -> anyhow::Result<BufWriter<File>> {
    Ok(BufWriter::new(File::create(path).with_context(|| {
        format!("cannot create {}", path.display())
    })?))
}

/// Runs `myolattice curves`.
pub fn run(args: CurvesArgs) -> anyhow::Result<()> {
    ensure!(args.samples >= 2, "--samples must be at least 2");
    ensure!(
        args.l_min.is_finite() && args.l_max.is_finite() && args.l_min < args.l_max,
        "--l-min must be below --l-max (got {} and {})",
        args.l_min,
        args.l_max
    );
    ensure!(
        args.v_min.is_finite() && args.v_max.is_finite() && args.v_min < args.v_max,
        "--v-min must be below --v-max (got {} and {})",
        args.v_min,
        args.v_max
    );
    let curves = DeGrooteFregly2016 {
        passive_strain_at_one_norm_force: args.passive_strain,
        active_force_width_scale: args.active_width_scale,
    };
    curves.validate()?;
    let act = ActivationDynamics {
        tau_activation: args.tau_activation,
        tau_deactivation: args.tau_deactivation,
        smoothing_b: args.smoothing_b,
        min_activation: args.min_activation,
        max_substep: args.max_substep,
    };
    act.validate()?;
    let dir = &args.output;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;

    // force–length
    let mut fl = Vec::with_capacity(args.samples);
    let path = dir.join("force_length.csv");
    let mut w = create(&path)?;
    writeln!(w, "l_norm,f_al,df_al,f_pe,df_pe,int_f_pe")?;
    for l in linspace(args.l_min, args.l_max, args.samples) {
        let (fal, fpe) = (
            curves.active_force_length(l),
            curves.passive_force_length(l),
        );
        writeln!(
            w,
            "{l},{fal},{},{fpe},{},{}",
            curves.active_force_length_derivative(l),
            curves.passive_force_length_derivative(l),
            curves.passive_force_length_integral(l)
        )?;
        fl.push((l, fal, fpe));
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))?;

    // force–velocity
    let mut fv = Vec::with_capacity(args.samples);
    let path = dir.join("force_velocity.csv");
    let mut w = create(&path)?;
    writeln!(w, "v_norm,f_v,df_v,v_inverse")?;
    for v in linspace(args.v_min, args.v_max, args.samples) {
        let f = DeGrooteFregly2016::force_velocity(v);
        writeln!(
            w,
            "{v},{f},{},{}",
            DeGrooteFregly2016::force_velocity_derivative(v),
            DeGrooteFregly2016::force_velocity_inverse(f)
        )?;
        fv.push((v, f));
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))?;

    // activation step response
    let dt = 1e-3;
    let mut trace = Vec::with_capacity(501);
    let path = dir.join("activation.csv");
    let mut w = create(&path)?;
    writeln!(w, "t,excitation,activation,da_dt")?;
    let mut a = act.min_activation;
    for i in 0..=500 {
        let t = i as f64 * dt;
        let e = act.sanitize_excitation(if (10..200).contains(&i) { 1.0 } else { 0.0 });
        writeln!(w, "{t},{e},{a},{}", act.derivative(a, e))?;
        trace.push((t, e, a));
        a = act.step(a, e, dt);
    }
    w.flush()
        .with_context(|| format!("cannot write {}", path.display()))?;

    if !args.no_plots {
        let text = register_font();
        let fl_png = dir.join("force_length.png");
        line_png(
            &fl_png,
            text,
            "DeGroote–Fregly 2016 force–length",
            "normalised fibre length",
            "normalised force",
            &[
                ("active f_AL", fl.iter().map(|p| (p.0, p.1)).collect(), RED),
                (
                    "passive f_PE",
                    fl.iter().map(|p| (p.0, p.2)).collect(),
                    BLUE,
                ),
                (
                    "total (a = 1)",
                    fl.iter().map(|p| (p.0, p.1 + p.2)).collect(),
                    BLACK,
                ),
            ],
        )?;
        line_png(
            &dir.join("force_velocity.png"),
            text,
            "DeGroote–Fregly 2016 force–velocity",
            "normalised fibre velocity (−1 = max shortening)",
            "force–velocity multiplier",
            &[("f_V", fv.clone(), RED)],
        )?;
        line_png(
            &dir.join("activation.png"),
            text,
            "Activation dynamics (De Groote 2016), dt = 1 ms",
            "time (s)",
            "excitation / activation",
            &[
                (
                    "excitation",
                    trace.iter().map(|p| (p.0, p.1)).collect(),
                    BLUE,
                ),
                (
                    "activation",
                    trace.iter().map(|p| (p.0, p.2)).collect(),
                    RED,
                ),
            ],
        )?;
    }
    log::info!(
        "wrote force_length, force_velocity and activation curves to {}",
        dir.display()
    );
    Ok(())
}

/// Registers a sans-serif font for plot text from common system locations;
/// returns whether one was found (plots are drawn without text otherwise).
fn register_font() -> bool {
    const CANDIDATES: &[&str] = &[
        "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/TTF/DejaVuSans.ttf",
        "/usr/share/fonts/dejavu/DejaVuSans.ttf",
        "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    ];
    for path in CANDIDATES {
        if let Ok(bytes) = std::fs::read(path) {
            let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
            if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                return true;
            }
        }
    }
    log::warn!("no system font found: plots are drawn without text");
    false
}

type Series = (&'static str, Vec<(f64, f64)>, RGBColor);

fn line_png(
    path: &Path,
    text: bool,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> anyhow::Result<()> {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, 0.0f64, f64::MIN);
    for (_, pts, _) in series {
        for &(x, y) in pts.iter().filter(|p| p.0.is_finite() && p.1.is_finite()) {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    ensure!(x0 < x1, "nothing to plot in {}", path.display());
    let y1 = if y1 > y0 {
        y1 + 0.05 * (y1 - y0)
    } else {
        y0 + 1.0
    };
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut builder = ChartBuilder::on(&root);
        builder.margin(20);
        if text {
            builder
                .caption(title, ("sans-serif", 26))
                .x_label_area_size(50)
                .y_label_area_size(60);
        }
        let mut chart = builder.build_cartesian_2d(x0..x1, y0..y1)?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc(x_label).y_desc(y_label);
        } else {
            mesh.disable_x_axis().disable_y_axis();
        }
        mesh.draw()?;
        for (name, pts, colour) in series {
            let colour = *colour;
            let s =
                chart.draw_series(LineSeries::new(pts.iter().copied(), colour.stroke_width(2)))?;
            if text {
                s.label(*name).legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            }
        }
        if text {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperLeft)
                .draw()?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("cannot draw {}: {e}", path.display()))
}
