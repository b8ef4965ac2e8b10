//! Discovery and environment: the ROS environment variables, the DDS participant they
//! configure, and other nodes with this node's name on the graph.

use super::NodeError;
use ros2_client::Context;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// DDS discovery settings from the ROS environment variables.
///
/// # Examples
/// ```
/// use myolattice::ros::node::{discovery_from_env, DiscoveryConfig};
/// let d = discovery_from_env(|k| (k == "ROS_DOMAIN_ID").then(|| "7".to_string())).unwrap();
/// assert_eq!(d, DiscoveryConfig { domain_id: 7, localhost_only: false });
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DiscoveryConfig {
    /// ROS_DOMAIN_ID (default 0).
    pub domain_id: u16,
    /// Restrict the participant to the loopback interface.
    pub localhost_only: bool,
}

/// Reads ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE and ROS_LOCALHOST_ONLY through `get`.
///
/// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (or `OFF`, which on this node also means
/// loopback only) or `ROS_LOCALHOST_ONLY=1` restrict the participant to 127.0.0.1;
/// `SUBNET` or unset mean all interfaces (ROS's default).
///
/// # Failures
/// [`NodeError::Env`] naming the variable, its value and the values it accepts.
///
/// # Examples
/// ```
/// use myolattice::ros::node::discovery_from_env;
/// let env = |k: &str| (k == "ROS_AUTOMATIC_DISCOVERY_RANGE").then(|| "LOCALHOST".to_string());
/// assert!(discovery_from_env(env).unwrap().localhost_only);
/// let bad = |k: &str| (k == "ROS_DOMAIN_ID").then(|| "999".to_string());
/// assert!(discovery_from_env(bad).unwrap_err().to_string().contains("ROS_DOMAIN_ID"));
/// ```
pub fn discovery_from_env(
    get: impl Fn(&str) -> Option<String>,
) -> Result<DiscoveryConfig, NodeError> {
    let domain_id = match get("ROS_DOMAIN_ID").map(|s| s.trim().to_string()) {
        None => 0,
        Some(s) if s.is_empty() => 0,
        Some(s) => match s.parse::<u16>() {
            Ok(d) if d <= 232 => d,
            _ => {
                return Err(NodeError::Env {
                    name: "ROS_DOMAIN_ID",
                    value: s,
                    reason: "must be an integer in [0, 232]",
                })
            }
        },
    };
    let range = get("ROS_AUTOMATIC_DISCOVERY_RANGE").map(|s| s.trim().to_ascii_uppercase());
    let localhost_only = match range.as_deref() {
        Some("LOCALHOST") | Some("OFF") => true,
        Some("SUBNET") | Some("SYSTEM_DEFAULT") | Some("") | None => {
            get("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1")
        }
        Some(other) => {
            return Err(NodeError::Env {
                name: "ROS_AUTOMATIC_DISCOVERY_RANGE",
                value: other.to_string(),
                reason: "must be LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT",
            })
        }
    };
    Ok(DiscoveryConfig {
        domain_id,
        localhost_only,
    })
}

/// Largest DDS sample the node accepts (bytes; issue 14, point 3): the patched RustDDS drops
/// fragmented samples claiming more before allocating anything. The node's largest inputs are
/// an activation array at the decoder's cap (65 536 doubles, 512 KiB, `interfaces::bounded`) and a
/// `set_parameters` request (strings of at most 4096 bytes, `frame_id` 256): 1 MiB is twice the
/// largest. A larger sample held in RustDDS's caches would stay there until replaced (RSS grew
/// from 18 to 154 MB with seven 10 MB `frame_id` requests under the 16 MiB default).
const NODE_MAX_SAMPLE_BYTES: usize = 1 << 20;

/// Largest DDS sample on every other topic the node reads (bytes): parameter and reset
/// service requests and `/clock`. The largest legitimate one, a `set_parameters` request
/// for every parameter at once, is a few kB (strings of at most 4096 bytes, `frame_id` 256);
/// at 64 KiB and a history depth of 10, a flood of samples under the cap leaves at most
/// 640 KiB per topic in RustDDS's caches (a 1 MB `frame_id` request left 6 MB at 1 MiB).
const NODE_MAX_OTHER_SAMPLE_BYTES: usize = 64 << 10;

/// The inputs that carry arrays (`large_inputs`, resolved topic names) keep the 1 MiB cap;
/// every other topic the node reads (parameter and reset services, /clock) is capped at
/// [`NODE_MAX_OTHER_SAMPLE_BYTES`], so a flood of large requests is dropped unassembled and
/// leaves nothing in RustDDS's caches.
pub(super) fn cap_samples<'a>(large_inputs: impl Iterator<Item = &'a String>) {
    let mut large: Vec<String> = large_inputs.map(|t| format!("rt{t}")).collect();
    large.sort();
    ros2_client::dds::rustdds::set_topic_max_fragmented_sample_size(move |topic| {
        if large.binary_search_by(|t| t.as_str().cmp(topic)).is_ok() {
            NODE_MAX_SAMPLE_BYTES
        } else {
            NODE_MAX_OTHER_SAMPLE_BYTES
        }
    });
}

/// The ROS context on the participant `disc` describes (domain, loopback only).
pub(super) fn context(disc: &DiscoveryConfig) -> Result<Context, NodeError> {
    // Fragmented samples over NODE_MAX_SAMPLE_BYTES are dropped by the (patched) RustDDS
    // before any buffer exists (vendor/README.md); MYOLATTICE_DDS_MAX_SAMPLE_BYTES overrides.
    ros2_client::dds::rustdds::set_max_fragmented_sample_size(NODE_MAX_SAMPLE_BYTES);
    let mut dpb = ros2_client::dds::rustdds::DomainParticipantBuilder::new(disc.domain_id);
    if disc.localhost_only {
        dpb = dpb.with_only_networks([std::net::IpAddr::from([127, 0, 0, 1])]);
    }
    let dp = dpb.build().map_err(|e| NodeError::Participant {
        domain_id: disc.domain_id,
        reason: format!("{e:?}"),
    })?;
    Context::from_domain_participant(dp).map_err(|source| NodeError::Dds {
        entity: "context".into(),
        source,
    })
}

/// How long a node with `name_collision:=refuse` looks for a namesake before it starts.
pub const NAME_COLLISION_WAIT: Duration = Duration::from_millis(1500);

/// Watches `ros_discovery_info` for other participants' nodes with this node's name.
///
/// A thread drains ros2-client's status channel (it holds 8 events and drops what does not
/// fit, so a burst of graph events at discovery would otherwise hide the one that matters).
pub(super) struct NameCollisions {
    found: Arc<std::sync::Mutex<Option<String>>>,
    reported: bool,
    fqn: String,
}

impl NameCollisions {
    pub(super) fn new(
        rx: Option<async_channel::Receiver<ros2_client::NodeEvent>>,
        own: ros2_client::Gid,
        fqn: String,
    ) -> Self {
        let found = Arc::new(std::sync::Mutex::new(None));
        if let Some(rx) = rx {
            let f = Arc::clone(&found);
            let name = fqn.clone();
            let _ = std::thread::Builder::new()
                .name("name-collisions".into())
                .spawn(move || {
                    // ends when the node (the channel's sender) is dropped
                    while let Ok(ev) = smol::block_on(rx.recv()) {
                        if let ros2_client::NodeEvent::ParticipantEntities(p) = ev {
                            if p.gid() != own
                                && p.nodes().iter().any(|n| n.fully_qualified_name() == name)
                            {
                                let mut g = f.lock().unwrap_or_else(|e| e.into_inner());
                                if g.is_none() {
                                    *g = Some(format!("participant {:?}", p.gid()));
                                }
                            }
                        }
                    }
                });
        }
        Self {
            found,
            reported: false,
            fqn,
        }
    }

    fn found(&self) -> Option<String> {
        self.found.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// `name_collision:=refuse`: waits [`NAME_COLLISION_WAIT`] for a namesake (the
    /// `ros_discovery_info` of the nodes already there arrives within the discovery time).
    ///
    /// # Failures
    /// [`NodeError::NameCollision`] when one is seen.
    pub(super) fn refuse(&self) -> Result<(), NodeError> {
        let t0 = Instant::now();
        while t0.elapsed() < NAME_COLLISION_WAIT {
            if let Some(other) = self.found() {
                return Err(NodeError::NameCollision {
                    name: self.fqn.clone(),
                    other,
                });
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        Ok(())
    }

    /// A namesake seen since the last call, once.
    pub(super) fn take_new(&mut self) -> Option<String> {
        if self.reported {
            return None;
        }
        let f = self.found()?;
        self.reported = true;
        Some(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn env_discovery() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| v.to_string())
            }
        };
        assert_eq!(
            discovery_from_env(env(&[])).unwrap(),
            DiscoveryConfig {
                domain_id: 0,
                localhost_only: false
            }
        );
        let d = discovery_from_env(env(&[
            ("ROS_DOMAIN_ID", "42"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        ]))
        .unwrap();
        assert_eq!(
            d,
            DiscoveryConfig {
                domain_id: 42,
                localhost_only: true
            }
        );
        assert!(
            discovery_from_env(env(&[("ROS_LOCALHOST_ONLY", "1")]))
                .unwrap()
                .localhost_only
        );
        // The deprecated ROS_LOCALHOST_ONLY=1 still restricts (the safer reading).
        assert!(
            discovery_from_env(env(&[
                ("ROS_LOCALHOST_ONLY", "1"),
                ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
            ]))
            .unwrap()
            .localhost_only
        );
        assert!(discovery_from_env(env(&[("ROS_DOMAIN_ID", "300")])).is_err());
        assert!(discovery_from_env(env(&[("ROS_DOMAIN_ID", "x")])).is_err());
        let e = discovery_from_env(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "MARS")])).unwrap_err();
        assert_eq!(
            e.to_string(),
            "environment variable ROS_AUTOMATIC_DISCOVERY_RANGE=\"MARS\": must be LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT"
        );
    }
}
