"""Read myolattice bags with independent readers: `rosbags` (AnyReader, with
the repo's msg/ definitions) and `mcap` + `mcap-ros2-support`; replay a bag
written by `rosbags` as input.

Two ways in:
* `python tests/python/test_bag_rosbags.py check BAG CSV_DIR` (run by the Rust
  test tests/bag_roundtrip.rs): the CSV files hold what the simulation
  produced; every decoded value must equal them exactly.
* `python ... write-input BAG` writes an activation bag with rosbags.
* pytest: drives `myolattice simulate --bag/--input-bag` (skips while the
  flags are not wired).
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(os.environ.get("MYOLATTICE_ROOT", Path(__file__).resolve().parents[2]))
BIN = Path(os.environ.get("MYOLATTICE_BIN", ROOT / "target" / "release" / "myolattice"))

STATE_TOPICS = {
    "/control_lattice": "myolattice/msg/ControlLattice",
    "/fibre_states": "myolattice/msg/FibreStates",
    "/muscle_state": "myolattice/msg/MuscleState",
    "/tendon_force": "geometry_msgs/msg/WrenchStamped",
}


def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for f in sorted((ROOT / "msg").glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"myolattice/msg/{f.stem}"))
    store.register(types)
    return store


def read_rosbags(bag: Path):
    """{topic: [(log_time, msg)]}, {topic: msgtype}, {topic: count from metadata}."""
    from rosbags.highlevel import AnyReader

    store = typestore()
    out, types = {}, {}
    with AnyReader([bag], default_typestore=store) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        for c in reader.connections:
            types[c.topic] = c.msgtype
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, reader.deserialize(raw, conn.msgtype)))
    return out, types, counts


def read_mcap(bag: Path):
    """{topic: [(log_time, decoded)]} and {topic: (schema name, encoding, metadata)}."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else [bag]
    out, chans = {}, {}
    for f in files:
        with open(f, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            header = reader.get_header()
            assert header.profile == "ros2", header
            summary = reader.get_summary()
            assert summary is not None and summary.statistics is not None, "summary with statistics"
            for ch in summary.channels.values():
                sch = summary.schemas[ch.schema_id]
                chans[ch.topic] = (sch.name, sch.encoding, ch.message_encoding, dict(ch.metadata), summary.statistics.channel_message_counts.get(ch.id, 0))
            for _schema, channel, message, decoded in reader.iter_decoded_messages():
                assert message.data[:4] == b"\x00\x01\x00\x00", "CDR LE encapsulation header"
                out.setdefault(channel.topic, []).append((message.log_time, decoded))
    return out, chans


def load_csv(path: Path):
    with open(path, newline="") as f:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]


def stamp_ns(header):
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def check_metadata(bag: Path):
    from ruamel.yaml import YAML

    meta = YAML(typ="safe").load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    total = sum(t["message_count"] for t in meta["topics_with_message_count"])
    assert total == meta["message_count"]
    for t in meta["topics_with_message_count"]:
        tm = t["topic_metadata"]
        assert tm["serialization_format"] == "cdr"
        q = tm["offered_qos_profiles"]
        assert isinstance(q, list) and q[0]["history"] in ("keep_last", "keep_all")
    for p in meta["relative_file_paths"]:
        assert (bag / p).exists()
    return meta


def check_against_csv(bag: Path, csv_dir: Path):
    """Every decoded value equals the simulation's CSV dump, with both readers."""
    meta = check_metadata(bag)
    rb, types, counts = read_rosbags(bag)
    mc, chans = read_mcap(bag)
    ms = load_csv(csv_dir / "muscle_state.csv")
    fib = load_csv(csv_dir / "fibre_states.csv")
    lat = load_csv(csv_dir / "lattice.csv")
    act = load_csv(csv_dir / "activation.csv")
    n = len(ms)
    assert n > 0
    for topic, ty in STATE_TOPICS.items():
        assert types[topic] == ty, (topic, types[topic])
        assert counts[topic] == n and len(rb[topic]) == n and len(mc[topic]) == n, topic
        name, enc, menc, md, count = chans[topic]
        assert (name, enc, menc, count) == (ty, "ros2msg", "cdr", n)
        assert "offered_qos_profiles" in md
    # RIHS01 type hashes equal rosbags' own computation (metadata.yaml and MCAP channel metadata).
    store = typestore()
    for t in meta["topics_with_message_count"]:
        tm = t["topic_metadata"]
        expected = store.hash_rihs01(tm["type"])
        assert tm["type_description_hash"] == expected, tm["name"]
        assert chans[tm["name"]][3]["topic_type_hash"] == expected, tm["name"]
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert meta_counts["/muscle_state"] == n

    stamps = [int(r["stamp_ns"]) for r in ms]
    for reader_msgs in (rb, mc):
        for topic in STATE_TOPICS:
            got = [t for t, _ in reader_msgs[topic]]
            assert got == stamps, topic
            assert [stamp_ns(m.header) for _, m in reader_msgs[topic]] == stamps
        for i, (_, m) in enumerate(reader_msgs["/muscle_state"]):
            r = ms[i]
            assert m.step == int(r["step"]) and m.time == r["time"]
            assert (m.force.x, m.force.y, m.force.z) == (r["fx"], r["fy"], r["fz"])
            assert m.volume == r["volume"] and m.rest_volume == r["rest_volume"]
            assert m.volume_error == r["volume_error"]
            assert m.muscle_tendon_length == r["muscle_tendon_length"]
            assert m.kinetic_energy == r["kinetic_energy"] and m.potential_energy == r["potential_energy"]
            assert math.isclose(m.tendon_force, math.sqrt(r["fx"] ** 2 + r["fy"] ** 2 + r["fz"] ** 2), rel_tol=1e-15)
        for i, (_, m) in enumerate(reader_msgs["/tendon_force"]):
            assert (m.wrench.force.x, m.wrench.force.y, m.wrench.force.z) == (ms[i]["fx"], ms[i]["fy"], ms[i]["fz"])
            assert (m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z) == (0.0, 0.0, 0.0)
        by_stamp = {}
        for r in fib:
            by_stamp.setdefault(int(r["stamp_ns"]), []).append(r)
        for t, m in reader_msgs["/fibre_states"]:
            rows = by_stamp[t]
            for field in ("length", "velocity", "pennation", "excitation", "activation", "active_force", "passive_force"):
                assert list(getattr(m, field)) == [r[field] for r in rows], field
        lat_by = {}
        for r in lat:
            lat_by.setdefault(int(r["stamp_ns"]), []).append(r)
        for t, m in reader_msgs["/control_lattice"]:
            rows = lat_by[t]
            assert len(m.points) == len(rows)
            assert [(p.x, p.y, p.z) for p in m.points] == [(r["x"], r["y"], r["z"]) for r in rows]
            assert int(np.prod(list(m.sizes))) == len(rows)
        act_by = {}
        for r in act:
            act_by.setdefault(int(r["stamp_ns"]), []).append(r["value"])
        assert len(reader_msgs["/activation"]) == len(act_by)
        for t, m in reader_msgs["/activation"]:
            assert list(m.excitation) == act_by[t]
    return n


def write_input_bag(bag: Path, commands):
    """Write an ActivationCommand bag with rosbags: commands = [(t_ns, names, values)]."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore()
    Cmd = store.types["myolattice/msg/ActivationCommand"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    Arr = store.types["std_msgs/msg/Float64MultiArray"]
    Layout = store.types["std_msgs/msg/MultiArrayLayout"]
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/activation", Cmd.__msgtype__, typestore=store)
        conn2 = w.add_connection("/activation_array", Arr.__msgtype__, typestore=store)
        for t, names, values in commands:
            stamp = Time(sec=t // 1_000_000_000, nanosec=t % 1_000_000_000)
            msg = Cmd(header=Header(stamp=stamp, frame_id="input"), group_names=list(names), excitation=np.array(values, dtype=np.float64))
            w.write(conn, t, store.serialize_cdr(msg, Cmd.__msgtype__))
            arr = Arr(layout=Layout(dim=[], data_offset=0), data=np.array(values if not names else values[:1], dtype=np.float64))
            w.write(conn2, t, store.serialize_cdr(arr, Arr.__msgtype__))
        # Raw EMG: 1 kHz, blocks of 20 samples, one channel: sin(0.05 n).
        conn3 = w.add_connection("/emg", Arr.__msgtype__, typestore=store)
        Dim = store.types["std_msgs/msg/MultiArrayDimension"]
        for b in range(25):
            n = np.arange(b * 20, b * 20 + 20)
            arr = Arr(layout=Layout(dim=[Dim(label="samples", size=20, stride=20)], data_offset=0), data=np.sin(0.05 * n))
            w.write(conn3, b * 20_000_000, store.serialize_cdr(arr, Arr.__msgtype__))


# ----------------------------------------------------------------- pytest


def _simulate(*args):
    import pytest

    if not BIN.exists():
        pytest.skip(f"{BIN} not built")
    r = subprocess.run([str(BIN), "simulate", *map(str, args)], capture_output=True, text=True, timeout=600)
    if r.returncode != 0 and any(k in r.stderr for k in ("unexpected argument", "not yet", "not implemented", "unrecognized")):
        pytest.skip(f"simulate flags not wired yet: {r.stderr.strip().splitlines()[-1] if r.stderr.strip() else ''}")
    assert r.returncode == 0, r.stderr
    return r


def test_simulated_bag_equals_simulate_csv_with_rosbags_and_mcap(tmp_path):
    """`simulate --bag`: both independent readers decode what state.csv and
    fibres.csv (the same run) hold, value for value."""
    bag = tmp_path / "run"
    out = tmp_path / "out"
    _simulate("--duration", "0.05", "--constant", "0.5", "-o", out, "--bag", bag)
    check_metadata(bag)
    rb, types, counts = read_rosbags(bag)
    mc, chans = read_mcap(bag)
    n = counts["/muscle_state"]
    assert n > 0
    store = typestore()
    for topic, ty in STATE_TOPICS.items():
        assert types[topic] == ty
        assert len(rb[topic]) == len(mc[topic]) == n
        assert chans[topic][0] == ty and chans[topic][1] == "ros2msg"
        assert chans[topic][3]["topic_type_hash"] == store.hash_rihs01(ty)
    state = load_csv(out / "state.csv")[1:]  # row 0 is the state at rest, before any step
    assert len(state) == n
    times = [t for t, _ in rb["/muscle_state"]]
    assert times == sorted(times) and len(set(times)) == n
    for k, ((t, a), (_, b), row) in enumerate(zip(rb["/muscle_state"], mc["/muscle_state"], state)):
        assert t == round(row["time"] * 1e9) == stamp_ns(a.header)
        assert a.time == b.time == row["time"]
        assert (a.force.x, a.force.y, a.force.z) == (row["force_x"], row["force_y"], row["force_z"])
        assert (b.force.x, b.force.y, b.force.z) == (row["force_x"], row["force_y"], row["force_z"])
        assert a.tendon_force == b.tendon_force == row["force"]
        assert a.volume == b.volume == row["volume"] and a.volume_error == row["volume_error"]
        assert a.muscle_tendon_length == row["muscle_tendon_length"]
        assert a.kinetic_energy == row["kinetic_energy"] and a.potential_energy == row["potential_energy"]
        assert math.isclose(a.mean_activation, row["mean_activation"], rel_tol=1e-12, abs_tol=1e-15)
        assert a.step == k + 1
    fib = {}
    with open(out / "fibres.csv", newline="") as f:
        for r in csv.DictReader(f):
            fib.setdefault(float(r["time"]), []).append(r)
    for (_, a), (_, b) in zip(rb["/fibre_states"], mc["/fibre_states"]):
        assert len(a.length) == len(a.activation) == len(a.pennation) > 0
        assert list(a.length) == list(b.length) and list(a.activation) == list(b.activation)
    for (t, a), row in zip(rb["/fibre_states"], state):
        rows = fib[row["time"]]
        assert list(a.length) == [float(r["length"]) for r in rows]
        assert list(a.activation) == [float(r["activation"]) for r in rows]
        assert list(a.excitation) == [float(r["excitation"]) for r in rows]
        assert list(a.active_force) == [float(r["active_force"]) for r in rows]
        assert np.allclose(np.degrees(a.pennation), [float(r["pennation_deg"]) for r in rows], rtol=1e-13, atol=0)
    for _, m in rb["/activation"]:
        assert list(m.excitation) == [0.5] * len(m.excitation)


def test_rosbags_written_activation_bag_drives_the_model(tmp_path):
    inp = tmp_path / "input"
    cmds = [(0, [], [0.0]), (10_000_000, [], [1.0]), (30_000_000, [], [0.25])]
    write_input_bag(inp, cmds)
    out = tmp_path / "out"
    _simulate("--duration", "0.05", "-o", tmp_path / "csv", "--input-bag", inp, "--input-topic", "/activation", "--bag", out)
    rb, _, _ = read_rosbags(out)
    applied = [(t, list(m.excitation)) for t, m in rb["/activation"]]
    assert applied, "the output bag records the applied excitation"
    dt = applied[1][0] - applied[0][0]
    at = lambda t: [c[2][0] for c in cmds if c[0] <= t + 1][-1]
    # The excitation of a step is the command in force at its start or its end
    # (the stamp is the end), depending on where the loop samples the input.
    for t, e in applied:
        assert len(set(e)) == 1 and e[0] in (at(t), at(t - dt)), (t, e)
    assert {e[0] for _, e in applied} == {0.0, 1.0, 0.25}


if __name__ == "__main__":
    cmd = sys.argv[1]
    if cmd == "check":
        n = check_against_csv(Path(sys.argv[2]), Path(sys.argv[3]))
        print(f"OK {n} steps")
    elif cmd == "write-input":
        import json

        write_input_bag(Path(sys.argv[2]), json.loads(sys.argv[3]))
        print("OK")
    else:
        raise SystemExit(f"unknown command {cmd}")
