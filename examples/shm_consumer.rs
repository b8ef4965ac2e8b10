//! Reads myolattice frames from iceoryx2 shared memory (Rust consumer example).
//!
//! ```text
//! cargo run --release --example shm_consumer -- --frames 100
//! cargo run --release --example shm_consumer -- --service /legs/left/soleus/shm_state --json
//! ```
//!
//! It waits for the publisher, then prints one line per frame: sequence,
//! time, force, volume error and the first fibre, or the whole state as JSON
//! with `--json`. Layout changes (another model, other sizes) are reported and
//! the consumer carries on with the new layout; an incompatible frame version
//! is an error.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Parser;
use myolattice::shm::{self, ShmConfig, ShmError, ShmSubscriber};

#[derive(Parser, Debug)]
#[command(about = "Read myolattice shm frames")]
struct Args {
    /// iceoryx2 service name (default: service_name_for("/", "myolattice")).
    #[arg(long)]
    service: Option<String>,
    /// iceoryx2 file prefix.
    #[arg(long)]
    prefix: Option<String>,
    /// iceoryx2 root folder.
    #[arg(long)]
    root: Option<PathBuf>,
    /// Stop after this many frames (0 = never).
    #[arg(long, default_value_t = 0)]
    frames: u64,
    /// Give up after this many seconds without a frame.
    #[arg(long, default_value_t = 10.0)]
    timeout: f64,
    /// Print every frame as a JSON line (sequence, session_id, state).
    #[arg(long)]
    json: bool,
}

fn main() -> Result<()> {
    env_logger::init();
    let args = Args::parse();
    let mut config = ShmConfig::new(match &args.service {
        Some(s) => s.clone(),
        None => shm::service_name_for("/", "myolattice")?,
    });
    config.prefix = args.prefix.clone();
    config.root_path = args.root.clone();
    let timeout = Duration::from_secs_f64(args.timeout);

    // The publisher creates the service; wait for it.
    let t0 = Instant::now();
    let mut sub = loop {
        match ShmSubscriber::new(&config, None) {
            Ok(s) => break s,
            Err(ShmError::ServiceNotFound { .. }) if t0.elapsed() < timeout => {
                std::thread::sleep(Duration::from_millis(20))
            }
            Err(e) => return Err(e).context("connecting to the shm service"),
        }
    };
    eprintln!("shm_consumer: connected to {:?}", config.service_name);

    let mut state = myolattice::mechanics::MuscleState::default();
    let mut n = 0u64;
    while args.frames == 0 || n < args.frames {
        let frame = match sub.wait(timeout) {
            Ok(Some(f)) => f,
            Ok(None) => anyhow::bail!("no frame for {} s", args.timeout),
            Err(ShmError::LayoutChanged { old, new }) => {
                eprintln!("shm_consumer: layout changed from ({old}) to ({new})");
                continue;
            }
            Err(e) => return Err(e.into()),
        };
        if args.json {
            frame.write_state(&mut state);
            let line = serde_json::json!({"sequence": frame.sequence(),
                "session_id": frame.session_id(), "joint_torques": frame.joint_torques(),
                "state": &state});
            println!("{line}");
        } else {
            let h = frame.header();
            let f0 = frame.fibres().first().copied().unwrap_or_default();
            println!(
                "seq {:>8} t {:>9.4} s  force [{:9.3} {:9.3} {:9.3}] N  dV/V0 {:+.2e}  fibre0 l {:.4} m a {:.3}",
                h.sequence, h.time, h.force[0], h.force[1], h.force[2], h.volume_error,
                f0.length, f0.activation
            );
        }
        n += 1;
    }
    Ok(())
}
