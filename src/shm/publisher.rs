//! The publishing side: one frame per simulation step, filled in place.

use core::mem::MaybeUninit;
use std::time::{SystemTime, UNIX_EPOCH};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::attribute::{
    AttributeKey, AttributeSpecifier, AttributeValue, AttributeVerifier,
};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeCreateError, PublishSubscribeOpenError,
};

use super::frame::{
    as_fibres_uninit_mut, ShmFrameHeader, ShmLayout, ShmWord, FIBRE_STRIDE, MAX_JOINT_TORQUES,
};
use super::{ShmConfig, ShmError};
use crate::mechanics::MuscleState;

type Svc = ipc_threadsafe::Service;

/// Publishes one frame per [`MuscleState`] on an iceoryx2 service and wakes the
/// consumers through an event service of the same name.
///
/// See the [module docs](crate::shm) for an example.
///
/// # Examples
/// ```no_run
/// use myolattice::shm::demo::{advance, demo_state};
/// use myolattice::shm::{service_name_for, ShmConfig, ShmLayout, ShmPublisher};
/// let mut state = demo_state([4, 3, 2], 10);
/// let layout = ShmLayout::for_state(&state, 0);
/// let config = ShmConfig::new(service_name_for("/", "myolattice")?);
/// let mut publisher = ShmPublisher::new(&config, &layout)?;
/// assert_eq!(publisher.layout(), &layout);
/// // one frame per step, sequence numbers counting from 0
/// for step in 0..3 {
///     assert_eq!(publisher.publish(&state)?, step);
///     advance(&mut state, 1e-3);
/// }
/// assert_eq!(publisher.next_sequence(), 3);
/// // a state of other sizes is refused, and nothing is published
/// assert!(publisher.publish(&demo_state([2, 2, 2], 10)).is_err());
/// # Ok::<(), myolattice::shm::ShmError>(())
/// ```
pub struct ShmPublisher {
    // Field order = drop order: ports before services before the node.
    publisher: Publisher<Svc, [ShmWord], ShmFrameHeader>,
    notifier: Notifier<Svc>,
    _event: iceoryx2::service::port_factory::event::PortFactory<Svc>,
    _service: iceoryx2::service::port_factory::publish_subscribe::PortFactory<
        Svc,
        [ShmWord],
        ShmFrameHeader,
    >,
    node: Node<Svc>,
    layout: ShmLayout,
    service_name: String,
    session_id: u64,
    sequence: u64,
    cleaned_dead_nodes: u64,
}

impl core::fmt::Debug for ShmPublisher {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ShmPublisher")
            .field("service", &self.service_name)
            .field("layout", &self.layout)
            .field("session_id", &self.session_id)
            .field("sequence", &self.sequence)
            .finish()
    }
}

fn session_id() -> u64 {
    let t = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    let mut bytes = Vec::with_capacity(16);
    bytes.extend_from_slice(&t.to_le_bytes());
    bytes.extend_from_slice(&(std::process::id() as u64).to_le_bytes());
    super::fnv1a64(&bytes) | 1
}

/// The attribute a myolattice publisher gives the services it creates.
pub const CREATOR_KEY: &str = "myolattice.creator";
/// Its value.
pub const CREATOR_VALUE: &str = "myolattice.ShmPublisher";

/// The creator attribute as iceoryx2 types; `service` and `operation` name the failure (which
/// only an iceoryx2 change in the allowed attribute text could cause).
pub(crate) fn creator_attribute(
    service: &str,
    operation: &'static str,
) -> Result<(AttributeKey, AttributeValue), ShmError> {
    let err = |e: &dyn std::fmt::Debug| ShmError::Iceoryx {
        service: service.to_string(),
        operation,
        reason: format!("{e:?}"),
    };
    let k = AttributeKey::try_from(CREATOR_KEY).map_err(|e| err(&e))?;
    let v = AttributeValue::try_from(CREATOR_VALUE).map_err(|e| err(&e))?;
    Ok((k, v))
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

impl ShmPublisher {
    /// Creates the node, removes stale resources of dead nodes, then opens or
    /// creates the frame service and its event service and a publisher sized for `layout`.
    pub fn new(config: &ShmConfig, layout: &ShmLayout) -> Result<Self, ShmError> {
        config.validate()?;
        if let Err(e) = config.check_socket_path_len() {
            log::warn!("shm: {e} (consumers will fail to connect)");
        }
        let service = config.service_name.clone();
        let name = config.iceoryx_service_name()?;
        let node = config.node("myolattice", true)?;
        // A SIGKILLed predecessor leaves its node, ports and shm segments
        // behind; remove them before we register as the service's publisher.
        let cleanup = node.try_cleanup_dead_nodes();
        if cleanup.cleanups > 0 || cleanup.failed_cleanups > 0 {
            log::info!(
                "shm: removed stale resources of {} dead iceoryx2 node(s), {} could not be removed",
                cleanup.cleanups,
                cleanup.failed_cleanups
            );
        }
        let iox = |operation: &'static str, reason: String| ShmError::Iceoryx {
            service: service.clone(),
            operation,
            reason,
        };

        let builder = || {
            node.service_builder(&name)
                .publish_subscribe::<[ShmWord]>()
                .user_header::<ShmFrameHeader>()
                .enable_safe_overflow(true)
                .max_publishers(1)
                .max_subscribers(config.max_subscribers)
                .max_nodes(config.max_nodes())
                .subscriber_max_buffer_size(config.subscriber_buffer)
                .history_size(config.history)
                .subscriber_max_borrowed_samples(2)
        };
        let incompatible = |o: PublishSubscribeOpenError| {
            use PublishSubscribeOpenError as O;
            match o {
                O::IncompatibleTypes
                | O::IncompatibleAttributes
                | O::IncompatibleOverflowBehavior
                | O::IncompatibleMessagingPattern
                | O::DoesNotSupportRequestedAmountOfPublishers
                | O::DoesNotSupportRequestedAmountOfSubscribers
                | O::DoesNotSupportRequestedAmountOfNodes
                | O::DoesNotSupportRequestedMinBufferSize
                | O::DoesNotSupportRequestedMinHistorySize
                | O::DoesNotSupportRequestedMinSubscriberBorrowedSamples
                | O::VersionMismatch => ShmError::IncompatibleService {
                    service: service.clone(),
                    reason: format!(
                        "{o:?}: the existing service was created with other settings \
                         or frame types; stop its users or pick another service name"
                    ),
                },
                other => iox("open service", format!("{other:?}")),
            }
        };
        let (key, value) = creator_attribute(&config.service_name, "define the creator attribute")?;
        let spec = AttributeSpecifier::new()
            .define(&key, &value)
            .map_err(|e| iox("define the creator attribute", format!("{e:?}")))?;
        // Create the service; a service of that name that exists already is only reused when a
        // myolattice publisher created it and none publishes on it any more (its node died and
        // the dead-node cleanup above removed its publisher, while consumers kept the service).
        let pubsub = match builder().create_with_attributes(&spec) {
            Ok(p) => p,
            Err(PublishSubscribeCreateError::AlreadyExists) => {
                let verifier = AttributeVerifier::new()
                    .require(&key, &value)
                    .map_err(|e| iox("require the creator attribute", format!("{e:?}")))?;
                let p = builder()
                    .open_with_attributes(&verifier)
                    .map_err(|e| match e {
                        PublishSubscribeOpenError::IncompatibleAttributes => ShmError::Squatted {
                            service: service.clone(),
                            reason: "it was not created by a myolattice publisher".into(),
                        },
                        PublishSubscribeOpenError::DoesNotExist => iox(
                            "open service",
                            "it vanished while being opened; retry".into(),
                        ),
                        other => incompatible(other),
                    })?;
                let publishers = p.dynamic_config().number_of_publishers();
                if publishers > 0 {
                    return Err(ShmError::PublisherExists { service });
                }
                log::warn!(
                    "shm: reusing service {service} left by an earlier myolattice publisher (its consumers kept it)"
                );
                p
            }
            Err(e) => return Err(iox("create service", format!("{e:?}"))),
        };

        let event = node
            .service_builder(&name)
            .event()
            .max_listeners(config.max_subscribers)
            .max_notifiers(1)
            .max_nodes(config.max_nodes())
            .open_or_create()
            .map_err(|e| iox("open or create event service", format!("{e:?}")))?;

        let publisher = pubsub
            .publisher_builder()
            .initial_max_slice_len(layout.payload_len().max(1))
            .allocation_strategy(AllocationStrategy::Static)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| match e {
                PublisherCreateError::ExceedsMaxSupportedPublishers => ShmError::PublisherExists {
                    service: service.clone(),
                },
                other => iox("create publisher", format!("{other:?}")),
            })?;
        let notifier = event
            .notifier_builder()
            .create()
            .map_err(|e| iox("create notifier", format!("{e:?}")))?;

        Ok(ShmPublisher {
            publisher,
            notifier,
            _event: event,
            _service: pubsub,
            node,
            layout: *layout,
            service_name: service,
            session_id: session_id(),
            sequence: 0,
            cleaned_dead_nodes: cleanup.cleanups,
        })
    }

    /// The layout every published frame has.
    pub fn layout(&self) -> &ShmLayout {
        &self.layout
    }

    /// The iceoryx2 service name.
    pub fn service_name(&self) -> &str {
        &self.service_name
    }

    /// Random id of this publisher instance (in every frame's header).
    pub fn session_id(&self) -> u64 {
        self.session_id
    }

    /// Sequence number the next frame will carry.
    pub fn next_sequence(&self) -> u64 {
        self.sequence
    }

    /// How many dead nodes' stale resources [`ShmPublisher::new`] removed.
    pub fn cleaned_dead_nodes(&self) -> u64 {
        self.cleaned_dead_nodes
    }

    /// Number of consumers currently connected.
    pub fn subscriber_count(&self) -> usize {
        self._service.dynamic_config().number_of_subscribers()
    }

    /// The iceoryx2 node (for advanced use, e.g. listing nodes).
    pub fn node(&self) -> &Node<Svc> {
        &self.node
    }

    /// Publishes `state` as the next frame and notifies waiting consumers.
    /// Returns the frame's sequence number. Does not allocate; never blocks on
    /// consumers (a full consumer buffer drops its oldest frame).
    pub fn publish(&mut self, state: &MuscleState) -> Result<u64, ShmError> {
        self.publish_with_torques(state, &[])
    }

    /// As [`ShmPublisher::publish`], with up to [`MAX_JOINT_TORQUES`] joint torques (N·m).
    pub fn publish_with_torques(
        &mut self,
        state: &MuscleState,
        joint_torques: &[f64],
    ) -> Result<u64, ShmError> {
        self.check(state, joint_torques)?;
        let layout = self.layout;
        let len = layout.payload_len();
        let mut sample =
            self.publisher
                .loan_slice_uninit(len.max(1))
                .map_err(|e| ShmError::Iceoryx {
                    service: self.service_name.clone(),
                    operation: "loan",
                    reason: format!("{e:?}"),
                })?;

        let seq = self.sequence;
        {
            let h = sample.user_header_mut();
            *h = ShmFrameHeader::default();
            layout.write_header(h);
            h.session_id = self.session_id;
            h.sequence = seq;
            h.step = state.step;
            h.time = state.time;
            h.publish_time_ns = now_ns();
            h.force = [state.force.x, state.force.y, state.force.z];
            h.muscle_tendon_length = state.muscle_tendon_length;
            h.volume = state.volume;
            h.rest_volume = state.rest_volume;
            h.volume_error = state.volume_error;
            h.kinetic_energy = state.kinetic_energy;
            h.potential_energy = state.potential_energy;
            h.joint_torque_count = joint_torques.len() as u32;
            h.joint_torques[..joint_torques.len()].copy_from_slice(joint_torques);
        }
        {
            let words: &mut [MaybeUninit<ShmWord>] = sample.payload_mut();
            let (pts, rest) = words.split_at_mut(layout.fibres_offset());
            for (w, p) in pts.chunks_exact_mut(3).zip(state.control_points.iter()) {
                w[0].write(ShmWord(p.x));
                w[1].write(ShmWord(p.y));
                w[2].write(ShmWord(p.z));
            }
            let n = state.fibres.len() * FIBRE_STRIDE;
            for (slot, f) in as_fibres_uninit_mut(&mut rest[..n])
                .iter_mut()
                .zip(&state.fibres)
            {
                slot.write(*f);
            }
            // Degenerate empty layout: the one word loaned is padding.
            for w in rest.iter_mut().skip(n) {
                w.write(ShmWord(0.0));
            }
        }
        // SAFETY: every one of the `len` words was written above (points
        // 3·n_points, fibres 7·n_fibres, padding for the rest).
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(|e| ShmError::Iceoryx {
            service: self.service_name.clone(),
            operation: "send",
            reason: format!("{e:?}"),
        })?;
        self.sequence += 1;
        if let Err(e) = self.notifier.notify() {
            log::warn!(
                "shm: event notification on {} failed: {e:?}",
                self.service_name
            );
        }
        Ok(seq)
    }

    fn check(&self, state: &MuscleState, joint_torques: &[f64]) -> Result<(), ShmError> {
        if !self.layout.matches_state(state) {
            return Err(ShmError::StateMismatch {
                expected: self.layout,
                detail: format!(
                    "state has lattice {:?}, degrees {:?}, {} control points, {} fibres",
                    state.lattice_size,
                    state.degrees,
                    state.control_points.len(),
                    state.fibres.len()
                ),
            });
        }
        if joint_torques.len() > MAX_JOINT_TORQUES {
            return Err(ShmError::TooManyJointTorques {
                count: joint_torques.len(),
                max: MAX_JOINT_TORQUES,
            });
        }
        let scalars = [
            ("time", state.time),
            ("force", state.force.x),
            ("force", state.force.y),
            ("force", state.force.z),
            ("muscle_tendon_length", state.muscle_tendon_length),
            ("volume", state.volume),
            ("rest_volume", state.rest_volume),
            ("volume_error", state.volume_error),
            ("kinetic_energy", state.kinetic_energy),
            ("potential_energy", state.potential_energy),
        ];
        for (i, (field, v)) in scalars.iter().enumerate() {
            if !v.is_finite() {
                let index = if *field == "force" { i - 1 } else { 0 };
                return Err(ShmError::NonFinite { field, index });
            }
        }
        for (i, p) in state.control_points.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite() && p.z.is_finite()) {
                return Err(ShmError::NonFinite {
                    field: "control_points",
                    index: i,
                });
            }
        }
        for (i, f) in state.fibres.iter().enumerate() {
            let all = f.length.is_finite()
                && f.velocity.is_finite()
                && f.pennation.is_finite()
                && f.excitation.is_finite()
                && f.activation.is_finite()
                && f.active_force.is_finite()
                && f.passive_force.is_finite();
            if !all {
                return Err(ShmError::NonFinite {
                    field: "fibres",
                    index: i,
                });
            }
        }
        for (i, t) in joint_torques.iter().enumerate() {
            if !t.is_finite() {
                return Err(ShmError::NonFinite {
                    field: "joint_torques",
                    index: i,
                });
            }
        }
        Ok(())
    }
}
