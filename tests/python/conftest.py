"""Shared fixtures of the Python tests (owned by the ROS node work; others may use them).

* ROOT / BIN: repo root (env MYOLATTICE_ROOT, default two levels up) and the
  release binary (env MYOLATTICE_BIN, default target/release/myolattice).
* ``ros_ws`` (session): colcon-builds the repo's interface package into
  build/ros_ws (scripts/build-interfaces.sh, skipped when its inputs are
  unchanged) and makes the generated types importable in this process.
* ``rclpy_node`` (session): an initialised rclpy context and node on the test
  domain.
* ``node_proc``: starts ``myolattice node`` processes, stops them by PID at
  teardown (SIGINT, then SIGKILL after a bounded wait) and keeps their logs.
* ``require_netns()``: DDS tests run only inside an isolated network namespace
  (scripts/netns-run); elsewhere they are skipped, so no DDS traffic ever
  reaches a real interface.
"""

from __future__ import annotations

import ctypes
import glob
import hashlib
import os
import random
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2])).resolve()
BIN = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice")).resolve()
WS = ROOT / "build" / "ros_ws"
INSTALL = WS / "install" / "myolattice"

# One DDS domain per test session (other sessions in the same namespace do not interfere).
DOMAIN_ID = int(os.environ.get("MYOLATTICE_TEST_DOMAIN", random.Random(os.getpid()).randint(1, 200)))
os.environ["ROS_DOMAIN_ID"] = str(DOMAIN_ID)
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
# UDP only for the rclpy peers: they reach the node over UDP anyway, and Fast DDS's
# shared-memory transport leaves fastrtps_* segments in /dev/shm for every peer a test kills.
os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
# The environment before any test imports a library that changes it (opensim's module sets
# loader variables that break rclpy's bundled libraries in child processes).
BASE_ENV = dict(os.environ)


def interfaces_of_namespace() -> list[str]:
    """Network interfaces of this process's network namespace (from /proc/self/net/dev)."""
    try:
        lines = Path("/proc/self/net/dev").read_text().splitlines()[2:]
    except OSError:
        return ["?"]
    return [ln.split(":", 1)[0].strip() for ln in lines if ":" in ln]


def in_isolated_netns() -> bool:
    """True when only the loopback interface exists (scripts/netns-run)."""
    return interfaces_of_namespace() == ["lo"]


# Under MYOLATTICE_REQUIRE_PEERS=1 (scripts/test.sh) a test that would skip for a missing peer,
# venv module, binary or namespace FAILS instead (hooks below), so CI cannot pass by skipping.
# Skips whose reason starts with "not applicable" (a parameter combination a test does not
# cover) stay skips. Locally every skip is listed with its reason (SKIPPED [..] reason).
REQUIRE_PEERS = os.environ.get("MYOLATTICE_REQUIRE_PEERS") == "1"
NOT_APPLICABLE = "not applicable"


def _skip_reason(longrepr) -> str:
    if isinstance(longrepr, tuple) and len(longrepr) == 3:
        return str(longrepr[2])
    return str(longrepr)


def _must_fail(reason: str) -> bool:
    return REQUIRE_PEERS and not reason.removeprefix("Skipped: ").startswith(NOT_APPLICABLE)


def pytest_configure(config):
    chars = getattr(config.option, "reportchars", "") or ""
    if "s" not in chars and "a" not in chars and "A" not in chars:
        config.option.reportchars = chars + "s"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    if rep.skipped and not hasattr(rep, "wasxfail"):
        reason = _skip_reason(rep.longrepr)
        if _must_fail(reason):
            rep.outcome = "failed"
            rep.longrepr = f"MYOLATTICE_REQUIRE_PEERS=1: a missing prerequisite fails the test: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    rep = outcome.get_result()
    if rep.skipped:
        reason = _skip_reason(rep.longrepr)
        if _must_fail(reason):
            rep.outcome = "failed"
            rep.longrepr = f"MYOLATTICE_REQUIRE_PEERS=1: a missing prerequisite fails the module: {reason}"


def require_netns() -> None:
    """Skips the calling test unless it runs inside an isolated loopback-only namespace."""
    if not in_isolated_netns():
        pytest.skip("DDS test: run inside scripts/netns-run (found interfaces %s)" % interfaces_of_namespace())


def require_binary() -> Path:
    if not BIN.exists():
        pytest.skip(f"{BIN} not built (cargo build --release)")
    return BIN


def _inputs_hash() -> str:
    h = hashlib.sha256()
    for p in sorted([*ROOT.glob("msg/*.msg"), *ROOT.glob("srv/*.srv"), ROOT / "package.xml", ROOT / "CMakeLists.txt",
                     ROOT / "scripts" / "build-interfaces.sh", *ROOT.glob("config/*"), *ROOT.glob("launch/*")]):
        if p.is_file():
            h.update(p.name.encode())
            h.update(p.read_bytes())
    if BIN.exists():
        h.update(str(BIN.stat().st_mtime_ns).encode())
    return h.hexdigest()


def build_interfaces() -> Path:
    """colcon-builds the interface package (bounded to 15 min); returns the install prefix."""
    stamp = WS / ".inputs-hash"
    want = _inputs_hash()
    if stamp.exists() and stamp.read_text() == want and (INSTALL / "share" / "myolattice" / "package.xml").exists():
        return INSTALL
    log = WS / "build-interfaces.log"
    WS.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    env["MYOLATTICE_BIN"] = str(BIN)
    with open(log, "w") as f:
        r = subprocess.run([str(ROOT / "scripts" / "build-interfaces.sh")], cwd=ROOT, env=env, stdout=f,
                           stderr=subprocess.STDOUT, timeout=900)
    if r.returncode != 0:
        raise RuntimeError(f"scripts/build-interfaces.sh failed ({r.returncode}); see {log}:\n" + log.read_text()[-3000:])
    stamp.write_text(want)
    return INSTALL


def activate_install(install: Path) -> None:
    """Makes the generated Python types importable in this process (what `. install/setup.sh` does)."""
    prefix = os.environ.get("AMENT_PREFIX_PATH", "")
    if str(install) not in prefix.split(os.pathsep):
        os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join([str(install), sys.prefix] + ([prefix] if prefix else []))
    lib = str(install / "lib")
    ld = os.environ.get("LD_LIBRARY_PATH", "")
    if lib not in ld.split(os.pathsep):
        os.environ["LD_LIBRARY_PATH"] = os.pathsep.join([lib] + ([ld] if ld else []))
    for sp in glob.glob(str(install / "lib" / "python3*" / "site-packages")):
        if sp not in sys.path:
            sys.path.insert(0, sp)
    # The loader reads LD_LIBRARY_PATH only at start-up: preload the generated libraries, and
    # before them any dependency the loader cannot find by itself (the ROS libraries of the
    # venv, e.g. libgeometry_msgs__rosidl_generator_c.so, when rclpy is not imported yet).
    for so in sorted(glob.glob(str(install / "lib" / "libmyolattice__*.so"))):
        _load_with_dependencies(so)


def _load_with_dependencies(so: str, depth: int = 0) -> None:
    for _ in range(64):
        try:
            ctypes.CDLL(so, mode=ctypes.RTLD_GLOBAL)
            return
        except OSError as e:
            missing = str(e).split(":", 1)[0].strip()
            if depth > 8 or not missing.startswith("lib") or missing == os.path.basename(so):
                raise
            found = [p for d in (Path(sys.prefix) / "lib", *Path(sys.prefix).glob("lib/python3*/site-packages/*"))
                     for p in [d / missing] if p.is_file()]
            if not found:
                raise
            _load_with_dependencies(str(found[0]), depth + 1)
    raise OSError(f"cannot load {so}")


@pytest.fixture(scope="session")
def ros_ws() -> Path:
    """The colcon-built interface package, importable (``from myolattice.msg import MuscleState``)."""
    install = build_interfaces()
    activate_install(install)
    return install


class Spinner:
    """Spins an rclpy node in a background thread."""

    def __init__(self, node):
        import rclpy.executors

        self.node = node
        self.executor = rclpy.executors.SingleThreadedExecutor()
        self.executor.add_node(node)
        self._stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        while not self._stop:
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception as e:  # noqa: BLE001 - shutdown races
                if self._stop:
                    return
                # A subscription destroyed by a test while spin_once waits on it raises
                # InvalidHandle here; the executor is fine afterwards, so keep spinning.
                if type(e).__name__ == "InvalidHandle":
                    continue
                raise

    def stop(self):
        self._stop = True
        self.thread.join(timeout=5)


@pytest.fixture(scope="session")
def rclpy_node(ros_ws):
    """A spinning rclpy node (Fast DDS) on the test domain."""
    require_netns()
    import rclpy
    from rclpy.node import Node

    rclpy.init()
    node = Node("myolattice_test_peer")
    spinner = Spinner(node)
    yield node
    spinner.stop()
    node.destroy_node()
    rclpy.shutdown()


class NodeProcess:
    """A running ``myolattice node`` with its log file."""

    def __init__(self, args: list[str], log_path: Path, env: dict[str, str]):
        self.args = args
        self.log_path = log_path
        self._log = open(log_path, "wb")
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT, env=env, cwd=ROOT)
        self.pid = self.proc.pid

    def log(self) -> str:
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Sends `sig` to this PID and waits (bounded); SIGKILLs it if it does not exit."""
        if self.proc.poll() is None:
            os.kill(self.pid, sig)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.kill(self.pid, signal.SIGKILL)
                self.proc.wait(timeout=10)
        self._log.close()
        return self.proc.returncode


@pytest.fixture
def node_proc(tmp_path):
    """Factory: ``start(extra_args, ros_args, env=None)`` starts a node; all are stopped at teardown."""
    require_binary()
    started: list[NodeProcess] = []

    def start(args: list[str] | None = None, ros_args: list[str] | None = None, env: dict | None = None,
              shm: bool = False, name: str = "node") -> NodeProcess:
        e = dict(os.environ)
        e.setdefault("RUST_LOG", "info,rustdds=warn,rustdds::network::udp_sender=error,ros2_client=warn")
        e.setdefault("ROS_DISTRO", "jazzy")
        e["ROS_DOMAIN_ID"] = str(DOMAIN_ID)
        if env:
            e.update(env)
        ra = list(ros_args or [])
        if shm:
            ra += ["-p", f"shm.prefix:=myotest{os.getpid()}_{len(started)}_", "-p", f"shm.root_path:={tmp_path}/iox2"]
        else:
            ra += ["-p", "shm.enable:=false"]
        argv = [str(BIN), "node", *(args or []), "--ros-args", *ra]
        p = NodeProcess(argv, tmp_path / f"{name}-{len(started)}.log", e)
        started.append(p)
        return p

    yield start
    for p in started:
        p.stop()


def wait_until(pred, timeout: float, what: str, poll: float = 0.02, proc: NodeProcess | None = None):
    """Polls `pred` until it returns a truthy value (returned) or `timeout` s pass (AssertionError)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        v = pred()
        if v:
            return v
        if proc is not None and not proc.alive():
            raise AssertionError(f"node exited ({proc.proc.returncode}) while waiting for {what}:\n{proc.log()[-4000:]}")
        time.sleep(poll)
    tail = ("\nnode log:\n" + proc.log()[-4000:]) if proc is not None else ""
    raise AssertionError(f"timed out after {timeout} s waiting for {what}{tail}")
