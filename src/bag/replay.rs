//! Drive a simulation from a bag: excitation commands or raw EMG.

use super::reader::BagReader;
use super::BagError;
use crate::emg::EmgRecording;
use crate::interfaces::myolattice::ActivationCommand;
use crate::interfaces::std_msgs::Float64MultiArray;
use crate::interfaces::RosMessage;

/// Time base of replayed messages.
///
/// # Examples
/// ```
/// use myolattice::bag::{replay::TimeBase, ActivationTrack, BagReader, BagWriter, Qos};
/// use myolattice::interfaces::myolattice::ActivationCommand;
/// let dir = tempfile::tempdir().unwrap();
/// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
/// let t = bag.add_topic_for::<ActivationCommand>("/activation", &Qos::reliable(10)).unwrap();
/// // commands at 2 s and 3 s of log time
/// bag.write(t, 2_000_000_000, &ActivationCommand::uniform(0.1)).unwrap();
/// bag.write(t, 3_000_000_000, &ActivationCommand::uniform(0.2)).unwrap();
/// bag.finish().unwrap();
/// let r = BagReader::open(dir.path().join("b")).unwrap();
/// let times = |base| -> Vec<f64> {
///     ActivationTrack::from_bag(&r, "/activation", base).unwrap().commands.iter().map(|c| c.time).collect()
/// };
/// assert_eq!(times(TimeBase::BagStart), [0.0, 1.0]);
/// assert_eq!(times(TimeBase::Absolute), [2.0, 3.0]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeBase {
    /// t = 0 at the first message of the whole bag (any topic).
    #[default]
    BagStart,
    /// t = log time as stored (ns → s), e.g. for bags whose stamps are
    /// simulation time (as [`super::SimulationRecorder`] writes them).
    Absolute,
}

/// One excitation command: time (s), group names (may be empty) and values.
///
/// # Examples
/// ```
/// use myolattice::bag::{replay::{Command, TimeBase}, ActivationTrack, BagReader, BagWriter, Qos};
/// use myolattice::interfaces::myolattice::ActivationCommand;
/// let dir = tempfile::tempdir().unwrap();
/// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
/// let t = bag.add_topic_for::<ActivationCommand>("/activation", &Qos::reliable(10)).unwrap();
/// let msg = ActivationCommand { group_names: vec!["lateral".into()], excitation: vec![0.4], ..Default::default() };
/// bag.write(t, 500_000_000, &msg).unwrap();
/// bag.finish().unwrap();
/// let r = BagReader::open(dir.path().join("b")).unwrap();
/// let track = ActivationTrack::from_bag(&r, "/activation", TimeBase::Absolute).unwrap();
/// // the message's names and values, at its log time in seconds
/// assert_eq!(track.commands, [Command { time: 0.5, names: vec!["lateral".into()], values: vec![0.4] }]);
/// assert_eq!(track.end_time(), 0.5);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// Time the command takes effect (s, in the track's time base).
    pub time: f64,
    /// Group names the values refer to (empty: values in group order, or one value for all).
    pub names: Vec<String>,
    /// Excitation values (finite).
    pub values: Vec<f64>,
}

/// Excitation commands read from a bag topic, replayed with zero-order hold
/// and the node's semantics: one value sets every group, n values (n = group
/// count) set the groups in order, named values set the named groups and
/// leave the others. Values are clamped to [0, 1].
///
/// # Examples
/// ```
/// use myolattice::bag::{ActivationTrack, replay::Command};
/// let track = ActivationTrack::from_commands("/activation", vec![
///     Command { time: 0.0, names: vec![], values: vec![0.2] },
///     Command { time: 0.5, names: vec!["b".into()], values: vec![0.9] },
/// ]);
/// let groups = vec!["a".to_string(), "b".to_string()];
/// let mut replay = track.replay(&groups).unwrap();
/// assert_eq!(replay.advance(0.1), &[0.2, 0.2]);
/// assert_eq!(replay.advance(0.6), &[0.2, 0.9]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ActivationTrack {
    /// Topic it came from.
    pub topic: String,
    /// Commands sorted by time.
    pub commands: Vec<Command>,
}

impl ActivationTrack {
    /// A track from commands (sorted here by time, stable).
    pub fn from_commands(topic: &str, mut commands: Vec<Command>) -> Self {
        commands.sort_by(|a, b| a.time.total_cmp(&b.time));
        Self {
            topic: topic.to_string(),
            commands,
        }
    }

    /// Read `topic` of type `myolattice/msg/ActivationCommand` or
    /// `std_msgs/msg/Float64MultiArray` (values after `layout.data_offset`).
    /// Message times are log times in `base`. Non-finite values are an error
    /// naming the message.
    ///
    /// # Examples
    /// ```
    /// use myolattice::bag::{replay::TimeBase, ActivationTrack, BagError, BagReader, BagWriter, Qos};
    /// use myolattice::interfaces::std_msgs::{Float64MultiArray, MultiArrayLayout};
    /// let dir = tempfile::tempdir().unwrap();
    /// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
    /// let ok = bag.add_topic_for::<Float64MultiArray>("/ok", &Qos::reliable(10)).unwrap();
    /// let bad = bag.add_topic_for::<Float64MultiArray>("/bad", &Qos::reliable(10)).unwrap();
    /// // one padding value in front of the excitations
    /// let layout = MultiArrayLayout { data_offset: 1, ..Default::default() };
    /// let msg = |data: Vec<f64>| Float64MultiArray { layout: layout.clone(), data };
    /// bag.write(ok, 0, &msg(vec![99.0, 0.2, 0.4])).unwrap();
    /// bag.write(bad, 0, &msg(vec![99.0, 0.3])).unwrap();
    /// bag.write(bad, 1_000_000, &msg(vec![99.0, f64::NAN])).unwrap();
    /// bag.finish().unwrap();
    /// let r = BagReader::open(dir.path().join("b")).unwrap();
    /// let track = ActivationTrack::from_bag(&r, "/ok", TimeBase::BagStart).unwrap();
    /// assert_eq!(track.commands[0].values, [0.2, 0.4]);
    /// // the NaN of the second message on /bad is refused, naming the topic, message and value
    /// let e = ActivationTrack::from_bag(&r, "/bad", TimeBase::BagStart).unwrap_err();
    /// assert!(matches!(e, BagError::BadValue { index: 1, .. }));
    /// assert_eq!(e.to_string(), "topic /bad, message 1: excitation[0] = NaN is not finite");
    /// ```
    pub fn from_bag(reader: &BagReader, topic: &str, base: TimeBase) -> Result<Self, BagError> {
        let type_name = reader.topic_type(topic)?;
        let t0 = match base {
            TimeBase::Absolute => 0,
            TimeBase::BagStart => {
                let mut t0 = u64::MAX;
                for t in reader.topics()? {
                    if t.count > 0 {
                        if let Some(m) = reader.raw(&t.name)?.first() {
                            t0 = t0.min(m.log_time);
                        }
                    }
                }
                if t0 == u64::MAX {
                    0
                } else {
                    t0
                }
            }
        };
        let secs = |ns: u64| ns.saturating_sub(t0) as f64 * 1e-9;
        let mut commands = Vec::new();
        if type_name == ActivationCommand::TYPE_NAME {
            for (time, m) in reader.decode::<ActivationCommand>(topic)? {
                if !m.group_names.is_empty() && m.group_names.len() != m.excitation.len() {
                    return Err(BagError::BadValue {
                        topic: topic.into(),
                        index: commands.len(),
                        message: format!(
                            "{} group names for {} values",
                            m.group_names.len(),
                            m.excitation.len()
                        ),
                    });
                }
                commands.push(Command {
                    time: secs(time),
                    names: m.group_names,
                    values: m.excitation,
                });
            }
        } else if type_name == Float64MultiArray::TYPE_NAME {
            for (time, m) in reader.decode::<Float64MultiArray>(topic)? {
                let off = (m.layout.data_offset as usize).min(m.data.len());
                commands.push(Command {
                    time: secs(time),
                    names: Vec::new(),
                    values: m.data[off..].to_vec(),
                });
            }
        } else {
            return Err(BagError::UnsupportedType {
                topic: topic.into(),
                type_name,
                supported: format!(
                    "{} or {}",
                    ActivationCommand::TYPE_NAME,
                    Float64MultiArray::TYPE_NAME
                ),
            });
        }
        for (index, c) in commands.iter().enumerate() {
            if let Some((i, v)) = c.values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(BagError::BadValue {
                    topic: topic.into(),
                    index,
                    message: format!("excitation[{i}] = {v} is not finite"),
                });
            }
            if c.values.is_empty() {
                return Err(BagError::BadValue {
                    topic: topic.into(),
                    index,
                    message: "no excitation values".into(),
                });
            }
        }
        Ok(Self::from_commands(topic, commands))
    }

    /// Time of the last command (s), 0 when empty.
    pub fn end_time(&self) -> f64 {
        self.commands.last().map_or(0.0, |c| c.time)
    }

    /// Check every command against `group_names` and start a replay (all
    /// groups at 0 before the first command).
    pub fn replay(&self, group_names: &[String]) -> Result<ActivationReplay<'_>, BagError> {
        let n = group_names.len();
        for (index, c) in self.commands.iter().enumerate() {
            let bad = |message: String| BagError::BadValue {
                topic: self.topic.clone(),
                index,
                message,
            };
            if c.names.is_empty() {
                if c.values.len() != 1 && c.values.len() != n {
                    return Err(bad(format!(
                        "{} values: need 1 or one per group ({n}: {})",
                        c.values.len(),
                        group_names.join(", ")
                    )));
                }
            } else {
                for name in &c.names {
                    if !group_names.contains(name) {
                        return Err(bad(format!(
                            "unknown group {name:?}; groups: {}",
                            group_names.join(", ")
                        )));
                    }
                }
            }
        }
        Ok(ActivationReplay {
            track: self,
            groups: group_names.to_vec(),
            cursor: 0,
            current: vec![0.0; n],
        })
    }
}

/// A running replay of an [`ActivationTrack`] (see [`ActivationTrack::replay`]).
///
/// # Examples
/// ```
/// use myolattice::bag::{replay::Command, ActivationTrack};
/// let cmd = |time, values: Vec<f64>| Command { time, names: vec![], values };
/// let track = ActivationTrack::from_commands("/a", vec![cmd(0.2, vec![0.3, 1.5]), cmd(0.1, vec![-1.0])]);
/// let groups = ["a".to_string(), "b".to_string()];
/// let mut replay = track.replay(&groups).unwrap();
/// assert_eq!(replay.current(), [0.0, 0.0]); // before the first command
/// assert_eq!(replay.advance(0.05), [0.0, 0.0]);
/// // commands sorted by time; values clamped to [0, 1]; zero-order hold between them
/// assert_eq!(replay.advance(0.1), [0.0, 0.0]);
/// assert_eq!(replay.advance(0.25), [0.3, 1.0]);
/// let last = replay.advance(9.0).to_vec();
/// assert_eq!(last, [0.3, 1.0]);
/// // a command with 3 values for 2 groups is refused when the replay starts
/// let bad = ActivationTrack::from_commands("/a", vec![cmd(0.0, vec![0.1; 3])]);
/// assert!(bad.replay(&groups).unwrap_err().to_string().contains("3 values"));
/// ```
#[derive(Debug, Clone)]
pub struct ActivationReplay<'a> {
    track: &'a ActivationTrack,
    groups: Vec<String>,
    cursor: usize,
    current: Vec<f64>,
}

impl ActivationReplay<'_> {
    /// Apply every command with time ≤ `t` (s) not applied yet and return the
    /// excitation per group. Times must not decrease between calls. No allocation.
    pub fn advance(&mut self, t: f64) -> &[f64] {
        while let Some(c) = self.track.commands.get(self.cursor) {
            if c.time > t + 1e-12 {
                break;
            }
            if c.names.is_empty() {
                if c.values.len() == 1 {
                    let v = c.values[0].clamp(0.0, 1.0);
                    self.current.iter_mut().for_each(|x| *x = v);
                } else {
                    for (x, v) in self.current.iter_mut().zip(&c.values) {
                        *x = v.clamp(0.0, 1.0);
                    }
                }
            } else {
                for (name, v) in c.names.iter().zip(&c.values) {
                    if let Some(i) = self.groups.iter().position(|g| g == name) {
                        self.current[i] = v.clamp(0.0, 1.0);
                    }
                }
            }
            self.cursor += 1;
        }
        &self.current
    }

    /// The excitation per group after the last [`ActivationReplay::advance`].
    pub fn current(&self) -> &[f64] {
        &self.current
    }
}

/// Raw EMG from a `std_msgs/msg/Float64MultiArray` topic: each message holds
/// a block of samples. With a 2-D layout (`dim[0]` samples × `dim[1]`
/// channels, row-major, labels of `dim[1]` ignored) the block has several
/// channels; otherwise one channel. `sample_rate = None` infers the rate from
/// the log times (samples before the last message / time span).
///
/// # Examples
/// ```
/// use myolattice::bag::{emg_from_bag, BagReader, BagWriter, Qos};
/// use myolattice::interfaces::std_msgs::{Float64MultiArray, MultiArrayDimension, MultiArrayLayout};
/// let dir = tempfile::tempdir().unwrap();
/// let mut bag = BagWriter::create(dir.path().join("b")).unwrap();
/// let t = bag.add_topic_for::<Float64MultiArray>("/emg", &Qos::sensor_data()).unwrap();
/// // 2 channels x 4 samples per message (row-major), one message every 4 ms: 1 kHz
/// let dim = |label: &str, size, stride| MultiArrayDimension { label: label.into(), size, stride };
/// let layout = MultiArrayLayout { dim: vec![dim("samples", 4, 8), dim("channels", 2, 2)], data_offset: 0 };
/// for k in 0..3u64 {
///     let data = (0..8).map(|i| (k * 8 + i) as f64).collect();
///     bag.write(t, k * 4_000_000, &Float64MultiArray { layout: layout.clone(), data }).unwrap();
/// }
/// bag.finish().unwrap();
/// let emg = emg_from_bag(&BagReader::open(dir.path().join("b")).unwrap(), "/emg", None).unwrap();
/// assert_eq!(emg.channels.len(), 2);
/// assert_eq!(emg.channels[0].len(), 12);
/// assert_eq!(&emg.channels[1][..3], [1.0, 3.0, 5.0]); // odd entries are channel 1
/// // rate from the log times: 8 samples before the last message over 8 ms
/// assert!((emg.sample_rate - 1000.0).abs() < 1e-9);
/// ```
pub fn emg_from_bag(
    reader: &BagReader,
    topic: &str,
    sample_rate: Option<f64>,
) -> Result<EmgRecording, BagError> {
    let type_name = reader.topic_type(topic)?;
    if type_name != Float64MultiArray::TYPE_NAME {
        return Err(BagError::UnsupportedType {
            topic: topic.into(),
            type_name,
            supported: Float64MultiArray::TYPE_NAME.into(),
        });
    }
    let msgs = reader.decode::<Float64MultiArray>(topic)?;
    let mut channels: Vec<Vec<f64>> = Vec::new();
    let mut first_last = None;
    let mut before_last = 0usize;
    for (index, (time, m)) in msgs.iter().enumerate() {
        let off = (m.layout.data_offset as usize).min(m.data.len());
        let data = &m.data[off..];
        let n_ch = if m.layout.dim.len() == 2 {
            m.layout.dim[1].size.max(1) as usize
        } else {
            1
        };
        if channels.is_empty() {
            channels = vec![Vec::new(); n_ch];
        }
        let bad = |message: String| BagError::BadValue {
            topic: topic.into(),
            index,
            message,
        };
        if n_ch != channels.len() {
            return Err(bad(format!(
                "{n_ch} channels, earlier messages had {}",
                channels.len()
            )));
        }
        if data.len() % n_ch != 0 {
            return Err(bad(format!(
                "{} values do not fill {n_ch} channels",
                data.len()
            )));
        }
        if let Some(i) = data.iter().position(|v| !v.is_finite()) {
            return Err(bad(format!("data[{i}] is not finite")));
        }
        if index + 1 == msgs.len() {
            before_last = channels[0].len();
        }
        for row in data.chunks(n_ch) {
            for (c, v) in channels.iter_mut().zip(row) {
                c.push(*v);
            }
        }
        first_last = Some(match first_last {
            None => (*time, *time),
            Some((a, _)) => (a, *time),
        });
    }
    if channels.is_empty() || channels[0].len() < 2 {
        return Err(BagError::BadValue {
            topic: topic.into(),
            index: 0,
            message: "fewer than 2 EMG samples".into(),
        });
    }
    let rate = match sample_rate {
        Some(r) => r,
        None => {
            let (a, b) = first_last.unwrap_or((0, 0));
            if b <= a || before_last == 0 {
                return Err(BagError::BadValue {
                    topic: topic.into(),
                    index: 0,
                    message: "cannot infer the EMG sample rate from one message: give it".into(),
                });
            }
            before_last as f64 / ((b - a) as f64 * 1e-9)
        }
    };
    let names = (0..channels.len())
        .map(|i| format!("{topic}[{i}]"))
        .collect();
    Ok(EmgRecording {
        names,
        channels,
        sample_rate: rate,
    })
}
