//! The validation suite of issue 17: what is measured on myolattice, what is asked of the
//! OpenSim equivalent, the checks with their bounds, and the data files and plots.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::mechanics::{InsertionMode, MechanicsConfig};
use crate::model::MuscleModel;
use crate::plot::{self, Series};

use super::protocol::{
    excitation_step, force_length, force_velocity, rise_time, slope, staircase, IsokineticPoint,
    LengthPoint, MuscleSummary, PennationMeasure, ProtocolError, Run, Settle, StaircasePoint,
    StepResponse,
};
use super::reference::{
    Case, CaseResult, IsokineticSpec, IsometricSpec, LumpedMuscle, OpensimRequest, OpensimResult,
    StepSpec,
};
use super::report::{Bound, Check, Table};
use super::ValidateError;

/// Name of the block's OpenSim case.
pub const CASE_BLOCK: &str = "block";
/// Name of the rigid-tendon soleus case.
pub const CASE_SOLEUS_RIGID: &str = "soleus_rigid";
/// Name of the compliant-tendon soleus case.
pub const CASE_SOLEUS_TENDON: &str = "soleus_tendon";

/// Achilles tendon stiffness (N/m): 430 ± 200 N/mm, Peltonen et al. 2010, J Exp Biol 213:1259.
pub const ACHILLES_STIFFNESS: f64 = 430e3;

/// What to run.
///
/// # Examples
/// ```
/// use myolattice::validate::{Options, ACHILLES_STIFFNESS};
/// let o = Options::default();
/// assert_eq!(o.tendon_stiffness, ACHILLES_STIFFNESS);
/// // the convergence check's time step is finer than the protocols'
/// assert!(o.fine_dt < o.config.dt);
/// // the block is 40 mm long along its fibres
/// let axis = o.block.solid.eval(1.0, 0.5, 0.5) - o.block.solid.eval(0.0, 0.5, 0.5);
/// assert!((axis.norm() - 0.04).abs() < 1e-12);
/// // the soleus sweep runs from −10 mm to +20 mm in 2.5 mm steps; the staircase rises to 1
/// assert_eq!(o.soleus_offsets.len(), 13);
/// assert!((o.soleus_offsets[12] - 0.02).abs() < 1e-12);
/// assert!(o.staircase.windows(2).all(|w| w[0] < w[1]) && o.staircase.last() == Some(&1.0));
/// ```
#[derive(Debug, Clone)]
pub struct Options {
    /// Base mechanics configuration (its insertion mode is set per protocol).
    pub config: MechanicsConfig,
    /// The pennate muscle (the bundled soleus by default).
    pub soleus: MuscleModel,
    /// The limit-case block ([`super::parallel_block`] 40 × 20 × 20 mm by default).
    pub block: MuscleModel,
    /// Tendon stiffness of the tendon-mode soleus protocols (N/m).
    pub tendon_stiffness: f64,
    /// The fine time step of the force-rise convergence check (s).
    pub fine_dt: f64,
    /// Duration of the excitation steps (s).
    pub rise_duration: f64,
    /// Holds of the quasi-static protocols.
    pub settle: Settle,
    /// Block force–length: normalised fibre lengths.
    pub block_lengths: Vec<f64>,
    /// Block force–velocity: velocities in v_max·L_opt; the checked ones are ±0.25 and ±0.5.
    pub block_velocities: Vec<f64>,
    /// Soleus force–length: muscle–tendon length changes (m).
    pub soleus_offsets: Vec<f64>,
    /// Soleus staircase: excitation levels.
    pub staircase: Vec<f64>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            config: MechanicsConfig::default(),
            soleus: MuscleModel::bundled_soleus(),
            block: super::parallel_block(0.04, 0.02, 0.02),
            tendon_stiffness: ACHILLES_STIFFNESS,
            fine_dt: 1e-4,
            rise_duration: 0.4,
            settle: Settle::default(),
            block_lengths: vec![0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6],
            block_velocities: vec![-0.5, -0.25, -0.1, 0.1, 0.25, 0.5],
            soleus_offsets: (0..=12).map(|i| -0.010 + 0.0025 * i as f64).collect(),
            staircase: vec![0.1, 0.25, 0.5, 0.75, 1.0],
        }
    }
}

/// Everything measured on myolattice.
///
/// # Examples
/// ```
/// use myolattice::validate::{measure, summarise, Options, Settle};
/// // a quick run: the block stands in for the soleus, one point per protocol, short holds
/// let mut o = Options::default();
/// o.soleus = o.block.clone();
/// o.block_lengths = vec![1.0];
/// o.block_velocities = vec![-1.0];
/// o.soleus_offsets = vec![0.0];
/// o.staircase = vec![1.0];
/// o.rise_duration = 0.002;
/// o.fine_dt = 5e-4;
/// o.settle = Settle { min_time: 0.002, max_time: 0.004, window: 0.001, ramp_speed: 1.0, ..Settle::default() };
/// let (block, soleus) = summarise(&o).unwrap();
/// let m = measure(&o, block, soleus);
/// assert_eq!((m.block_fl.len(), m.block_fv.len(), m.soleus_fl.len()), (1, 1, 1));
/// assert_eq!((m.dt, m.fine_dt, m.settle_max_time), (o.config.dt, 5e-4, 0.004));
/// // the steps hold the rest sample and one per step of their time step
/// let steps = |dt: f64| (o.rise_duration / dt).round() as usize + 1;
/// assert_eq!(m.rise_rigid.as_ref().unwrap().samples.len(), steps(o.config.dt));
/// assert_eq!(m.rise_rigid_fine.as_ref().unwrap().samples.len(), steps(5e-4));
/// assert_eq!(m.staircase.as_ref().unwrap().0[0].excitation, 1.0);
/// ```
#[derive(Debug)]
pub struct Measurements {
    /// The block at rest.
    pub block: MuscleSummary,
    /// The soleus at rest.
    pub soleus: MuscleSummary,
    /// Block isometric force–length, one result per normalised length.
    pub block_fl: Vec<Result<LengthPoint, ProtocolError>>,
    /// Block isokinetic force–velocity, one per velocity.
    pub block_fv: Vec<Result<IsokineticPoint, ProtocolError>>,
    /// Soleus isometric force–length, one per length change.
    pub soleus_fl: Vec<Result<LengthPoint, ProtocolError>>,
    /// Soleus isometric staircase and its largest volume error.
    pub staircase: Result<(Vec<StaircasePoint>, f64), ProtocolError>,
    /// Soleus isometric step at the configured dt.
    pub rise_rigid: Result<StepResponse, ProtocolError>,
    /// The same at the fine dt.
    pub rise_rigid_fine: Result<StepResponse, ProtocolError>,
    /// Soleus step through the tendon at the configured dt.
    pub rise_tendon: Result<StepResponse, ProtocolError>,
    /// Tendon stiffness of `rise_tendon` (N/m).
    pub tendon_stiffness: f64,
    /// Time step of the protocols (s).
    pub dt: f64,
    /// Fine time step of `rise_rigid_fine` (s).
    pub fine_dt: f64,
    /// Longest hold of the quasi-static protocols (s).
    pub settle_max_time: f64,
    /// Whether the block's whole insertion face follows the tendon (see [`block_config`]).
    pub block_whole_face: bool,
}

/// The configuration of the limit-case block, and whether its whole insertion face follows
/// the tendon. From `base`:
/// * the origin is attached to bone over its whole face when the mechanics has an origin
///   attachment patch (`origin: {v, w}` ranges): the block's end faces are its tendon plates.
///   Done through the configuration's serialised form, so it holds for any mechanics
///   configuration that has such a patch and changes nothing for one that has not;
/// * the tendon pulls the whole insertion face (`insertion.tendon_edge` = the insertion face)
///   when the mechanics accepts that for `model`, else the configured tendon edge is kept;
///   with it both end faces slide (`origin.sliding`, `insertion.sliding`): they hold only
///   along the line of action, as the end plates of the Hill limit case.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// use myolattice::validate::{block_config, parallel_block};
/// let (c, _whole_face) = block_config(&MechanicsConfig::default(), &parallel_block(0.04, 0.02, 0.02));
/// let v = serde_json::to_value(&c).unwrap();
/// if let Some(o) = v.get("origin") {
///     assert_eq!(o["w"], serde_json::json!([0.0, 1.0]));
/// }
/// ```
pub fn block_config(base: &MechanicsConfig, model: &MuscleModel) -> (MechanicsConfig, bool) {
    let mut c = base.clone();
    if let Ok(mut v) = serde_json::to_value(base) {
        if let Some(o) = v.get_mut("origin").and_then(|o| o.as_object_mut()) {
            if o.contains_key("v") && o.contains_key("w") {
                o.insert("v".into(), serde_json::json!([0.0, 1.0]));
                o.insert("w".into(), serde_json::json!([0.0, 1.0]));
            }
        }
        if let Ok(x) = serde_json::from_value(v) {
            c = x;
        }
    }
    let mut whole = c.clone();
    whole.insertion.tendon_edge = model.insertion;
    // both end plates hold only along the fibres and let the face slide in its plane, so the
    // incompressible block narrows as it stretches and its passive load is the fibres' fPE
    // (bonded in all three directions it carried 1.02 F_max at 1.25 L_opt, OpenSim 0.086)
    whole.origin.sliding = true;
    whole.insertion.sliding = true;
    if crate::mechanics::Muscle::new(model, &whole).is_ok() {
        (whole, true)
    } else {
        (c, false)
    }
}

/// Reads the rest summaries of both muscles.
///
/// # Failures
/// [`ProtocolError::Build`] when a muscle cannot be built.
///
/// # Examples
/// ```
/// use myolattice::validate::{summarise, Options};
/// // the block twice, to keep the example quick
/// let mut o = Options::default();
/// o.soleus = o.block.clone();
/// let (block, soleus) = summarise(&o).unwrap();
/// // 40 mm parallel fibres: L_opt is the block's length and the axis pennation zero
/// assert!((block.optimal_length - 0.04).abs() < 1e-9 && block.pennation.abs() < 1e-9);
/// // the lumped fibre sits at L_opt at the rest length
/// let fibre = block.rest_length - block.tendon_slack_length;
/// assert!((fibre - block.optimal_length * block.pennation.cos()).abs() < 1e-12);
/// assert_eq!(soleus.max_isometric_force, block.max_isometric_force);
/// ```
pub fn summarise(opts: &Options) -> Result<(MuscleSummary, MuscleSummary), ProtocolError> {
    let block = Run::new(
        "block summary",
        &opts.block,
        &block_config(&opts.config, &opts.block).0,
        InsertionMode::Isometric,
    )?;
    let soleus = Run::new(
        "soleus summary",
        &opts.soleus,
        &opts.config,
        InsertionMode::Isometric,
    )?;
    Ok((
        MuscleSummary::of(block.muscle(), PennationMeasure::Axis),
        MuscleSummary::of(soleus.muscle(), PennationMeasure::Aponeurosis),
    ))
}

fn dense(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let n = ((hi - lo) / step).round() as usize;
    (0..=n).map(|i| lo + step * i as f64).collect()
}

fn block_lengths(opts: &Options, s: &MuscleSummary) -> Vec<f64> {
    let mut l: Vec<f64> = opts
        .block_lengths
        .iter()
        .chain(&dense(0.4, 1.7, 0.02))
        .map(|ln| s.rest_length + (ln - 1.0) * s.optimal_length * s.pennation.cos())
        .collect();
    l.sort_by(f64::total_cmp);
    l.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    l
}

fn soleus_lengths(opts: &Options, s: &MuscleSummary) -> Vec<f64> {
    let mut l: Vec<f64> = opts
        .soleus_offsets
        .iter()
        .chain(&dense(-0.012, 0.022, 0.0005))
        .map(|d| s.rest_length + d)
        .collect();
    l.sort_by(f64::total_cmp);
    l.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    l
}

/// The OpenSim request: the block (isometric and isokinetic, rigid tendon), the soleus with a
/// rigid tendon (isometric sweep and excitation step) and with the tendon of
/// `opts.tendon_stiffness` (isometric at rest and excitation step).
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::validate::*;
/// let o = Options::default();
/// let m = Muscle::new(&o.block, &MechanicsConfig::default()).unwrap();
/// let b = MuscleSummary::of(&m, PennationMeasure::Axis);
/// // the block's summary stands in for the soleus too
/// let r = opensim_request(&o, &b, &b);
/// let names: Vec<&str> = r.cases.iter().map(|c| c.name.as_str()).collect();
/// assert_eq!(names, [CASE_BLOCK, CASE_SOLEUS_RIGID, CASE_SOLEUS_TENDON]);
/// // the block sweep is sorted, without repeats, and passes through the rest length
/// let l = &r.cases[0].isometric.as_ref().unwrap().lengths;
/// assert!(l.windows(2).all(|w| w[0] < w[1]));
/// assert!(l.iter().any(|x| (x - b.rest_length).abs() < 1e-12));
/// assert!(r.cases[2].isokinetic.is_none() && r.cases[2].step.is_some());
/// ```
pub fn opensim_request(
    opts: &Options,
    block: &MuscleSummary,
    soleus: &MuscleSummary,
) -> OpensimRequest {
    let floor = block.activation.min_activation;
    let step = |s: &MuscleSummary| StepSpec {
        length: s.rest_length,
        dt: opts.config.dt,
        duration: opts.rise_duration,
        initial_activation: s.activation.min_activation,
        excitation: 1.0,
    };
    let mut velocities: Vec<f64> = opts
        .block_velocities
        .iter()
        .chain(&dense(-1.0, 1.0, 0.05))
        .map(|v| v * block.max_contraction_velocity * block.optimal_length)
        .collect();
    velocities.sort_by(f64::total_cmp);
    velocities.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let mut levels = vec![soleus.activation.min_activation];
    levels.extend(dense(0.1, 1.0, 0.05));
    OpensimRequest::new(vec![
        Case {
            name: CASE_BLOCK.into(),
            muscle: LumpedMuscle::of(block, None),
            rest_length: block.rest_length,
            isometric: Some(IsometricSpec {
                lengths: block_lengths(opts, block),
                activations: vec![1.0, floor],
            }),
            isokinetic: Some(IsokineticSpec {
                length: block.rest_length,
                activation: 1.0,
                velocities,
            }),
            step: None,
        },
        Case {
            name: CASE_SOLEUS_RIGID.into(),
            muscle: LumpedMuscle::of(soleus, None),
            rest_length: soleus.rest_length,
            isometric: Some(IsometricSpec {
                lengths: soleus_lengths(opts, soleus),
                activations: vec![1.0, soleus.activation.min_activation],
            }),
            isokinetic: None,
            step: Some(step(soleus)),
        },
        Case {
            name: CASE_SOLEUS_TENDON.into(),
            muscle: LumpedMuscle::of(soleus, Some(opts.tendon_stiffness)),
            rest_length: soleus.rest_length,
            isometric: Some(IsometricSpec {
                lengths: vec![soleus.rest_length],
                activations: levels,
            }),
            isokinetic: None,
            step: Some(step(soleus)),
        },
    ])
}

/// Runs every myolattice protocol (in parallel where independent).
///
/// The example of [`Measurements`] runs a quick one.
pub fn measure(opts: &Options, block: MuscleSummary, soleus: MuscleSummary) -> Measurements {
    let cfg = &opts.config;
    let (bcfg, block_whole_face) = block_config(cfg, &opts.block);
    let bcfg = &bcfg;
    let mut fine = cfg.clone();
    fine.dt = opts.fine_dt;
    let mut tendon = cfg.clone();
    tendon.insertion.tendon_stiffness = opts.tendon_stiffness;
    let block_offsets: Vec<f64> = opts
        .block_lengths
        .iter()
        .map(|ln| (ln - 1.0) * block.optimal_length * block.pennation.cos())
        .collect();
    let span = 0.2 * block.optimal_length;
    let ((block_fl, block_fv), ((soleus_fl, stairs), (rigid, (rigid_fine, with_tendon)))) =
        rayon::join(
            || {
                rayon::join(
                    || force_length(&opts.block, bcfg, &block_offsets, &opts.settle),
                    || {
                        force_velocity(
                            &opts.block,
                            bcfg,
                            &block,
                            &opts.block_velocities,
                            span,
                            &opts.settle,
                        )
                    },
                )
            },
            || {
                rayon::join(
                    || {
                        rayon::join(
                            || force_length(&opts.soleus, cfg, &opts.soleus_offsets, &opts.settle),
                            || staircase(&opts.soleus, cfg, &opts.staircase, &opts.settle),
                        )
                    },
                    || {
                        rayon::join(
                            || {
                                excitation_step(
                                    "soleus isometric step",
                                    &opts.soleus,
                                    cfg,
                                    InsertionMode::Isometric,
                                    opts.rise_duration,
                                )
                            },
                            || {
                                rayon::join(
                                    || {
                                        excitation_step(
                                            "soleus isometric step, fine dt",
                                            &opts.soleus,
                                            &fine,
                                            InsertionMode::Isometric,
                                            opts.rise_duration,
                                        )
                                    },
                                    || {
                                        excitation_step(
                                            "soleus step through the tendon",
                                            &opts.soleus,
                                            &tendon,
                                            InsertionMode::Tendon,
                                            opts.rise_duration,
                                        )
                                    },
                                )
                            },
                        )
                    },
                )
            },
        );
    Measurements {
        block,
        soleus,
        block_fl,
        block_fv,
        soleus_fl,
        staircase: stairs,
        rise_rigid: rigid,
        rise_rigid_fine: rigid_fine,
        rise_tendon: with_tendon,
        tendon_stiffness: opts.tendon_stiffness,
        dt: opts.config.dt,
        fine_dt: opts.fine_dt,
        settle_max_time: opts.settle.max_time,
        block_whole_face,
    }
}

fn ok_points<T: Copy>(r: &[Result<T, ProtocolError>]) -> (Vec<T>, String) {
    let mut notes = Vec::new();
    let mut out = Vec::new();
    for x in r {
        match x {
            Ok(p) => out.push(*p),
            Err(e) => notes.push(crate::error_chain(&e)),
        }
    }
    (out, notes.join("; "))
}

fn mark(check: Check, failures: &str) -> Check {
    if failures.is_empty() {
        check
    } else {
        check.incomplete(failures)
    }
}

fn err_check(
    id: &str,
    quantity: &str,
    unit: &str,
    reference: &str,
    bound: Bound,
    e: &ProtocolError,
) -> Check {
    Check::new(id, quantity, unit, None, reference, bound).incomplete(crate::error_chain(e))
}

fn missing_case(name: &str) -> String {
    format!("OpenSim case `{name}` missing from the result")
}

fn deg(x: f64) -> f64 {
    x.to_degrees()
}

/// `max |a − b| / scale` over pairs, NaN when empty.
fn max_err(pairs: &[(f64, f64)], scale: impl Fn(f64) -> f64) -> Option<f64> {
    if pairs.is_empty() {
        return None;
    }
    Some(
        pairs
            .iter()
            .map(|&(a, b)| (a - b).abs() / scale(b))
            .fold(0.0, f64::max),
    )
}

/// Compares the measurements with the OpenSim result: the table of issue 17, point 4.
pub fn evaluate(m: &Measurements, os: &OpensimResult) -> Table {
    let mut t = Vec::new();
    let b = &m.block;
    let s = &m.soleus;
    let floor = b.activation.min_activation;
    let os_block = os.case(CASE_BLOCK);
    let os_rigid = os.case(CASE_SOLEUS_RIGID);
    let os_tendon = os.case(CASE_SOLEUS_TENDON);

    // ---------------------------------------------------------------- limit case
    t.push(Check::new(
        "block.max_isometric_force",
        "block: F_max = Σ fibre F_max",
        "N",
        Some(b.max_isometric_force),
        format!(
            "OpenSim max_isometric_force = {:.4} N (same)",
            b.max_isometric_force
        ),
        Bound::None,
    ));
    t.push(Check::new(
        "block.optimal_length",
        "block: L_opt = mean rest fibre length",
        "mm",
        Some(b.optimal_length * 1e3),
        format!(
            "pennation {:.3}°, fibre L_opt spread {:.2e}",
            deg(b.pennation),
            b.optimal_length_spread
        ),
        Bound::None,
    ));
    let (fl, fl_fail) = ok_points(&m.block_fl);
    let mut total = Vec::new();
    let mut passive = Vec::new();
    let mut os_fibre = Vec::new();
    let mut missing = Vec::new();
    for p in &fl {
        let l = b.rest_length + p.offset;
        match os_block.and_then(|c| Some((c.isometric_at(l, 1.0)?, c.isometric_at(l, floor)?))) {
            Some((a, r)) => {
                total.push((p.total.tension, a.tendon_force));
                passive.push((p.passive.tension, r.tendon_force));
                os_fibre.push((l, r.fiber_length));
            }
            None => missing.push(format!("OpenSim rows at {l:.5} m missing")),
        }
    }
    let unsettled: Vec<String> = fl
        .iter()
        .filter(|p| !p.settled)
        .map(|p| format!("{:.1}", 1.0 + p.offset / b.optimal_length))
        .collect();
    let note = |extra: &str| {
        let mut n = fl_fail.clone();
        if !missing.is_empty() {
            n = [n, missing.join("; ")].join(" ");
        }
        if !extra.is_empty() {
            n = [n, extra.to_string()].join(" ");
        }
        n.trim().to_string()
    };
    let unsettled_note = if !unsettled.is_empty() {
        format!(
            "the tension still drifted after {:.1} s at {} L_opt",
            m.settle_max_time,
            unsettled.join(", ")
        )
    } else {
        String::new()
    };
    let (lo, hi) = measured_range(b, &m.block_fl);
    let range = format!("{lo:.1}–{hi:.1} L_opt");
    let fmax = b.max_isometric_force;
    t.push(Check::new(
        "block.insertion",
        "block: tendon attachment",
        "",
        None,
        if m.block_whole_face {
            "the whole insertion face follows the tendon (an end plate)".to_string()
        } else {
            "only the tendon edge follows the tendon: the mechanics has no whole-face insertion, the rest of the face is free".to_string()
        },
        Bound::None,
    ));
    t.push(mark(
        Check::new(
            "block.fl_total_error",
            &format!("block: isometric total force–length, max |Δ| / F_max over {range}"),
            "F_max",
            max_err(&total, |_| fmax),
            "OpenSim DeGrooteFregly2016Muscle, rigid tendon",
            Bound::AtMost(0.05),
        )
        .with_note(&unsettled_note),
        &note(""),
    ));
    t.push(mark(
        Check::new(
            "block.fl_passive_error",
            &format!("block: isometric passive force–length (activation {floor}), max |Δ| / F_max over {range}"),
            "F_max",
            max_err(&passive, |_| fmax),
            "OpenSim, same activation floor",
            Bound::AtMost(0.05),
        ),
        &note(""),
    ));
    let (fv, fv_fail) = ok_points(&m.block_fv);
    for vn in [-0.5f64, -0.25, 0.25, 0.5] {
        let id = format!(
            "block.fv_{}{}",
            if vn < 0.0 { "m" } else { "p" },
            (vn.abs() * 100.0).round()
        );
        let q = format!("block: isokinetic force at {vn:+} v_max, |Δ| / F_OpenSim");
        let p = fv.iter().find(|p| (p.norm_velocity - vn).abs() < 1e-12);
        let osv = os_block.and_then(|c| {
            c.isokinetic.iter().find(|r| {
                p.is_some_and(|p| (r.velocity - p.velocity).abs() <= 1e-9 * p.velocity.abs())
            })
        });
        let check = match (p, osv) {
            (Some(p), Some(r)) => Check::new(
                &id,
                &q,
                "",
                Some((p.tension - r.tendon_force).abs() / r.tendon_force.abs()),
                format!(
                    "OpenSim {:.2} N; myolattice {:.2} N",
                    r.tendon_force, p.tension
                ),
                Bound::AtMost(0.10),
            ),
            (None, _) => Check::new(&id, &q, "", None, "OpenSim", Bound::AtMost(0.10)).incomplete(
                if fv_fail.is_empty() {
                    "not run".to_string()
                } else {
                    fv_fail.clone()
                },
            ),
            (Some(_), None) => Check::new(&id, &q, "", None, "", Bound::AtMost(0.10))
                .incomplete(missing_case(CASE_BLOCK)),
        };
        t.push(check);
    }
    let xs: Vec<f64> = fl.iter().map(|p| p.offset).collect();
    let ys: Vec<f64> = fl.iter().map(|p| p.passive.fibre_length).collect();
    let os_slope = slope(
        &os_fibre.iter().map(|p| p.0).collect::<Vec<_>>(),
        &os_fibre.iter().map(|p| p.1).collect::<Vec<_>>(),
    );
    t.push(mark(
        Check::new(
            "block.fibre_excursion",
            &format!("block: fibre excursion per muscle–tendon length, passive, {range}"),
            "mm/mm",
            (xs.len() >= 2).then(|| slope(&xs, &ys)),
            format!("OpenSim {os_slope:.4}"),
            Bound::Within(0.95, 1.05),
        ),
        &note(""),
    ));

    // ---------------------------------------------------------------- pennate soleus
    t.push(Check::new(
        "soleus.max_isometric_force",
        "soleus: F_max = Σ fibre F_max",
        "N",
        Some(s.max_isometric_force),
        "issue 17: 2349 N",
        Bound::None,
    ));
    t.push(Check::new(
        "soleus.optimal_length",
        "soleus: L_opt = mean rest fibre length",
        "mm",
        Some(s.optimal_length * 1e3),
        "issue 17: 35.47 mm",
        Bound::None,
    ));
    t.push(Check::new(
        "soleus.pennation_rest",
        "soleus: α_opt = mean rest pennation",
        "deg",
        Some(deg(s.pennation)),
        "issue 17: 32.2°; in vivo ≈ 31 ± 3° (Bolsterlee et al. 2018)",
        Bound::None,
    ));
    t.push(Check::new(
        "soleus.tendon_slack_length",
        "soleus: lumped tendon slack length L_MT,rest − L_opt cos α_opt",
        "mm",
        Some(s.tendon_slack_length * 1e3),
        format!("L_MT,rest {:.2} mm", s.rest_length * 1e3),
        Bound::None,
    ));
    match &m.staircase {
        Ok((pts, _)) => {
            let ratios: Vec<f64> = pts
                .iter()
                .map(|p| p.sample.tension / p.sample.fibre_force_along)
                .collect();
            let (i, r) = ratios
                .iter()
                .copied()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap_or((0, f64::NAN));
            let levels: Vec<String> = pts.iter().map(|p| format!("{}", p.excitation)).collect();
            let unsettled = pts.iter().filter(|p| !p.settled).count();
            t.push(
                Check::new(
                    "soleus.tendon_force_fraction",
                    &format!(
                        "soleus: isometric tendon force / Σ(F_active+F_passive) cos α, minimum over excitations {}",
                        levels.join(", ")
                    ),
                    "",
                    pts.get(i).map(|_| r),
                    "a lumped Hill model: 1 by construction",
                    Bound::AtLeast(0.90),
                )
                .with_note(if unsettled > 0 {
                    format!("{unsettled} levels did not settle")
                } else {
                    String::new()
                }),
            );
        }
        Err(e) => t.push(err_check(
            "soleus.tendon_force_fraction",
            "soleus: isometric tendon force / Σ(F_active+F_passive) cos α",
            "",
            "1 by construction",
            Bound::AtLeast(0.90),
            e,
        )),
    }
    let (sfl, sfl_fail) = ok_points(&m.soleus_fl);
    let mut active = Vec::new();
    let mut spassive = Vec::new();
    let mut smissing = Vec::new();
    for p in &sfl {
        let l = s.rest_length + p.offset;
        match os_rigid.and_then(|c| Some((c.isometric_at(l, 1.0)?, c.isometric_at(l, floor)?))) {
            Some((a, r)) => {
                active.push((
                    p.offset,
                    p.total.tension - p.passive.tension,
                    a.tendon_force - r.tendon_force,
                ));
                spassive.push((
                    p.passive.tension,
                    r.tendon_force,
                    p.offset,
                    p.passive.fibre_length,
                    r.fiber_length,
                ));
            }
            None => smissing.push(format!("OpenSim rows at {l:.5} m missing")),
        }
    }
    let snote = [sfl_fail.clone(), smissing.join("; ")]
        .join(" ")
        .trim()
        .to_string();
    let srange = "−10…+20 mm";
    let argmax = |f: &dyn Fn(&(f64, f64, f64)) -> f64| {
        active
            .iter()
            .enumerate()
            .max_by(|a, b| f(a.1).total_cmp(&f(b.1)))
            .map(|(i, p)| (i, p.0))
    };
    let ml_opt = argmax(&|p| p.1);
    let os_opt = argmax(&|p| p.2);
    let interior = ml_opt.is_some_and(|(i, _)| i > 0 && i + 1 < active.len());
    t.push(mark(
        Check::new(
            "soleus.fl_active_optimum",
            &format!(
                "soleus: active force–length optimum (length change of the maximum over {srange})"
            ),
            "mm",
            ml_opt.map(|o| o.1 * 1e3),
            format!(
                "OpenSim maximum at {}",
                os_opt
                    .map(|o| format!("{:+.1} mm", o.1 * 1e3))
                    .unwrap_or_else(|| "—".into())
            ),
            Bound::Holds("interior maximum".into(), interior),
        ),
        &snote,
    ));
    t.push(mark(
        Check::new(
            "soleus.fl_active_error",
            &format!("soleus: active force–length, max |Δ| / F_OpenSim over {srange}"),
            "",
            max_err(
                &active.iter().map(|p| (p.1, p.2)).collect::<Vec<_>>(),
                |b| b.abs(),
            ),
            "OpenSim, rigid tendon (active = total − relaxed)",
            Bound::AtMost(0.20),
        ),
        &snote,
    ));
    if let Some(p) = spassive.iter().find(|p| (p.2 - 0.01).abs() < 1e-9) {
        t.push(Check::new(
            "soleus.passive_at_plus10",
            "soleus: passive force at +10 mm",
            "N",
            Some(p.0),
            format!("OpenSim {:.1} N", p.1),
            Bound::None,
        ));
    }
    if let Some(p) = spassive.iter().find(|p| (p.2 + 0.01).abs() < 1e-9) {
        t.push(Check::new(
            "soleus.passive_at_minus10",
            "soleus: passive force at −10 mm",
            "N",
            Some(p.0),
            format!("OpenSim {:.1} N", p.1),
            Bound::None,
        ));
    }
    if spassive.len() >= 2 {
        let x: Vec<f64> = spassive.iter().map(|p| p.2).collect();
        let y: Vec<f64> = spassive.iter().map(|p| p.3).collect();
        let yo: Vec<f64> = spassive.iter().map(|p| p.4).collect();
        t.push(Check::new(
            "soleus.fibre_excursion",
            &format!("soleus: fibre excursion per muscle–tendon length, passive, {srange}"),
            "mm/mm",
            Some(slope(&x, &y)),
            format!(
                "OpenSim {:.3} (constant-thickness, rigid tendon)",
                slope(&x, &yo)
            ),
            Bound::None,
        ));
    }

    // MVC through the tendon
    let os_t_step = os_tendon.and_then(|c| c.step.as_ref());
    let os_rest =
        os_t_step.and_then(|st| Some((*st.pennation.first()?, *st.fiber_length.first()?)));
    let os_mvc = os_t_step.and_then(|st| {
        Some((
            *st.pennation.last()?,
            *st.fiber_length.last()?,
            *st.tendon_force.last()?,
        ))
    });
    let os_text = |f: &dyn Fn((f64, f64), (f64, f64, f64)) -> String| match (os_rest, os_mvc) {
        (Some(r), Some(m)) => f(r, m),
        _ => missing_case(CASE_SOLEUS_TENDON),
    };
    let k_mm = format!("{:.0}", m.tendon_stiffness / 1e3);
    match &m.rise_tendon {
        Ok(r) => {
            let (a, z) = (r.first(), r.last());
            t.push(Check::new(
                "soleus.mvc_tendon_force",
                &format!("soleus: MVC tendon force through a {k_mm} N/mm tendon"),
                "N",
                Some(z.tension),
                os_text(&|_, m| format!("OpenSim {:.0} N; in vivo triceps surae 3.5 ± 0.6 kN (Peltonen et al. 2010)", m.2)),
                Bound::None,
            ));
            t.push(Check::new(
                "soleus.pennation_mvc",
                &format!("soleus: pennation at MVC, {k_mm} N/mm tendon"),
                "deg",
                Some(deg(z.pennation)),
                os_text(&|_, m| {
                    format!(
                        "in vivo ≈ 40° (Manal et al. 2006); OpenSim {:.1}°",
                        deg(m.0)
                    )
                }),
                Bound::Within(38.0, 45.0),
            ));
            t.push(Check::new(
                "soleus.pennation_rise",
                "soleus: pennation rise rest → MVC",
                "deg",
                Some(deg(z.pennation - a.pennation)),
                os_text(&|r, m| {
                    format!(
                        "in vivo +6–12° (Maganaris et al. 1998); OpenSim {:+.1}°",
                        deg(m.0 - r.0)
                    )
                }),
                Bound::AtLeast(8.0),
            ));
            t.push(Check::new(
                "soleus.fascicle_shortening",
                "soleus: fascicle shortening rest → MVC",
                "%",
                Some(100.0 * (1.0 - z.fibre_length / a.fibre_length)),
                os_text(&|r, m| format!("OpenSim {:.1} %", 100.0 * (1.0 - m.1 / r.1))),
                Bound::AtLeast(15.0),
            ));
            let th = match (r.rest_thickness, r.final_thickness) {
                (Some(a), Some(b)) => Some(100.0 * (b / a - 1.0)),
                _ => None,
            };
            let mut c = Check::new(
                "soleus.thickness_change",
                "soleus: thickness change rest → MVC (origin-face normal at mid-belly)",
                "%",
                th,
                "in vivo +38–47 % (Maganaris et al. 1998); OpenSim: constant thickness, 0 %",
                Bound::AtLeast(-2.0),
            );
            if th.is_none() {
                c = c.incomplete("the normal misses the insertion face");
            }
            t.push(c);
        }
        Err(e) => {
            for (id, q, u, bound) in [
                (
                    "soleus.pennation_mvc",
                    "soleus: pennation at MVC",
                    "deg",
                    Bound::Within(38.0, 45.0),
                ),
                (
                    "soleus.pennation_rise",
                    "soleus: pennation rise rest → MVC",
                    "deg",
                    Bound::AtLeast(8.0),
                ),
                (
                    "soleus.fascicle_shortening",
                    "soleus: fascicle shortening rest → MVC",
                    "%",
                    Bound::AtLeast(15.0),
                ),
                (
                    "soleus.thickness_change",
                    "soleus: thickness change rest → MVC",
                    "%",
                    Bound::AtLeast(-2.0),
                ),
            ] {
                t.push(err_check(id, q, u, "", bound, e));
            }
        }
    }

    // volume
    let mut vmax: f64 = 0.0;
    let mut vnote = Vec::new();
    for r in &m.soleus_fl {
        match r {
            Ok(p) => vmax = vmax.max(p.max_volume_error),
            Err(e) => vnote.push(crate::error_chain(&e)),
        }
    }
    match &m.staircase {
        Ok((_, v)) => vmax = vmax.max(*v),
        Err(e) => vnote.push(crate::error_chain(&e)),
    }
    for r in [&m.rise_rigid, &m.rise_rigid_fine, &m.rise_tendon] {
        match r {
            Ok(x) => vmax = vmax.max(x.max_volume_error),
            Err(e) => vnote.push(crate::error_chain(&e)),
        }
    }
    t.push(mark(
        Check::new(
            "soleus.volume_error_max",
            "soleus: largest |relative volume error| over every step of every protocol",
            "%",
            Some(100.0 * vmax),
            "incompressible tissue: 0",
            Bound::AtMost(0.1),
        ),
        &vnote.join("; "),
    ));

    // force rise
    let os_rise = |c: Option<&CaseResult>| {
        c.and_then(|c| c.step.as_ref())
            .and_then(|st| rise_time(&st.time, &st.tendon_force, 0.1, 0.9))
    };
    let os_rigid_rise = os_rise(os_rigid);
    let os_tendon_rise = os_rise(os_tendon);
    let ms = |x: Option<f64>| x.map(|v| v * 1e3);
    let dt_ms = m.dt * 1e3;
    let fine_ms = m.fine_dt * 1e3;
    let rise = m.rise_rigid.as_ref().ok().and_then(|r| r.rise_time());
    let rise_fine = m.rise_rigid_fine.as_ref().ok().and_then(|r| r.rise_time());
    let note_of = |r: &Result<StepResponse, ProtocolError>| {
        r.as_ref()
            .err()
            .map(|e| crate::error_chain(e))
            .unwrap_or_default()
    };
    let rigid_note = note_of(&m.rise_rigid);
    let step_note = [rigid_note.clone(), note_of(&m.rise_rigid_fine)]
        .iter()
        .filter(|n| !n.is_empty())
        .cloned()
        .collect::<Vec<_>>()
        .join("; ");
    t.push(mark(
        Check::new(
            "soleus.rise_time",
            &format!(
                "soleus: isometric force rise 10–90 % after an excitation step, dt {dt_ms} ms"
            ),
            "ms",
            ms(rise),
            format!(
                "OpenSim {} ms (rigid tendon, RK-Merson fixed {dt_ms} ms)",
                ms(os_rigid_rise)
                    .map(|v| format!("{v:.1}"))
                    .unwrap_or_else(|| "—".into())
            ),
            Bound::None,
        ),
        &rigid_note,
    ));
    t.push(Check::new(
        "soleus.rise_time_fine",
        &format!("soleus: isometric force rise 10–90 %, dt {fine_ms} ms"),
        "ms",
        ms(rise_fine),
        "",
        Bound::None,
    ));
    t.push(mark(
        Check::new(
            "soleus.rise_time_dt_error",
            &format!("soleus: force rise at dt {dt_ms} ms vs {fine_ms} ms, |Δ| / fine"),
            "",
            rise.zip(rise_fine).map(|(a, b)| (a - b).abs() / b),
            "converged in dt: 0",
            Bound::AtMost(0.10),
        ),
        &step_note,
    ));
    t.push(mark(
        Check::new(
            "soleus.rise_time_opensim_error",
            &format!(
                "soleus: force rise at dt {dt_ms} ms vs the OpenSim equivalent, |Δ| / OpenSim"
            ),
            "",
            rise.zip(os_rigid_rise).map(|(a, b)| (a - b).abs() / b),
            format!(
                "OpenSim {} ms",
                ms(os_rigid_rise)
                    .map(|v| format!("{v:.1}"))
                    .unwrap_or_else(|| "—".into())
            ),
            Bound::AtMost(0.15),
        ),
        &rigid_note,
    ));
    let tendon_rise = m.rise_tendon.as_ref().ok().and_then(|r| r.rise_time());
    t.push(Check::new(
        "soleus.rise_time_tendon",
        &format!("soleus: force rise 10–90 % through the {k_mm} N/mm tendon, dt {dt_ms} ms"),
        "ms",
        ms(tendon_rise),
        format!(
            "OpenSim {} ms (compliant tendon)",
            ms(os_tendon_rise)
                .map(|v| format!("{v:.1}"))
                .unwrap_or_else(|| "—".into())
        ),
        Bound::None,
    ));
    if let Ok(r) = &m.rise_rigid {
        let os_f = os_rigid
            .and_then(|c| c.step.as_ref())
            .and_then(|st| st.tendon_force.last().copied());
        t.push(Check::new(
            "soleus.mvc_rigid_force",
            "soleus: isometric MVC tendon force, rigid insertion",
            "N",
            Some(r.last().tension),
            format!(
                "OpenSim {} N (rigid tendon)",
                os_f.map(|v| format!("{v:.0}"))
                    .unwrap_or_else(|| "—".into())
            ),
            Bound::None,
        ));
    }
    Table { checks: t }
}

/// The range of normalised lengths actually measured.
fn measured_range(s: &MuscleSummary, r: &[Result<LengthPoint, ProtocolError>]) -> (f64, f64) {
    r.iter()
        .filter_map(|p| p.as_ref().ok())
        .map(|p| 1.0 + p.offset / s.optimal_length)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        })
}

/// A CSV file being built: a header, then one row per call, fields as `Display` prints them.
struct Csv(String);

impl Csv {
    fn new(header: &str) -> Self {
        Self(format!("{header}\n"))
    }

    fn row(&mut self, fields: &[&dyn std::fmt::Display]) {
        for (i, f) in fields.iter().enumerate() {
            let sep = if i == 0 { "" } else { "," };
            let _ = write!(self.0, "{sep}{f}");
        }
        self.0.push('\n');
    }

    /// Writes the file `dir/name` and adds its path to `out`.
    fn write(&self, dir: &Path, name: &str, out: &mut Vec<PathBuf>) -> Result<(), ValidateError> {
        let p = dir.join(name);
        std::fs::write(&p, &self.0).map_err(|source| ValidateError::Io {
            path: p.display().to_string(),
            source,
        })?;
        out.push(p);
        Ok(())
    }
}

/// Writes the measured curves beside the OpenSim ones as CSV files into `dir`:
/// `block_force_length.csv`, `block_force_velocity.csv`, `soleus_force_length.csv`,
/// `soleus_staircase.csv`, `step_responses.csv`.
///
/// # Failures
/// [`ValidateError::Io`] naming the file.
pub fn write_data(
    dir: &Path,
    m: &Measurements,
    os: &OpensimResult,
) -> Result<Vec<PathBuf>, ValidateError> {
    let mut out = Vec::new();
    let b = &m.block;
    let s = &m.soleus;
    let floor = b.activation.min_activation;
    let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
    let ob = os.case(CASE_BLOCK);
    let mut t = Csv::new("norm_length,offset_m,myolattice_total_N,myolattice_passive_N,myolattice_fibre_length_m,opensim_total_N,opensim_passive_N,opensim_fibre_length_m");
    for p in m.block_fl.iter().flatten() {
        let l = b.rest_length + p.offset;
        let a = ob.and_then(|c| c.isometric_at(l, 1.0));
        let r = ob.and_then(|c| c.isometric_at(l, floor));
        t.row(&[
            &(1.0 + p.offset / (b.optimal_length * b.pennation.cos())),
            &p.offset,
            &p.total.tension,
            &p.passive.tension,
            &p.passive.fibre_length,
            &nan(a.map(|x| x.tendon_force)),
            &nan(r.map(|x| x.tendon_force)),
            &nan(r.map(|x| x.fiber_length)),
        ]);
    }
    t.write(dir, "block_force_length.csv", &mut out)?;
    let mut t =
        Csv::new("norm_velocity,velocity_m_s,myolattice_N,myolattice_fibre_velocity_m_s,opensim_N");
    for p in m.block_fv.iter().flatten() {
        let r = ob.and_then(|c| {
            c.isokinetic
                .iter()
                .find(|r| (r.velocity - p.velocity).abs() <= 1e-9 * p.velocity.abs())
        });
        t.row(&[
            &p.norm_velocity,
            &p.velocity,
            &p.tension,
            &p.fibre_velocity,
            &nan(r.map(|x| x.tendon_force)),
        ]);
    }
    t.write(dir, "block_force_velocity.csv", &mut out)?;
    let orr = os.case(CASE_SOLEUS_RIGID);
    let mut t = Csv::new("offset_m,myolattice_total_N,myolattice_passive_N,myolattice_active_N,myolattice_fibre_length_m,myolattice_pennation_deg,opensim_total_N,opensim_passive_N,opensim_active_N,opensim_fibre_length_m");
    for p in m.soleus_fl.iter().flatten() {
        let l = s.rest_length + p.offset;
        let a = orr.and_then(|c| c.isometric_at(l, 1.0));
        let r = orr.and_then(|c| c.isometric_at(l, floor));
        t.row(&[
            &p.offset,
            &p.total.tension,
            &p.passive.tension,
            &(p.total.tension - p.passive.tension),
            &p.passive.fibre_length,
            &deg(p.passive.pennation),
            &nan(a.map(|x| x.tendon_force)),
            &nan(r.map(|x| x.tendon_force)),
            &nan(a.zip(r).map(|(a, r)| a.tendon_force - r.tendon_force)),
            &nan(r.map(|x| x.fiber_length)),
        ]);
    }
    t.write(dir, "soleus_force_length.csv", &mut out)?;
    let mut t = Csv::new(
        "excitation,activation,tension_N,fibre_force_N,fibre_force_along_N,pennation_deg,settled",
    );
    if let Ok((pts, _)) = &m.staircase {
        for p in pts {
            t.row(&[
                &p.excitation,
                &p.sample.activation,
                &p.sample.tension,
                &p.sample.fibre_force,
                &p.sample.fibre_force_along,
                &deg(p.sample.pennation),
                &p.settled,
            ]);
        }
    }
    t.write(dir, "soleus_staircase.csv", &mut out)?;
    let mut t = Csv::new("series,time_s,tension_N,activation,fibre_length_m,pennation_deg");
    for (name, r) in [
        ("myolattice_isometric", &m.rise_rigid),
        ("myolattice_isometric_fine", &m.rise_rigid_fine),
        ("myolattice_tendon", &m.rise_tendon),
    ] {
        if let Ok(r) = r {
            for x in &r.samples {
                t.row(&[
                    &name,
                    &x.time,
                    &x.tension,
                    &x.activation,
                    &x.fibre_length,
                    &deg(x.pennation),
                ]);
            }
        }
    }
    for (name, c) in [
        ("opensim_rigid", os.case(CASE_SOLEUS_RIGID)),
        ("opensim_tendon", os.case(CASE_SOLEUS_TENDON)),
    ] {
        if let Some(st) = c.and_then(|c| c.step.as_ref()) {
            for i in 0..st.time.len() {
                t.row(&[
                    &name,
                    &st.time[i],
                    &st.tendon_force[i],
                    &st.activation[i],
                    &st.fiber_length[i],
                    &deg(st.pennation[i]),
                ]);
            }
        }
    }
    t.write(dir, "step_responses.csv", &mut out)?;
    Ok(out)
}

/// Draws a line chart into `dir/name` and adds it to `out`; a chart without any data is
/// skipped (the table says why), other plot errors are errors.
fn chart(
    dir: &Path,
    name: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    out: &mut Vec<PathBuf>,
) -> Result<(), ValidateError> {
    let p = dir.join(name);
    match plot::line_chart(&p, title, x_label, y_label, series) {
        Ok(()) => out.push(p),
        Err(plot::PlotError::NoData { .. }) => {}
        Err(e) => return Err(e.into()),
    }
    Ok(())
}

/// Draws the comparison plots into `dir`: `force_length_block.png`, `force_length_soleus.png`,
/// `force_velocity.png`, `force_rise.png`, `pennation_force.png`, each myolattice beside
/// OpenSim; returns the files written (a plot with no finite data at all is skipped).
///
/// # Failures
/// [`ValidateError::Plot`].
pub fn write_plots(
    dir: &Path,
    m: &Measurements,
    os: &OpensimResult,
) -> Result<Vec<PathBuf>, ValidateError> {
    let mut out = Vec::new();
    let b = &m.block;
    let s = &m.soleus;
    let floor = b.activation.min_activation;
    let fmax = b.max_isometric_force;
    let lnorm = |l: f64| 1.0 + (l - b.rest_length) / (b.optimal_length * b.pennation.cos());
    let pts = |f: &dyn Fn(&LengthPoint) -> (f64, f64), r: &[Result<LengthPoint, ProtocolError>]| {
        r.iter().flatten().map(f).collect::<Vec<_>>()
    };
    let os_rows = |c: Option<&CaseResult>, a: f64, f: &dyn Fn(f64, f64) -> (f64, f64)| {
        c.map(|c| {
            c.isometric
                .iter()
                .filter(|p| (p.activation - a).abs() < 1e-12)
                .map(|p| f(p.length, p.tendon_force))
                .collect::<Vec<_>>()
        })
        .unwrap_or_default()
    };
    let ob = os.case(CASE_BLOCK);
    let ml_t = pts(
        &|p| (1.0 + p.offset / b.optimal_length, p.total.tension / fmax),
        &m.block_fl,
    );
    let ml_p = pts(
        &|p| (1.0 + p.offset / b.optimal_length, p.passive.tension / fmax),
        &m.block_fl,
    );
    let os_t = os_rows(ob, 1.0, &|l, f| (lnorm(l), f / fmax));
    let os_p = os_rows(ob, floor, &|l, f| (lnorm(l), f / fmax));
    chart(
        dir,
        "force_length_block.png",
        "Parallel-fibred block: isometric force–length (rigid tendon)",
        "fibre length / L_opt",
        "tendon force / F_max",
        &[
            Series {
                name: "myolattice total",
                points: &ml_t,
            },
            Series {
                name: "OpenSim total",
                points: &os_t,
            },
            Series {
                name: "myolattice passive",
                points: &ml_p,
            },
            Series {
                name: "OpenSim passive",
                points: &os_p,
            },
        ],
        &mut out,
    )?;

    let orr = os.case(CASE_SOLEUS_RIGID);
    let ml_a = pts(
        &|p| (p.offset * 1e3, p.total.tension - p.passive.tension),
        &m.soleus_fl,
    );
    let ml_sp = pts(&|p| (p.offset * 1e3, p.passive.tension), &m.soleus_fl);
    let os_1 = os_rows(orr, 1.0, &|l, f| ((l - s.rest_length) * 1e3, f));
    let os_0 = os_rows(orr, floor, &|l, f| ((l - s.rest_length) * 1e3, f));
    let os_a: Vec<(f64, f64)> = os_1
        .iter()
        .zip(&os_0)
        .map(|(a, r)| (a.0, a.1 - r.1))
        .collect();
    chart(
        dir,
        "force_length_soleus.png",
        "Soleus: isometric force–length (rigid tendon)",
        "muscle–tendon length change (mm)",
        "tendon force (N)",
        &[
            Series {
                name: "myolattice active",
                points: &ml_a,
            },
            Series {
                name: "OpenSim active",
                points: &os_a,
            },
            Series {
                name: "myolattice passive",
                points: &ml_sp,
            },
            Series {
                name: "OpenSim passive",
                points: &os_0,
            },
        ],
        &mut out,
    )?;

    let mut ml_v: Vec<(f64, f64)> = m
        .block_fv
        .iter()
        .flatten()
        .map(|p| (p.norm_velocity, p.tension / fmax))
        .collect();
    if let Some(iso) = m.block_fl.iter().flatten().find(|p| p.offset.abs() < 1e-12) {
        ml_v.push((0.0, iso.total.tension / fmax));
    }
    ml_v.sort_by(|a, b| a.0.total_cmp(&b.0));
    let vscale = b.max_contraction_velocity * b.optimal_length;
    let os_v: Vec<(f64, f64)> = ob
        .map(|c| {
            c.isokinetic
                .iter()
                .map(|r| (r.velocity / vscale, r.tendon_force / fmax))
                .collect()
        })
        .unwrap_or_default();
    chart(
        dir,
        "force_velocity.png",
        "Parallel-fibred block: isokinetic force–velocity at L_opt",
        "muscle–tendon velocity / (v_max L_opt)",
        "tendon force / F_max",
        &[
            Series {
                name: "myolattice",
                points: &ml_v,
            },
            Series {
                name: "OpenSim",
                points: &os_v,
            },
        ],
        &mut out,
    )?;

    let series = |r: &Result<StepResponse, ProtocolError>,
                  f: &dyn Fn(&super::Sample) -> (f64, f64)| {
        r.as_ref()
            .map(|r| r.samples.iter().map(f).collect::<Vec<_>>())
            .unwrap_or_default()
    };
    let os_series = |c: &str, f: &dyn Fn(&super::reference::OpensimSeries, usize) -> (f64, f64)| {
        os.case(c)
            .and_then(|c| c.step.as_ref())
            .map(|st| (0..st.time.len()).map(|i| f(st, i)).collect::<Vec<_>>())
            .unwrap_or_default()
    };
    let r1 = series(&m.rise_rigid, &|x| (x.time * 1e3, x.tension));
    let r2 = series(&m.rise_rigid_fine, &|x| (x.time * 1e3, x.tension));
    let r3 = series(&m.rise_tendon, &|x| (x.time * 1e3, x.tension));
    let o1 = os_series(CASE_SOLEUS_RIGID, &|st, i| {
        (st.time[i] * 1e3, st.tendon_force[i])
    });
    let o2 = os_series(CASE_SOLEUS_TENDON, &|st, i| {
        (st.time[i] * 1e3, st.tendon_force[i])
    });
    let dt_ms = m.dt * 1e3;
    let fine_ms = m.fine_dt * 1e3;
    let n1 = format!("myolattice rigid, dt {dt_ms} ms");
    let n2 = format!("myolattice rigid, dt {fine_ms} ms");
    let n3 = format!("myolattice tendon {:.0} N/mm", m.tendon_stiffness / 1e3);
    chart(
        dir,
        "force_rise.png",
        "Soleus: tendon force after an excitation step at t = 0",
        "time (ms)",
        "tendon force (N)",
        &[
            Series {
                name: &n1,
                points: &r1,
            },
            Series {
                name: &n2,
                points: &r2,
            },
            Series {
                name: "OpenSim rigid tendon",
                points: &o1,
            },
            Series {
                name: &n3,
                points: &r3,
            },
            Series {
                name: "OpenSim compliant tendon",
                points: &o2,
            },
        ],
        &mut out,
    )?;

    let pf = series(&m.rise_tendon, &|x| (x.tension, deg(x.pennation)));
    let opf = os_series(CASE_SOLEUS_TENDON, &|st, i| {
        (st.tendon_force[i], deg(st.pennation[i]))
    });
    chart(
        dir,
        "pennation_force.png",
        "Soleus: pennation against tendon force, step through the tendon",
        "tendon force (N)",
        "mean pennation (deg)",
        &[
            Series {
                name: &n3,
                points: &pf,
            },
            Series {
                name: "OpenSim compliant tendon",
                points: &opf,
            },
        ],
        &mut out,
    )?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::StepError;
    use crate::validate::reference::{OpensimPoint, OpensimSeries};
    use crate::validate::Sample;

    /// Tendon force of a made-up muscle at length change `d` (m) and activation `a`.
    fn force(d: f64, a: f64) -> f64 {
        a * 1000.0 * (-(d / 0.012).powi(2)).exp() + 20.0 * (1.0 + 40.0 * d).max(0.0)
    }

    fn fibre(d: f64) -> f64 {
        0.035 + d
    }

    fn response(dt: f64, duration: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
        let n = (duration / dt).round() as usize;
        let t: Vec<f64> = (0..=n).map(|i| i as f64 * dt).collect();
        let up = |t: f64| 1.0 - (-t / 0.03).exp();
        let f = t.iter().map(|&t| 1000.0 * up(t)).collect();
        let pen = t.iter().map(|&t| 0.56 + 0.17 * up(t)).collect();
        let lf = t.iter().map(|&t| 0.035 - 0.006 * up(t)).collect();
        (t, f, pen, lf)
    }

    fn step_response(dt: f64, duration: f64) -> StepResponse {
        let (t, f, pen, lf) = response(dt, duration);
        StepResponse {
            samples: (0..t.len())
                .map(|i| Sample {
                    time: t[i],
                    tension: f[i],
                    pennation: pen[i],
                    fibre_length: lf[i],
                    activation: 1.0,
                    ..Default::default()
                })
                .collect(),
            rest_thickness: Some(0.02),
            final_thickness: Some(0.0199),
            max_volume_error: 1e-5,
            dt,
        }
    }

    fn length_point(d: f64) -> LengthPoint {
        let s = |a: f64| Sample {
            offset: d,
            tension: force(d, a),
            fibre_length: fibre(d),
            ..Default::default()
        };
        LengthPoint {
            offset: d,
            passive: s(0.01),
            total: s(1.0),
            settled: true,
            max_volume_error: 2e-5,
        }
    }

    /// Made-up myolattice measurements and an OpenSim result that agree exactly.
    fn agreeing() -> (Measurements, OpensimResult) {
        let opts = Options::default();
        let (block, soleus) = summarise(&opts).unwrap();
        let request = opensim_request(&opts, &block, &soleus);
        let cases = request
            .cases
            .iter()
            .map(|c| {
                let iso = c.isometric.as_ref().unwrap();
                let mut isometric = Vec::new();
                for &l in &iso.lengths {
                    for &a in &iso.activations {
                        let d = l - c.rest_length;
                        isometric.push(OpensimPoint {
                            length: l,
                            activation: a,
                            tendon_force: force(d, a),
                            active_fiber_force: 0.0,
                            passive_fiber_force: 0.0,
                            fiber_length: fibre(d),
                            fiber_velocity: 0.0,
                            pennation: 0.0,
                            velocity: 0.0,
                        });
                    }
                }
                let isokinetic = c
                    .isokinetic
                    .iter()
                    .flat_map(|k| k.velocities.iter())
                    .map(|&v| OpensimPoint {
                        length: c.rest_length,
                        activation: 1.0,
                        tendon_force: 100.0 + 50.0 * v,
                        active_fiber_force: 0.0,
                        passive_fiber_force: 0.0,
                        fiber_length: 0.04,
                        fiber_velocity: v,
                        pennation: 0.0,
                        velocity: v,
                    })
                    .collect();
                let step = c.step.as_ref().map(|s| {
                    let (time, tendon_force, pennation, fiber_length) = response(s.dt, s.duration);
                    OpensimSeries {
                        activation: vec![1.0; time.len()],
                        active_fiber_force: vec![0.0; time.len()],
                        passive_fiber_force: vec![0.0; time.len()],
                        time,
                        tendon_force,
                        pennation,
                        fiber_length,
                        integrator: "test".into(),
                    }
                });
                CaseResult {
                    name: c.name.clone(),
                    tendon_strain_at_one_norm_force: None,
                    isometric,
                    isokinetic,
                    step,
                }
            })
            .collect();
        let os = OpensimResult {
            format: crate::validate::RESULT_FORMAT.into(),
            version: 1,
            opensim_version: "4.6".into(),
            cases,
        };
        let block_fl = opts
            .block_lengths
            .iter()
            .map(|ln| Ok(length_point((ln - 1.0) * block.optimal_length)))
            .collect();
        let vscale = block.max_contraction_velocity * block.optimal_length;
        let block_fv = opts
            .block_velocities
            .iter()
            .map(|&vn| {
                Ok(IsokineticPoint {
                    norm_velocity: vn,
                    velocity: vn * vscale,
                    tension: 100.0 + 50.0 * vn * vscale,
                    fibre_velocity: vn * vscale,
                    fibre_length: block.optimal_length,
                    max_volume_error: 0.0,
                })
            })
            .collect();
        let soleus_fl = opts
            .soleus_offsets
            .iter()
            .map(|&d| Ok(length_point(d)))
            .collect();
        let stairs = opts
            .staircase
            .iter()
            .map(|&e| StaircasePoint {
                excitation: e,
                sample: Sample {
                    tension: 950.0 * e,
                    fibre_force_along: 1000.0 * e,
                    ..Default::default()
                },
                settled: true,
            })
            .collect();
        let m = Measurements {
            block,
            soleus,
            block_fl,
            block_fv,
            soleus_fl,
            staircase: Ok((stairs, 3e-5)),
            rise_rigid: Ok(step_response(opts.config.dt, opts.rise_duration)),
            rise_rigid_fine: Ok(step_response(opts.fine_dt, opts.rise_duration)),
            rise_tendon: Ok(step_response(opts.config.dt, opts.rise_duration)),
            tendon_stiffness: opts.tendon_stiffness,
            dt: opts.config.dt,
            fine_dt: opts.fine_dt,
            settle_max_time: opts.settle.max_time,
            block_whole_face: false,
        };
        (m, os)
    }

    fn row<'a>(t: &'a Table, id: &str) -> &'a Check {
        t.checks
            .iter()
            .find(|c| c.id == id)
            .unwrap_or_else(|| panic!("no row {id}"))
    }

    #[test]
    fn agreeing_curves_pass_every_check_and_every_file_is_written() {
        let (m, os) = agreeing();
        let t = evaluate(&m, &os);
        assert!(t.failures().is_empty(), "{}", t.summary());
        assert_eq!(t.passes().len(), 17, "{}", t.summary());
        for id in [
            "block.fl_total_error",
            "block.fl_passive_error",
            "block.fv_m50",
            "soleus.fl_active_error",
        ] {
            assert!(row(&t, id).value.unwrap() < 1e-12, "{id}");
        }
        assert!((row(&t, "block.fibre_excursion").value.unwrap() - 1.0).abs() < 1e-9);
        assert!((row(&t, "soleus.tendon_force_fraction").value.unwrap() - 0.95).abs() < 1e-12);
        assert_eq!(row(&t, "soleus.fl_active_optimum").value, Some(0.0));
        // first-order rise τ = 30 ms: 10–90 % = τ ln 9
        let rise = row(&t, "soleus.rise_time").value.unwrap();
        assert!((rise - 30.0 * 9f64.ln()).abs() < 0.05, "{rise}");
        assert!(
            (row(&t, "soleus.pennation_rise").value.unwrap() - 0.17f64.to_degrees()).abs() < 0.01
        );
        assert!((row(&t, "soleus.thickness_change").value.unwrap() + 0.5).abs() < 1e-9);

        let dir = tempfile::tempdir().unwrap();
        let data = write_data(dir.path(), &m, &os).unwrap();
        assert_eq!(data.len(), 5);
        let block = std::fs::read_to_string(dir.path().join("block_force_length.csv")).unwrap();
        assert_eq!(block.lines().count(), 1 + m.block_fl.len());
        let plots = write_plots(dir.path(), &m, &os).unwrap();
        assert_eq!(plots.len(), 5);
        for p in plots {
            assert!(
                std::fs::metadata(&p).unwrap().len() > 10_000,
                "{}",
                p.display()
            );
        }
    }

    #[test]
    fn one_bad_measurement_fails_only_its_checks() {
        let (mut m, os) = agreeing();
        // 10 % of F_max too much at one length
        if let Ok(p) = &mut m.block_fl[3] {
            p.total.tension += 0.1 * m.block.max_isometric_force;
        }
        m.rise_rigid_fine = Err(ProtocolError::Step {
            protocol: "soleus isometric step, fine dt".into(),
            source: StepError::Inverted {
                step: 7,
                cell: [1, 2, 3],
            },
        });
        m.soleus_fl[0] = Err(ProtocolError::Step {
            protocol: "force-length at -10.0 mm".into(),
            source: StepError::Inverted {
                step: 3,
                cell: [0, 0, 0],
            },
        });
        let t = evaluate(&m, &os);
        let mut fails: Vec<&str> = t.failures().iter().map(|c| c.id.as_str()).collect();
        fails.sort();
        assert_eq!(
            fails,
            [
                "block.fl_total_error",
                "soleus.fl_active_error",
                "soleus.fl_active_optimum",
                "soleus.rise_time_dt_error",
                "soleus.volume_error_max",
            ],
            "{}",
            t.summary()
        );
        let e = row(&t, "block.fl_total_error").value.unwrap();
        assert!((e - 0.1).abs() < 1e-9, "{e}");
        assert!(row(&t, "soleus.rise_time_dt_error")
            .note
            .contains("inverted"));
        assert!(!row(&t, "soleus.fl_active_error").complete);
        // with no OpenSim data at all every comparison fails, nothing panics, plots of
        // myolattice alone are still drawn
        let none = OpensimResult {
            cases: vec![],
            ..os
        };
        let t = evaluate(&m, &none);
        assert!(t.failures().len() >= 10, "{}", t.summary());
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(write_plots(dir.path(), &m, &none).unwrap().len(), 5);
    }
}
