//! The node against a ros2-client peer over DDS. Runs only inside an isolated
//! loopback-only network namespace (`scripts/netns-run cargo test --release`);
//! elsewhere the test returns early so no DDS traffic reaches a real interface.

#[path = "support/require.rs"]
mod require;

use myolattice::interfaces::myolattice::{ActivationCommand, MuscleState};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn node_answers_a_ros2_client_peer() {
    if !require::isolated_netns() {
        require::missing(
            "node_answers_a_ros2_client_peer",
            "not inside the isolated network namespace: run inside scripts/netns-run",
        );
        return;
    }
    let domain: u16 = 150 + (std::process::id() % 50) as u16;
    let mut child = Command::new(env!("CARGO_BIN_EXE_myolattice"))
        .args([
            "node",
            "--duration",
            "40",
            "--ros-args",
            "-r",
            "__ns:=/rtest",
            "-p",
            "shm.enable:=false",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();

    let ctx = Context::from_domain_participant(
        ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain)
            .build()
            .unwrap(),
    )
    .unwrap();
    let mut node = ctx
        .new_node(NodeName::new("/", "rust_peer").unwrap(), NodeOptions::new())
        .unwrap();
    let sensor = QosProfile::subscription_default()
        .reliability_best_effort()
        .history(History::KeepLast { depth: 50 });
    let reliable = QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(50)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let st = node
        .create_topic(
            &Name::parse("/rtest/muscle_state").unwrap(),
            MessageTypeName::new("myolattice", "MuscleState"),
            &sensor,
        )
        .unwrap();
    let sub = node
        .create_subscription::<MuscleState>(&st, Some(sensor.clone()))
        .unwrap();
    let at = node
        .create_topic(
            &Name::parse("/rtest/activation").unwrap(),
            MessageTypeName::new("myolattice", "ActivationCommand"),
            &reliable,
        )
        .unwrap();
    let publ = node
        .create_publisher::<ActivationCommand>(&at, Some(reliable))
        .unwrap();
    let spinner = node.spinner().unwrap();
    std::thread::spawn(move || smol::block_on(spinner.spin()));

    let t0 = Instant::now();
    let mut baseline = None;
    let mut peak: f64 = 0.0;
    let mut n = 0usize;
    while t0.elapsed() < Duration::from_secs(35) {
        while let Ok(Some((m, _))) = sub.take() {
            n += 1;
            assert!(m.tendon_force.is_finite() && m.volume.is_finite());
            if baseline.is_none() && n > 20 {
                baseline = Some(m.tendon_force);
            }
            if baseline.is_some() {
                peak = peak.max(m.tendon_force);
            }
            if m.mean_activation > 0.9 {
                break;
            }
        }
        if let Some(b) = baseline {
            let _ = publ.publish(ActivationCommand::uniform(1.0));
            if peak > 1.5 * b + 1.0 && n > 200 {
                break;
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let t1 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break Some(s);
        }
        if t1.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let b = baseline.expect("muscle_state received from the node");
    assert!(
        peak > 1.5 * b + 1.0,
        "force rose from {b} N to only {peak} N ({n} messages)"
    );
    assert!(
        status.is_some_and(|s| s.success()),
        "clean exit on SIGTERM: {status:?}"
    );
}

/// Latency from an activation command in to the next `muscle_state` reflecting it,
/// measured by an in-process ros2-client peer (no Python in the path), and the
/// rates received at the 1 kHz simulation. Prints the figures.
#[test]
fn latency_and_rates() {
    if !require::isolated_netns() {
        require::missing(
            "latency_and_rates",
            "not inside the isolated network namespace: run inside scripts/netns-run",
        );
        return;
    }
    let domain: u16 = 100 + (std::process::id() % 50) as u16;
    let mut child = Command::new(env!("CARGO_BIN_EXE_myolattice"))
        .args([
            "node",
            "--duration",
            "60",
            "--ros-args",
            "-r",
            "__ns:=/lat",
            "-p",
            "shm.enable:=false",
            "-p",
            "input_timeout:=5.0",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let ctx = Context::from_domain_participant(
        ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain)
            .build()
            .unwrap(),
    )
    .unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/", "rust_bench").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let sensor = QosProfile::subscription_default()
        .reliability_best_effort()
        .history(History::KeepLast { depth: 100 });
    let reliable = QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(50)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 });
    let mk = |n: &str, t: &str| {
        (
            Name::parse(n).unwrap(),
            MessageTypeName::new("myolattice", t),
        )
    };
    let (n1, t1) = mk("/lat/muscle_state", "MuscleState");
    let st = node.create_topic(&n1, t1, &sensor).unwrap();
    let sub = node
        .create_subscription::<MuscleState>(&st, Some(sensor.clone()))
        .unwrap();
    let (n2, t2) = mk("/lat/fibre_states", "FibreStates");
    let ft = node.create_topic(&n2, t2, &sensor).unwrap();
    let fsub = node
        .create_subscription::<myolattice::interfaces::myolattice::FibreStates>(
            &ft,
            Some(sensor.clone()),
        )
        .unwrap();
    let (n3, t3) = mk("/lat/activation", "ActivationCommand");
    let at = node.create_topic(&n3, t3, &reliable).unwrap();
    let publ = node
        .create_publisher::<ActivationCommand>(&at, Some(reliable))
        .unwrap();
    let spinner = node.spinner().unwrap();
    std::thread::spawn(move || smol::block_on(spinner.spin()));

    // Discovery: wait for states and for the node's reader to match.
    let t0 = Instant::now();
    let mut got = 0;
    while got < 200 && t0.elapsed() < Duration::from_secs(30) {
        while let Ok(Some(_)) = sub.take() {
            got += 1;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(got >= 200, "no muscle_state from the node");
    // The node's activation reader has matched once a command comes back in a state: a
    // probe value (outside the measured ones) is re-sent until seen, within a bound.
    let probe = 0.05;
    let t1 = Instant::now();
    let mut matched = false;
    while !matched {
        assert!(
            t1.elapsed() < Duration::from_secs(30),
            "no muscle_state reflected the probe command within 30 s (activation reader never matched)"
        );
        let _ = publ.publish(ActivationCommand::uniform(probe));
        let sent = Instant::now();
        while !matched && sent.elapsed() < Duration::from_millis(100) {
            while let Ok(Some((m, _))) = sub.take() {
                matched |= (m.mean_excitation - probe).abs() < 1e-12;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    while let Ok(Some(_)) = sub.take() {}
    while let Ok(Some(_)) = fsub.take() {}

    let mut lat_ms = Vec::new();
    let mut states = 0u64;
    let mut fibres = 0u64;
    let cycles = 100;
    let w0 = Instant::now();
    for k in 0..cycles {
        // A new value each time, so a state can only match the command just sent.
        let v = 0.1 + 0.5 * k as f64 / cycles as f64;
        let sent = Instant::now();
        let _ = publ.publish(ActivationCommand::uniform(v));
        let mut seen = false;
        while sent.elapsed() < Duration::from_millis(if seen { 50 } else { 500 }) {
            while let Ok(Some((m, _))) = sub.take() {
                states += 1;
                if !seen && (m.mean_excitation - v).abs() < 1e-12 {
                    seen = true;
                    lat_ms.push(sent.elapsed().as_secs_f64() * 1e3);
                }
            }
            while let Ok(Some(_)) = fsub.take() {
                fibres += 1;
            }
            std::thread::sleep(Duration::from_micros(50));
        }
    }
    let window = w0.elapsed().as_secs_f64();
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let t1 = Instant::now();
    while child.try_wait().unwrap().is_none() && t1.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    lat_ms.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let q = |p: f64| lat_ms[((lat_ms.len() as f64 - 1.0) * p).round() as usize];
    let state_rate = states as f64 / window;
    let fibre_rate = fibres as f64 / window;
    println!(
        "node latency (ros2-client peer): n={} p50={:.3} ms p99={:.3} ms min={:.3} max={:.3}; received muscle_state {:.0} Hz, fibre_states {:.0} Hz",
        lat_ms.len(),
        q(0.5),
        q(0.99),
        lat_ms[0],
        lat_ms[lat_ms.len() - 1],
        state_rate,
        fibre_rate
    );
    assert!(
        lat_ms.len() >= cycles * 9 / 10,
        "only {} of {cycles} commands seen",
        lat_ms.len()
    );
    assert!(q(0.5) < 50.0, "p50 {} ms", q(0.5));
    assert!(state_rate > 500.0, "muscle_state at {state_rate} Hz");
}
