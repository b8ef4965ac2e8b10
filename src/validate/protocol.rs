//! Experimental protocols run on a [`Muscle`]: quasi-static isometric length sweeps,
//! isokinetic ramps, excitation steps and activation staircases, each measured at the
//! tendon as a muscle physiologist would.
//!
//! The protocols only use the muscle's public driving interface (excitation, muscle–tendon
//! length, step, state, tension), so they work for any mechanics behind it.

use nalgebra::Vector3;
use thiserror::Error;

use crate::mechanics::{
    ActivationDynamics, DeGrooteFregly2016, InsertionMode, MechanicsConfig, MechanicsError, Muscle,
    StepError,
};
use crate::model::{Face, MuscleModel};
use crate::spline::BSplineSolid;

/// A protocol that could not be run to its end.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{InsertionMode, MechanicsConfig};
/// use myolattice::validate::{parallel_block, ProtocolError, Run};
/// // a time step over the mechanics' 10 ms limit: the muscle cannot be built
/// let config = MechanicsConfig { dt: 0.02, ..MechanicsConfig::default() };
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let e = Run::new("my sweep", &block, &config, InsertionMode::Isometric).unwrap_err();
/// assert!(matches!(e, ProtocolError::Build { .. }));
/// // the error names the protocol, its source the field at fault
/// assert_eq!(e.to_string(), "my sweep: cannot build the muscle");
/// let cause = std::error::Error::source(&e).unwrap().to_string();
/// assert!(cause.contains("`dt`") && cause.contains("0.02"));
/// ```
#[derive(Debug, Error)]
pub enum ProtocolError {
    /// The muscle could not be built for the protocol.
    #[error("{protocol}: cannot build the muscle")]
    Build {
        /// Protocol name.
        protocol: String,
        /// Why.
        #[source]
        source: MechanicsError,
    },
    /// A step failed (the mechanics rolled it back).
    #[error("{protocol}")]
    Step {
        /// Protocol name.
        protocol: String,
        /// The step error.
        #[source]
        source: StepError,
    },
}

/// How the rest pennation angle handed to a lumped model is measured.
///
/// # Examples
///
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::validate::{parallel_block, MuscleSummary, PennationMeasure};
/// let m = Muscle::new(&parallel_block(0.04, 0.02, 0.02), &MechanicsConfig::default()).unwrap();
/// // Fibres of a parallel block run along its axis: zero pennation measured from the axis.
/// let axis = MuscleSummary::of(&m, PennationMeasure::Axis);
/// assert!(axis.pennation.abs() < 1e-9);
/// // The measure changes only the angle, not the other parameters.
/// let apo = MuscleSummary::of(&m, PennationMeasure::Aponeurosis);
/// assert_eq!(apo.max_isometric_force, axis.max_isometric_force);
/// assert_eq!(apo.optimal_length, axis.optimal_length);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PennationMeasure {
    /// Mean of the fibres' reported pennation (angle to the origin aponeurosis), as for a
    /// pennate muscle whose aponeuroses run along the line of action.
    Aponeurosis,
    /// Mean angle between each fibre's chord and the muscle's axis (from the centre of the
    /// origin face to the centre of the insertion face), as for a parallel-fibred muscle whose
    /// end faces are the tendon plates. Geometric: where the mechanics attaches its tendon
    /// does not enter.
    Axis,
}

/// The architecture parameters of a lumped Hill model equivalent to a muscle at rest
/// (REFERENCE: "Muscle-level references"): F_max = Σ fibre F_max, L_opt = mean rest fibre
/// length, α_opt = mean rest pennation, tendon slack length L_MT,rest − L_opt cos α_opt, so
/// that the lumped fibre sits at L_opt at the rest muscle–tendon length.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::validate::{parallel_block, MuscleSummary, PennationMeasure};
/// let model = parallel_block(0.04, 0.02, 0.02);
/// let m = Muscle::new(&model, &MechanicsConfig::default()).unwrap();
/// let s = MuscleSummary::of(&m, PennationMeasure::Axis);
/// assert!((s.optimal_length - 0.04).abs() < 1e-9);
/// assert!(s.pennation.abs() < 1e-9);
/// assert!((s.max_isometric_force - 0.3e6 * 0.02 * 0.02).abs() < 1e-6);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct MuscleSummary {
    /// Model name.
    pub name: String,
    /// Number of fibres.
    pub fibres: usize,
    /// Σ fibre F_max (N).
    pub max_isometric_force: f64,
    /// Mean rest fibre length (m).
    pub optimal_length: f64,
    /// Mean rest pennation (rad).
    pub pennation: f64,
    /// Largest relative deviation of a fibre's L_opt from the mean.
    pub optimal_length_spread: f64,
    /// Rest muscle–tendon length (m).
    pub rest_length: f64,
    /// Tendon slack length of the lumped model (m).
    pub tendon_slack_length: f64,
    /// v_max in optimal lengths per second (of fibre 0).
    pub max_contraction_velocity: f64,
    /// Fibre damping β (of fibre 0).
    pub fibre_damping: f64,
    /// Curve shapes (of fibre 0).
    pub curves: DeGrooteFregly2016,
    /// Activation dynamics of the muscle.
    pub activation: ActivationDynamics,
    /// Rest volume (m³).
    pub rest_volume: f64,
    /// Rest thickness between the origin and insertion faces (m), see [`thickness`].
    pub rest_thickness: Option<f64>,
}

impl MuscleSummary {
    /// Reads the summary of a muscle at its current (rest) state.
    pub fn of(muscle: &Muscle, pennation: PennationMeasure) -> Self {
        let n = muscle.fibre_count();
        let params: Vec<_> = (0..n).map(|f| *muscle.fibre_model(f).params()).collect();
        let f_max: f64 = params.iter().map(|p| p.max_isometric_force).sum();
        let l_opt = params.iter().map(|p| p.optimal_length).sum::<f64>() / n as f64;
        let spread = params
            .iter()
            .map(|p| (p.optimal_length / l_opt - 1.0).abs())
            .fold(0.0, f64::max);
        let alpha = match pennation {
            PennationMeasure::Aponeurosis => {
                muscle
                    .state()
                    .fibres
                    .iter()
                    .map(|f| f.pennation)
                    .sum::<f64>()
                    / n as f64
            }
            PennationMeasure::Axis => {
                let solid = muscle.current_solid();
                let (uo, ui) = if muscle.model().origin == Face::U0 {
                    (0.0, 1.0)
                } else {
                    (1.0, 0.0)
                };
                let e = (solid.eval(ui, 0.5, 0.5) - solid.eval(uo, 0.5, 0.5)).normalize();
                (0..n)
                    .map(|f| {
                        let p = muscle.fibre_polyline(f, 2);
                        let d = p[1] - p[0];
                        (d.dot(&e).abs() / d.norm()).clamp(0.0, 1.0).acos()
                    })
                    .sum::<f64>()
                    / n as f64
            }
        };
        let rest_length = muscle.rest_muscle_tendon_length();
        Self {
            name: muscle.model().name.clone(),
            fibres: n,
            max_isometric_force: f_max,
            optimal_length: l_opt,
            pennation: alpha,
            optimal_length_spread: spread,
            rest_length,
            tendon_slack_length: rest_length - l_opt * alpha.cos(),
            max_contraction_velocity: params[0].max_contraction_velocity,
            fibre_damping: params[0].damping,
            curves: params[0].curves,
            activation: muscle.config().activation,
            rest_volume: muscle.state().rest_volume,
            rest_thickness: thickness(muscle.current_solid(), muscle.model()),
        }
    }
}

/// What is measured at the tendon and in the fibres after one step.
///
/// # Examples
///
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::validate::{parallel_block, Sample};
/// let m = Muscle::new(&parallel_block(0.04, 0.02, 0.02), &MechanicsConfig::default()).unwrap();
/// let s = Sample::of(&m, 0.0);
/// // At rest: fibres as long as the block; activation the mean over the fibres and the
/// // force along the line of action Σ F cos α, recomputed from the state.
/// assert!((s.fibre_length - 0.04).abs() < 1e-9);
/// let f = &m.state().fibres;
/// let mean = f.iter().map(|x| x.activation).sum::<f64>() / f.len() as f64;
/// assert!((s.activation - mean).abs() < 1e-15 && (0.0..=1.0).contains(&s.activation));
/// let along: f64 = f.iter().map(|x| (x.active_force + x.passive_force) * x.pennation.cos()).sum();
/// assert!((s.fibre_force_along - along).abs() <= 1e-12 * (1.0 + along.abs()));
/// ```
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Sample {
    /// Simulation time (s).
    pub time: f64,
    /// Muscle–tendon length change from rest imposed by the protocol (m).
    pub offset: f64,
    /// Tendon tension (N), [`Muscle::tension`].
    pub tension: f64,
    /// Mean fibre activation.
    pub activation: f64,
    /// Mean fibre length (m).
    pub fibre_length: f64,
    /// Mean fibre velocity (m/s).
    pub fibre_velocity: f64,
    /// Mean pennation (rad).
    pub pennation: f64,
    /// Σ (F_active + F_passive) over the fibres (N).
    pub fibre_force: f64,
    /// Σ (F_active + F_passive) cos α over the fibres (N).
    pub fibre_force_along: f64,
    /// Relative volume error.
    pub volume_error: f64,
}

impl Sample {
    /// Reads a sample from a muscle's last state.
    pub fn of(muscle: &Muscle, offset: f64) -> Self {
        let s = muscle.state();
        let n = s.fibres.len().max(1) as f64;
        let mut out = Sample {
            time: s.time,
            offset,
            tension: muscle.tension(),
            volume_error: s.volume_error,
            ..Default::default()
        };
        for f in &s.fibres {
            out.activation += f.activation / n;
            out.fibre_length += f.length / n;
            out.fibre_velocity += f.velocity / n;
            out.pennation += f.pennation / n;
            let force = f.active_force + f.passive_force;
            out.fibre_force += force;
            out.fibre_force_along += force * f.pennation.cos();
        }
        out
    }
}

/// Settings shared by the quasi-static protocols.
///
/// # Examples
///
/// ```
/// use myolattice::validate::Settle;
/// let s = Settle::default();
/// // A consistent hold: the settling window fits in the shortest hold, which is shorter
/// // than the longest one.
/// assert!(s.window <= s.min_time && s.min_time < s.max_time);
/// assert!(s.tolerance > 0.0 && s.ramp_speed > 0.0);
/// let quick = Settle { max_time: 0.2, ..s };
/// assert_eq!(quick.window, s.window);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settle {
    /// Shortest hold (s).
    pub min_time: f64,
    /// Longest hold (s); a hold that has not settled by then is reported as not settled.
    pub max_time: f64,
    /// Window over which the tension must change by less than `tolerance` (s).
    pub window: f64,
    /// Tolerated tension change over `window`, as a fraction of F_max.
    pub tolerance: f64,
    /// Speed of the slow length ramps that bring the muscle to a new length (m/s).
    pub ramp_speed: f64,
}

impl Default for Settle {
    fn default() -> Self {
        Self {
            min_time: 0.05,
            max_time: 0.6,
            window: 0.02,
            tolerance: 1e-3,
            ramp_speed: 0.1,
        }
    }
}

/// A muscle being driven by a protocol: tracks the imposed length change and the largest
/// volume error seen.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{InsertionMode, MechanicsConfig};
/// use myolattice::validate::{parallel_block, Run};
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let mut run = Run::new("stretch", &block, &MechanicsConfig::default(), InsertionMode::Prescribed).unwrap();
/// let rest = run.sample();
/// assert_eq!((run.steps, rest.offset, rest.time), (0, 0.0, 0.0));
/// // a 1 mm stretch at 0.1 m/s: ceil(1 mm / (0.1 m/s · dt)) steps, ending at the target
/// let dt = run.muscle().dt();
/// run.ramp_to(1e-3, 0.1).unwrap();
/// let n = (1e-3 / (0.1 * dt)).ceil() as u64;
/// let s = run.sample();
/// assert_eq!(run.steps, n);
/// assert!((s.offset - 1e-3).abs() < 1e-15 && (s.time - n as f64 * dt).abs() < 1e-12);
/// // the insertion is driven: the fibres are longer than at rest
/// assert!(s.fibre_length > rest.fibre_length);
/// assert!(run.max_volume_error >= s.volume_error.abs());
/// ```
#[derive(Debug)]
pub struct Run {
    muscle: Muscle,
    protocol: String,
    offset: f64,
    f_max: f64,
    /// Largest |relative volume error| over every step so far.
    pub max_volume_error: f64,
    /// Steps taken.
    pub steps: u64,
}

impl Run {
    /// Builds the muscle for a protocol with the insertion held as `mode`.
    ///
    /// # Failures
    /// [`ProtocolError::Build`] when the muscle cannot be built.
    pub fn new(
        protocol: &str,
        model: &MuscleModel,
        config: &MechanicsConfig,
        mode: InsertionMode,
    ) -> Result<Self, ProtocolError> {
        let mut config = config.clone();
        config.insertion.mode = mode;
        config.insertion.trajectory.clear();
        let muscle = Muscle::new(model, &config).map_err(|source| ProtocolError::Build {
            protocol: protocol.into(),
            source,
        })?;
        let f_max = (0..muscle.fibre_count())
            .map(|f| muscle.fibre_model(f).params().max_isometric_force)
            .sum();
        Ok(Self {
            muscle,
            protocol: protocol.into(),
            offset: 0.0,
            f_max,
            max_volume_error: 0.0,
            steps: 0,
        })
    }

    /// The muscle.
    pub fn muscle(&self) -> &Muscle {
        &self.muscle
    }

    /// The current sample (after the last step, or at rest).
    pub fn sample(&self) -> Sample {
        Sample::of(&self.muscle, self.offset)
    }

    /// Sets every group's excitation.
    pub fn excite(&mut self, e: f64) {
        self.muscle.set_excitation(e);
    }

    /// One step at muscle–tendon length change `offset` (m, from rest).
    ///
    /// # Failures
    /// [`ProtocolError::Step`] when the mechanics rejects the step.
    pub fn step_at(&mut self, offset: f64) -> Result<Sample, ProtocolError> {
        self.offset = offset;
        let rest = self.muscle.rest_muscle_tendon_length();
        self.muscle.set_muscle_tendon_length(rest + offset);
        self.muscle.step().map_err(|source| ProtocolError::Step {
            protocol: self.protocol.clone(),
            source,
        })?;
        self.steps += 1;
        let s = self.sample();
        self.max_volume_error = self.max_volume_error.max(s.volume_error.abs());
        Ok(s)
    }

    /// Moves the length change linearly to `target` at `speed` (m/s).
    ///
    /// # Failures
    /// As [`Run::step_at`].
    pub fn ramp_to(&mut self, target: f64, speed: f64) -> Result<(), ProtocolError> {
        let h = self.muscle.dt();
        let start = self.offset;
        let n = ((target - start).abs() / (speed * h)).ceil() as usize;
        for i in 1..=n {
            self.step_at(start + (target - start) * i as f64 / n as f64)?;
        }
        Ok(())
    }

    /// Holds the current length until the tension settles (see [`Settle`]); returns the last
    /// sample and whether it settled.
    ///
    /// # Failures
    /// As [`Run::step_at`].
    pub fn settle(&mut self, s: &Settle) -> Result<(Sample, bool), ProtocolError> {
        let h = self.muscle.dt();
        let window = ((s.window / h).round() as usize).max(1);
        let min = (s.min_time / h).round() as usize;
        let max = ((s.max_time / h).round() as usize).max(min + window);
        let mut ring = vec![f64::NAN; window];
        let tol = s.tolerance * self.f_max;
        let mut last = self.sample();
        for i in 0..max {
            last = self.step_at(self.offset)?;
            let old = ring[i % window];
            ring[i % window] = last.tension;
            if i >= min.max(window) && (last.tension - old).abs() < tol {
                return Ok((last, true));
            }
        }
        Ok((last, false))
    }
}

/// One length of an isometric force–length sweep.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// use myolattice::validate::{force_length, parallel_block};
/// # use myolattice::validate::Settle;
/// // short holds keep the example quick
/// let settle = Settle { min_time: 0.004, max_time: 0.008, window: 0.002, ..Settle::default() };
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let points = force_length(&block, &MechanicsConfig::default(), &[0.0], &settle);
/// let p = points[0].as_ref().unwrap();
/// assert_eq!((p.offset, p.passive.offset, p.total.offset), (0.0, 0.0, 0.0));
/// // the relaxed hold comes first, then the excited one, with more activation
/// assert!(p.total.time > p.passive.time);
/// assert!(p.total.activation > p.passive.activation);
/// assert!(p.max_volume_error >= p.passive.volume_error.abs().max(p.total.volume_error.abs()));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LengthPoint {
    /// Muscle–tendon length change from rest (m).
    pub offset: f64,
    /// Relaxed (zero excitation) sample.
    pub passive: Sample,
    /// Fully excited sample.
    pub total: Sample,
    /// Whether both holds settled.
    pub settled: bool,
    /// Largest |relative volume error| during the run.
    pub max_volume_error: f64,
}

/// Isometric force–length: for each length change (m), a fresh muscle with a kinematically
/// driven insertion (prescribed mode, a rigid tendon) is ramped slowly to the length, held
/// relaxed until the tension settles (passive), then fully excited and held until it settles
/// again (total). Lengths run in parallel; each has its own result, so a length the mechanics
/// cannot reach leaves the others.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// use myolattice::validate::{force_length, parallel_block, Settle};
/// // a time step over the mechanics' 10 ms limit: no muscle can be built
/// let bad = MechanicsConfig { dt: 0.02, ..MechanicsConfig::default() };
/// let block = parallel_block(0.04, 0.02, 0.02);
/// // each length has its own result, named by its length change
/// let r = force_length(&block, &bad, &[-1e-3, 2e-3], &Settle::default());
/// let e: Vec<String> = r.iter().map(|p| p.as_ref().unwrap_err().to_string()).collect();
/// assert_eq!(e, ["force-length at -1.0 mm: cannot build the muscle", "force-length at +2.0 mm: cannot build the muscle"]);
/// ```
/// See [`LengthPoint`] for a sweep that runs.
pub fn force_length(
    model: &MuscleModel,
    config: &MechanicsConfig,
    offsets: &[f64],
    settle: &Settle,
) -> Vec<Result<LengthPoint, ProtocolError>> {
    use rayon::prelude::*;
    offsets
        .par_iter()
        .map(|&d| {
            let mut run = Run::new(
                &format!("force-length at {:+.1} mm", d * 1e3),
                model,
                config,
                InsertionMode::Prescribed,
            )?;
            run.ramp_to(d, settle.ramp_speed)?;
            let (passive, ok1) = run.settle(settle)?;
            run.excite(1.0);
            let (total, ok2) = run.settle(settle)?;
            Ok(LengthPoint {
                offset: d,
                passive,
                total,
                settled: ok1 && ok2,
                max_volume_error: run.max_volume_error,
            })
        })
        .collect()
}

/// One isokinetic contraction.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{InsertionMode, MechanicsConfig};
/// use myolattice::validate::{force_velocity, parallel_block, MuscleSummary, PennationMeasure, Run};
/// # use myolattice::validate::Settle;
/// // short holds keep the example quick
/// let settle = Settle { min_time: 0.004, max_time: 0.008, window: 0.002, ..Settle::default() };
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let config = MechanicsConfig::default();
/// let rest = Run::new("summary", &block, &config, InsertionMode::Isometric).unwrap();
/// let s = MuscleSummary::of(rest.muscle(), PennationMeasure::Axis);
/// // shortening at a quarter of v_max through ±0.5 mm about the rest length, and isometric
/// let points = force_velocity(&block, &config, &s, &[-0.25, 0.0], 5e-4, &settle);
/// let (short, iso) = (points[0].as_ref().unwrap(), points[1].as_ref().unwrap());
/// let v = -0.25 * s.max_contraction_velocity * s.optimal_length;
/// assert_eq!((short.norm_velocity, short.velocity), (-0.25, v));
/// assert_eq!((iso.norm_velocity, iso.velocity), (0.0, 0.0));
/// // the fibres of the driven block shorten with it
/// assert!(short.fibre_velocity < 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IsokineticPoint {
    /// Muscle–tendon velocity in v_max·L_opt (negative = shortening).
    pub norm_velocity: f64,
    /// Muscle–tendon velocity (m/s).
    pub velocity: f64,
    /// Tendon tension as the length passes the rest length (N), interpolated between steps.
    pub tension: f64,
    /// Mean fibre velocity there (m/s).
    pub fibre_velocity: f64,
    /// Mean fibre length there (m).
    pub fibre_length: f64,
    /// Largest |relative volume error| during the run.
    pub max_volume_error: f64,
}

/// Isokinetic force–velocity: with the insertion driven kinematically, the muscle is brought
/// to `span` (m) before the rest length on the side it comes from, fully excited and held until
/// it settles, then moved at constant velocity `norm_velocity · v_max · L_opt` through the rest
/// length, where the tension is read. Velocities run in parallel, each with its own result.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle};
/// use myolattice::validate::{force_velocity, parallel_block, MuscleSummary, PennationMeasure, Settle};
/// // a time step over the mechanics' 10 ms limit: no muscle can be built
/// let bad = MechanicsConfig { dt: 0.02, ..MechanicsConfig::default() };
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let s = MuscleSummary::of(&Muscle::new(&block, &MechanicsConfig::default()).unwrap(), PennationMeasure::Axis);
/// let r = force_velocity(&block, &bad, &s, &[-0.5, 0.25], 1e-3, &Settle::default());
/// let e: Vec<String> = r.iter().map(|p| p.as_ref().unwrap_err().to_string()).collect();
/// assert_eq!(e[0], "force-velocity at -0.50 v_max: cannot build the muscle");
/// assert_eq!(e[1], "force-velocity at +0.25 v_max: cannot build the muscle");
/// ```
/// See [`IsokineticPoint`] for contractions that run.
pub fn force_velocity(
    model: &MuscleModel,
    config: &MechanicsConfig,
    summary: &MuscleSummary,
    norm_velocities: &[f64],
    span: f64,
    settle: &Settle,
) -> Vec<Result<IsokineticPoint, ProtocolError>> {
    use rayon::prelude::*;
    norm_velocities
        .par_iter()
        .map(|&vn| {
            let v = vn * summary.max_contraction_velocity * summary.optimal_length;
            let mut run = Run::new(
                &format!("force-velocity at {vn:+.2} v_max"),
                model,
                config,
                InsertionMode::Prescribed,
            )?;
            let start = if v == 0.0 { 0.0 } else { -span * v.signum() };
            run.ramp_to(start, settle.ramp_speed)?;
            run.excite(1.0);
            let (held, _) = run.settle(settle)?;
            if v == 0.0 {
                // isometric: the settled hold at the rest length
                return Ok(IsokineticPoint {
                    norm_velocity: vn,
                    velocity: v,
                    tension: held.tension,
                    fibre_velocity: held.fibre_velocity,
                    fibre_length: held.fibre_length,
                    max_volume_error: run.max_volume_error,
                });
            }
            let h = run.muscle().dt();
            let n = ((2.0 * span) / (v.abs() * h)).ceil() as usize;
            let mut prev = run.sample();
            for i in 1..=n {
                let d = start + v * h * i as f64;
                let s = run.step_at(d)?;
                if (prev.offset - 0.0) * (s.offset - 0.0) <= 0.0 && s.offset != prev.offset {
                    let t = (0.0 - prev.offset) / (s.offset - prev.offset);
                    let lerp = |a: f64, b: f64| a + (b - a) * t;
                    return Ok(IsokineticPoint {
                        norm_velocity: vn,
                        velocity: v,
                        tension: lerp(prev.tension, s.tension),
                        fibre_velocity: lerp(prev.fibre_velocity, s.fibre_velocity),
                        fibre_length: lerp(prev.fibre_length, s.fibre_length),
                        max_volume_error: run.max_volume_error,
                    });
                }
                prev = s;
            }
            unreachable!("a ramp from -span to at least +span crosses the rest length")
        })
        .collect()
}

/// The response to a step of full excitation at t = 0 from rest, with the insertion held as
/// `mode` (isometric: rigid; tendon: the configured tendon spring), for `duration` seconds at
/// the configuration's time step. The first sample is the rest state at t = 0.
///
/// # Failures
/// [`ProtocolError`] when the muscle cannot be built or a step fails.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{InsertionMode, MechanicsConfig};
/// use myolattice::validate::{excitation_step, parallel_block};
/// // a time step over the mechanics' 10 ms limit: no muscle can be built
/// let bad = MechanicsConfig { dt: 0.02, ..MechanicsConfig::default() };
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let e = excitation_step("twitch", &block, &bad, InsertionMode::Isometric, 0.1).unwrap_err();
/// assert_eq!(e.to_string(), "twitch: cannot build the muscle");
/// ```
/// See [`StepResponse`] for a step that runs.
pub fn excitation_step(
    name: &str,
    model: &MuscleModel,
    config: &MechanicsConfig,
    mode: InsertionMode,
    duration: f64,
) -> Result<StepResponse, ProtocolError> {
    let mut run = Run::new(name, model, config, mode)?;
    let rest_thickness = thickness(run.muscle().current_solid(), model);
    let mut samples = vec![run.sample()];
    run.excite(1.0);
    let n = (duration / run.muscle().dt()).round() as usize;
    samples.reserve(n);
    for _ in 0..n {
        samples.push(run.step_at(0.0)?);
    }
    Ok(StepResponse {
        samples,
        rest_thickness,
        final_thickness: thickness(run.muscle().current_solid(), model),
        max_volume_error: run.max_volume_error,
        dt: run.muscle().dt(),
    })
}

/// What [`excitation_step`] measured.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{InsertionMode, MechanicsConfig};
/// use myolattice::validate::{excitation_step, parallel_block, rise_time};
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let config = MechanicsConfig::default();
/// let r = excitation_step("step", &block, &config, InsertionMode::Isometric, 0.01).unwrap();
/// // the rest sample, then one per step
/// let n = (0.01 / config.dt).round() as usize;
/// assert_eq!((r.samples.len(), r.dt), (n + 1, config.dt));
/// assert_eq!(r.first().time, 0.0);
/// assert!((r.last().time - n as f64 * config.dt).abs() < 1e-12);
/// assert!(r.last().activation > r.first().activation);
/// // the block's thickness from origin to insertion face is its 40 mm length
/// assert!((r.rest_thickness.unwrap() - 0.04).abs() < 1e-12);
/// // the rise time is rise_time's over the samples
/// let t: Vec<f64> = r.samples.iter().map(|s| s.time).collect();
/// let f: Vec<f64> = r.samples.iter().map(|s| s.tension).collect();
/// assert_eq!(r.rise_time(), rise_time(&t, &f, 0.1, 0.9));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct StepResponse {
    /// One sample per step, the rest state first.
    pub samples: Vec<Sample>,
    /// Thickness at rest (m), see [`thickness`].
    pub rest_thickness: Option<f64>,
    /// Thickness at the end (m).
    pub final_thickness: Option<f64>,
    /// Largest |relative volume error|.
    pub max_volume_error: f64,
    /// Time step (s).
    pub dt: f64,
}

impl StepResponse {
    /// The 10–90 % rise time of the tension, see [`rise_time`].
    pub fn rise_time(&self) -> Option<f64> {
        let t: Vec<f64> = self.samples.iter().map(|s| s.time).collect();
        let f: Vec<f64> = self.samples.iter().map(|s| s.tension).collect();
        rise_time(&t, &f, 0.1, 0.9)
    }
    /// The last sample.
    pub fn last(&self) -> Sample {
        *self
            .samples
            .last()
            .expect("the rest sample is always there")
    }
    /// The first (rest) sample.
    pub fn first(&self) -> Sample {
        self.samples[0]
    }
}

/// One level of an isometric activation staircase.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// use myolattice::validate::{parallel_block, staircase};
/// # use myolattice::validate::Settle;
/// // short holds keep the example quick
/// let settle = Settle { min_time: 0.004, max_time: 0.008, window: 0.002, ..Settle::default() };
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let (points, max_volume_error) =
///     staircase(&block, &MechanicsConfig::default(), &[0.2, 1.0], &settle).unwrap();
/// assert_eq!(points.iter().map(|p| p.excitation).collect::<Vec<_>>(), [0.2, 1.0]);
/// // more excitation, more activation; the worst volume error covers every sample
/// assert!(points[1].sample.activation > points[0].sample.activation);
/// assert!(points.iter().all(|p| p.sample.volume_error.abs() <= max_volume_error));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaircasePoint {
    /// Excitation held.
    pub excitation: f64,
    /// The settled sample.
    pub sample: Sample,
    /// Whether it settled.
    pub settled: bool,
}

/// Isometric staircase: excitation rises through `levels`, each held until the tension
/// settles.
///
/// # Failures
/// [`ProtocolError`] when the muscle cannot be built or a step fails.
///
/// # Examples
/// ```
/// use myolattice::mechanics::MechanicsConfig;
/// use myolattice::validate::{parallel_block, staircase, Settle};
/// // a time step over the mechanics' 10 ms limit: no muscle can be built
/// let bad = MechanicsConfig { dt: 0.02, ..MechanicsConfig::default() };
/// let block = parallel_block(0.04, 0.02, 0.02);
/// let e = staircase(&block, &bad, &[0.5, 1.0], &Settle::default()).unwrap_err();
/// assert_eq!(e.to_string(), "activation staircase: cannot build the muscle");
/// ```
/// See [`StaircasePoint`] for a staircase that runs.
pub fn staircase(
    model: &MuscleModel,
    config: &MechanicsConfig,
    levels: &[f64],
    settle: &Settle,
) -> Result<(Vec<StaircasePoint>, f64), ProtocolError> {
    let mut run = Run::new(
        "activation staircase",
        model,
        config,
        InsertionMode::Isometric,
    )?;
    let mut out = Vec::with_capacity(levels.len());
    for &e in levels {
        run.excite(e);
        let (sample, settled) = run.settle(settle)?;
        out.push(StaircasePoint {
            excitation: e,
            sample,
            settled,
        });
    }
    Ok((out, run.max_volume_error))
}

/// 10–90 % (generally `lo`–`hi`) rise time of `values` sampled at `times`: the time between
/// the first crossings of `v0 + lo (v_end − v0)` and `v0 + hi (v_end − v0)`, `v0` the first and
/// `v_end` the last value, each crossing interpolated linearly between samples.
///
/// # Examples
/// ```
/// use myolattice::validate::rise_time;
/// // first-order rise with τ = 20 ms: 10–90 % takes τ ln 9
/// let t: Vec<f64> = (0..=1000).map(|i| i as f64 * 1e-3).collect();
/// let f: Vec<f64> = t.iter().map(|t| 1.0 - (-t / 0.02).exp()).collect();
/// let r = rise_time(&t, &f, 0.1, 0.9).unwrap();
/// assert!((r - 0.02 * 9f64.ln()).abs() < 1e-4);
/// ```
pub fn rise_time(times: &[f64], values: &[f64], lo: f64, hi: f64) -> Option<f64> {
    let (&v0, &v1) = (values.first()?, values.last()?);
    if v0.is_nan() || v1.is_nan() || v1 <= v0 || times.len() != values.len() {
        return None;
    }
    let cross = |p: f64| {
        let level = v0 + p * (v1 - v0);
        values.windows(2).zip(times.windows(2)).find_map(|(v, t)| {
            (v[0] < level && v[1] >= level)
                .then(|| t[0] + (t[1] - t[0]) * (level - v[0]) / (v[1] - v[0]))
        })
    };
    Some(cross(hi)? - cross(lo)?)
}

/// Least-squares slope of y against x (NaN for fewer than two distinct x).
///
/// # Examples
/// ```
/// use myolattice::validate::slope;
/// assert!((slope(&[0.0, 1.0, 2.0], &[1.0, 3.0, 5.0]) - 2.0).abs() < 1e-12);
/// ```
pub fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len()) as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// Muscle thickness as ultrasound measures it: the distance from the middle of the origin face
/// (u at the origin side, v = w = ½) along that face's normal to the insertion face. `None`
/// when the normal misses the insertion face.
///
/// # Examples
/// ```
/// use myolattice::model::MuscleModel;
/// use myolattice::spline::BSplineSolid;
/// use myolattice::validate::thickness;
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 4], [3, 3, 3], Vector3::zeros(), Vector3::new(0.03, 0.05, 0.1));
/// let model = MuscleModel::new("box", "posterior", solid.clone());
/// assert!((thickness(&solid, &model).unwrap() - 0.03).abs() < 1e-12);
/// ```
pub fn thickness(solid: &BSplineSolid, model: &MuscleModel) -> Option<f64> {
    let (uo, ui) = if model.origin == Face::U0 {
        (0.0, 1.0)
    } else {
        (1.0, 0.0)
    };
    let (p0, j0) = solid.eval_jacobian(uo, 0.5, 0.5);
    let n: Vector3<f64> = j0.column(1).cross(&j0.column(2)).normalize();
    let (mut v, mut w) = (0.5, 0.5);
    let mut t = (solid.eval(ui, v, w) - p0).dot(&n);
    for _ in 0..50 {
        let (x, j) = solid.eval_jacobian(ui, v, w);
        let r = x - p0 - n * t;
        if r.norm() < 1e-13 {
            return Some(t.abs());
        }
        let a = nalgebra::Matrix3::from_columns(&[j.column(1).into(), j.column(2).into(), -n]);
        let d = a.lu().solve(&(-r))?;
        // the solid clamps its parameters to [0, 1]: a normal that misses the face ends on its
        // border with a residual and no convergence
        v = (v + d[0]).clamp(0.0, 1.0);
        w = (w + d[1]).clamp(0.0, 1.0);
        t += d[2];
    }
    None
}
