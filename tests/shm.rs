//! Integration tests of the iceoryx2 shared-memory output.
//!
//! Multi-process cases re-run this test binary as a child (`child_entry`,
//! selected by the env var `MYO_SHM_CHILD`). Every test uses its own iceoryx2
//! prefix and root folder and checks that nothing is left in /dev/shm.

use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use myolattice::mechanics::MuscleState;
use myolattice::shm::demo::{advance, demo_state};
use myolattice::shm::{
    remove_iceoryx_files, ShmConfig, ShmError, ShmLayout, ShmPublisher, ShmSubscriber,
};

const LATTICE: [usize; 3] = [6, 5, 4];
const FIBRES: usize = 60;
const MODEL_HASH: u64 = 0xfeed;

/// A private iceoryx2 prefix + root folder, removed (and checked) on drop.
struct Sandbox {
    config: ShmConfig,
}

static COUNTER: AtomicUsize = AtomicUsize::new(0);

impl Sandbox {
    fn new(tag: &str) -> Self {
        let n = COUNTER.fetch_add(1, Ordering::SeqCst);
        let id = format!("myot{}x{n}{tag}_", std::process::id());
        let root = std::env::temp_dir().join(format!("{id}iox2"));
        let mut config = ShmConfig::new(format!("/test/{tag}/shm_state"));
        config.prefix = Some(id);
        config.root_path = Some(root);
        config.max_subscribers = 4;
        Sandbox { config }
    }

    fn shm_files(&self) -> Vec<String> {
        let prefix = self.config.prefix.clone().unwrap();
        std::fs::read_dir("/dev/shm")
            .map(|d| {
                d.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .filter(|n| n.starts_with(&prefix))
                    .collect()
            })
            .unwrap_or_default()
    }

    fn child_env(&self, cmd: &mut Command) {
        cmd.env("MYO_SHM_PREFIX", self.config.prefix.as_ref().unwrap())
            .env("MYO_SHM_ROOT", self.config.root_path.as_ref().unwrap())
            .env("MYO_SHM_SERVICE", &self.config.service_name)
            .env(
                "MYO_SHM_MAX_SUBSCRIBERS",
                self.config.max_subscribers.to_string(),
            )
            .env("MYO_SHM_BUFFER", self.config.subscriber_buffer.to_string());
    }
}

impl Drop for Sandbox {
    fn drop(&mut self) {
        let _ = remove_iceoryx_files(&self.config);
        let root: &PathBuf = self.config.root_path.as_ref().unwrap();
        if !std::thread::panicking() {
            assert!(
                self.shm_files().is_empty(),
                "left in /dev/shm: {:?}",
                self.shm_files()
            );
            assert!(!root.exists(), "root folder {} left behind", root.display());
        }
    }
}

fn state_at(step: u64) -> MuscleState {
    let mut s = demo_state(LATTICE, FIBRES);
    for _ in 0..step {
        advance(&mut s, 1e-3);
    }
    s
}

fn layout() -> ShmLayout {
    ShmLayout::for_state(&state_at(0), MODEL_HASH)
}

fn wait_frame(sub: &mut ShmSubscriber, timeout: Duration) -> myolattice::shm::ShmFrame {
    sub.wait(timeout)
        .expect("receive failed")
        .expect("no frame within timeout")
}

/// A child process of this test binary with its stdout lines on a channel.
struct ChildProc {
    child: Child,
    lines: mpsc::Receiver<String>,
}

impl ChildProc {
    fn spawn(sandbox: &Sandbox, role: &str, extra: &[(&str, String)]) -> Self {
        let mut cmd = Command::new(std::env::current_exe().unwrap());
        cmd.args(["--exact", "child_entry", "--nocapture", "--test-threads=1"])
            .env("MYO_SHM_CHILD", role)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        sandbox.child_env(&mut cmd);
        for (k, v) in extra {
            cmd.env(k, v);
        }
        let mut child = cmd.spawn().expect("spawn child");
        let out = child.stdout.take().unwrap();
        let (tx, lines) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        ChildProc { child, lines }
    }

    /// Next stdout line starting with `tag`, within `timeout`.
    fn expect_line(&self, tag: &str, timeout: Duration) -> String {
        let deadline = Instant::now() + timeout;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.lines.recv_timeout(left) {
                // libtest may print "test child_entry ... " in front.
                Ok(l) if l.contains(tag) => return l[l.find(tag).unwrap()..].to_string(),
                Ok(_) => continue,
                Err(e) => panic!("child did not print {tag:?} within {timeout:?}: {e}"),
            }
        }
    }

    fn sigkill(&mut self) {
        // Child::kill sends SIGKILL to this child's PID only.
        self.child.kill().expect("SIGKILL child");
        let _ = self.child.wait();
    }

    fn wait_exit(&mut self, timeout: Duration) -> std::process::ExitStatus {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(st) = self.child.try_wait().unwrap() {
                return st;
            }
            if Instant::now() > deadline {
                self.sigkill();
                panic!("child did not exit within {timeout:?}");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for ChildProc {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

/// Child roles (runs only when MYO_SHM_CHILD is set).
#[test]
fn child_entry() {
    let Ok(role) = std::env::var("MYO_SHM_CHILD") else {
        return;
    };
    let env = |k: &str| std::env::var(k).unwrap();
    let mut config = ShmConfig::new(env("MYO_SHM_SERVICE"));
    config.prefix = Some(env("MYO_SHM_PREFIX"));
    config.root_path = Some(PathBuf::from(env("MYO_SHM_ROOT")));
    config.max_subscribers = env("MYO_SHM_MAX_SUBSCRIBERS").parse().unwrap();
    config.subscriber_buffer = env("MYO_SHM_BUFFER").parse().unwrap();
    match role.as_str() {
        // Publishes frames 0.. (forever or MYO_SHM_FRAMES) at 1 kHz.
        "publisher" => {
            let frames: u64 = std::env::var("MYO_SHM_FRAMES")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(u64::MAX);
            let wait_subs: usize = std::env::var("MYO_SHM_WAIT_SUBS")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(0);
            let mut state = state_at(0);
            let mut publisher = ShmPublisher::new(&config, &layout()).expect("child publisher");
            let t0 = Instant::now();
            while publisher.subscriber_count() < wait_subs {
                assert!(t0.elapsed() < Duration::from_secs(20), "no subscriber");
                std::thread::sleep(Duration::from_millis(2));
            }
            println!(
                "READY {} {}",
                publisher.session_id(),
                publisher.cleaned_dead_nodes()
            );
            let start = Instant::now();
            for n in 0..frames {
                if n > 0 {
                    advance(&mut state, 1e-3);
                }
                publisher.publish(&state).unwrap();
                let next = start + Duration::from_micros(1000 * (n + 1));
                if let Some(d) = next.checked_duration_since(Instant::now()) {
                    std::thread::sleep(d);
                }
            }
            println!("DONE");
            std::thread::sleep(Duration::from_millis(300));
        }
        // Connects, takes a few frames, then stalls without reading (until killed).
        "stalled_consumer" => {
            let mut sub = ShmSubscriber::new(&config, Some(&layout())).expect("child subscriber");
            let f = wait_frame(&mut sub, Duration::from_secs(10));
            println!("GOT {}", f.sequence());
            let _held = f; // keep one sample borrowed while stalled
            loop {
                std::thread::sleep(Duration::from_secs(1));
            }
        }
        other => panic!("unknown child role {other}"),
    }
}

#[test]
fn in_process_frames_equal_published_states() {
    let sb = Sandbox::new("inproc");
    let layout = layout();
    let mut publisher = ShmPublisher::new(&sb.config, &layout).unwrap();
    let mut sub = ShmSubscriber::new(&sb.config, Some(&layout)).unwrap();
    assert_eq!(sub.max_subscribers(), 4);
    let mut state = state_at(0);
    let mut received = MuscleState::default();
    for n in 0..300u64 {
        if n > 0 {
            advance(&mut state, 1e-3);
        }
        let torques = [n as f64, -1.5, 2.25];
        let seq = publisher.publish_with_torques(&state, &torques).unwrap();
        assert_eq!(seq, n);
        let frame = wait_frame(&mut sub, Duration::from_secs(2));
        assert_eq!(frame.sequence(), n);
        assert_eq!(frame.session_id(), publisher.session_id());
        assert_eq!(frame.joint_torques(), &torques);
        assert_eq!(*frame.layout(), layout);
        frame.write_state(&mut received);
        // Bit-exact: every field of MuscleState goes through shm unchanged.
        assert_eq!(
            received, state,
            "frame {n} differs from the published state"
        );
        assert_eq!(
            frame.fibres()[FIBRES - 1].passive_force,
            state.fibres[FIBRES - 1].passive_force
        );
    }
    // Bursts within the buffer arrive complete and in order.
    let mut expected = Vec::new();
    for _ in 0..10 {
        advance(&mut state, 1e-3);
        let seq = publisher.publish(&state).unwrap();
        expected.push((seq, state.clone()));
    }
    for (seq, s) in expected {
        let frame = sub.receive().unwrap().expect("burst frame missing");
        assert_eq!(frame.sequence(), seq);
        assert_eq!(frame.to_state(), s);
        assert!(frame.joint_torques().is_empty());
    }
    assert!(sub.receive().unwrap().is_none());
}

#[test]
fn safe_overflow_keeps_the_newest_frames() {
    let sb = Sandbox::new("overflow");
    let mut publisher = ShmPublisher::new(&sb.config, &layout()).unwrap();
    let mut sub = ShmSubscriber::new(&sb.config, None).unwrap();
    let mut state = state_at(0);
    for _ in 0..100 {
        publisher.publish(&state).unwrap();
        advance(&mut state, 1e-3);
    }
    // Buffer holds 16: frames 84..=99 survive, in order.
    let mut seqs = Vec::new();
    while let Some(f) = sub.receive().unwrap() {
        assert_eq!(f.to_state(), state_at(f.sequence()));
        seqs.push(f.sequence());
    }
    assert_eq!(seqs, (84..100).collect::<Vec<_>>());
}

#[test]
fn cross_process_frames_equal_the_simulation() {
    let mut sb = Sandbox::new("xproc");
    // 256 ms of slack: no loss even when the test machine is loaded.
    sb.config.subscriber_buffer = 256;
    let mut child = ChildProc::spawn(
        &sb,
        "publisher",
        &[
            ("MYO_SHM_FRAMES", "1500".into()),
            ("MYO_SHM_WAIT_SUBS", "1".into()),
        ],
    );
    // Connect as soon as the child has created the service.
    let t0 = Instant::now();
    let mut sub = loop {
        match ShmSubscriber::new(&sb.config, Some(&layout())) {
            Ok(s) => break s,
            Err(ShmError::ServiceNotFound { .. }) if t0.elapsed() < Duration::from_secs(20) => {
                std::thread::sleep(Duration::from_millis(5))
            }
            Err(e) => panic!("{e}"),
        }
    };
    child.expect_line("READY", Duration::from_secs(20));
    let mut expected = state_at(0);
    let mut got = MuscleState::default();
    for n in 0..1500u64 {
        let frame = wait_frame(&mut sub, Duration::from_secs(5));
        assert_eq!(frame.sequence(), n, "lost or reordered frame at 1 kHz");
        if n > 0 {
            advance(&mut expected, 1e-3);
        }
        frame.write_state(&mut got);
        assert_eq!(got, expected, "frame {n}");
    }
    child.expect_line("DONE", Duration::from_secs(10));
    assert!(child.wait_exit(Duration::from_secs(10)).success());
}

#[test]
fn sigkilled_consumer_does_not_stall_the_publisher() {
    let mut sb = Sandbox::new("killsub");
    sb.config.max_subscribers = 2;
    let mut publisher = ShmPublisher::new(&sb.config, &layout()).unwrap();
    let mut live = ShmSubscriber::new(&sb.config, None).unwrap();
    let mut consumer = ChildProc::spawn(&sb, "stalled_consumer", &[]);
    let t0 = Instant::now();
    while publisher.subscriber_count() < 2 {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "child never subscribed"
        );
        std::thread::sleep(Duration::from_millis(2));
    }
    let mut state = state_at(0);
    let mut seq = 0;
    let mut publish_some = |n: usize, publisher: &mut ShmPublisher, live: &mut ShmSubscriber| {
        let mut worst = Duration::ZERO;
        for _ in 0..n {
            let t = Instant::now();
            seq = publisher.publish(&state).unwrap();
            worst = worst.max(t.elapsed());
            advance(&mut state, 1e-3);
            // the live consumer keeps up and sees every frame
            let f = live
                .receive()
                .unwrap()
                .expect("live consumer missed a frame");
            assert_eq!(f.sequence(), seq);
        }
        worst
    };
    publish_some(1, &mut publisher, &mut live);
    consumer.expect_line("GOT", Duration::from_secs(20));
    // Stalled consumer: its buffer overflows, the publisher does not wait.
    let worst = publish_some(2000, &mut publisher, &mut live);
    assert!(
        worst < Duration::from_millis(250),
        "publish took {worst:?} with a stalled consumer"
    );
    consumer.sigkill();
    let worst = publish_some(2000, &mut publisher, &mut live);
    assert!(
        worst < Duration::from_millis(250),
        "publish took {worst:?} after SIGKILL"
    );
    // The dead consumer's slot is reclaimed: a new consumer fits in max_subscribers = 2.
    let mut again =
        ShmSubscriber::new(&sb.config, None).expect("slot of the killed consumer not freed");
    publish_some(1, &mut publisher, &mut live);
    assert_eq!(again.receive().unwrap().unwrap().sequence(), seq);
}

#[test]
fn sigkilled_publisher_restarts_and_consumers_resume() {
    let sb = Sandbox::new("killpub");
    let mut first = ChildProc::spawn(&sb, "publisher", &[]);
    let ready = first.expect_line("READY", Duration::from_secs(20));
    let session1: u64 = ready.split_whitespace().nth(1).unwrap().parse().unwrap();
    let mut sub = ShmSubscriber::new(&sb.config, Some(&layout())).unwrap();
    let f = wait_frame(&mut sub, Duration::from_secs(5));
    assert_eq!(f.session_id(), session1);
    drop(f);
    first.sigkill();
    // Drain what the dead publisher had delivered.
    while sub.receive().unwrap().is_some() {}

    // Restart with the consumer still attached to the service.
    let second = ChildProc::spawn(&sb, "publisher", &[]);
    let ready = second.expect_line("READY", Duration::from_secs(20));
    let mut it = ready.split_whitespace().skip(1);
    let session2: u64 = it.next().unwrap().parse().unwrap();
    let cleaned: u64 = it.next().unwrap().parse().unwrap();
    assert_ne!(session1, session2);
    assert_eq!(
        cleaned, 1,
        "the restarted publisher should clean the killed one"
    );
    let deadline = Instant::now() + Duration::from_secs(10);
    let frame = loop {
        let f = wait_frame(&mut sub, Duration::from_secs(5));
        if f.session_id() == session2 {
            break f;
        }
        assert!(Instant::now() < deadline, "old session frames only");
    };
    assert_eq!(frame.to_state(), state_at(frame.sequence()));
    drop(frame);
    drop(sub);
    drop(second);

    // Restart again with nobody attached: stale service files of the killed
    // publisher are cleaned and the service is created anew.
    let mut third = ChildProc::spawn(&sb, "publisher", &[]);
    third.expect_line("READY", Duration::from_secs(20));
    let mut sub = ShmSubscriber::new(&sb.config, Some(&layout())).unwrap();
    let f = wait_frame(&mut sub, Duration::from_secs(5));
    assert_eq!(f.to_state(), state_at(f.sequence()));
    drop(f);
    drop(sub);
    third.sigkill();
    // Nobody else alive: the next publisher itself removes what the SIGKILLed one left.
    let node = sb.config.clone();
    let p = ShmPublisher::new(&node, &layout()).unwrap();
    assert_eq!(p.cleaned_dead_nodes(), 1);
}

#[test]
fn too_many_consumers_is_a_clear_error_for_that_consumer_only() {
    let mut sb = Sandbox::new("maxsub");
    sb.config.max_subscribers = 2;
    let mut publisher = ShmPublisher::new(&sb.config, &layout()).unwrap();
    let mut a = ShmSubscriber::new(&sb.config, None).unwrap();
    let mut b = ShmSubscriber::new(&sb.config, None).unwrap();
    let err = ShmSubscriber::new(&sb.config, None).unwrap_err();
    match &err {
        ShmError::TooManyConsumers { max, .. } => assert_eq!(*max, 2),
        other => panic!("expected TooManyConsumers, got {other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("maximum number of consumers (2)"), "{msg}");
    let seq = publisher.publish(&state_at(0)).unwrap();
    assert_eq!(a.receive().unwrap().unwrap().sequence(), seq);
    assert_eq!(b.receive().unwrap().unwrap().sequence(), seq);
    // Once one leaves, the refused consumer can join.
    drop(b);
    let mut c = ShmSubscriber::new(&sb.config, None).unwrap();
    let seq = publisher.publish(&state_at(0)).unwrap();
    assert_eq!(c.receive().unwrap().unwrap().sequence(), seq);
}

#[test]
fn changed_layout_or_model_is_reported_not_misread() {
    let sb = Sandbox::new("layout");
    let l1 = layout();
    let mut sub = {
        let mut p = ShmPublisher::new(&sb.config, &l1).unwrap();
        let mut sub = ShmSubscriber::new(&sb.config, None).unwrap();
        let mut strict = ShmSubscriber::new(&sb.config, Some(&l1)).unwrap();
        p.publish(&state_at(0)).unwrap();
        assert!(sub.receive().unwrap().is_some());
        assert!(strict.receive().unwrap().is_some());
        assert_eq!(sub.layout(), Some(&l1));
        drop(p);

        // Same service, another model with more fibres.
        let other = demo_state(LATTICE, FIBRES + 7);
        let l2 = ShmLayout::for_state(&other, MODEL_HASH + 1);
        let mut p = ShmPublisher::new(&sb.config, &l2).unwrap();
        p.publish(&other).unwrap();
        match sub.receive() {
            Err(ShmError::LayoutChanged { old, new }) => {
                assert_eq!(old, l1);
                assert_eq!(new, l2);
            }
            other => panic!("expected LayoutChanged, got {other:?}"),
        }
        // The frame that changed it is delivered next, read with the new sizes.
        let f = sub.receive().unwrap().unwrap();
        assert_eq!(f.fibres().len(), FIBRES + 7);
        assert_eq!(f.to_state(), other);
        match strict.receive() {
            Err(ShmError::LayoutMismatch { expected, found }) => {
                assert_eq!(expected, l1);
                assert_eq!(found, l2);
            }
            other => panic!("expected LayoutMismatch, got {other:?}"),
        }

        // Only the model changed (same sizes): still a layout change.
        drop(p);
        drop(f);
        let l3 = ShmLayout::for_state(&other, MODEL_HASH + 2);
        let mut p = ShmPublisher::new(&sb.config, &l3).unwrap();
        p.publish(&other).unwrap();
        assert!(matches!(sub.receive(), Err(ShmError::LayoutChanged { new, .. }) if new == l3));
        sub
    };
    assert!(sub.receive().unwrap().is_some());
}

/// A different frame version (another header type name) cannot be opened.
#[test]
fn other_frame_version_is_refused_at_open() {
    use iceoryx2::prelude::*;
    #[derive(Debug, Default, Clone, Copy, ZeroCopySend)]
    #[type_name("myolattice::ShmFrameHeader_v2")]
    #[repr(C)]
    struct HeaderV2 {
        magic: u32,
        layout_version: u32,
    }
    let sb = Sandbox::new("version");
    let cfg = sb.config.iceoryx_config().unwrap();
    let node = NodeBuilder::new()
        .config(&cfg)
        .create::<ipc_threadsafe::Service>()
        .unwrap();
    let name: ServiceName = sb.config.service_name.as_str().try_into().unwrap();
    let service = node
        .service_builder(&name)
        .publish_subscribe::<[myolattice::shm::ShmWord]>()
        .user_header::<HeaderV2>()
        .create()
        .unwrap();
    let err = ShmSubscriber::new(&sb.config, None).unwrap_err();
    assert!(
        matches!(err, ShmError::IncompatibleService { .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("ShmFrameHeader_v1"), "{err}");
    // The publisher side refuses too instead of publishing v1 frames into it.
    let err = ShmPublisher::new(&sb.config, &layout()).unwrap_err();
    assert!(
        matches!(err, ShmError::IncompatibleService { .. }),
        "{err:?}"
    );
    drop(service);
}

#[test]
fn non_finite_and_mismatched_states_are_not_published() {
    let sb = Sandbox::new("nan");
    let mut publisher = ShmPublisher::new(&sb.config, &layout()).unwrap();
    let mut sub = ShmSubscriber::new(&sb.config, None).unwrap();
    let mut s = state_at(3);
    s.fibres[5].active_force = f64::NAN;
    match publisher.publish(&s) {
        Err(ShmError::NonFinite { field, index }) => assert_eq!((field, index), ("fibres", 5)),
        other => panic!("{other:?}"),
    }
    let mut s = state_at(3);
    s.force.z = f64::INFINITY;
    assert!(matches!(
        publisher.publish(&s),
        Err(ShmError::NonFinite {
            field: "force",
            index: 2
        })
    ));
    let s = demo_state(LATTICE, FIBRES + 1);
    assert!(matches!(
        publisher.publish(&s),
        Err(ShmError::StateMismatch { .. })
    ));
    assert!(matches!(
        publisher.publish_with_torques(&state_at(0), &[0.0; 9]),
        Err(ShmError::TooManyJointTorques { count: 9, max: 8 })
    ));
    assert!(
        sub.receive().unwrap().is_none(),
        "a refused state was published"
    );
    assert_eq!(publisher.next_sequence(), 0);
    assert_eq!(publisher.publish(&state_at(0)).unwrap(), 0);
    assert_eq!(sub.receive().unwrap().unwrap().sequence(), 0);
}

#[test]
fn missing_service_is_reported() {
    let sb = Sandbox::new("missing");
    let err = ShmSubscriber::new(&sb.config, None).unwrap_err();
    assert!(matches!(err, ShmError::ServiceNotFound { .. }), "{err:?}");
}

#[test]
fn stepped_soleus_frames_equal_the_muscle_state() {
    use myolattice::mechanics::Muscle;
    let sb = Sandbox::new("soleus");
    let mut muscle = Muscle::bundled_soleus();
    let layout = ShmLayout::for_muscle(&muscle);
    assert_eq!(layout.n_fibres as usize, muscle.fibre_count());
    let mut publisher = ShmPublisher::new(&sb.config, &layout).unwrap();
    let mut sub = ShmSubscriber::new(&sb.config, Some(&layout)).unwrap();
    muscle.set_excitation(0.5);
    let mut got = MuscleState::default();
    let first_force = muscle.state().force;
    let mut published = 0;
    for n in 0..150u64 {
        // Mechanics stability is tested in tests/mechanics*; here only what was stepped.
        let Ok(state) = muscle.step() else { break };
        published += 1;
        assert_eq!(publisher.publish(state).unwrap(), n);
        let frame = wait_frame(&mut sub, Duration::from_secs(2));
        assert_eq!(frame.sequence(), n);
        assert_eq!(
            frame.header().model_hash,
            myolattice::shm::model_hash(muscle.model())
        );
        frame.write_state(&mut got);
        assert_eq!(
            &got,
            muscle.state(),
            "frame {n} differs from the muscle state"
        );
    }
    // The frames carried a changing simulation, not a constant.
    assert!(published >= 30, "only {published} soleus steps succeeded");
    assert_eq!(got.step, published);
    assert!(got.fibres.iter().any(|f| f.activation > 0.05));
    assert_ne!(got.force, first_force);
}
