//! Publishes muscle frames on iceoryx2 shared memory, as the node does, without ROS.
//!
//! Frames come from a synthetic soleus-sized state (`myolattice::shm::demo`).
//! `--log FILE` writes every published state as one JSON line
//! `{"sequence": .., "session_id": .., "state": MuscleState}` so independent
//! consumers (tests/python/test_shm.py) can compare what they read.
//!
//! ```text
//! cargo run --release --example shm_publisher -- --frames 5000 --rate 1000
//! cargo run --release --example shm_publisher -- --print-layout
//! ```

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Parser;
use myolattice::shm::{self, demo, ShmConfig, ShmLayout, ShmPublisher};

#[derive(Parser, Debug)]
#[command(about = "Publish myolattice shm frames (synthetic state)")]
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
    /// Number of frames to publish (0 = until killed).
    #[arg(long, default_value_t = 1000)]
    frames: u64,
    /// Frames per second (0 = as fast as possible).
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Lattice size n_u,n_v,n_w.
    #[arg(long, value_delimiter = ',', default_values_t = demo::SOLEUS_LIKE_LATTICE)]
    lattice: Vec<usize>,
    /// Number of fibres.
    #[arg(long, default_value_t = demo::SOLEUS_LIKE_FIBRES)]
    fibres: usize,
    /// Model hash to announce.
    #[arg(long, default_value_t = 0x5013_u64)]
    model_hash: u64,
    /// Joint torques to add to every frame (count; values are synthetic).
    #[arg(long, default_value_t = 0)]
    torques: usize,
    /// Maximum number of consumers.
    #[arg(long, default_value_t = 8)]
    max_subscribers: usize,
    /// Frames buffered per consumer before the oldest is dropped.
    #[arg(long, default_value_t = 16)]
    buffer: usize,
    /// Wait until this many consumers are connected before publishing.
    #[arg(long, default_value_t = 0)]
    wait_subscribers: usize,
    /// Give up waiting for consumers after this many seconds.
    #[arg(long, default_value_t = 20.0)]
    wait_timeout: f64,
    /// Keep the service up this many milliseconds after the last frame.
    #[arg(long, default_value_t = 200)]
    linger_ms: u64,
    /// Write every published state as a JSON line to this file.
    #[arg(long)]
    log: Option<PathBuf>,
    /// Step the bundled soleus (`Muscle::bundled_soleus`, excitation 0.3) instead of the
    /// synthetic state; a failed step resets the muscle.
    #[arg(long)]
    soleus: bool,
    /// Print the frame layout (type names, header field offsets) as JSON and exit.
    #[arg(long)]
    print_layout: bool,
}

fn main() -> Result<()> {
    env_logger::init();
    let args = Args::parse();
    if args.lattice.len() != 3 {
        bail!("--lattice needs three sizes, got {:?}", args.lattice);
    }
    let lattice = [args.lattice[0], args.lattice[1], args.lattice[2]];
    let mut state = demo::demo_state(lattice, args.fibres);
    let mut muscle = if args.soleus {
        let mut m = myolattice::mechanics::Muscle::bundled_soleus();
        m.set_excitation(0.3);
        Some(m)
    } else {
        None
    };
    let layout = match &muscle {
        Some(m) => ShmLayout::for_muscle(m),
        None => ShmLayout::for_state(&state, args.model_hash),
    };

    if args.print_layout {
        let fields: Vec<_> = shm::header_field_offsets()
            .into_iter()
            .map(|(name, offset, size)| serde_json::json!({"name": name, "offset": offset, "size": size}))
            .collect();
        let out = serde_json::json!({
            "layout_version": shm::LAYOUT_VERSION,
            "magic": shm::MAGIC,
            "header_type_name": shm::HEADER_TYPE_NAME,
            "word_type_name": shm::WORD_TYPE_NAME,
            "header_size": std::mem::size_of::<shm::ShmFrameHeader>(),
            "fibre_stride": shm::FIBRE_STRIDE,
            "max_joint_torques": shm::MAX_JOINT_TORQUES,
            "fields": fields,
            "example_layout_hash": layout.layout_hash(),
            "example_layout": {"lattice_size": layout.lattice_size, "degrees": layout.degrees,
                               "n_fibres": layout.n_fibres, "model_hash": layout.model_hash},
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }

    let mut config = ShmConfig::new(match &args.service {
        Some(s) => s.clone(),
        None => shm::service_name_for("/", "myolattice")?,
    });
    config.prefix = args.prefix.clone();
    config.root_path = args.root.clone();
    config.max_subscribers = args.max_subscribers;
    config.subscriber_buffer = args.buffer;
    let mut publisher = ShmPublisher::new(&config, &layout)
        .with_context(|| format!("creating shm publisher on {:?}", config.service_name))?;
    let mut log = match &args.log {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).with_context(|| format!("creating {}", p.display()))?,
        )),
        None => None,
    };
    eprintln!(
        "shm_publisher: service {:?}, layout {}, {} bytes/frame, session {:016x}, cleaned {} dead node(s)",
        config.service_name,
        layout,
        layout.frame_bytes(),
        publisher.session_id(),
        publisher.cleaned_dead_nodes()
    );

    let t0 = Instant::now();
    while publisher.subscriber_count() < args.wait_subscribers {
        if t0.elapsed().as_secs_f64() > args.wait_timeout {
            bail!(
                "only {} of {} consumers connected after {} s",
                publisher.subscriber_count(),
                args.wait_subscribers,
                args.wait_timeout
            );
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    println!("READY");
    std::io::stdout().flush()?;

    let period = if args.rate > 0.0 {
        Duration::from_secs_f64(1.0 / args.rate)
    } else {
        Duration::ZERO
    };
    let torques: Vec<f64> = (0..args.torques).map(|i| i as f64 + 0.5).collect();
    let start = Instant::now();
    let mut n = 0u64;
    while args.frames == 0 || n < args.frames {
        if let Some(m) = muscle.as_mut() {
            if let Err(e) = m.step() {
                eprintln!("shm_publisher: soleus step failed ({e:?}); resetting");
                m.reset();
                m.set_excitation(0.3);
            }
            state.clone_from(m.state());
        } else if n > 0 {
            demo::advance(&mut state, 1e-3);
        }
        let seq = publisher.publish_with_torques(&state, &torques)?;
        if let Some(log) = log.as_mut() {
            let line = serde_json::json!({"sequence": seq, "session_id": publisher.session_id(),
                                          "joint_torques": torques, "state": &state});
            writeln!(log, "{line}")?;
        }
        n += 1;
        if !period.is_zero() {
            let next = start + Duration::from_secs_f64(n as f64 / args.rate);
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            }
        }
    }
    if let Some(mut log) = log {
        log.flush()?;
    }
    let secs = start.elapsed().as_secs_f64();
    eprintln!(
        "shm_publisher: published {n} frames in {secs:.3} s ({:.0} frames/s)",
        n as f64 / secs
    );
    println!("DONE {n}");
    std::io::stdout().flush()?;
    std::thread::sleep(Duration::from_millis(args.linger_ms));
    Ok(())
}
