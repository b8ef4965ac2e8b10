//! The consuming side: receives frames and checks their layout.

use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use nalgebra::Vector3;

use super::frame::{as_fibres, as_points, check_header, FrameError, ShmFrameHeader, ShmLayout};
use super::frame::{ShmPoint, ShmWord};
use super::{ShmConfig, ShmError};
use crate::mechanics::{FibreState, MuscleState};

type Svc = ipc_threadsafe::Service;

/// One received frame, borrowed from shared memory (zero copy) until dropped.
///
/// # Examples
/// ```no_run
/// use myolattice::shm::{ShmConfig, ShmSubscriber};
/// use std::time::Duration;
/// let mut subscriber = ShmSubscriber::new(&ShmConfig::new("/myolattice/shm_state"), None)?;
/// if let Some(frame) = subscriber.wait(Duration::from_secs(1))? {
///     let layout = *frame.layout();
///     assert_eq!(frame.control_points().len(), layout.n_points());
///     assert_eq!(frame.fibres().len(), layout.n_fibres as usize);
///     // a copy that outlives the frame (the sample goes back to the publisher on drop)
///     let state = frame.to_state();
///     assert_eq!(state.time, frame.time());
///     drop(frame);
///     assert_eq!(state.fibres.len(), layout.n_fibres as usize);
/// }
/// # Ok::<(), myolattice::shm::ShmError>(())
/// ```
pub struct ShmFrame {
    sample: Sample<Svc, [ShmWord], ShmFrameHeader>,
    layout: ShmLayout,
}

impl core::fmt::Debug for ShmFrame {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ShmFrame")
            .field("sequence", &self.sequence())
            .field("layout", &self.layout)
            .finish()
    }
}

impl ShmFrame {
    /// The frame header.
    pub fn header(&self) -> &ShmFrameHeader {
        self.sample.user_header()
    }

    /// The frame's layout (checked against the header).
    pub fn layout(&self) -> &ShmLayout {
        &self.layout
    }

    /// Publisher sequence number.
    pub fn sequence(&self) -> u64 {
        self.header().sequence
    }

    /// Publisher session id (changes when the publisher restarts).
    pub fn session_id(&self) -> u64 {
        self.header().session_id
    }

    /// Simulation time (s).
    pub fn time(&self) -> f64 {
        self.header().time
    }

    /// Control points, index `i + n_u·(j + n_v·k)`.
    pub fn control_points(&self) -> &[ShmPoint] {
        let h = self.header();
        let start = h.points_offset as usize;
        as_points(&self.sample.payload()[start..start + 3 * h.n_points as usize])
    }

    /// Per-fibre states, read in place (the payload stores [`FibreState`] as it is).
    pub fn fibres(&self) -> &[FibreState] {
        let h = self.header();
        let start = h.fibres_offset as usize;
        as_fibres(&self.sample.payload()[start..start + 7 * h.n_fibres as usize])
    }

    /// The valid joint torques (N·m).
    pub fn joint_torques(&self) -> &[f64] {
        let h = self.header();
        &h.joint_torques[..h.joint_torque_count as usize]
    }

    /// Copies the frame into `state` (reusing its buffers). Kinetic/potential
    /// energies, volumes and lengths come from the header.
    pub fn write_state(&self, state: &mut MuscleState) {
        let h = self.header();
        state.step = h.step;
        state.time = h.time;
        state.lattice_size = h.lattice_size.map(|n| n as usize);
        state.degrees = h.degrees.map(|n| n as usize);
        state.control_points.clear();
        state
            .control_points
            .extend(self.control_points().iter().map(Vector3::from));
        state.fibres.clear();
        state.fibres.extend_from_slice(self.fibres());
        state.force = Vector3::new(h.force[0], h.force[1], h.force[2]);
        state.muscle_tendon_length = h.muscle_tendon_length;
        state.volume = h.volume;
        state.rest_volume = h.rest_volume;
        state.volume_error = h.volume_error;
        state.kinetic_energy = h.kinetic_energy;
        state.potential_energy = h.potential_energy;
    }

    /// The frame as a new [`MuscleState`].
    pub fn to_state(&self) -> MuscleState {
        let mut s = MuscleState::default();
        self.write_state(&mut s);
        s
    }
}

/// Receives frames from a [`super::ShmPublisher`]'s service, checking every
/// frame's version, sizes and model hash.
///
/// See the [module docs](crate::shm) for an example.
///
/// # Examples
/// ```no_run
/// use myolattice::shm::{ShmConfig, ShmError, ShmLayout, ShmSubscriber};
/// use std::time::Duration;
/// // expect the layout the node's model_info announced: other frames are refused
/// let expected = ShmLayout { lattice_size: [6, 6, 10], degrees: [3, 3, 3], n_fibres: 60, model_hash: 0 };
/// let mut subscriber = ShmSubscriber::new(&ShmConfig::new("/myolattice/shm_state"), Some(&expected))?;
/// let mut last = None;
/// for _ in 0..100 {
///     match subscriber.wait(Duration::from_millis(100)) {
///         Ok(Some(frame)) => {
///             // sequence numbers grow; a gap means this consumer lost frames
///             assert!(last.is_none_or(|s| frame.sequence() > s));
///             last = Some(frame.sequence());
///         }
///         Ok(None) => {} // timeout
///         Err(ShmError::LayoutMismatch { found, .. }) => eprintln!("frame of another model: {found}"),
///         Err(e) => return Err(e),
///     }
/// }
/// # Ok::<(), myolattice::shm::ShmError>(())
/// ```
pub struct ShmSubscriber {
    pending: Option<ShmFrame>,
    subscriber: Subscriber<Svc, [ShmWord], ShmFrameHeader>,
    listener: Listener<Svc>,
    service: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        Svc,
        [ShmWord],
        ShmFrameHeader,
    >,
    _event: iceoryx2::service::port_factory::event::PortFactory<Svc>,
    _node: Node<Svc>,
    service_name: String,
    expected: Option<ShmLayout>,
    current: Option<ShmLayout>,
    /// (lattice size, degrees, fibres) from the model_info the caller read.
    model_shape: Option<([u32; 3], [u32; 3], u32)>,
    rejected: u64,
}

/// Why a frame's contents are refused (`None`: every number finite).
/// What is wrong with a received frame ([`ShmError::BadFrame`]).
///
/// # Examples
/// ```
/// use myolattice::shm::{FrameError, FrameFault};
/// let f = FrameFault::Header(FrameError::Magic { found: 1 });
/// assert!(f.to_string().starts_with("header.magic is 0x00000001"), "{f}");
/// let f = FrameFault::ModelMismatch { frame: ([4, 4, 5], [3, 3, 3], 8), model: ([6, 6, 10], [3, 3, 3], 60) };
/// assert!(f.to_string().contains("model_info says [6, 6, 10]"), "{f}");
/// ```
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FrameFault {
    /// The header is inconsistent (magic, version, sizes).
    #[error(transparent)]
    Header(FrameError),
    /// A header number (time, force, energies, torques) is NaN or infinite.
    #[error("non-finite number in the header")]
    NonFiniteHeader,
    /// A payload word (point or fibre value) is NaN or infinite.
    #[error("non-finite payload word {0}")]
    NonFinitePayload(usize),
    /// The frame's lattice and fibres are not the model's.
    #[error("lattice {:?}, degrees {:?}, {} fibres; model_info says {:?}, {:?}, {} fibres", .frame.0, .frame.1, .frame.2, .model.0, .model.1, .model.2)]
    ModelMismatch {
        /// The frame's (lattice size, degrees, fibre count).
        frame: ([u32; 3], [u32; 3], u32),
        /// The model's.
        model: ([u32; 3], [u32; 3], u32),
    },
}

fn non_finite(header: &ShmFrameHeader, payload: &[ShmWord]) -> Option<FrameFault> {
    let h = header;
    let n = (h.joint_torque_count as usize).min(h.joint_torques.len());
    let scalars = [
        h.time,
        h.muscle_tendon_length,
        h.volume,
        h.rest_volume,
        h.volume_error,
        h.kinetic_energy,
        h.potential_energy,
    ];
    if !scalars
        .iter()
        .chain(&h.force)
        .chain(&h.joint_torques[..n])
        .all(|x| x.is_finite())
    {
        return Some(FrameFault::NonFiniteHeader);
    }
    let len = (h.payload_len as usize).min(payload.len());
    payload[..len]
        .iter()
        .position(|w| !w.0.is_finite())
        .map(FrameFault::NonFinitePayload)
}

impl core::fmt::Debug for ShmSubscriber {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ShmSubscriber")
            .field("service", &self.service_name)
            .field("expected", &self.expected)
            .field("current", &self.current)
            .finish()
    }
}

impl ShmSubscriber {
    /// Opens the service `config.service_name` (it must exist: the publisher
    /// creates it) and connects a subscriber and an event listener.
    ///
    /// With `expected` set, frames of any other layout are rejected with
    /// [`ShmError::LayoutMismatch`]; without it, the subscriber adopts the first
    /// frame's layout and reports [`ShmError::LayoutChanged`] when it changes.
    /// Only the prefix, root path and node name of `config` are used.
    pub fn new(config: &ShmConfig, expected: Option<&ShmLayout>) -> Result<Self, ShmError> {
        config.check_socket_path_len()?;
        let service_name = config.service_name.clone();
        let name = config.iceoryx_service_name()?;
        let node = config.node("myolattice_consumer", true)?;
        // Free the slots of consumers that were SIGKILLed.
        let _ = node.try_cleanup_dead_nodes();
        let svc = service_name.clone();
        let (key, value) =
            super::publisher::creator_attribute(&svc, "require the creator attribute")?;
        let verifier = iceoryx2::service::attribute::AttributeVerifier::new()
            .require(&key, &value)
            .map_err(|e| ShmError::Iceoryx {
                service: svc.clone(),
                operation: "require the creator attribute",
                reason: format!("{e:?}"),
            })?;
        let service = node
            .service_builder(&name)
            .publish_subscribe::<[ShmWord]>()
            .user_header::<ShmFrameHeader>()
            .open_with_attributes(&verifier)
            .map_err(|e| match e {
                PublishSubscribeOpenError::IncompatibleAttributes => ShmError::Squatted {
                    service: svc.clone(),
                    reason: "it was not created by a myolattice publisher".into(),
                },
                PublishSubscribeOpenError::DoesNotExist => ShmError::ServiceNotFound {
                    service: svc.clone(),
                },
                PublishSubscribeOpenError::ExceedsMaxNumberOfNodes => ShmError::TooManyConsumers {
                    service: svc.clone(),
                    max: 0,
                },
                PublishSubscribeOpenError::IncompatibleTypes
                | PublishSubscribeOpenError::IncompatibleMessagingPattern
                | PublishSubscribeOpenError::VersionMismatch => ShmError::IncompatibleService {
                    service: svc.clone(),
                    reason: format!(
                        "{e:?}: the publisher uses another frame type or layout version"
                    ),
                },
                other => ShmError::Iceoryx {
                    service: svc.clone(),
                    operation: "open service",
                    reason: format!("{other:?}"),
                },
            })?;
        let max = service.static_config().max_subscribers();
        let subscriber = service.subscriber_builder().create().map_err(|e| match e {
            SubscriberCreateError::ExceedsMaxSupportedSubscribers => ShmError::TooManyConsumers {
                service: svc.clone(),
                max,
            },
            other => ShmError::Iceoryx {
                service: svc.clone(),
                operation: "create subscriber",
                reason: format!("{other:?}"),
            },
        })?;
        let event = node
            .service_builder(&name)
            .event()
            .open()
            .map_err(|e| match e {
                // the publisher creates its event service just after the data service: a
                // consumer that connects in between sees a service that is not there yet
                iceoryx2::service::builder::event::EventOpenError::DoesNotExist => {
                    ShmError::ServiceNotFound {
                        service: svc.clone(),
                    }
                }
                other => ShmError::Iceoryx {
                    service: svc.clone(),
                    operation: "open event service",
                    reason: format!("{other:?}"),
                },
            })?;
        let listener = event.listener_builder().create().map_err(|e| {
            use iceoryx2::port::listener::ListenerCreateError as L;
            match e {
                L::ExceedsMaxSupportedListeners => ShmError::TooManyConsumers {
                    service: svc.clone(),
                    max,
                },
                other => ShmError::Iceoryx {
                    service: svc.clone(),
                    operation: "create listener",
                    reason: format!("{other:?}"),
                },
            }
        })?;
        Ok(ShmSubscriber {
            pending: None,
            subscriber,
            listener,
            service,
            _event: event,
            _node: node,
            service_name,
            expected: expected.copied(),
            current: None,
            model_shape: None,
            rejected: 0,
        })
    }

    /// Checks every further frame against the `model_info` the caller read: lattice size,
    /// degrees and fibre count must match (else [`ShmError::BadFrame`]).
    pub fn set_model_info(&mut self, info: &crate::interfaces::myolattice::ModelInfo) {
        self.model_shape = Some((
            info.sizes,
            info.degrees,
            u32::try_from(info.fibre_group.len()).unwrap_or(u32::MAX),
        ));
    }

    /// Frames refused so far (non-finite numbers, a header inconsistent with the model).
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// The layout of the frames received last (or the expected one).
    pub fn layout(&self) -> Option<&ShmLayout> {
        self.current.as_ref().or(self.expected.as_ref())
    }

    /// Number of live publishers on the service (0 or 1).
    pub fn publisher_count(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// Maximum number of consumers the publisher configured.
    pub fn max_subscribers(&self) -> usize {
        self.service.static_config().max_subscribers()
    }

    /// Takes the next frame if one is there.
    pub fn receive(&mut self) -> Result<Option<ShmFrame>, ShmError> {
        if let Some(frame) = self.pending.take() {
            return Ok(Some(frame));
        }
        let sample = match self.subscriber.receive() {
            Ok(Some(s)) => s,
            Ok(None) => return Ok(None),
            Err(e) => {
                return Err(ShmError::Iceoryx {
                    service: self.service_name.clone(),
                    operation: "receive",
                    reason: format!("{e:?}"),
                })
            }
        };
        let header = sample.user_header();
        let checked = check_header(header, sample.payload().len())
            .map_err(FrameFault::Header)
            .and_then(|layout| {
                if let Some(why) = non_finite(header, sample.payload()) {
                    return Err(why);
                }
                match self.model_shape {
                    Some(model)
                        if model != (layout.lattice_size, layout.degrees, layout.n_fibres) =>
                    {
                        Err(FrameFault::ModelMismatch {
                            frame: (layout.lattice_size, layout.degrees, layout.n_fibres),
                            model,
                        })
                    }
                    _ => Ok(layout),
                }
            });
        let layout = match checked {
            Ok(l) => l,
            Err(reason) => {
                self.rejected += 1;
                return Err(ShmError::BadFrame {
                    sequence: header.sequence,
                    reason,
                });
            }
        };
        if let Some(expected) = self.expected {
            if layout != expected {
                return Err(ShmError::LayoutMismatch {
                    expected,
                    found: layout,
                });
            }
        }
        let frame = ShmFrame { sample, layout };
        match self.current.replace(layout) {
            Some(old) if old != layout => {
                self.pending = Some(frame);
                Err(ShmError::LayoutChanged { old, new: layout })
            }
            _ => Ok(Some(frame)),
        }
    }

    /// Waits up to `timeout` for the next frame (woken by the publisher's event).
    pub fn wait(&mut self, timeout: Duration) -> Result<Option<ShmFrame>, ShmError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(frame) = self.receive()? {
                return Ok(Some(frame));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            // Wake on the publisher's notification; cap the wait so a lost
            // notification (publisher restart) costs at most 10 ms.
            let slice = (deadline - now).min(Duration::from_millis(10));
            self.listener
                .timed_wait(|_| {}, slice)
                .map_err(|e| ShmError::Iceoryx {
                    service: self.service_name.clone(),
                    operation: "wait for event",
                    reason: format!("{e:?}"),
                })?;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn non_finite_numbers_are_found_in_header_and_payload() {
        let mut h = ShmFrameHeader {
            payload_len: 3,
            ..Default::default()
        };
        let mut p = [ShmWord(0.0), ShmWord(1.0), ShmWord(2.0), ShmWord(f64::NAN)];
        assert_eq!(non_finite(&h, &p), None, "word 3 is beyond payload_len");
        p[1].0 = f64::INFINITY;
        assert_eq!(non_finite(&h, &p), Some(FrameFault::NonFinitePayload(1)));
        p[1].0 = 1.0;
        h.force[2] = f64::NAN;
        assert_eq!(non_finite(&h, &p), Some(FrameFault::NonFiniteHeader));
        h.force[2] = 0.0;
        h.joint_torques[5] = f64::NAN;
        assert_eq!(
            non_finite(&h, &p),
            None,
            "torque 5 is beyond joint_torque_count"
        );
        h.joint_torque_count = 6;
        assert!(non_finite(&h, &p).is_some());
    }
}
