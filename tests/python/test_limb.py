"""Issue 9, point 4: several node processes on one DDS domain make one limb.

Three `myolattice node` processes run inside the one isolated network namespace of this test
session (scripts/netns-run), on the session's domain:

* ``/leg/soleus_node``: one muscle (the bundled soleus), ankle only, r = 0.05 m constant;
  its topics are in namespace /leg (``/leg/tendon_force``, ``/leg/joint_torques``).
* ``/leg/gastroc/gastroc_node``: one muscle crossing two joints, ankle r(θ) = 0.04 + 0.01·θ and
  knee r = −0.02 m (a negative moment arm: the tension gives a negative knee torque); its own
  namespace, with ``joint_states`` remapped to the limb's one topic ``/leg/joint_states``.
* ``/leg/deep_node``: ``--muscles FILE`` with two muscles (``tib_post``: bundled soleus,
  r = 0.03 m; ``fhl``: the anterior soleus model file, r = 0.02 m), topics under
  ``/leg/<muscle>/`` and the shared ``/leg/joint_states``.

A Python rclpy "controller" publishes the limb's pose on ``/leg/joint_states`` and an excitation
per muscle, subscribes to every muscle's ``tendon_force`` (geometry_msgs/WrenchStamped) and
``joint_torques`` (sensor_msgs/JointState, effort = torque) and checks:

* it sees every muscle's force and torque, with the configured joint names, and the kinematics
  each node used (``joint_torques.position``) equal to the pose it published: one JointState
  topic drives muscles in three processes;
* independently of the node's moment-arm code, each torque equals r(θ) × the tendon force
  magnitude of the same step (matched by stamp) within 2 % + 0.01 N·m (the torque uses the
  tension along the line of action, the wrench is the whole insertion force: a small angle
  between them is allowed for);
* signs (docs/kinematics.md): positive moment arm and tension give a positive torque, the
  negative knee moment arm a negative one;
* the summed torque per joint (what a controller does with the efforts) equals Σ r·F.

Every wait is bounded; the nodes are stopped by PID (conftest.node_proc).
"""

from __future__ import annotations

import math
import threading
import time

import pytest

from conftest import ROOT, require_netns, wait_until

ANKLE = "ankle_angle_r"
KNEE = "knee_angle_r"
# The pose the controller publishes and the joints' reference angles (rest length): every
# muscle is a few mm longer than at rest at this pose (the lattice tolerates lengthening well).
POSE = {ANKLE: 0.10, KNEE: 0.30}
REF = {ANKLE: 0.20, KNEE: 0.0}

# muscle -> (namespace of its topics, {joint: moment-arm polynomial}, excitation)
MUSCLES = {
    "soleus": ("/leg", {ANKLE: [0.05]}, 0.4),
    "gastroc": ("/leg/gastroc", {ANKLE: [0.04, 0.01], KNEE: [-0.02]}, 0.5),
    "tib_post": ("/leg/tib_post", {ANKLE: [0.03]}, 0.3),
    "fhl": ("/leg/fhl", {ANKLE: [0.02]}, 0.6),
}


def moment_arm(coeffs, theta):
    return sum(c * theta ** n for n, c in enumerate(coeffs))


def mechanics_yaml(joints: dict) -> str:
    lines = ["insertion:", "  mode: tendon", "joints:"]
    for name, coeffs in joints.items():
        lines += [f"  - name: {name}", f"    moment_arm: [{', '.join(repr(c) for c in coeffs)}]",
                  f"    reference_angle: {REF[name]!r}"]
    return "\n".join(lines) + "\n"


def stamp_ns(h):
    return h.stamp.sec * 1_000_000_000 + h.stamp.nanosec


class Topic:
    """Thread-safe store of the messages of one subscription (bounded)."""

    def __init__(self, node, msg_type, name, qos):
        self.items = []
        self.lock = threading.Lock()
        self.node = node
        self.sub = node.create_subscription(msg_type, name, self._cb, qos)

    def _cb(self, msg):
        with self.lock:
            self.items.append((time.monotonic(), msg))
            if len(self.items) > 5000:
                del self.items[:1000]

    def since(self, t):
        with self.lock:
            return [m for tt, m in self.items if tt >= t]

    def count(self):
        with self.lock:
            return len(self.items)

    def close(self):
        self.node.destroy_subscription(self.sub)


COMMON = ["-p", "state_rate:=50.0", "-p", "fibre_rate:=5.0", "-p", "lattice_rate:=5.0", "-p", "marker_rate:=0.0",
          "-p", "input_timeout:=2.0", "-p", "diagnostics_rate:=1.0"]


@pytest.fixture
def limb(node_proc, rclpy_node, tmp_path):
    require_netns()
    from geometry_msgs.msg import WrenchStamped
    from myolattice.msg import ActivationCommand
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
    from sensor_msgs.msg import JointState

    for m, (_, joints, _) in MUSCLES.items():
        (tmp_path / f"{m}.mechanics.yaml").write_text(mechanics_yaml(joints))
    (tmp_path / "deep.muscles.yaml").write_text(
        "format: myolattice-muscles\nversion: 1\nthreads: 0\nmuscles:\n"
        "  - name: tib_post\n    model: bundled:soleus\n    mechanics: tib_post.mechanics.yaml\n"
        f"  - name: fhl\n    model: {ROOT / 'models' / 'soleus_anterior.yaml'}\n    mechanics: fhl.mechanics.yaml\n")
    procs = [
        node_proc(["--config", str(tmp_path / "soleus.mechanics.yaml")],
                  ["-r", "__ns:=/leg", "-r", "__node:=soleus_node", *COMMON], name="soleus"),
        node_proc(["--config", str(tmp_path / "gastroc.mechanics.yaml")],
                  ["-r", "__ns:=/leg/gastroc", "-r", "__node:=gastroc_node", "-r", "joint_states:=/leg/joint_states",
                   *COMMON], name="gastroc"),
        node_proc(["--muscles", str(tmp_path / "deep.muscles.yaml")],
                  ["-r", "__ns:=/leg", "-r", "__node:=deep_node", *COMMON], name="deep"),
    ]
    n = rclpy_node
    sensor = qos_profile_sensor_data
    reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    subs = {}
    for m, (ns, _, _) in MUSCLES.items():
        # single-muscle nodes: topics in their namespace; the --muscles node's: /leg/<muscle>/
        subs[m] = (Topic(n, WrenchStamped, f"{ns}/tendon_force", sensor),
                   Topic(n, JointState, f"{ns}/joint_torques", sensor))
    js_pub = n.create_publisher(JointState, "/leg/joint_states", reliable)
    act_pubs = {m: n.create_publisher(ActivationCommand, f"{ns}/activation", reliable)
                for m, (ns, _, _) in MUSCLES.items()}
    stop = threading.Event()

    def controller():
        """Publishes the pose at 100 Hz and each muscle's excitation at 10 Hz."""
        k = 0
        while not stop.is_set():
            js = JointState()
            js.header.stamp = n.get_clock().now().to_msg()
            js.name = [ANKLE, KNEE]
            js.position = [POSE[ANKLE], POSE[KNEE]]
            js.velocity = [0.0, 0.0]
            js_pub.publish(js)
            if k % 10 == 0:
                for m, (_, _, e) in MUSCLES.items():
                    cmd = ActivationCommand()
                    cmd.excitation = [e]
                    act_pubs[m].publish(cmd)
            k += 1
            stop.wait(0.01)

    th = threading.Thread(target=controller, daemon=True)
    th.start()
    yield procs, subs
    stop.set()
    th.join(timeout=5)
    for f, t in subs.values():
        f.close()
        t.close()
    n.destroy_publisher(js_pub)
    for p in act_pubs.values():
        n.destroy_publisher(p)


def test_controller_sees_every_muscle_of_the_limb(limb):
    procs, subs = limb
    t_start = time.monotonic()

    def everyone_heard():
        for p in procs:
            if not p.alive():
                raise AssertionError(f"node exited ({p.proc.returncode}):\n{p.log()[-4000:]}")
        return all(f.count() > 20 and t.count() > 20 for f, t in subs.values())

    wait_until(everyone_heard, 40, "tendon_force and joint_torques of every muscle")
    # Activation (τa 15 ms) and the lattice settle quickly; then wait until every node uses the
    # published pose, and give the forces a second at the excitation.
    def pose_used():
        for m, (_, torques) in subs.items():
            recent = torques.since(time.monotonic() - 0.2)
            if not recent:
                return False
            js = recent[-1]
            for name, th in zip(js.name, js.position):
                if abs(th - POSE[name]) > 1e-9:
                    return False
        return True

    wait_until(pose_used, 20, "every node using the published /leg/joint_states pose")

    def force_of(w):
        return math.sqrt(w.wrench.force.x ** 2 + w.wrench.force.y ** 2 + w.wrench.force.z ** 2)

    # steady forces: every muscle's |F| over the last 0.3 s within 1 % of its mean (bounded)
    def steady():
        for forces, _ in subs.values():
            recent = [force_of(w) for w in forces.since(time.monotonic() - 0.3)]
            if len(recent) < 10:
                return False
            mean = sum(recent) / len(recent)
            if max(recent) - min(recent) > 0.01 * abs(mean) + 0.01:
                return False
        return True

    wait_until(steady, 20, "steady tendon forces on every muscle")
    t0 = time.monotonic()

    # a one-second window of messages (by their stamps) from every muscle, bounded
    def window_full():
        for forces, torques in subs.values():
            fs = forces.since(t0)
            if not fs or not torques.since(t0):
                return False
            if (stamp_ns(fs[-1].header) - stamp_ns(fs[0].header)) * 1e-9 < 1.0:
                return False
        return True

    wait_until(window_full, 10, "one second of tendon_force and joint_torques from every muscle")

    sums = {ANKLE: 0.0, KNEE: 0.0}
    sums_rf = {ANKLE: 0.0, KNEE: 0.0}
    report = []
    for m, (ns, joints, e) in MUSCLES.items():
        forces, torques = subs[m]
        fs = {stamp_ns(w.header): w for w in forces.since(t0)}
        ts = torques.since(t0)
        assert fs and ts, f"{m}: nothing received in the last second"
        # names and kinematics
        for js in ts:
            assert list(js.name) == list(joints), f"{m}: joint_torques names {list(js.name)}, configured {list(joints)}"
            assert len(js.effort) == len(joints) and len(js.position) == len(joints)
            assert all(math.isfinite(v) for v in js.effort), f"{m}: non-finite torque {js.effort}"
            for name, th in zip(js.name, js.position):
                assert th == pytest.approx(POSE[name], abs=1e-9), f"{m}: node used {name} = {th}, published {POSE[name]}"
        # torque = r(θ) × |F| at equal stamps
        matched = 0
        worst = 0.0
        for js in ts:
            w = fs.get(stamp_ns(js.header))
            if w is None:
                continue
            f = math.sqrt(w.wrench.force.x ** 2 + w.wrench.force.y ** 2 + w.wrench.force.z ** 2)
            for name, tau in zip(js.name, js.effort):
                expect = moment_arm(joints[name], POSE[name]) * f
                worst = max(worst, abs(tau - expect) / max(abs(expect), 1e-9))
                assert tau == pytest.approx(expect, rel=0.02, abs=0.01), \
                    f"{m}/{name}: torque {tau} N·m, r(θ)·|F| = {expect} N·m (|F| = {f} N)"
            matched += 1
        assert matched >= 10, f"{m}: only {matched} joint_torques/tendon_force pairs with equal stamps"
        # signs: tension ≥ 0; positive moment arm → positive torque, negative → negative
        last = ts[-1]
        for name, tau in zip(last.name, last.effort):
            r = moment_arm(joints[name], POSE[name])
            assert math.copysign(1.0, tau) == math.copysign(1.0, r) and abs(tau) > 0.1, \
                f"{m}/{name}: torque {tau} N·m with moment arm {r} m"
        # the controller's sum per joint: the latest effort of each muscle
        f_last = max(fs.items())[1].wrench.force
        f_mag = math.sqrt(f_last.x ** 2 + f_last.y ** 2 + f_last.z ** 2)
        for name, tau in zip(last.name, last.effort):
            sums[name] += tau
            sums_rf[name] += moment_arm(joints[name], POSE[name]) * f_mag
        report.append(f"{m}: |F| {f_mag:.1f} N, torques {dict(zip(last.name, (round(v, 3) for v in last.effort)))}, "
                      f"{matched} matched, worst |τ − r·F|/(r·F) {worst:.2e}")
    print("\n".join(report))
    print(f"summed torque per joint: {sums} (Σ r·|F|: {sums_rf}); elapsed {time.monotonic() - t_start:.1f} s")
    # every muscle contributes to the ankle; only gastrocnemius to the knee
    assert sums[ANKLE] > max(
        subs_last_effort(subs, m, ANKLE) for m in MUSCLES
    ), "ankle sum must exceed each muscle's share"
    for j in (ANKLE, KNEE):
        assert sums[j] == pytest.approx(sums_rf[j], rel=0.05, abs=0.05), f"sum at {j}: {sums[j]} vs Σ r·F {sums_rf[j]}"
    assert sums[KNEE] < 0.0


def subs_last_effort(subs, muscle, joint):
    js = subs[muscle][1].since(0.0)[-1]
    return dict(zip(js.name, js.effort)).get(joint, 0.0)
