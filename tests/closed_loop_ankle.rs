//! Closed loop (issue 9, point 5): a toy ankle driven by the soleus node's torque, with the
//! joint state fed back to the node, at 1 kHz over DDS and over shared memory.
//!
//! The simulator in this process integrates the ankle at 1 kHz (semi-implicit Euler, wall-clock
//! paced), sends θ, θ̇ to a spawned `myolattice node` and reads back its torque:
//!
//! * DDS: `sensor_msgs/JointState` on `joint_states` in, `joint_torques` (JointState effort) out;
//! * shared memory: `ShmJointState` on `<ns>/<node>/shm_joint_state` in, the state frames'
//!   `joint_torques()` out (the excitation still goes over DDS);
//! * in process (reference, no transport, not paced): the same muscle stepped here.
//!
//! DDS runs only inside the isolated network namespace (`scripts/netns-run cargo test`); elsewhere
//! the two node tests return early. The three tests take turns (two cores).
//!
//! # The toy ankle
//!
//! I·θ̈ = τ − m·g·l·sin θ − b·θ̇: a load m = 40 kg on a lever l = 0.5 m (m·g·l = 196.2 N·m),
//! I = m·l² = 10 kg·m², b = 90 N·m·s/rad, θ = 0 hanging straight down. The muscle is the
//! bundled soleus in `tendon` mode (k_t = 2·10⁵ N/m) with one joint `ankle`, constant moment arm
//! r = 0.05 m, at constant excitation 0.5. A growing θ shortens the muscle–tendon unit
//! (L = L_rest − r·(θ − θ_ref)), so the tendon slackens and the torque τ = r·F falls as θ grows.
//!
//! The reference angle (rest length) is θ_ref = 0.3 rad, so over the whole experiment
//! (θ ∈ [0, 0.25]) the muscle–tendon unit is 2.5–15 mm *longer* than at rest. Reason: the
//! bundled lattice inverts once the muscle–tendon unit is shortened ≈ 2–4 mm below its rest
//! length (checked with `myolattice simulate`, prescribed and tendon modes alike), while it
//! takes 20 mm of lengthening; with θ_ref = 0 the muscle could not lift the load at all.
//!
//! Why these constants: linearised about θ*, I·δθ̈ + b·δθ̇ + K·δθ = 0 with
//! K = K_m + m·g·l·cos θ* ≈ 179 + 193 = 372 N·m/rad (K_m = −dτ/dθ = r²·k_eff, k_eff ≈ 7.2·10⁴ N/m
//! for muscle and tendon in series, measured below), so ω_n = √(K/I) ≈ 6.1 rad/s (≈ 1 Hz) and
//! ζ = b/(2√(K·I)) ≈ 0.74: settling in ≈ 4/(ζ·ω_n) ≈ 0.9 s with ≈ 3 % overshoot. A loop delay d
//! acts as a negative damping ≈ K_m·d = 0.4–0.9 N·m·s/rad for d = 2–5 ms, two orders below b,
//! and costs a phase of ω_n·d ≈ 0.01–0.03 rad. A real foot (I ≈ 0.01 kg·m²) would put ω_n near
//! 130 rad/s, where the same delay costs 0.3–0.7 rad of phase next to the muscle lattice's own
//! modes: the loaded lever keeps this a test of the interface, not of delay robustness.
//! Semi-implicit Euler at 1 ms is far inside its stability limit (ω_n·dt ≈ 0.006).
//!
//! # Hand calculation (numbers of the first runs; every run measures its own)
//!
//! 1. Open loop, joint clamped (constant JointState, same excitation), settled torque:
//!    τ(θa = 0) = 67.88 N·m (F = 1358 N), τ(θb = 0.25 rad) = 23.14 N·m (F = 463 N), equal over
//!    DDS, shared memory and in process to 0.01 N·m; slope −dτ/dθ = 179.0 N·m/rad.
//! 2. Statics, r·F(θ*) = m·g·l·sin θ* with r·F(θ) the straight line through the two points:
//!    67.88 − 179.0·θ* = 196.2·sin θ* → θ* = 0.1815 rad = 10.40° (bisection in the test; small
//!    angles: 67.88 / (179.0 + 196.2) = 0.181 rad).
//! 3. Closed loop from θ(0) = 0, θ̇(0) = 0: settles at 10.36° (error −0.04°), within 0.1° of θ*
//!    after ≈ 1.0 s, peak 10.57°; identical over DDS, shared memory and in process.
//!
//! Tolerance: |θ_end − θ*| ≤ max(0.25°, 2.5 % of the deflection θ* − θa) = 0.26°. The hand
//! calculation's own errors are small: the two-point line for a slightly stiffening F(θ) (the
//! tendon-mode force–length slope rises ≈ 5 % over 15 mm: ≤ 0.05°), the clamped force's slow
//! viscoelastic creep (≈ 0.3 % per second: ≤ 0.01°), torque noise (±0.02 N·m, averaged over
//! 0.5 s); velocity effects vanish at rest, the loop delay does not enter the statics. So 0.25°
//! leaves a 5× margin over the observed 0.04° and still catches a 5 % error in the delivered
//! torque (≈ 0.27°), a stale or wrongly extrapolated joint state, or a lost feedback path; the
//! loose "1° or 10 %" would let a 15 % torque error pass. Stability: |θ̇| < 0.01 rad/s over the
//! last 0.5 s, θ peak to peak < 0.2° over the last second and not growing from the second
//! before, no NaN. Signs (docs/kinematics.md): τ > 0 for r > 0 and F ≥ 0, τ falls as θ grows,
//! θ settles above θa. Also τ / (r·|F|) = 0.997 (the wrench is the whole insertion force, the
//! torque uses its component along the line of action), checked within 5 %.

#[path = "support/require.rs"]
mod require;

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use myolattice::interfaces::builtin_interfaces::Time;
use myolattice::interfaces::myolattice::{ActivationCommand, MuscleState};
use myolattice::interfaces::sensor_msgs::JointState;
use myolattice::interfaces::std_msgs::Header;
use myolattice::mechanics::{MechanicsConfig, Muscle};
use myolattice::model::MuscleModel;
use myolattice::shm::{
    remove_iceoryx_files, service_name_for, ShmConfig, ShmError, ShmJointPublisher, ShmJointState,
    ShmSubscriber,
};
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};

// ---------------------------------------------------------------- the toy ankle

/// Joint name, as configured in the node's mechanics file.
const JOINT: &str = "ankle";
/// Constant moment arm r (m).
const MOMENT_ARM: f64 = 0.05;
/// Tendon stiffness (N/m) of the toy's mechanics config.
const TENDON_STIFFNESS: f64 = 2.0e5;
/// Load mass m (kg) and its lever l (m): gravity torque m·g·l·sin θ.
const MASS: f64 = 40.0;
const LEVER: f64 = 0.5;
const GRAVITY: f64 = 9.81;
/// Moment of inertia about the joint (kg·m²): the load as a point mass, I = m·l².
const INERTIA: f64 = MASS * LEVER * LEVER;
/// Viscous joint damping b (N·m·s/rad).
const DAMPING: f64 = 90.0;
/// Constant excitation of the muscle.
const EXCITATION: f64 = 0.5;
/// Simulator step (s): 1 kHz, wall-clock paced.
const DT: f64 = 1e-3;
/// Angles of the open-loop (clamped) characterisation (rad).
const THETA_A: f64 = 0.0;
const THETA_B: f64 = 0.25;
/// The joint's reference angle (rad): the rest muscle–tendon length is at θ = 0.3 rad, so the
/// whole experiment (θ ∈ [0, 0.25]) keeps the muscle–tendon unit longer than at rest.
const REFERENCE_ANGLE: f64 = 0.3;

fn mgl() -> f64 {
    MASS * GRAVITY * LEVER
}

/// State of the pendulum ankle I·θ̈ = τ − m·g·l·sin θ − b·θ̇.
#[derive(Debug, Clone, Copy, Default)]
struct Ankle {
    theta: f64,
    omega: f64,
}

impl Ankle {
    /// One semi-implicit (symplectic) Euler step: velocity first, then position with the new velocity.
    fn step(&mut self, torque: f64, dt: f64) {
        let acc = (torque - mgl() * self.theta.sin() - DAMPING * self.omega) / INERTIA;
        self.omega += dt * acc;
        self.theta += dt * self.omega;
    }
}

/// Solves r·F(θ) = m·g·l·sin θ with τ(θ) = r·F(θ) the straight line through the two clamped
/// measurements, by bisection on [lo, hi] (the residual changes sign there).
fn equilibrium(tau_a: f64, tau_b: f64) -> f64 {
    let tau = |th: f64| tau_a + (tau_b - tau_a) * (th - THETA_A) / (THETA_B - THETA_A);
    let resid = |th: f64| tau(th) - mgl() * th.sin();
    let (mut lo, mut hi) = (THETA_A, THETA_A);
    // the line falls, gravity rises: step out until the residual turns negative
    while resid(hi) > 0.0 {
        hi += 0.01;
        assert!(
            hi < 1.5,
            "no equilibrium below 1.5 rad (tau_a {tau_a}, tau_b {tau_b})"
        );
    }
    if resid(lo) < 0.0 {
        panic!("muscle torque {tau_a} N·m at θ_a cannot hold the load: no positive equilibrium");
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if resid(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

// ---------------------------------------------------------------- processes and DDS

/// The two modes share two cores with the node: never run them at the same time.
static SERIAL: Mutex<()> = Mutex::new(());

/// A spawned `myolattice node`; stopped by PID (SIGTERM, then SIGKILL after 10 s) on drop.
struct NodeProc {
    child: Child,
    log: PathBuf,
}

impl NodeProc {
    fn spawn(args: &[String], domain: u16, log: PathBuf) -> Self {
        let out = std::fs::File::create(&log).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_myolattice"))
            .args(args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .env(
                "RUST_LOG",
                "warn,rustdds=error,rustdds::network::udp_sender=error,ros2_client=error",
            )
            .stdout(out.try_clone().unwrap())
            .stderr(out)
            .spawn()
            .expect("spawn myolattice node");
        NodeProc { child, log }
    }

    fn alive(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    fn log_tail(&self) -> String {
        let mut s = String::new();
        if let Ok(mut f) = std::fs::File::open(&self.log) {
            let _ = f.read_to_string(&mut s);
        }
        let n = s.len().saturating_sub(3000);
        let start = (n..=s.len())
            .find(|&i| s.is_char_boundary(i))
            .unwrap_or(s.len());
        s[start..].to_string()
    }

    /// SIGTERM and a bounded wait; Some(success) if it exited by itself.
    fn stop(&mut self) -> Option<bool> {
        if let Ok(Some(s)) = self.child.try_wait() {
            return Some(s.success());
        }
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(10) {
            if let Ok(Some(s)) = self.child.try_wait() {
                return Some(s.success());
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        None
    }
}

impl Drop for NodeProc {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The DDS side every mode needs (activation), plus the DDS joint link of the DDS mode.
struct Dds {
    _node: ros2_client::Node,
    _ctx: Context,
    activation: ros2_client::Publisher<ActivationCommand>,
    joint_states: Option<ros2_client::Publisher<JointState>>,
    joint_torques: Option<ros2_client::Subscription<JointState>>,
    muscle_state: Option<ros2_client::Subscription<MuscleState>>,
}

fn sensor_qos(depth: usize) -> QosProfile {
    QosProfile::subscription_default()
        .reliability_best_effort()
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth })
}

fn reliable_qos() -> QosProfile {
    QosProfile::subscription_default()
        .reliability_reliable(WhenFull::Wait(Duration::from_millis(5)))
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

impl Dds {
    fn new(domain: u16, ns: &str, joint_link: bool, peer: &str) -> Self {
        let ctx = Context::from_domain_participant(
            ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain)
                .build()
                .unwrap(),
        )
        .unwrap();
        let mut node = ctx
            .new_node(NodeName::new("/", peer).unwrap(), NodeOptions::new())
            .unwrap();
        let topic =
            |node: &mut ros2_client::Node, name: &str, pkg: &str, ty: &str, q: &QosProfile| {
                node.create_topic(
                    &Name::parse(&format!("{ns}/{name}")).unwrap(),
                    MessageTypeName::new(pkg, ty),
                    q,
                )
                .unwrap()
            };
        let rel = reliable_qos();
        let t = topic(
            &mut node,
            "activation",
            "myolattice",
            "ActivationCommand",
            &rel,
        );
        let activation = node
            .create_publisher::<ActivationCommand>(&t, Some(rel.clone()))
            .unwrap();
        let (mut joint_states, mut joint_torques, mut muscle_state) = (None, None, None);
        if joint_link {
            // best effort: a lost sample is replaced by the next one a millisecond later
            let q = sensor_qos(10);
            let t = topic(&mut node, "joint_states", "sensor_msgs", "JointState", &q);
            joint_states = Some(
                node.create_publisher::<JointState>(&t, Some(q.clone()))
                    .unwrap(),
            );
            let q = sensor_qos(50);
            let t = topic(&mut node, "joint_torques", "sensor_msgs", "JointState", &q);
            joint_torques = Some(
                node.create_subscription::<JointState>(&t, Some(q.clone()))
                    .unwrap(),
            );
            let t = topic(&mut node, "muscle_state", "myolattice", "MuscleState", &q);
            muscle_state = Some(
                node.create_subscription::<MuscleState>(&t, Some(q.clone()))
                    .unwrap(),
            );
        }
        let spinner = node.spinner().unwrap();
        std::thread::spawn(move || smol::block_on(spinner.spin()));
        Dds {
            _node: node,
            _ctx: ctx,
            activation,
            joint_states,
            joint_torques,
            muscle_state,
        }
    }

    fn excite(&self, e: f64) {
        let _ = self.activation.publish(ActivationCommand::uniform(e));
    }
}

// ---------------------------------------------------------------- the joint links

/// One torque sample from the node.
#[derive(Debug, Clone, Copy)]
struct TorqueSample {
    /// τ (N·m) about the ankle.
    torque: f64,
    /// The joint angle the node used, if the link reports it (DDS: `joint_torques.position`).
    position_used: Option<f64>,
    /// The tendon force the node reports at the same step (N), if known.
    tendon_force: Option<f64>,
}

/// How the simulator talks to the node.
trait JointLink {
    /// Sends θ, θ̇ of the ankle.
    fn send(&mut self, theta: f64, omega: f64);
    /// Every torque sample received since the last call, oldest first.
    fn poll(&mut self, out: &mut Vec<TorqueSample>);
}

struct DdsLink<'a> {
    dds: &'a Dds,
    msg: JointState,
    forces: std::collections::HashMap<i64, f64>,
}

impl<'a> DdsLink<'a> {
    fn new(dds: &'a Dds) -> Self {
        DdsLink {
            dds,
            msg: JointState {
                header: Header::new(Time::default(), ""),
                name: vec![JOINT.to_string()],
                position: vec![0.0],
                velocity: vec![0.0],
                effort: vec![],
            },
            forces: Default::default(),
        }
    }
}

impl JointLink for DdsLink<'_> {
    fn send(&mut self, theta: f64, omega: f64) {
        self.msg.header.stamp = Time::now();
        self.msg.position[0] = theta;
        self.msg.velocity[0] = omega;
        let _ = self
            .dds
            .joint_states
            .as_ref()
            .unwrap()
            .publish(self.msg.clone());
    }

    fn poll(&mut self, out: &mut Vec<TorqueSample>) {
        if let Some(sub) = &self.dds.muscle_state {
            while let Ok(Some((m, _))) = sub.take() {
                self.forces
                    .insert(m.header.stamp.as_nanos(), m.tendon_force);
            }
            if self.forces.len() > 4000 {
                self.forces.clear();
            }
        }
        let sub = self.dds.joint_torques.as_ref().unwrap();
        while let Ok(Some((m, _))) = sub.take() {
            let Some(i) = m.name.iter().position(|n| n == JOINT) else {
                continue;
            };
            let Some(&torque) = m.effort.get(i) else {
                continue;
            };
            out.push(TorqueSample {
                torque,
                position_used: m.position.get(i).copied(),
                tendon_force: self.forces.get(&m.header.stamp.as_nanos()).copied(),
            });
        }
    }
}

/// Shared memory: an iceoryx2 publisher of [`ShmJointState`] on `<ns>/<node>/shm_joint_state`,
/// the node's state frames (`<ns>/<node>/shm_state`) for the torque.
struct ShmLink {
    publisher: ShmJointPublisher,
    frames: ShmSubscriber,
    js: ShmJointState,
}

impl ShmLink {
    fn new(frames: &ShmConfig, joints: &ShmConfig, node: &mut NodeProc) -> Self {
        let t0 = Instant::now();
        // the node creates its frame service at start-up: retry until it is there (bounded)
        let frames = loop {
            match ShmSubscriber::new(frames, None) {
                Ok(s) => break s,
                Err(e) => {
                    assert!(
                        t0.elapsed() < Duration::from_secs(20) && node.alive(),
                        "node's shm frame service not available after {:?}: {e}\n{}",
                        t0.elapsed(),
                        node.log_tail()
                    );
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        };
        let publisher = ShmJointPublisher::new(joints).expect("joint-state publisher");
        let mut js = ShmJointState::new();
        js.push(JOINT, 0.0, 0.0).unwrap();
        ShmLink {
            publisher,
            frames,
            js,
        }
    }
}

impl JointLink for ShmLink {
    fn send(&mut self, theta: f64, omega: f64) {
        self.js.set(0, theta, omega);
        self.js.stamp_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_nanos() as i64)
            .unwrap_or(0);
        self.publisher
            .publish(&self.js)
            .expect("publish joint state");
    }

    fn poll(&mut self, out: &mut Vec<TorqueSample>) {
        loop {
            match self.frames.receive() {
                Ok(Some(frame)) => {
                    let Some(&torque) = frame.joint_torques().first() else {
                        continue;
                    };
                    let f = frame.header().force;
                    out.push(TorqueSample {
                        torque,
                        position_used: None,
                        tendon_force: Some((f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt()),
                    });
                }
                Ok(None) => break,
                Err(ShmError::LayoutChanged { .. }) => continue,
                Err(e) => panic!("shm receive: {e}"),
            }
        }
    }
}

/// The reference: the same muscle stepped in this process, no transport, no wall clock. The
/// torque of the angle sent at tick k is used at tick k + 1, as the node's would be at best.
struct InProcess {
    muscle: Muscle,
    last: Option<TorqueSample>,
}

impl InProcess {
    fn new(config: &Path) -> Self {
        let text = std::fs::read_to_string(config).unwrap();
        let cfg = MechanicsConfig::from_yaml_str(&text, "ankle").unwrap();
        let mut muscle = Muscle::new(&MuscleModel::bundled_soleus(), &cfg).unwrap();
        muscle.set_excitation(EXCITATION);
        InProcess { muscle, last: None }
    }
}

impl JointLink for InProcess {
    fn send(&mut self, theta: f64, _omega: f64) {
        self.muscle.set_joint_angles(&[theta]);
        self.muscle.step().expect("muscle step");
        let mut tau = [0.0];
        self.muscle.joint_torques(&[theta], &mut tau);
        self.last = Some(TorqueSample {
            torque: tau[0],
            position_used: Some(theta),
            tendon_force: Some(self.muscle.state().force.norm()),
        });
    }

    fn poll(&mut self, out: &mut Vec<TorqueSample>) {
        out.extend(self.last.take());
    }
}

// ---------------------------------------------------------------- the experiment

/// What the experiment needs besides the joint link: the excitation (over DDS) and the node's
/// liveness, or nothing for the in-process reference; `paced` = wall clock at 1 kHz.
struct Ctx<'a> {
    dds: Option<&'a Dds>,
    node: Option<&'a mut NodeProc>,
    paced: bool,
}

impl Ctx<'_> {
    /// Every 50 ticks: the excitation again (reliable, but lost before discovery), and a
    /// check that the node still runs.
    fn tick(&mut self, k: usize) {
        if k % 50 != 0 {
            return;
        }
        if let Some(d) = self.dds {
            d.excite(EXCITATION);
        }
        if let Some(n) = self.node.as_deref_mut() {
            assert!(n.alive(), "node exited:\n{}", n.log_tail());
        }
    }
    fn log(&self) -> String {
        self.node
            .as_deref()
            .map(NodeProc::log_tail)
            .unwrap_or_default()
    }
}

/// Wall-clock pacing at 1 kHz; counts ticks that had to be caught up.
struct Pacer {
    next: Instant,
    late: u64,
    paced: bool,
}

impl Pacer {
    fn new(paced: bool) -> Self {
        Pacer {
            next: Instant::now(),
            late: 0,
            paced,
        }
    }
    fn wait(&mut self) {
        if !self.paced {
            return;
        }
        self.next += Duration::from_secs_f64(DT);
        let now = Instant::now();
        if self.next > now {
            std::thread::sleep(self.next - now);
        } else if now - self.next > Duration::from_millis(50) {
            // preempted for more than 50 ticks (the node's own max_catchup_steps): resynchronise
            // instead of bursting; shorter delays are caught up tick by tick
            self.late += 1;
            self.next = now;
        }
    }
}

#[derive(Debug, Default)]
#[allow(dead_code)] // printed through Debug
struct Figures {
    tau_a: f64,
    tau_b: f64,
    theta_star: f64,
    theta_end: f64,
    tolerance: f64,
    settle_time: f64,
    loop_rate: f64,
    torque_rate: f64,
    step_delay_ms: f64,
    loop_age_ms: Option<f64>,
    torque_over_rf: Option<f64>,
    /// Highest θ of the closed loop (rad).
    peak: f64,
    /// Time (s) of the closed loop to first cover 90 % of the deflection θ* − θa.
    rise_90: f64,
}

fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len().max(1) as f64;
    let m = x.iter().sum::<f64>() / n;
    let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / n;
    (m, v.sqrt())
}

/// What a clamp phase measured.
struct Clamped {
    /// Mean torque (N·m) and its standard deviation over the last `window` s.
    torque: f64,
    sd: f64,
    /// Round-trip delay (s) from the first changed angle sent to the first torque reflecting it.
    delay: Option<f64>,
    /// (torque, tendon force) pairs of the window, where the link reports the force.
    forces: Vec<(f64, f64)>,
}

/// Clamps the joint: a linear ramp from `from` to `to` over `ramp` s (the node's muscle cannot
/// take a jump of millimetres in one step), then holds `to` for `hold` s. `held_torque` is
/// the settled torque at `from` when the round-trip delay is to be measured.
#[allow(clippy::too_many_arguments)]
fn clamp(
    link: &mut dyn JointLink,
    ctx: &mut Ctx,
    pacer: &mut Pacer,
    (from, to): (f64, f64),
    ramp: f64,
    hold: f64,
    window: f64,
    held_torque: Option<(f64, f64)>,
) -> Clamped {
    let ramp_ticks = (ramp / DT).round() as usize;
    let ticks = ramp_ticks + (hold / DT).round() as usize;
    let keep_from = ticks - (window / DT).round() as usize;
    let speed = if ramp_ticks > 0 {
        (to - from) / ramp
    } else {
        0.0
    };
    let mut kept = Vec::new();
    let mut forces = Vec::new();
    let mut buf = Vec::new();
    let mut t_first_change: Option<Instant> = None;
    let mut delay = None;
    for k in 0..ticks {
        ctx.tick(k);
        let (theta, omega) = if k < ramp_ticks {
            (
                from + (to - from) * (k + 1) as f64 / ramp_ticks as f64,
                speed,
            )
        } else {
            (to, 0.0)
        };
        if t_first_change.is_none() && theta != from {
            t_first_change = Some(Instant::now());
        }
        link.send(theta, omega);
        buf.clear();
        link.poll(&mut buf);
        for s in &buf {
            if let (None, Some(t1), Some((tau0, threshold))) = (delay, t_first_change, held_torque)
            {
                let reflects = match s.position_used {
                    Some(p) => (p - from).abs() > 1e-9,
                    None => (s.torque - tau0).abs() > threshold,
                };
                if reflects {
                    delay = Some(t1.elapsed().as_secs_f64());
                }
            }
            if k >= keep_from {
                kept.push(s.torque);
                if let Some(f) = s.tendon_force {
                    forces.push((s.torque, f));
                }
            }
        }
        pacer.wait();
    }
    assert!(
        kept.len() > (window / DT) as usize / 4,
        "only {} torque samples in the last {window} s at θ = {to}",
        kept.len()
    );
    assert!(kept.iter().all(|t| t.is_finite()), "non-finite torque");
    let (torque, sd) = mean_sd(&kept);
    Clamped {
        torque,
        sd,
        delay,
        forces,
    }
}

fn run_experiment(label: &str, link: &mut dyn JointLink, ctx: &mut Ctx) -> Figures {
    let mut pacer = Pacer::new(ctx.paced);
    let mut buf = Vec::new();
    // discovery: the first torque sample, bounded
    let t0 = Instant::now();
    let mut seen = 0usize;
    let mut tick = 0usize;
    while seen < 50 {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "[{label}] no joint torque from the node within 20 s (got {seen}):\n{}",
            ctx.log()
        );
        ctx.tick(tick);
        link.send(REFERENCE_ANGLE, 0.0);
        tick += 1;
        buf.clear();
        link.poll(&mut buf);
        seen += buf.len();
        pacer.wait();
    }
    eprintln!("[{label}] discovery {:.2} s", t0.elapsed().as_secs_f64());

    // 1. open loop, joint clamped: the muscle's torque at θa and θb, same excitation. The node
    //    starts at the rest length (θ = θ_ref); ramp from there.
    let a = clamp(
        link,
        ctx,
        &mut pacer,
        (REFERENCE_ANGLE, THETA_A),
        0.5,
        1.5,
        0.5,
        None,
    );
    let threshold = (20.0 * a.sd).max(0.3);
    let b = clamp(
        link,
        ctx,
        &mut pacer,
        (THETA_A, THETA_B),
        0.2,
        1.3,
        0.5,
        Some((a.torque, threshold)),
    );
    // back to θa: the loop starts from a settled muscle
    let a2 = clamp(
        link,
        ctx,
        &mut pacer,
        (THETA_B, THETA_A),
        0.2,
        1.0,
        0.3,
        None,
    );
    let (tau_a, sd_a, tau_b, sd_b, tau_a2) = (a.torque, a.sd, b.torque, b.sd, a2.torque);
    let forces = a.forces;
    let delay = b.delay;
    eprintln!(
        "[{label}] clamped: τ(θa={THETA_A}) = {tau_a:.3} ± {sd_a:.3} N·m (again {tau_a2:.3}), τ(θb={THETA_B}) = {tau_b:.3} ± {sd_b:.3} N·m"
    );
    // sign convention (docs/kinematics.md): r > 0, tension ≥ 0 → τ > 0; a growing angle
    // shortens the muscle–tendon unit, the tendon slackens, the torque falls
    assert!(
        tau_a > 0.0 && tau_b > 0.0,
        "[{label}] torques must be positive (τ = r·F, r > 0, F ≥ 0): {tau_a}, {tau_b}"
    );
    assert!(
        tau_b < tau_a,
        "[{label}] torque must fall as θ grows (L = L_rest − r·(θ − θ_ref)): τa {tau_a}, τb {tau_b}"
    );
    assert!(
        (tau_a2 - tau_a).abs() < 0.02 * tau_a.abs() + 0.2,
        "[{label}] the clamped torque is not reproducible: {tau_a} then {tau_a2}"
    );
    let delay = delay.unwrap_or_else(|| panic!("[{label}] torque never reflected the step to θb"));

    // 2. hand calculation: r·F(θ*) = m·g·l·sin θ*, F linear through the two points
    let theta_star = equilibrium(tau_a, tau_b);
    let deflection = theta_star - THETA_A;
    let tolerance = (0.25f64).to_radians().max(0.025 * deflection.abs());
    eprintln!(
        "[{label}] predicted θ* = {:.4} rad = {:.2}° (tolerance {:.2}°); stiffness −dτ/dθ = {:.1} N·m/rad, m·g·l = {:.1} N·m",
        theta_star,
        theta_star.to_degrees(),
        tolerance.to_degrees(),
        (tau_a - tau_b) / (THETA_B - THETA_A),
        mgl()
    );

    // 3. closed loop from θ(0) = θa, θ̇(0) = 0, at 1 kHz for 5 s
    let secs = 5.0;
    let ticks = (secs / DT) as usize;
    let mut ankle = Ankle {
        theta: THETA_A,
        omega: 0.0,
    };
    let mut torque = tau_a;
    let mut hist: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(ticks); // t, θ, θ̇, τ
    let mut received = 0usize;
    let mut ages = Vec::new();
    let late0 = pacer.late;
    let start = Instant::now();
    for k in 0..ticks {
        ctx.tick(k);
        buf.clear();
        link.poll(&mut buf);
        received += buf.len();
        if let Some(s) = buf.last() {
            torque = s.torque;
            // the age of the kinematics behind this torque: how many ticks ago we sent that angle
            if let Some(p) = s.position_used {
                let lo = hist.len().saturating_sub(40);
                if let Some((j, d)) = hist[lo..]
                    .iter()
                    .enumerate()
                    .map(|(j, h)| (j + lo, (h.1 - p).abs()))
                    .min_by(|a, b| a.1.partial_cmp(&b.1).unwrap())
                {
                    if d < 1e-4 && (ankle.omega.abs() > 0.02) {
                        ages.push((hist.len() - j) as f64 * DT * 1e3);
                    }
                }
            }
        }
        assert!(
            torque.is_finite(),
            "[{label}] non-finite torque at tick {k}"
        );
        ankle.step(torque, DT);
        assert!(
            ankle.theta.is_finite() && ankle.omega.is_finite(),
            "[{label}] the ankle blew up at tick {k}"
        );
        link.send(ankle.theta, ankle.omega);
        hist.push((
            start.elapsed().as_secs_f64(),
            ankle.theta,
            ankle.omega,
            torque,
        ));
        pacer.wait();
    }
    let elapsed = start.elapsed().as_secs_f64();
    let loop_rate = ticks as f64 / elapsed;
    let torque_rate = received as f64 / elapsed;

    // 4. checks
    let n = hist.len();
    let last_half = &hist[n - 500..];
    let last_sec = &hist[n - 1000..];
    let prev_sec = &hist[n - 2000..n - 1000];
    let max_speed = last_half.iter().map(|h| h.2.abs()).fold(0.0, f64::max);
    let p2p = |w: &[(f64, f64, f64, f64)]| {
        let mx = w.iter().map(|h| h.1).fold(f64::MIN, f64::max);
        let mn = w.iter().map(|h| h.1).fold(f64::MAX, f64::min);
        mx - mn
    };
    let (p2p_last, p2p_prev) = (p2p(last_sec), p2p(prev_sec));
    let theta_end = mean_sd(&last_half.iter().map(|h| h.1).collect::<Vec<_>>()).0;
    let tau_end = mean_sd(&last_half.iter().map(|h| h.3).collect::<Vec<_>>()).0;
    // settle time in simulated time (= wall time when paced): the last tick outside the band
    let settled_after = |band: f64| {
        hist.iter()
            .rposition(|h| (h.1 - theta_star).abs() > band)
            .map(|i| (i + 1) as f64 * DT)
            .unwrap_or(0.0)
    };
    let settle_time = settled_after(tolerance);
    let settle_fine = settled_after(0.1f64.to_radians());
    let peak = hist.iter().map(|h| h.1).fold(f64::MIN, f64::max);
    let rise_90 = first_reaching(&hist.iter().map(|h| h.1).collect::<Vec<_>>(), theta_star);
    ages.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let loop_age_ms = (!ages.is_empty()).then(|| ages[ages.len() / 2]);
    let torque_over_rf = (!forces.is_empty()).then(|| {
        forces
            .iter()
            .map(|(t, f)| t / (MOMENT_ARM * f))
            .sum::<f64>()
            / forces.len() as f64
    });
    eprintln!(
        "[{label}] closed loop: θ_end = {:.4} rad = {:.2}° (predicted {:.2}°, error {:.3}°), τ_end = {:.2} N·m (m·g·l·sin θ_end = {:.2}), \
         peak {:.2}°, settled within tolerance after {:.2} s (within 0.1° of θ* after {:.2} s), |θ̇| ≤ {:.4} rad/s over the last 0.5 s, \
         p2p {:.4}° (last s) / {:.4}° (second-last s); loop {:.0} Hz ({} resyncs), torques received {:.0} Hz, \
         step round trip {:.1} ms, kinematics age at use (median) {:?} ms, τ/(r·|F|) {:?}",
        theta_end,
        theta_end.to_degrees(),
        theta_star.to_degrees(),
        (theta_end - theta_star).to_degrees(),
        tau_end,
        mgl() * theta_end.sin(),
        peak.to_degrees(),
        settle_time,
        settle_fine,
        max_speed,
        p2p_last.to_degrees(),
        p2p_prev.to_degrees(),
        loop_rate,
        pacer.late - late0,
        torque_rate,
        delay * 1e3,
        loop_age_ms,
        torque_over_rf
    );
    assert!(
        (theta_end - theta_star).abs() <= tolerance,
        "[{label}] settled at {:.3}°, the hand calculation predicts {:.3}° ± {:.3}°",
        theta_end.to_degrees(),
        theta_star.to_degrees(),
        tolerance.to_degrees()
    );
    assert!(
        theta_end > THETA_A,
        "[{label}] positive torque must raise θ"
    );
    assert!(
        max_speed < 0.01,
        "[{label}] not at rest: |θ̇| up to {max_speed} rad/s in the last 0.5 s"
    );
    assert!(
        p2p_last < 0.2f64.to_radians(),
        "[{label}] oscillating: {:.3}° peak to peak in the last second",
        p2p_last.to_degrees()
    );
    assert!(
        p2p_last <= p2p_prev + 0.02f64.to_radians(),
        "[{label}] growing oscillation: {:.4}° after {:.4}°",
        p2p_last.to_degrees(),
        p2p_prev.to_degrees()
    );
    assert!(
        settle_time < 3.0,
        "[{label}] settled only after {settle_time} s"
    );
    if ctx.paced {
        assert!(loop_rate > 950.0, "[{label}] loop ran at {loop_rate} Hz");
        assert!(
            torque_rate > 800.0,
            "[{label}] torques arrived at only {torque_rate} Hz"
        );
    }
    if let Some(q) = torque_over_rf {
        assert!(
            (q - 1.0).abs() < 0.05,
            "[{label}] τ / (r·|F|) = {q}: the torque is not the moment arm times the tendon force"
        );
    }
    Figures {
        tau_a,
        tau_b,
        theta_star,
        theta_end,
        tolerance,
        settle_time,
        loop_rate,
        torque_rate,
        step_delay_ms: delay * 1e3,
        loop_age_ms,
        torque_over_rf,
        peak,
        rise_90,
    }
}

/// Time (s, ticks of `DT`) at which a closed-loop angle series from θa first covers 90 % of
/// the way to `theta_star`.
fn first_reaching(theta: &[f64], theta_star: f64) -> f64 {
    let target = THETA_A + 0.9 * (theta_star - THETA_A);
    theta
        .iter()
        .position(|&t| t >= target)
        .map_or(f64::INFINITY, |i| (i + 1) as f64 * DT)
}

/// The closed loop predicted with a muscle of no dynamics of its own: τ(θ) the straight line
/// through the two clamped torques, the same ankle and integrator, from θa at rest for 5 s.
/// Returns the angle series.
fn quasi_static_loop(tau_a: f64, tau_b: f64) -> Vec<f64> {
    let tau = |th: f64| tau_a + (tau_b - tau_a) * (th - THETA_A) / (THETA_B - THETA_A);
    let mut ankle = Ankle {
        theta: THETA_A,
        omega: 0.0,
    };
    (0..5000)
        .map(|_| {
            ankle.step(tau(ankle.theta), DT);
            ankle.theta
        })
        .collect()
}

/// The toy's mechanics config: tendon mode, one joint with a constant moment arm.
fn write_config(dir: &Path) -> PathBuf {
    let p = dir.join("ankle.mechanics.yaml");
    std::fs::write(
        &p,
        format!(
            "insertion:\n  mode: tendon\n  tendon_stiffness: {TENDON_STIFFNESS:?}\njoints:\n  - name: {JOINT}\n    moment_arm: [{MOMENT_ARM:?}]\n    reference_angle: {REFERENCE_ANGLE:?}\n"
        ),
    )
    .unwrap();
    p
}

fn node_args(config: &Path, ns: &str, shm: Option<(&str, &Path)>) -> Vec<String> {
    let mut a: Vec<String> = [
        "node",
        "--config",
        config.to_str().unwrap(),
        "--duration",
        "60",
        "--ros-args",
        "-r",
        &format!("__ns:={ns}"),
        "-r",
        "__node:=soleus",
        "-p",
        "input_timeout:=2.0",
        "-p",
        "marker_rate:=0.0",
        "-p",
        "fibre_rate:=10.0",
        "-p",
        "lattice_rate:=10.0",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    match shm {
        None => a.extend(["-p".into(), "shm.enable:=false".into()]),
        Some((prefix, root)) => a.extend([
            "-p".into(),
            format!("shm.prefix:={prefix}"),
            "-p".into(),
            format!("shm.root_path:={}", root.display()),
        ]),
    }
    a
}

#[test]
fn closed_loop_over_dds() {
    if !require::isolated_netns() {
        require::missing(
            "closed_loop_over_dds",
            "not inside the isolated network namespace: run inside scripts/netns-run",
        );
        return;
    }
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(dir.path());
    let domain: u16 = 60 + (std::process::id() % 30) as u16;
    let ns = "/ankle_dds";
    let mut node = NodeProc::spawn(
        &node_args(&config, ns, None),
        domain,
        dir.path().join("node.log"),
    );
    let dds = Dds::new(domain, ns, true, "ankle_sim_dds");
    let mut link = DdsLink::new(&dds);
    let mut ctx = Ctx {
        dds: Some(&dds),
        node: Some(&mut node),
        paced: true,
    };
    let f = run_experiment("dds", &mut link, &mut ctx);
    eprintln!("[dds] figures: {f:?}");
    let clean = node.stop();
    assert_eq!(
        clean,
        Some(true),
        "node did not exit cleanly on SIGTERM:\n{}",
        node.log_tail()
    );
}

#[test]
fn closed_loop_over_shared_memory() {
    if !require::isolated_netns() {
        // the excitation still goes over DDS
        require::missing(
            "closed_loop_over_shared_memory",
            "not inside the isolated network namespace: run inside scripts/netns-run",
        );
        return;
    }
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(dir.path());
    let domain: u16 = 90 + (std::process::id() % 30) as u16;
    let ns = "/ankle_shm";
    // a private iceoryx2 prefix and a short root folder (Unix socket paths ≤ 108 bytes)
    let prefix = format!("myoank{}_", std::process::id());
    let root = std::env::temp_dir().join(format!("{prefix}iox2"));
    let mut frames = ShmConfig::new(service_name_for(ns, "soleus").unwrap());
    frames.prefix = Some(prefix.clone());
    frames.root_path = Some(root.clone());
    let mut joints = frames.clone();
    joints.service_name = format!("{ns}/soleus/shm_joint_state");
    let mut args = node_args(&config, ns, Some((&prefix, &root)));
    // the DDS state topics are not used here: spare the two cores
    args.extend(["-p".into(), "state_rate:=50.0".into()]);
    let mut node = NodeProc::spawn(&args, domain, dir.path().join("node.log"));
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let dds = Dds::new(domain, ns, false, "ankle_sim_shm");
        let mut link = ShmLink::new(&frames, &joints, &mut node);
        let mut ctx = Ctx {
            dds: Some(&dds),
            node: Some(&mut node),
            paced: true,
        };
        let f = run_experiment("shm", &mut link, &mut ctx);
        eprintln!("[shm] figures: {f:?}");
        drop(link);
        node.stop()
    }));
    let clean = node.stop();
    let _ = remove_iceoryx_files(&frames);
    let left: Vec<String> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.starts_with(&prefix))
                .collect()
        })
        .unwrap_or_default();
    match outcome {
        Err(p) => std::panic::resume_unwind(p),
        Ok(first) => {
            assert_eq!(
                first.or(clean),
                Some(true),
                "node did not exit cleanly on SIGTERM:\n{}",
                node.log_tail()
            );
        }
    }
    assert!(left.is_empty(), "left in /dev/shm: {left:?}");
    assert!(
        !root.exists(),
        "iceoryx2 root {} left behind",
        root.display()
    );
}

/// The same experiment with the muscle in this process (no DDS, no shared memory, not paced):
/// the reference the two transports are held to, and a check of the hand calculation that
/// needs no network namespace.
#[test]
fn closed_loop_in_process_reference() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let config = write_config(dir.path());
    let mut link = InProcess::new(&config);
    let mut ctx = Ctx {
        dds: None,
        node: None,
        paced: false,
    };
    let f = run_experiment("in-process", &mut link, &mut ctx);
    eprintln!("[in-process] figures: {f:?}");
    // run_experiment checked the settled angle against the statics. The transient against a
    // prediction of its own: the same ankle driven by a muscle without dynamics (the clamped
    // torque line), integrated here. The muscle's lag and viscoelastic damping move it a
    // little (observed: the muscle overshoots less), so the tolerances are the settle
    // tolerance on the peak and 25 % on the rise time (ω_n·t_r ≈ 1.8 rad for ζ ≈ 0.74;
    // a 25 % error is a stiffness error of ~50 % or a doubled damping).
    let predicted = quasi_static_loop(f.tau_a, f.tau_b);
    let peak_pred = predicted.iter().copied().fold(f64::MIN, f64::max);
    let rise_pred = first_reaching(&predicted, f.theta_star);
    eprintln!(
        "[in-process] quasi-static prediction: peak {:.3}° (measured {:.3}°), 90 % rise {:.3} s (measured {:.3} s)",
        peak_pred.to_degrees(),
        f.peak.to_degrees(),
        rise_pred,
        f.rise_90
    );
    assert!(
        (f.theta_end - f.theta_star).abs() <= f.tolerance,
        "settled at {} rad, predicted {} rad",
        f.theta_end,
        f.theta_star
    );
    assert!(
        f.peak >= f.theta_star - f.tolerance && f.peak <= peak_pred + f.tolerance,
        "peak {:.3}° outside [θ* − tol, predicted peak + tol] = [{:.3}°, {:.3}°]",
        f.peak.to_degrees(),
        (f.theta_star - f.tolerance).to_degrees(),
        (peak_pred + f.tolerance).to_degrees()
    );
    assert!(
        (f.rise_90 - rise_pred).abs() <= 0.25 * rise_pred,
        "90 % rise after {:.3} s, the quasi-static loop predicts {:.3} s ± 25 %",
        f.rise_90,
        rise_pred
    );
}
