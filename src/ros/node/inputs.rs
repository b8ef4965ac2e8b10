//! Inputs: draining the node's readers once per loop pass (activation commands and arrays,
//! lengths, joint states over DDS and shared memory, `/clock`, `~/reset`).

use super::endpoints::NodeInputs;
use super::pacing::ClockEvent;
use super::{Channel, Loop, Slot};
use crate::interfaces::myolattice::ResetResponse;

/// At most this many samples are taken from one reader per pass.
const MAX_SAMPLES_PER_PASS: usize = 1000;

impl Loop {
    /// Takes what every reader holds at `now` (s since start) and applies it.
    pub(super) fn poll_inputs(
        &mut self,
        inputs: &mut NodeInputs,
        channels: &mut [Channel],
        slots: &mut [Slot],
        now: f64,
    ) {
        for c in channels.iter_mut() {
            let core = &mut c.core;
            for _ in 0..MAX_SAMPLES_PER_PASS {
                match c.inputs.activation.take() {
                    Ok(Some((cmd, _))) => {
                        let _ = core.input.apply_command(now, &cmd);
                    }
                    Ok(None) => break,
                    Err(e) => {
                        core.stats.read_errors += 1;
                        core.input.note_undecodable(now, &format!("{e:?}"));
                    }
                }
            }
            for _ in 0..MAX_SAMPLES_PER_PASS {
                match c.inputs.array.take() {
                    Ok(Some((arr, _))) => {
                        let _ = core
                            .input
                            .apply_array(now, &arr.data, arr.layout.data_offset);
                    }
                    Ok(None) => break,
                    Err(e) => {
                        core.stats.read_errors += 1;
                        core.input.note_undecodable(now, &format!("{e:?}"));
                    }
                }
            }
            for _ in 0..MAX_SAMPLES_PER_PASS {
                match c.inputs.length.take() {
                    Ok(Some((arr, _))) => {
                        let _ = core.kin.apply_length(now, &arr.data);
                    }
                    Ok(None) => break,
                    Err(_) => core.stats.read_errors += 1,
                }
            }
        }
        for _ in 0..MAX_SAMPLES_PER_PASS {
            match inputs.joint_states.take() {
                Ok(Some((js, _))) => {
                    for c in channels.iter_mut() {
                        if !c.core.kin.coupling().is_empty() {
                            let _ = c.core.kin.apply_joint_state(
                                now,
                                &js.name,
                                &js.position,
                                &js.velocity,
                            );
                        }
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    self.stats.read_errors += 1;
                    if self.stats.read_errors < 5 {
                        log::warn!("undecodable JointState: {e:?}");
                    }
                }
            }
        }
        if let Some(sub) = inputs.shm_joints.as_mut() {
            match sub.latest() {
                Ok(Some(js)) => {
                    for c in channels.iter_mut() {
                        if !c.core.kin.coupling().is_empty() {
                            let _ = c.core.kin.apply_lookup(now, |n| js.find(n));
                        }
                    }
                }
                Ok(None) => {}
                Err(e) => {
                    self.stats.shm_joint_errors += 1;
                    if self.stats.shm_joint_errors < 5 {
                        log::warn!("shared-memory joint state: {}", crate::error_chain(&e));
                    }
                }
            }
        }
        for _ in 0..MAX_SAMPLES_PER_PASS {
            let Some(clock) = inputs.clock.as_ref() else {
                break;
            };
            match clock.take() {
                Ok(Some((c, _))) => {
                    if self.pacer.on_clock(c.clock.as_nanos()) == ClockEvent::JumpedBack {
                        log::warn!("/clock jumped back; restarting sim-time pacing");
                    }
                }
                Ok(None) => break,
                Err(_) => self.stats.read_errors += 1,
            }
        }
        for _ in 0..100 {
            match inputs.reset.receive_request() {
                Ok(Some((rid, req))) => {
                    for (c, s) in channels.iter_mut().zip(slots.iter_mut()) {
                        s.backend.reset();
                        if req.clear_excitation {
                            c.core.input.clear();
                        }
                    }
                    self.stats.resets += 1;
                    log::info!("reset to rest (clear_excitation: {})", req.clear_excitation);
                    let resp = ResetResponse {
                        success: true,
                        message: format!("reset {} to rest", self.id.fully_qualified()),
                    };
                    if let Err(e) = inputs.reset.send_response(rid, resp) {
                        log::warn!("reset response failed: {e:?}");
                    }
                    for (c, s) in channels.iter().zip(slots.iter()) {
                        self.publish_info(c, s);
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    self.stats.read_errors += 1;
                    log::warn!("reset request unreadable: {e:?}");
                    break;
                }
            }
        }
    }
}
