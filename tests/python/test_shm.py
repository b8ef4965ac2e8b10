"""Python (PyPI iceoryx2 0.10 + python/myolattice_shm.py) reading frames of the Rust publisher.

The publisher is examples/shm_publisher (built by `cargo build --release --all-targets`);
it logs every published state as JSON, and the frames read here must equal it exactly.
Every test uses its own iceoryx2 prefix and root folder and leaves nothing in /dev/shm.
"""

import ctypes
import itertools
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2]))
sys.path.insert(0, str(ROOT / "python"))

iox2 = pytest.importorskip("iceoryx2")
import myolattice_shm as m  # noqa: E402

_counter = itertools.count()


def publisher_bin() -> Path:
    env = os.environ.get("MYOLATTICE_SHM_PUBLISHER")
    if env:
        return Path(env)
    main_bin = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice"))
    path = main_bin.parent / "examples" / "shm_publisher"
    if not path.exists():
        pytest.fail(f"{path} missing: run `cargo build --release --examples` (or set MYOLATTICE_SHM_PUBLISHER)")
    return path


class Sandbox:
    """A private iceoryx2 prefix + root folder; child publishers killed by PID at the end."""

    def __init__(self, tmp_path: Path, tag: str):
        self.prefix = f"myopy{os.getpid()}x{next(_counter)}{tag}_"
        # Short on purpose: iceoryx2's event sockets live under it (sun_path <= 108 bytes).
        self.root = Path("/tmp") / (self.prefix + "iox2")
        self.service = f"/pytest/{tag}/shm_state"
        self.procs = []

    def publisher(self, *args, log=None):
        cmd = [str(publisher_bin()), "--prefix", self.prefix, "--root", str(self.root), "--service", self.service]
        if log is not None:
            cmd += ["--log", str(log)]
        cmd += [str(a) for a in args]
        p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.procs.append(p)
        return p

    def consumer(self, timeout=20.0, **kw) -> m.ShmConsumer:
        deadline = time.monotonic() + timeout
        while True:
            try:
                return m.ShmConsumer(self.service, prefix=self.prefix, root_path=str(self.root), **kw)
            except iox2.PublishSubscribeOpenError:
                for p in self.procs:
                    if p.poll() not in (None, 0):
                        pytest.fail(f"publisher exited with {p.returncode}: {p.stderr.read()}")
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.01)

    def shm_files(self):
        return [f for f in os.listdir("/dev/shm") if f.startswith(self.prefix)]

    def close(self):
        for p in self.procs:
            if p.poll() is None:
                p.kill()  # SIGKILL to this PID only
            p.communicate(timeout=10)
        for f in self.shm_files():
            os.unlink(os.path.join("/dev/shm", f))
        subprocess.run(["rm", "-rf", str(self.root)], check=True)
        assert not self.shm_files()
        assert not self.root.exists()


@pytest.fixture
def sandbox(tmp_path, request):
    sb = Sandbox(tmp_path, request.node.name.replace("test_", "")[:12].replace("_", ""))
    yield sb
    sb.close()


def wait_exit(p: subprocess.Popen, timeout=30.0):
    out, err = p.communicate(timeout=timeout)
    assert p.returncode == 0, f"publisher failed ({p.returncode}): {err}"
    return out, err


def test_ctypes_layout_equals_rust_layout():
    out = subprocess.run([str(publisher_bin()), "--print-layout"], capture_output=True, text=True, timeout=30, check=True)
    rust = json.loads(out.stdout)
    assert rust["layout_version"] == m.LAYOUT_VERSION
    assert rust["magic"] == m.MAGIC
    assert rust["header_type_name"] == m.ShmFrameHeader.type_name() == iox2.get_type_name(m.ShmFrameHeader)
    assert rust["word_type_name"] == m.ShmWord.type_name() == iox2.get_type_name(m.ShmWord)
    assert rust["header_size"] == ctypes.sizeof(m.ShmFrameHeader)
    assert rust["fibre_stride"] == m.FIBRE_STRIDE == ctypes.sizeof(m.ShmFibre) // 8
    assert rust["max_joint_torques"] == m.MAX_JOINT_TORQUES
    py_fields = [(name, getattr(m.ShmFrameHeader, name).offset, getattr(m.ShmFrameHeader, name).size)
                 for name, _ in m.ShmFrameHeader._fields_]
    rust_fields = [(f["name"], f["offset"], f["size"]) for f in rust["fields"]]
    assert py_fields == rust_fields
    ex = rust["example_layout"]
    layout = m.Layout(tuple(ex["lattice_size"]), tuple(ex["degrees"]), ex["n_fibres"], ex["model_hash"])
    assert layout.layout_hash() == rust["example_layout_hash"]


@pytest.mark.parametrize("source,n", [("synthetic", 1500), ("soleus", 500)])
def test_frames_equal_the_published_states(sandbox, tmp_path, source, n):
    """Every frame read equals the state the publisher logged for that sequence number.

    ``soleus`` steps the bundled soleus muscle (real simulation output)."""
    log = tmp_path / "published.jsonl"
    extra = ["--soleus"] if source == "soleus" else []
    # 256-frame buffer: no loss even on a loaded test machine
    pub = sandbox.publisher("--frames", n, "--rate", 1000, "--wait-subscribers", 1, "--torques", 3,
                            "--buffer", 256, *extra, log=log)
    consumer = sandbox.consumer()
    frames, latencies = [], []
    try:
        for _ in range(n):
            f = consumer.wait(timeout=5.0)
            assert f is not None, f"timed out after {len(frames)} frames"
            latencies.append(time.time_ns() - f.header.publish_time_ns)
            frames.append(f)
    finally:
        consumer.close()
    wait_exit(pub)
    published = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(published) == n
    assert [f.sequence for f in frames] == list(range(n)), "frames lost or reordered at 1 kHz"
    for f, p in zip(frames, published):
        s = p["state"]
        h = f.header
        assert h.sequence == p["sequence"] and h.session_id == p["session_id"]
        assert h.step == s["step"] and h.time == s["time"]
        assert list(h.lattice_size) == s["lattice_size"] and list(h.degrees) == s["degrees"]
        assert list(h.force) == s["force"]
        for key in ("muscle_tendon_length", "volume", "rest_volume", "volume_error",
                    "kinetic_energy", "potential_energy"):
            assert getattr(h, key) == s[key], key
        assert f.joint_torques == p["joint_torques"]
        np.testing.assert_array_equal(f.control_points, np.array(s["control_points"]))
        for key in m.FIBRE_FIELDS:
            np.testing.assert_array_equal(f.fibres[key], np.array([fb[key] for fb in s["fibres"]]), err_msg=key)
    lat = np.array(latencies[100:]) / 1e3
    print(f"\n[{source}] Rust->Python publish-to-receive latency at 1 kHz ({len(lat)} frames of "
          f"{frames[0].layout.payload_len * 8 + 264} B): p50 {np.percentile(lat, 50):.1f} us, "
          f"p99 {np.percentile(lat, 99):.1f} us")


def test_layout_change_is_reported(sandbox):
    first = sandbox.publisher("--frames", 5, "--fibres", 50, "--wait-subscribers", 1, "--linger-ms", 0)
    consumer = sandbox.consumer()
    try:
        got = [consumer.wait(5.0) for _ in range(5)]
        assert [f.sequence for f in got] == list(range(5))
        assert consumer.layout.n_fibres == 50
        wait_exit(first)
        second = sandbox.publisher("--frames", 5, "--fibres", 60, "--model-hash", 99, "--wait-subscribers", 1)
        with pytest.raises(m.LayoutChanged) as info:
            consumer.wait(10.0)
        assert info.value.old.n_fibres == 50 and info.value.new.n_fibres == 60
        assert info.value.new.model_hash == 99
        f = consumer.wait(1.0)
        assert f.layout.n_fibres == 60 and len(f.fibres) == 60
        wait_exit(second)
    finally:
        consumer.close()


def test_expected_layout_mismatch_is_an_error(sandbox):
    pub = sandbox.publisher("--frames", 3, "--wait-subscribers", 1)
    wrong = m.Layout((10, 8, 6), (3, 3, 3), 499, 0x5013)
    consumer = sandbox.consumer(expected=wrong)
    try:
        with pytest.raises(m.LayoutError, match="differs from the expected"):
            consumer.wait(5.0)
    finally:
        consumer.close()
    wait_exit(pub)


def test_too_many_consumers_is_an_error_for_that_consumer_only(sandbox):
    pub = sandbox.publisher("--frames", 0, "--max-subscribers", 1)
    first = sandbox.consumer()
    try:
        with pytest.raises(m.TooManyConsumers, match="maximum number of consumers"):
            m.ShmConsumer(sandbox.service, prefix=sandbox.prefix, root_path=str(sandbox.root))
        f1 = first.wait(5.0)
        f2 = first.wait(5.0)
        assert f1 is not None and f2 is not None and f2.sequence > f1.sequence
    finally:
        pub.kill()
        pub.wait(10)
        first.close()
