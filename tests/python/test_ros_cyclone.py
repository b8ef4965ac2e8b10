"""Interop with Cyclone DDS (PyPI `cyclonedds`, the other Jazzy RMW's DDS), one topic each way.

Cyclone publishes a `myolattice/msg/ActivationCommand` to the node and subscribes
to its `myolattice/msg/MuscleState`, with types declared here as IDL structs under
the ROS 2 DDS type names and XCDR1 data representation (RustDDS speaks XCDR1 only).
"""

import os
import time
from dataclasses import dataclass, field

import pytest

from conftest import DOMAIN_ID, require_netns, wait_until

# Cyclone on a loopback-only namespace: use lo and allow multicast on it.
os.environ.setdefault(
    "CYCLONEDDS_URI",
    "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"lo\" multicast=\"true\"/></Interfaces>"
    "<AllowMulticast>true</AllowMulticast></General></Domain></CycloneDDS>",
)

cyclonedds = pytest.importorskip("cyclonedds")
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.idl.types import float64, int32, sequence, uint32, uint64  # noqa: E402


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class ActivationCommand(IdlStruct, typename="myolattice::msg::dds_::ActivationCommand_"):
    header: Header = field(default_factory=Header)
    group_names: sequence[str] = field(default_factory=list)
    excitation: sequence[float64] = field(default_factory=list)


@dataclass
class MuscleState(IdlStruct, typename="myolattice::msg::dds_::MuscleState_"):
    header: Header = field(default_factory=Header)
    step: uint64 = 0
    time: float64 = 0.0
    force: Vector3 = field(default_factory=Vector3)
    tendon_force: float64 = 0.0
    muscle_tendon_length: float64 = 0.0
    volume: float64 = 0.0
    rest_volume: float64 = 0.0
    volume_error: float64 = 0.0
    mean_excitation: float64 = 0.0
    mean_activation: float64 = 0.0
    kinetic_energy: float64 = 0.0
    potential_energy: float64 = 0.0


def test_cyclone_both_ways(node_proc):
    require_netns()
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration

    p = node_proc(ros_args=["-r", "__ns:=/cyc", "-p", "state_rate:=100.0"])
    dp = DomainParticipant(DOMAIN_ID)
    xcdr1 = Policy.DataRepresentation(use_cdrv0_representation=True)
    wq = Qos(Policy.Reliability.Reliable(duration(seconds=1)), Policy.History.KeepLast(10), xcdr1)
    rq = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(50), xcdr1)
    w = DataWriter(dp, Topic(dp, "rt/cyc/activation", ActivationCommand), qos=wq)
    r = DataReader(dp, Topic(dp, "rt/cyc/muscle_state", MuscleState), qos=rq)
    got: list[MuscleState] = []

    def read_some():
        got.extend(r.take(N=100))
        return got

    # Node -> Cyclone.
    wait_until(lambda: len(read_some()) >= 5, 30, "MuscleState at the Cyclone reader", proc=p)
    s = got[-1]
    assert s.header.frame_id == "muscle" and s.step > 0 and s.rest_volume > 0
    # Cyclone -> node: excitation 0.6 shows up in the node's state.
    t0 = time.monotonic()

    def applied():
        if time.monotonic() - t0 < 20:
            w.write(ActivationCommand(excitation=[0.6]))
        read_some()
        return [m for m in got[-50:] if abs(m.mean_excitation - 0.6) < 1e-12]

    wait_until(applied, 25, "Cyclone command applied by the node", poll=0.1, proc=p)
    assert "rejected" not in p.log()
