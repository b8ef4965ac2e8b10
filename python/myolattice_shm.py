"""ctypes definition of the myolattice shared-memory frame (layout version 1).

Mirrors ``src/shm/frame.rs``; the layout is documented in ``docs/shm-layout.md``.
A frame is one iceoryx2 0.10 sample of the publish-subscribe service
``<namespace>/<node>/shm_state``:

* user header  ``ShmFrameHeader`` (type name ``myolattice::ShmFrameHeader_v1``, 264 bytes)
* payload      ``Slice[ShmWord]`` (type name ``myolattice::ShmWord_v1``, 8-byte f64 words):
  ``n_points`` control points (x, y, z) from word ``points_offset``, then
  ``n_fibres`` fibre records of 7 words (``ShmFibre``) from word ``fibres_offset``.

An event service of the same name is notified after every frame.

Note: iceoryx2 0.10's Python ``Slice.len()`` of a received sample returns bytes,
not elements; this module never uses it and reads the counts from the header.

Usage::

    from myolattice_shm import ShmConsumer
    with ShmConsumer("/myolattice/shm_state") as c:
        frame = c.wait(timeout=1.0)
        print(frame.sequence, frame.force, frame.fibres["active_force"].sum())
"""

from __future__ import annotations

import ctypes
import re
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np

LAYOUT_VERSION = 1
MAGIC = int.from_bytes(b"MYOL", "little")
HEADER_TYPE_NAME = "myolattice::ShmFrameHeader_v1"
WORD_TYPE_NAME = "myolattice::ShmWord_v1"
POINT_STRIDE = 3
FIBRE_STRIDE = 7
MAX_JOINT_TORQUES = 8
FIBRE_FIELDS = (
    "length",
    "velocity",
    "pennation",
    "excitation",
    "activation",
    "active_force",
    "passive_force",
)


class ShmWord(ctypes.Structure):
    """One payload word (an f64)."""

    _fields_ = [("value", ctypes.c_double)]

    @staticmethod
    def type_name() -> str:
        return WORD_TYPE_NAME


class ShmFrameHeader(ctypes.Structure):
    """The fixed user header of every frame (264 bytes, no implicit padding)."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("layout_version", ctypes.c_uint32),
        ("header_size", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("model_hash", ctypes.c_uint64),
        ("layout_hash", ctypes.c_uint64),
        ("session_id", ctypes.c_uint64),
        ("sequence", ctypes.c_uint64),
        ("step", ctypes.c_uint64),
        ("time", ctypes.c_double),
        ("publish_time_ns", ctypes.c_uint64),
        ("lattice_size", ctypes.c_uint32 * 3),
        ("degrees", ctypes.c_uint32 * 3),
        ("n_points", ctypes.c_uint32),
        ("n_fibres", ctypes.c_uint32),
        ("fibre_stride", ctypes.c_uint32),
        ("points_offset", ctypes.c_uint32),
        ("fibres_offset", ctypes.c_uint32),
        ("payload_len", ctypes.c_uint32),
        ("force", ctypes.c_double * 3),
        ("muscle_tendon_length", ctypes.c_double),
        ("volume", ctypes.c_double),
        ("rest_volume", ctypes.c_double),
        ("volume_error", ctypes.c_double),
        ("kinetic_energy", ctypes.c_double),
        ("potential_energy", ctypes.c_double),
        ("joint_torque_count", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("joint_torques", ctypes.c_double * MAX_JOINT_TORQUES),
    ]

    @staticmethod
    def type_name() -> str:
        return HEADER_TYPE_NAME


class ShmPoint(ctypes.Structure):
    """A control point as stored in the payload (m)."""

    _fields_ = [("x", ctypes.c_double), ("y", ctypes.c_double), ("z", ctypes.c_double)]


class ShmFibre(ctypes.Structure):
    """One fibre record as stored in the payload (SI units, radians)."""

    _fields_ = [(name, ctypes.c_double) for name in FIBRE_FIELDS]


assert ctypes.sizeof(ShmFrameHeader) == 264
assert ctypes.sizeof(ShmFibre) == FIBRE_STRIDE * 8
FIBRE_DTYPE = np.dtype([(name, "<f8") for name in FIBRE_FIELDS])


class LayoutError(Exception):
    """A frame is not a consistent version-1 frame, or not the expected layout."""


class LayoutChanged(LayoutError):
    """The publisher's layout (sizes or model) changed; ``old`` and ``new`` are ``Layout``s.

    The consumer adopts the new layout; the frame is returned by the next call.
    """

    def __init__(self, old: "Layout", new: "Layout"):
        super().__init__(f"shm frame layout changed from ({old}) to ({new})")
        self.old = old
        self.new = new


class FrameRejected(Exception):
    """A frame with a non-finite value or a header inconsistent with the model (counted in
    ``ShmConsumer.rejected``)."""


class SquattedService(Exception):
    """The service was not created by a myolattice publisher (another process may squat it)."""


CREATOR_KEY = "myolattice.creator"
CREATOR_VALUE = "myolattice.ShmPublisher"


class TooManyConsumers(Exception):
    """The service already has its configured maximum number of consumers."""


@dataclass(frozen=True)
class Layout:
    """What a frame's shape depends on."""

    lattice_size: tuple
    degrees: tuple
    n_fibres: int
    model_hash: int

    @property
    def n_points(self) -> int:
        a, b, c = self.lattice_size
        return a * b * c

    @property
    def fibres_offset(self) -> int:
        return self.n_points * POINT_STRIDE

    @property
    def payload_len(self) -> int:
        return self.fibres_offset + self.n_fibres * FIBRE_STRIDE

    def layout_hash(self) -> int:
        """FNV-1a 64 of version and sizes, as computed by the publisher."""
        data = MAGIC.to_bytes(4, "little") + LAYOUT_VERSION.to_bytes(4, "little")
        for v in tuple(self.lattice_size) + tuple(self.degrees):
            data += int(v).to_bytes(4, "little")
        data += self.n_fibres.to_bytes(4, "little") + FIBRE_STRIDE.to_bytes(4, "little")
        data += self.model_hash.to_bytes(8, "little")
        return fnv1a64(data)

    def __str__(self) -> str:
        l, d = self.lattice_size, self.degrees
        return (
            f"v{LAYOUT_VERSION} lattice {l[0]}x{l[1]}x{l[2]} degrees {d[0]}/{d[1]}/{d[2]} "
            f"fibres {self.n_fibres} model {self.model_hash:016x}"
        )


def fnv1a64(data: bytes) -> int:
    """FNV-1a 64-bit hash."""
    h = 0xCBF29CE484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def check_header(h: ShmFrameHeader) -> Layout:
    """Validates a header and returns its layout; raises ``LayoutError``."""
    if h.magic != MAGIC:
        raise LayoutError(f"header.magic is {h.magic:#010x}, expected {MAGIC:#010x}")
    if h.layout_version != LAYOUT_VERSION:
        raise LayoutError(
            f"header.layout_version is {h.layout_version}, this reader understands {LAYOUT_VERSION}"
        )
    if h.header_size != ctypes.sizeof(ShmFrameHeader):
        raise LayoutError(f"header.header_size is {h.header_size}, expected 264")
    layout = Layout(tuple(h.lattice_size), tuple(h.degrees), h.n_fibres, h.model_hash)
    for field, found, expected in (
        ("n_points", h.n_points, layout.n_points),
        ("fibre_stride", h.fibre_stride, FIBRE_STRIDE),
        ("points_offset", h.points_offset, 0),
        ("fibres_offset", h.fibres_offset, layout.fibres_offset),
        ("payload_len", h.payload_len, layout.payload_len),
        ("joint_torque_count<=8", min(h.joint_torque_count, MAX_JOINT_TORQUES), h.joint_torque_count),
    ):
        if found != expected:
            raise LayoutError(f"header.{field} is {found}, expected {expected}")
    return layout


@dataclass
class Frame:
    """A frame copied out of shared memory (numpy arrays own their data)."""

    header: ShmFrameHeader
    layout: Layout
    control_points: np.ndarray  # (n_points, 3), index i + n_u*(j + n_v*k)
    fibres: np.ndarray  # structured, dtype FIBRE_DTYPE, (n_fibres,)

    @property
    def sequence(self) -> int:
        return self.header.sequence

    @property
    def session_id(self) -> int:
        return self.header.session_id

    @property
    def time(self) -> float:
        return self.header.time

    @property
    def force(self) -> np.ndarray:
        return np.array(self.header.force[:])

    @property
    def joint_torques(self) -> list:
        return list(self.header.joint_torques[: self.header.joint_torque_count])


def read_frame(sample) -> Frame:
    """Copies an iceoryx2 sample of the frame service into a ``Frame``."""
    header = ShmFrameHeader.from_buffer_copy(
        (ctypes.c_char * ctypes.sizeof(ShmFrameHeader)).from_address(sample.user_header_ptr)
    )
    layout = check_header(header)
    base = sample.payload_ptr
    words = (ctypes.c_double * layout.payload_len).from_address(base)
    flat = np.ctypeslib.as_array(words)
    points = flat[: layout.fibres_offset].reshape(layout.n_points, 3).copy()
    fibres = flat[layout.fibres_offset : layout.payload_len].copy().view(FIBRE_DTYPE)
    return Frame(header, layout, points, fibres)


def check_frame(frame: Frame, model_info=None) -> None:
    """Raises ``FrameRejected`` for a non-finite number in the frame, or a header that does not
    match ``model_info`` (a ``myolattice/msg/ModelInfo``, or any object with ``sizes``,
    ``degrees`` and ``fibre_group``)."""
    h = frame.header
    scalars = [h.time, *h.force[:], *h.joint_torques[: h.joint_torque_count]]
    if not all(np.isfinite(scalars)):
        raise FrameRejected(f"frame {h.sequence}: non-finite time, force or joint torque in the header")
    if not np.all(np.isfinite(frame.control_points)):
        raise FrameRejected(f"frame {h.sequence}: non-finite control point")
    for name in FIBRE_FIELDS:
        if not np.all(np.isfinite(frame.fibres[name])):
            raise FrameRejected(f"frame {h.sequence}: non-finite fibre {name}")
    if model_info is not None:
        want = (tuple(int(x) for x in model_info.sizes), tuple(int(x) for x in model_info.degrees),
                len(model_info.fibre_group))
        got = (tuple(frame.layout.lattice_size), tuple(frame.layout.degrees), frame.layout.n_fibres)
        if want != got:
            raise FrameRejected(
                f"frame {h.sequence}: lattice {got[0]}, degrees {got[1]}, {got[2]} fibres; "
                f"model_info says {want[0]}, {want[1]}, {want[2]} fibres"
            )


def service_name_for(namespace: str, node_name: str) -> str:
    """``<namespace>/<node_name>/shm_state``, like the Rust ``service_name_for``."""
    token = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
    parts = [p for p in namespace.split("/") if p]
    for p in parts + [node_name]:
        if not token.match(p):
            raise ValueError(f"{p!r} is not a valid ROS name component")
    return "".join("/" + p for p in parts) + "/" + node_name + "/shm_state"


class ShmConsumer:
    """Subscribes to a myolattice shm service (iceoryx2 Python binding 0.10).

    ``expected``: a ``Layout`` every frame must have (else ``LayoutError``); without
    it the consumer adopts the first frame's layout and raises ``LayoutChanged``
    when it changes.

    Every frame is checked (``check_frame``): a frame with a non-finite number, or whose
    header disagrees with ``model_info`` (when given, e.g. the node's latched ``model_info``
    message), is dropped, counted in ``rejected`` and reported as ``FrameRejected``. A service
    not created by a myolattice publisher is refused (``SquattedService``).
    """

    def __init__(
        self,
        service_name: str,
        prefix: Optional[str] = None,
        root_path: Optional[str] = None,
        expected: Optional[Layout] = None,
        node_name: str = "myolattice_py_consumer",
        model_info=None,
    ):
        import iceoryx2 as iox2

        self._iox2 = iox2
        root_len = len(str(root_path).rstrip("/")) + 1 if root_path is not None else len("/tmp/iceoryx2/")
        sock_len = root_len + len(prefix if prefix is not None else "iox2_") + 45
        if sock_len > 107:
            raise ValueError(
                f"root_path + prefix too long: iceoryx2's event socket path would be up to {sock_len} "
                "bytes, the Unix limit is 107; use a shorter root path"
            )
        cfg = iox2.config.default()
        if prefix is not None:
            cfg.global_cfg.prefix = iox2.FileName.new(prefix)
        if root_path is not None:
            root = str(root_path)
            cfg.global_cfg.root_path = iox2.Path.new(root if root.endswith("/") else root + "/")
        self.node = (
            iox2.NodeBuilder.new()
            .name(iox2.NodeName.new(node_name))
            .config(cfg)
            .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
            .create(iox2.ServiceType.Ipc)
        )
        name = iox2.ServiceName.new(service_name)
        self.service_name = service_name
        verifier = iox2.AttributeVerifier.new().require(
            iox2.AttributeKey.new(CREATOR_KEY), iox2.AttributeValue.new(CREATOR_VALUE)
        )
        try:
            self.service = (
                self.node.service_builder(name)
                .publish_subscribe(iox2.Slice[ShmWord])
                .user_header(ShmFrameHeader)
                .open_with_attributes(verifier)
            )
        except Exception as e:  # noqa: BLE001 - the binding raises its own error classes
            if "IncompatibleAttributes" in repr(e) or "IncompatibleAttributes" in str(e):
                raise SquattedService(
                    f"shm service {service_name!r} was not created by a myolattice publisher: refused"
                ) from e
            raise
        try:
            self.subscriber = self.service.subscriber_builder().create()
        except iox2.SubscriberCreateError as e:
            if "ExceedsMaxSupportedSubscribers" in repr(e) or "ExceedsMaxSupportedSubscribers" in str(e):
                raise TooManyConsumers(
                    f"shm service {service_name!r} already has its maximum number of consumers"
                ) from e
            raise
        # The publisher creates its event service just after the frame service: a consumer that
        # opened the frame service in between waits for it (bounded) instead of failing.
        deadline = time.monotonic() + 2.0
        while True:
            try:
                self.event = self.node.service_builder(name).event().open()
                break
            except iox2.EventOpenError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.005)
        self.listener = self.event.listener_builder().create()
        self.expected = expected
        self.model_info = model_info
        self.rejected = 0
        self.layout: Optional[Layout] = None
        self._pending: Optional[Frame] = None

    def receive(self) -> Optional[Frame]:
        """The next frame, or None if none is waiting."""
        if self._pending is not None:
            frame, self._pending = self._pending, None
            return frame
        sample = self.subscriber.receive()
        if sample is None:
            return None
        try:
            frame = read_frame(sample)
        finally:
            sample.delete()
        try:
            check_frame(frame, self.model_info)
        except FrameRejected:
            self.rejected += 1
            raise
        if self.expected is not None and frame.layout != self.expected:
            raise LayoutError(
                f"shm frame layout ({frame.layout}) differs from the expected ({self.expected})"
            )
        old, self.layout = self.layout, frame.layout
        if old is not None and old != frame.layout:
            self._pending = frame
            raise LayoutChanged(old, frame.layout)
        return frame

    def wait(self, timeout: float) -> Optional[Frame]:
        """Waits up to ``timeout`` seconds for the next frame (woken by the event service)."""
        deadline = time.monotonic() + timeout
        while True:
            frame = self.receive()
            if frame is not None:
                return frame
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ms = max(1, min(10, int(left * 1000)))
            self.listener.timed_wait(self._iox2.Duration.from_millis(ms))

    def close(self) -> None:
        """Releases the ports and the node."""
        for attr in ("listener", "subscriber"):
            port = getattr(self, attr, None)
            if port is not None:
                port.delete()
                setattr(self, attr, None)
        self.event = None
        self.service = None
        self.node = None

    def __enter__(self) -> "ShmConsumer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
