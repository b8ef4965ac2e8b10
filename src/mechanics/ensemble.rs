//! Several muscles stepped together, on threads where it pays.
//!
//! Each muscle's step reads and writes only its own state, so stepping them in parallel gives
//! bit-for-bit the results of stepping them one after the other: the thread count changes the
//! speed, never the numbers.

use super::muscle::{Muscle, StepError};
use thiserror::Error;

/// A thread pool could not be started.
///
/// # Examples
/// ```
/// use myolattice::mechanics::{Stepper, StepperError};
/// // the operating system refusing threads cannot be provoked portably; the message names
/// // the thread count and the reason
/// let e = StepperError { threads: 64, reason: "resource temporarily unavailable".into() };
/// assert_eq!(e.to_string(), "cannot start 64 stepping threads: resource temporarily unavailable");
/// // one thread runs inline and cannot fail that way
/// assert_eq!(Stepper::new(1).map(|s| s.threads()).ok(), Some(1));
/// ```
#[derive(Debug, Error)]
#[error("cannot start {threads} stepping threads: {reason}")]
pub struct StepperError {
    /// Threads asked for.
    pub threads: usize,
    /// Why.
    pub reason: String,
}

/// Runs one closure per item, on a fixed pool of threads (or inline with one thread).
///
/// # Examples
/// ```
/// use myolattice::mechanics::Stepper;
/// let s = Stepper::new(2).unwrap();
/// let mut v = vec![1, 2, 3];
/// s.for_each_mut(&mut v, |x| *x *= 10);
/// assert_eq!(v, [10, 20, 30]);
/// ```
#[derive(Debug)]
pub struct Stepper {
    pool: Option<rayon::ThreadPool>,
    threads: usize,
}

impl Stepper {
    /// A stepper on `threads` threads; 0 means one per available core, 1 runs inline on the
    /// caller's thread.
    ///
    /// # Failures
    /// [`StepperError`] when the operating system refuses the threads.
    pub fn new(threads: usize) -> Result<Self, StepperError> {
        let threads = if threads == 0 {
            std::thread::available_parallelism().map_or(1, |n| n.get())
        } else {
            threads
        };
        let pool = if threads > 1 {
            Some(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .thread_name(|i| format!("myolattice-step-{i}"))
                    .build()
                    .map_err(|e| StepperError {
                        threads,
                        reason: e.to_string(),
                    })?,
            )
        } else {
            None
        };
        Ok(Self { pool, threads })
    }

    /// A stepper for `items` items: `threads` threads, or with 0 one per available core; in
    /// both cases no more than there are items (a thread without an item would only wait).
    ///
    /// # Failures
    /// [`StepperError`] when the operating system refuses the threads.
    ///
    /// # Examples
    /// ```
    /// use myolattice::mechanics::Stepper;
    /// // never more threads than items
    /// assert_eq!(Stepper::for_items(8, 3).unwrap().threads(), 3);
    /// assert_eq!(Stepper::for_items(4, 0).unwrap().threads(), 1);
    /// ```
    pub fn for_items(threads: usize, items: usize) -> Result<Self, StepperError> {
        let wanted = match threads {
            0 => std::thread::available_parallelism().map_or(1, |c| c.get()),
            t => t,
        };
        Self::new(wanted.min(items.max(1)))
    }

    /// Number of threads.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// Calls `f` on every item, in parallel when the pool has more than one thread and there is
    /// more than one item. Returns when all are done.
    pub fn for_each_mut<T: Send>(&self, items: &mut [T], f: impl Fn(&mut T) + Sync) {
        match &self.pool {
            Some(pool) if items.len() > 1 => pool.install(|| {
                use rayon::prelude::*;
                items.par_iter_mut().with_max_len(1).for_each(&f)
            }),
            _ => items.iter_mut().for_each(f),
        }
    }
}

/// Muscles advanced together by one time step each per [`MuscleEnsemble::step`].
///
/// # Examples
/// ```
/// use myolattice::mechanics::{MechanicsConfig, Muscle, MuscleEnsemble};
/// use myolattice::model::MuscleModel;
/// use myolattice::spline::BSplineSolid;
/// use nalgebra::Vector3;
/// let solid = BSplineSolid::from_box([4, 4, 5], [3, 3, 3], Vector3::zeros(), Vector3::new(0.02, 0.04, 0.08));
/// let m = Muscle::new(&MuscleModel::new("block", "posterior", solid), &MechanicsConfig::default()).unwrap();
/// let mut e = MuscleEnsemble::new(vec![m.clone(), m], 2).unwrap();
/// e.muscle_mut(0).set_excitation(1.0);
/// for _ in 0..20 {
///     assert!(e.step().iter().all(Option::is_none));
/// }
/// assert!(e.muscle(0).state().fibres[0].activation > e.muscle(1).state().fibres[0].activation);
/// ```
#[derive(Debug)]
pub struct MuscleEnsemble {
    slots: Vec<Slot>,
    failures: Vec<Option<StepError>>,
    stepper: Stepper,
}

#[derive(Debug)]
struct Slot {
    muscle: Muscle,
    failure: Option<StepError>,
}

impl MuscleEnsemble {
    /// The muscles, stepped on `threads` threads (0 = one per core), at most one per muscle.
    ///
    /// # Failures
    /// [`StepperError`] when the threads cannot be started.
    pub fn new(muscles: Vec<Muscle>, threads: usize) -> Result<Self, StepperError> {
        let stepper = Stepper::for_items(threads, muscles.len())?;
        Ok(Self {
            failures: vec![None; muscles.len()],
            slots: muscles
                .into_iter()
                .map(|muscle| Slot {
                    muscle,
                    failure: None,
                })
                .collect(),
            stepper,
        })
    }

    /// Number of stepping threads.
    pub fn threads(&self) -> usize {
        self.stepper.threads()
    }

    /// Number of muscles.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// No muscles.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// The muscles, in order.
    pub fn muscles(&self) -> impl ExactSizeIterator<Item = &Muscle> + '_ {
        self.slots.iter().map(|s| &s.muscle)
    }

    /// One muscle.
    pub fn muscle(&self, i: usize) -> &Muscle {
        &self.slots[i].muscle
    }

    /// One muscle, mutable (to set excitations and kinematics between steps).
    pub fn muscle_mut(&mut self, i: usize) -> &mut Muscle {
        &mut self.slots[i].muscle
    }

    /// Every muscle, mutable.
    pub fn muscles_mut(&mut self) -> Vec<&mut Muscle> {
        self.slots.iter_mut().map(|s| &mut s.muscle).collect()
    }

    /// Advances every muscle by one step. Entry `i` of the result is muscle `i`'s failure, if
    /// any (that muscle was rolled back, see [`Muscle::step`]); the others advanced normally.
    pub fn step(&mut self) -> &[Option<StepError>] {
        self.stepper.for_each_mut(&mut self.slots, |s| {
            s.failure = s.muscle.step().err();
        });
        for (f, s) in self.failures.iter_mut().zip(&mut self.slots) {
            *f = s.failure.take();
        }
        &self.failures
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mechanics::MechanicsConfig;
    use crate::model::MuscleModel;
    use crate::spline::BSplineSolid;
    use nalgebra::Vector3;

    fn block(length: f64) -> Muscle {
        let solid = BSplineSolid::from_box(
            [4, 4, 5],
            [3, 3, 3],
            Vector3::zeros(),
            Vector3::new(0.02, 0.03, length),
        );
        Muscle::new(
            &MuscleModel::new("block", "posterior", solid),
            &MechanicsConfig::default(),
        )
        .unwrap()
    }

    #[test]
    fn threads_do_not_change_the_numbers() {
        let muscles = vec![block(0.08), block(0.06), block(0.1)];
        let run = |threads| {
            let mut e = MuscleEnsemble::new(muscles.clone(), threads).unwrap();
            for (i, m) in e.muscles_mut().into_iter().enumerate() {
                m.set_excitation(0.3 * (i + 1) as f64);
            }
            for _ in 0..40 {
                assert!(e.step().iter().all(Option::is_none));
            }
            e.muscles().map(|m| m.state().clone()).collect::<Vec<_>>()
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one.len(), 3);
        for (a, b) in one.iter().zip(&two) {
            // bit-for-bit
            assert_eq!(a.control_points, b.control_points);
            assert_eq!(a.force, b.force);
        }
        // and the muscles really differ from each other
        assert_ne!(one[0].force, one[1].force);
    }
}
