//! Raw EMG → muscle excitation in [0, 1], causal, one sample at a time.
//!
//! The chain (defaults in brackets, see [`EmgConfig`]):
//! 1. high-pass Butterworth [4th order, 20 Hz] removes offset and motion artefact;
//!    optionally a low-pass band limit \[off\] makes it a band-pass;
//! 2. full-wave rectification |x|;
//! 3. low-pass Butterworth envelope [4th order, 6 Hz];
//! 4. MVC normalisation: divide by the MVC envelope level (given, or for
//!    offline processing the recording's maximum envelope);
//! 5. clamp to [0, 1].
//!
//! Every filter is causal and designed in code (bilinear transform, see
//! [`filter`]). [`EmgProcessor::process`] does no allocation, so the ROS node
//! uses the same code online; [`process_offline`] runs it over a whole
//! recording. The envelope lags the true amplitude by the low-pass filter's
//! group delay (≈ 2.61 / (2π f_c) for 4th order: 69 ms at 6 Hz).

pub mod filter;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use filter::{Kind, Sos};

/// Errors of EMG processing and EMG files.
///
/// # Examples
/// ```
/// use myolattice::emg::{EmgError, EmgRecording};
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("emg.csv");
/// std::fs::write(&path, "time,soleus\n0.000,0.1\n0.001,oops\n").unwrap();
/// let err = EmgRecording::read_csv(&path, None, None).unwrap_err();
/// // line 3 of the file (the header is line 1), column `soleus`
/// assert!(matches!(&err, EmgError::Csv { row: 3, column, .. } if column == "soleus"));
/// let msg = err.to_string();
/// assert!(msg.contains("emg.csv") && msg.contains("row 3") && msg.contains("\"oops\""));
/// ```
#[derive(Debug, thiserror::Error)]
pub enum EmgError {
    /// A filter could not be designed from the given parameters.
    #[error("EMG filter: {0}")]
    Design(String),
    /// An invalid configuration value.
    #[error("EMG config field {field}: {message}")]
    Config {
        /// The field name.
        field: &'static str,
        /// What is wrong with it.
        message: String,
    },
    /// Reading an EMG CSV file failed.
    #[error("{path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// A malformed EMG CSV file.
    #[error("{path}: row {row}, column {column:?}: {message}")]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line number in the file (the header is line 1).
        row: usize,
        /// Column name (or index when there is no header).
        column: String,
        /// What is wrong.
        message: String,
    },
}

/// How excitation is normalised.
///
/// # Examples
/// ```
/// use myolattice::emg::{process_offline, EmgConfig, Mvc};
/// let fs = 1000.0;
/// let burst: Vec<f64> = (0..1500).map(|n| (0.9 * n as f64).sin() * if n > 500 { 1.0 } else { 0.1 }).collect();
/// let own = process_offline(&burst, &EmgConfig { mvc: Mvc::RecordingMax, ..EmgConfig::new(fs) }).unwrap();
/// // a given MVC of twice the recording maximum halves every excitation
/// let given = Mvc::Given(2.0 * own.mvc);
/// let half = process_offline(&burst, &EmgConfig { mvc: given, ..EmgConfig::new(fs) }).unwrap();
/// for (a, b) in own.excitation.iter().zip(&half.excitation) {
///     assert!((0.5 * a - b).abs() < 1e-12);
/// }
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mvc {
    /// Envelope level of a maximal voluntary contraction, in the EMG's units
    /// (e.g. V or mV): excitation = envelope / value.
    Given(f64),
    /// Offline only: the maximum envelope of the recording itself (per channel).
    RecordingMax,
}

/// Parameters of the EMG → excitation chain.
///
/// # Examples
/// ```
/// use myolattice::emg::{EmgConfig, EmgProcessor, Mvc};
/// let cfg = EmgConfig { mvc: Mvc::Given(0.5), ..EmgConfig::new(2000.0) };
/// let mut p = EmgProcessor::new(&cfg).unwrap();
/// // a 100 Hz burst of amplitude 0.5 (rectified mean 2/π · 0.5)
/// let mut e = 0.0;
/// for n in 0..4000 {
///     let x = 0.5 * (2.0 * std::f64::consts::PI * 100.0 * n as f64 / 2000.0).sin();
///     e = p.process(x);
/// }
/// assert!((e - 2.0 / std::f64::consts::PI).abs() < 0.02);
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EmgConfig {
    /// EMG sample rate (Hz).
    pub sample_rate: f64,
    /// High-pass cutoff (Hz), default 20.
    pub highpass_hz: f64,
    /// High-pass order, default 4.
    pub highpass_order: usize,
    /// Optional low-pass band limit before rectification (Hz), e.g. 450; off by default.
    pub bandlimit_hz: Option<f64>,
    /// Band-limit order, default 4.
    pub bandlimit_order: usize,
    /// Envelope low-pass cutoff (Hz), default 6.
    pub envelope_hz: f64,
    /// Envelope low-pass order, default 4.
    pub envelope_order: usize,
    /// Normalisation, default [`Mvc::RecordingMax`] (offline); online needs [`Mvc::Given`].
    pub mvc: Mvc,
}

impl Default for EmgConfig {
    fn default() -> Self {
        Self::new(1000.0)
    }
}

impl EmgConfig {
    /// Default chain for EMG sampled at `sample_rate` Hz.
    pub fn new(sample_rate: f64) -> Self {
        Self {
            sample_rate,
            highpass_hz: 20.0,
            highpass_order: 4,
            bandlimit_hz: None,
            bandlimit_order: 4,
            envelope_hz: 6.0,
            envelope_order: 4,
            mvc: Mvc::RecordingMax,
        }
    }

    /// Check every value (cutoffs below Nyquist and ordered, MVC positive).
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::{EmgConfig, EmgError};
    /// assert!(EmgConfig::new(2000.0).validate().is_ok());
    /// // a band limit must lie above the high-pass cutoff
    /// let c = EmgConfig { bandlimit_hz: Some(15.0), ..EmgConfig::new(2000.0) };
    /// assert!(matches!(c.validate(), Err(EmgError::Config { field: "bandlimit_hz", .. })));
    /// // cutoffs must lie below Nyquist
    /// let c = EmgConfig { envelope_hz: 600.0, ..EmgConfig::new(1000.0) };
    /// let err = c.validate().unwrap_err();
    /// assert_eq!(err.to_string(), "EMG config field envelope_hz: 600 Hz: must be in (0, 500) Hz");
    /// ```
    pub fn validate(&self) -> Result<(), EmgError> {
        let nyq = 0.5 * self.sample_rate;
        if !(self.sample_rate.is_finite() && self.sample_rate > 0.0) {
            return Err(EmgError::Config {
                field: "sample_rate",
                message: format!("{} Hz: must be positive", self.sample_rate),
            });
        }
        let check = |field: &'static str, f: f64| {
            if f.is_finite() && f > 0.0 && f < nyq {
                Ok(())
            } else {
                Err(EmgError::Config {
                    field,
                    message: format!("{f} Hz: must be in (0, {nyq}) Hz"),
                })
            }
        };
        check("highpass_hz", self.highpass_hz)?;
        check("envelope_hz", self.envelope_hz)?;
        if let Some(b) = self.bandlimit_hz {
            check("bandlimit_hz", b)?;
            if b <= self.highpass_hz {
                return Err(EmgError::Config {
                    field: "bandlimit_hz",
                    message: format!("{b} Hz: must be above highpass_hz {}", self.highpass_hz),
                });
            }
        }
        for (field, o) in [
            ("highpass_order", self.highpass_order),
            ("bandlimit_order", self.bandlimit_order),
            ("envelope_order", self.envelope_order),
        ] {
            if !(1..=16).contains(&o) {
                return Err(EmgError::Config {
                    field,
                    message: format!("{o}: use 1 to 16"),
                });
            }
        }
        if let Mvc::Given(m) = self.mvc {
            if !(m.is_finite() && m > 0.0) {
                return Err(EmgError::Config {
                    field: "mvc",
                    message: format!("{m}: must be positive and finite"),
                });
            }
        }
        Ok(())
    }

    /// Envelope delay at low frequencies (s): the envelope filter's DC group delay.
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::EmgConfig;
    /// // an analog 4th-order Butterworth low-pass delays DC by Σₖ sin((2k−1)π/8) / ω_c = 2.613 / ω_c;
    /// // the bilinear design at 6 Hz and 1 kHz is within 1 % of that
    /// let d = EmgConfig::new(1000.0).envelope_delay().unwrap();
    /// let analog: f64 = (1..=4).map(|k| ((2 * k - 1) as f64 * std::f64::consts::PI / 8.0).sin()).sum::<f64>()
    ///     / (2.0 * std::f64::consts::PI * 6.0);
    /// assert!((d / analog - 1.0).abs() < 0.01, "{d} vs {analog}");
    /// ```
    pub fn envelope_delay(&self) -> Result<f64, EmgError> {
        let lp = Sos::butterworth(
            Kind::LowPass,
            self.envelope_order,
            self.envelope_hz,
            self.sample_rate,
        )?;
        Ok(lp.dc_group_delay() / self.sample_rate)
    }
}

/// Streaming EMG → excitation for one channel.
///
/// Built once; [`EmgProcessor::process`] then runs per sample with no
/// allocation. The high-pass starts in the steady state of the first sample
/// (scipy: `sosfilt_zi(sos) * x[0]`), the envelope filter at rest. Non-finite input samples are replaced by 0 (and counted), so
/// the output is always finite and in [0, 1].
///
/// # Examples
/// ```
/// use myolattice::emg::{EmgConfig, EmgError, EmgProcessor, Mvc};
/// // online processing needs a given MVC: the recording maximum is refused, naming the field
/// let err = EmgProcessor::new(&EmgConfig::new(1000.0)).unwrap_err();
/// assert!(matches!(err, EmgError::Config { field: "mvc", .. }));
/// let mut p = EmgProcessor::new(&EmgConfig { mvc: Mvc::Given(0.2), ..EmgConfig::new(1000.0) }).unwrap();
/// // an electrode offset alone: the high-pass starts settled, so no excitation
/// for _ in 0..2000 {
///     assert!(p.process(0.7) < 1e-9);
/// }
/// // a non-finite sample is counted and replaced by 0; the output stays in [0, 1]
/// let e = p.process(f64::NAN);
/// assert!(p.rejected() == 1 && (0.0..=1.0).contains(&e));
/// ```
#[derive(Debug, Clone)]
pub struct EmgProcessor {
    highpass: Sos,
    bandlimit: Option<Sos>,
    envelope: Sos,
    inv_mvc: f64,
    last_envelope: f64,
    rejected: u64,
    primed: bool,
}

impl EmgProcessor {
    /// A processor for `config`; the MVC must be [`Mvc::Given`] (online use).
    pub fn new(config: &EmgConfig) -> Result<Self, EmgError> {
        match config.mvc {
            Mvc::Given(m) => Self::with_mvc(config, m),
            Mvc::RecordingMax => Err(EmgError::Config {
                field: "mvc",
                message: "online processing needs a given MVC value (the recording maximum is known only offline)"
                    .into(),
            }),
        }
    }

    /// A processor that normalises by `mvc` whatever `config.mvc` says.
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::{EmgConfig, EmgProcessor};
    /// // the recording-maximum config is fine here: the MVC is given explicitly
    /// let mut p = EmgProcessor::with_mvc(&EmgConfig::new(1000.0), 0.4).unwrap();
    /// for n in 0..1500 {
    ///     let e = p.process((0.5 * n as f64).sin());
    ///     assert_eq!(e, p.excitation());
    ///     assert!((e - (p.envelope() / 0.4).clamp(0.0, 1.0)).abs() < 1e-15);
    /// }
    /// assert!(EmgProcessor::with_mvc(&EmgConfig::new(1000.0), -1.0).is_err());
    /// ```
    pub fn with_mvc(config: &EmgConfig, mvc: f64) -> Result<Self, EmgError> {
        let cfg = EmgConfig {
            mvc: Mvc::Given(mvc),
            ..config.clone()
        };
        cfg.validate()?;
        let fs = cfg.sample_rate;
        Ok(Self {
            highpass: Sos::butterworth(Kind::HighPass, cfg.highpass_order, cfg.highpass_hz, fs)?,
            bandlimit: cfg
                .bandlimit_hz
                .map(|b| Sos::butterworth(Kind::LowPass, cfg.bandlimit_order, b, fs))
                .transpose()?,
            envelope: Sos::butterworth(Kind::LowPass, cfg.envelope_order, cfg.envelope_hz, fs)?,
            inv_mvc: 1.0 / mvc,
            last_envelope: 0.0,
            rejected: 0,
            primed: false,
        })
    }

    /// One raw EMG sample in, the excitation in [0, 1] out.
    #[inline]
    pub fn process(&mut self, sample: f64) -> f64 {
        let env = self.process_envelope(sample);
        (env * self.inv_mvc).clamp(0.0, 1.0)
    }

    /// One raw EMG sample in, the un-normalised envelope (EMG units) out.
    #[inline]
    pub fn process_envelope(&mut self, sample: f64) -> f64 {
        let x = if sample.is_finite() {
            sample
        } else {
            self.rejected += 1;
            0.0
        };
        if !self.primed {
            // Start the high-pass in the steady state of the first sample, so
            // an electrode offset does not ring through the envelope.
            self.highpass.settle(x);
            self.primed = true;
        }
        let mut y = self.highpass.process(x);
        if let Some(b) = &mut self.bandlimit {
            y = b.process(y);
        }
        let env = self.envelope.process(y.abs());
        // A Butterworth low-pass of a non-negative signal undershoots slightly
        // at sharp offsets; the envelope of a magnitude is never negative.
        self.last_envelope = if env.is_finite() { env.max(0.0) } else { 0.0 };
        self.last_envelope
    }

    /// The last envelope value (EMG units).
    pub fn envelope(&self) -> f64 {
        self.last_envelope
    }

    /// The last excitation value.
    pub fn excitation(&self) -> f64 {
        (self.last_envelope * self.inv_mvc).clamp(0.0, 1.0)
    }

    /// Number of non-finite input samples replaced by 0.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Zero every filter state.
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::{EmgConfig, EmgProcessor, Mvc};
    /// let cfg = EmgConfig { mvc: Mvc::Given(0.5), bandlimit_hz: Some(450.0), ..EmgConfig::new(2000.0) };
    /// let mut p = EmgProcessor::new(&cfg).unwrap();
    /// assert_eq!(p.filters().len(), 3); // high-pass, band limit, envelope
    /// let x: Vec<f64> = (0..500).map(|n| 0.3 + (0.7 * n as f64).sin()).collect();
    /// let first: Vec<f64> = x.iter().map(|&s| p.process(s)).collect();
    /// // after a reset the processor repeats itself exactly, as a new one would
    /// p.reset();
    /// let again: Vec<f64> = x.iter().map(|&s| p.process(s)).collect();
    /// assert_eq!(first, again);
    /// ```
    pub fn reset(&mut self) {
        self.highpass.reset();
        if let Some(b) = &mut self.bandlimit {
            b.reset();
        }
        self.envelope.reset();
        self.last_envelope = 0.0;
        self.primed = false;
    }

    /// The filters in processing order (high-pass, band limit, envelope).
    pub fn filters(&self) -> Vec<&Sos> {
        let mut v = vec![&self.highpass];
        if let Some(b) = &self.bandlimit {
            v.push(b);
        }
        v.push(&self.envelope);
        v
    }
}

/// Result of [`process_offline`] for one channel.
///
/// # Examples
/// ```
/// use myolattice::emg::{process_offline, EmgConfig};
/// let x: Vec<f64> = (0..2000).map(|n| (0.6 * n as f64).sin()).collect();
/// let o = process_offline(&x, &EmgConfig::new(1000.0)).unwrap();
/// assert_eq!((o.envelope.len(), o.excitation.len()), (x.len(), x.len()));
/// // the recording maximum normalises: the largest excitation is 1
/// let peak = o.excitation.iter().copied().fold(0.0, f64::max);
/// assert!((peak - 1.0).abs() < 1e-15);
/// assert_eq!(o.mvc, o.envelope.iter().copied().fold(0.0, f64::max));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct OfflineEmg {
    /// Envelope per input sample (EMG units).
    pub envelope: Vec<f64>,
    /// Excitation per input sample, in [0, 1].
    pub excitation: Vec<f64>,
    /// The MVC level used (given, or the envelope's maximum).
    pub mvc: f64,
}

/// Run the causal chain over a whole recording (same filters as online).
///
/// With [`Mvc::RecordingMax`] the excitation is the envelope divided by its
/// maximum over the recording (a silent recording gives all zeros).
///
/// # Examples
/// ```
/// use myolattice::emg::{process_offline, EmgConfig, EmgProcessor, Mvc};
/// let cfg = EmgConfig { mvc: Mvc::Given(0.3), ..EmgConfig::new(2000.0) };
/// let x: Vec<f64> = (0..3000).map(|n| 0.4 * (1.3 * n as f64).sin()).collect();
/// let offline = process_offline(&x, &cfg).unwrap();
/// // the same causal filters as the streaming processor, sample for sample
/// let mut online = EmgProcessor::new(&cfg).unwrap();
/// for (i, &s) in x.iter().enumerate() {
///     assert_eq!(online.process(s), offline.excitation[i]);
/// }
/// // a silent recording normalised by its own maximum gives zeros
/// let silent = process_offline(&[0.0; 100], &EmgConfig::new(2000.0)).unwrap();
/// assert!(silent.excitation.iter().all(|&e| e == 0.0));
/// ```
pub fn process_offline(signal: &[f64], config: &EmgConfig) -> Result<OfflineEmg, EmgError> {
    let mut p = EmgProcessor::with_mvc(config, 1.0)?;
    let envelope: Vec<f64> = signal.iter().map(|&x| p.process_envelope(x)).collect();
    let mvc = match config.mvc {
        Mvc::Given(m) => m,
        Mvc::RecordingMax => envelope.iter().copied().fold(0.0, f64::max),
    };
    let excitation = if mvc > 0.0 {
        let inv = 1.0 / mvc; // as the streaming processor does, bit for bit
        envelope.iter().map(|e| (e * inv).clamp(0.0, 1.0)).collect()
    } else {
        vec![0.0; envelope.len()]
    };
    Ok(OfflineEmg {
        envelope,
        excitation,
        mvc,
    })
}

/// Raw EMG channels read from a CSV file.
///
/// # Examples
/// ```
/// use myolattice::emg::EmgRecording;
/// let dir = tempfile::tempdir().unwrap();
/// let path = dir.path().join("emg.csv");
/// // 5 samples 0.5 ms apart: 2000 Hz from the time column
/// let mut text = String::from("t,gastroc,soleus\n");
/// for n in 0..5 {
///     text.push_str(&format!("{},{},{}\n", n as f64 * 0.0005, n, -n));
/// }
/// std::fs::write(&path, text).unwrap();
/// let rec = EmgRecording::read_csv(&path, None, None).unwrap();
/// assert_eq!(rec.names, ["gastroc", "soleus"]); // the time column is not a channel
/// assert!((rec.sample_rate - 2000.0).abs() < 1e-9);
/// assert!((rec.duration() - 5.0 / 2000.0).abs() < 1e-12);
/// // pick one channel by name
/// let one = EmgRecording::read_csv(&path, Some(2000.0), Some(&["soleus".to_string()])).unwrap();
/// assert_eq!(one.channels, vec![vec![0.0, -1.0, -2.0, -3.0, -4.0]]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct EmgRecording {
    /// Channel names (CSV header).
    pub names: Vec<String>,
    /// Samples per channel, all of equal length.
    pub channels: Vec<Vec<f64>>,
    /// Sample rate (Hz).
    pub sample_rate: f64,
}

impl EmgRecording {
    /// Read an EMG CSV: a header row, one numeric column per channel. A column
    /// named `t`, `time` or `time_s` holds sample times and is not a channel;
    /// `sample_rate = None` then takes the rate from it (mean spacing).
    /// `columns` picks channels by name (default: every other column).
    pub fn read_csv(
        path: &Path,
        sample_rate: Option<f64>,
        columns: Option<&[String]>,
    ) -> Result<Self, EmgError> {
        let csv_err = |row: usize, column: &str, message: String| EmgError::Csv {
            path: path.to_path_buf(),
            row,
            column: column.to_string(),
            message,
        };
        crate::io::files::check_regular_file(path, crate::io::files::MAX_INPUT_BYTES).map_err(
            |e| EmgError::Io {
                path: path.to_path_buf(),
                source: e,
            },
        )?;
        let file = std::fs::File::open(path).map_err(|e| EmgError::Io {
            path: path.to_path_buf(),
            source: e,
        })?;
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(file);
        let header: Vec<String> = rdr
            .headers()
            .map_err(|e| csv_err(1, "", e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        let time_col = header
            .iter()
            .position(|h| matches!(h.to_ascii_lowercase().as_str(), "t" | "time" | "time_s"));
        let picked: Vec<usize> = match columns {
            Some(cols) => cols
                .iter()
                .map(|c| {
                    header.iter().position(|h| h == c).ok_or_else(|| {
                        csv_err(
                            1,
                            c,
                            format!("no such column (columns: {})", header.join(", ")),
                        )
                    })
                })
                .collect::<Result<_, _>>()?,
            None => (0..header.len()).filter(|&i| Some(i) != time_col).collect(),
        };
        if picked.is_empty() {
            return Err(csv_err(1, "", "no EMG channel column".into()));
        }
        let mut channels = vec![Vec::new(); picked.len()];
        let mut times = Vec::new();
        for (r, rec) in rdr.records().enumerate() {
            let row = r + 2;
            let rec = rec.map_err(|e| csv_err(row, "", e.to_string()))?;
            let parse = |i: usize| -> Result<f64, EmgError> {
                let s = rec.get(i).unwrap_or("");
                let v: f64 = s
                    .parse()
                    .map_err(|_| csv_err(row, &header[i], format!("{s:?} is not a number")))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(csv_err(row, &header[i], format!("{s} is not finite")))
                }
            };
            for (c, &i) in picked.iter().enumerate() {
                channels[c].push(parse(i)?);
            }
            if let Some(t) = time_col {
                times.push(parse(t)?);
            }
        }
        if channels[0].len() < 2 {
            return Err(csv_err(2, "", "need at least 2 samples".into()));
        }
        let sample_rate = match sample_rate {
            Some(r) => r,
            None => {
                let t = time_col.ok_or_else(|| {
                    csv_err(
                        1,
                        "",
                        "no sample rate given and no time column (t, time or time_s)".into(),
                    )
                })?;
                let span = times[times.len() - 1] - times[0];
                if span.is_nan() || span <= 0.0 {
                    return Err(csv_err(
                        2,
                        &header[t],
                        "time column does not increase".into(),
                    ));
                }
                (times.len() - 1) as f64 / span
            }
        };
        if !(sample_rate.is_finite() && sample_rate > 0.0) {
            return Err(EmgError::Config {
                field: "sample_rate",
                message: format!("{sample_rate} Hz: must be positive"),
            });
        }
        Ok(Self {
            names: picked.iter().map(|&i| header[i].clone()).collect(),
            channels,
            sample_rate,
        })
    }

    /// Duration (s) from the first to one past the last sample.
    pub fn duration(&self) -> f64 {
        self.channels
            .first()
            .map_or(0.0, |c| c.len() as f64 / self.sample_rate)
    }

    /// Turn every channel into excitation with `config` (its `sample_rate`
    /// is replaced by the recording's).
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::{process_offline, EmgConfig, EmgRecording};
    /// let rec = EmgRecording {
    ///     names: vec!["a".into(), "b".into()],
    ///     channels: vec![(0..800).map(|n| (0.3 * n as f64).sin()).collect(), (0..800).map(|n| 0.2 * (1.1 * n as f64).cos()).collect()],
    ///     sample_rate: 1500.0,
    /// };
    /// // the config's sample rate is replaced by the recording's
    /// let track = rec.to_excitation(&EmgConfig::new(1.0)).unwrap();
    /// assert_eq!((track.len(), track.sample_rate, track.names.clone()), (800, 1500.0, rec.names.clone()));
    /// let b = process_offline(&rec.channels[1], &EmgConfig::new(1500.0)).unwrap();
    /// assert_eq!(track.values[1], b.excitation);
    /// assert_eq!(track.mvc[1], b.mvc);
    /// ```
    pub fn to_excitation(&self, config: &EmgConfig) -> Result<ExcitationTrack, EmgError> {
        let cfg = EmgConfig {
            sample_rate: self.sample_rate,
            ..config.clone()
        };
        let mut values = Vec::with_capacity(self.channels.len());
        let mut mvc = Vec::with_capacity(self.channels.len());
        for c in &self.channels {
            let o = process_offline(c, &cfg)?;
            values.push(o.excitation);
            mvc.push(o.mvc);
        }
        Ok(ExcitationTrack {
            names: self.names.clone(),
            sample_rate: self.sample_rate,
            start_time: 0.0,
            values,
            mvc,
        })
    }
}

/// Excitation per channel on a regular time grid, read by zero-order hold.
///
/// # Examples
/// ```
/// use myolattice::emg::ExcitationTrack;
/// let track = ExcitationTrack {
///     names: vec!["lateral".into(), "medial".into()],
///     sample_rate: 10.0,
///     start_time: 1.0,
///     values: vec![vec![0.1, 0.2, 0.3], vec![0.9, 0.8, 0.7]],
///     mvc: vec![1.0, 1.0],
/// };
/// assert!((track.duration() - 0.3).abs() < 1e-12);
/// // zero-order hold: 0 before the start, the last sample at or before t, held at the end
/// assert_eq!(track.at(0, 0.5), 0.0);
/// assert_eq!(track.at(0, 1.15), 0.2);
/// assert_eq!(track.at(1, 9.0), 0.7);
/// // groups map to channels by name
/// let groups = ["medial".to_string(), "lateral".to_string()];
/// assert_eq!(track.group_map(&groups).unwrap(), vec![1, 0]);
/// let mut out = [0.0; 2];
/// track.groups_at(&groups, 1.0, &mut out).unwrap();
/// assert_eq!(out, [0.9, 0.1]);
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct ExcitationTrack {
    /// Channel names.
    pub names: Vec<String>,
    /// Samples per second (Hz).
    pub sample_rate: f64,
    /// Time of sample 0 (s).
    pub start_time: f64,
    /// Excitation per channel, in [0, 1].
    pub values: Vec<Vec<f64>>,
    /// MVC level used per channel.
    pub mvc: Vec<f64>,
}

impl ExcitationTrack {
    /// Number of samples per channel.
    pub fn len(&self) -> usize {
        self.values.first().map_or(0, Vec::len)
    }

    /// True when the track has no samples.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Duration covered (s).
    pub fn duration(&self) -> f64 {
        self.len() as f64 / self.sample_rate
    }

    /// Causal value of channel `c` at time `t`: the last sample at or before `t`
    /// (0 before the first sample, the last value after the end).
    #[inline]
    pub fn at(&self, c: usize, t: f64) -> f64 {
        let v = &self.values[c];
        if v.is_empty() {
            return 0.0;
        }
        let x = (t - self.start_time) * self.sample_rate;
        if x < -1e-9 {
            return 0.0;
        }
        // The small tolerance keeps t = n/rate on sample n despite rounding.
        let i = ((x + 1e-9).floor() as usize).min(v.len() - 1);
        v[i]
    }

    /// Fill `out` (one value per excitation group) for time `t`: one channel
    /// drives every group; otherwise channels map to groups by name when every
    /// group name is a channel, else in order (channel count must equal group count).
    pub fn groups_at(
        &self,
        group_names: &[String],
        t: f64,
        out: &mut [f64],
    ) -> Result<(), EmgError> {
        let map = self.group_map(group_names)?;
        for (o, &c) in out.iter_mut().zip(&map) {
            *o = self.at(c, t);
        }
        Ok(())
    }

    /// Fill `out` for time `t` with a map from [`ExcitationTrack::group_map`]
    /// (computed once; this call does not allocate).
    #[inline]
    ///
    /// # Examples
    /// ```
    /// use myolattice::emg::ExcitationTrack;
    /// // one channel drives every group
    /// let track = ExcitationTrack {
    ///     names: vec!["emg".into()], sample_rate: 100.0, start_time: 0.0,
    ///     values: vec![vec![0.0, 0.5, 1.0]], mvc: vec![1.0],
    /// };
    /// let groups = ["deep".to_string(), "superficial".to_string()];
    /// let map = track.group_map(&groups).unwrap();
    /// assert_eq!(map, [0, 0]);
    /// let mut out = [0.0; 2];
    /// track.fill(&map, 0.015, &mut out);
    /// assert_eq!(out, [0.5, 0.5]);
    /// ```
    pub fn fill(&self, map: &[usize], t: f64, out: &mut [f64]) {
        for (o, &c) in out.iter_mut().zip(map) {
            *o = self.at(c, t);
        }
    }

    /// Channel index feeding each group (see [`ExcitationTrack::groups_at`]).
    pub fn group_map(&self, group_names: &[String]) -> Result<Vec<usize>, EmgError> {
        if self.names.len() == 1 {
            return Ok(vec![0; group_names.len()]);
        }
        if group_names.iter().all(|g| self.names.contains(g)) {
            return Ok(group_names
                .iter()
                .map(|g| self.names.iter().position(|n| n == g).unwrap())
                .collect());
        }
        if self.names.len() == group_names.len() {
            return Ok((0..group_names.len()).collect());
        }
        Err(EmgError::Config {
            field: "channels",
            message: format!(
                "{} EMG channels ({}) do not map to {} excitation groups ({}): give one channel, one per group, or name columns after groups",
                self.names.len(),
                self.names.join(", "),
                group_names.len(),
                group_names.join(", ")
            ),
        })
    }
}

/// Process every channel of `recording` and write a CSV with columns
/// `time` (s) and, per channel, `<name>_envelope` (EMG units) and
/// `<name>_excitation` ([0, 1]); returns the MVC used per channel.
/// (`myolattice emg IN.csv --rate HZ [--mvc X] -o OUT.csv`.)
///
/// # Examples
/// ```
/// use myolattice::emg::{write_excitation_csv, EmgConfig, EmgRecording};
/// let rec = EmgRecording {
///     names: vec!["soleus".into()],
///     channels: vec![(0..400).map(|n| (0.7 * n as f64).sin()).collect()],
///     sample_rate: 1000.0,
/// };
/// let dir = tempfile::tempdir().unwrap();
/// let out = dir.path().join("excitation.csv");
/// let mvc = write_excitation_csv(&rec, &EmgConfig::new(1000.0), &out).unwrap();
/// let text = std::fs::read_to_string(&out).unwrap();
/// let mut lines = text.lines();
/// assert_eq!(lines.next(), Some("time,soleus_envelope,soleus_excitation"));
/// assert_eq!(lines.count(), 400); // one row per sample
/// // the MVC returned is the envelope maximum (the default normalisation)
/// let max_env = text.lines().skip(1)
///     .map(|l| l.split(',').nth(1).unwrap().parse::<f64>().unwrap())
///     .fold(0.0, f64::max);
/// assert_eq!(mvc, vec![max_env]);
/// ```
pub fn write_excitation_csv(
    recording: &EmgRecording,
    config: &EmgConfig,
    out: &Path,
) -> Result<Vec<f64>, EmgError> {
    use std::io::Write as _;
    let cfg = EmgConfig {
        sample_rate: recording.sample_rate,
        ..config.clone()
    };
    let results: Vec<OfflineEmg> = recording
        .channels
        .iter()
        .map(|c| process_offline(c, &cfg))
        .collect::<Result<_, _>>()?;
    let io = |e: std::io::Error| EmgError::Io {
        path: out.to_path_buf(),
        source: e,
    };
    let mut w = std::io::BufWriter::new(std::fs::File::create(out).map_err(io)?);
    let mut header = String::from("time");
    for n in &recording.names {
        header.push_str(&format!(",{n}_envelope,{n}_excitation"));
    }
    writeln!(w, "{header}").map_err(io)?;
    let len = recording.channels.first().map_or(0, Vec::len);
    for i in 0..len {
        let mut line = format!("{:?}", i as f64 / recording.sample_rate);
        for r in &results {
            line.push_str(&format!(",{:?},{:?}", r.envelope[i], r.excitation[i]));
        }
        writeln!(w, "{line}").map_err(io)?;
    }
    w.flush().map_err(io)?;
    Ok(results.iter().map(|r| r.mvc).collect())
}
