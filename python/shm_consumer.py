#!/usr/bin/env python3
"""Minimal Python consumer of myolattice shm frames (PyPI iceoryx2==0.10.0, numpy).

    python python/shm_consumer.py --service /myolattice/shm_state --frames 100
    python python/shm_consumer.py --json        # one JSON line per frame

Waits for the publisher, then prints each frame's sequence, time, force, volume
error and mean fibre activation. A changed layout (another model or sizes) is
reported and reading continues with the new layout.
"""

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import iceoryx2 as iox2  # noqa: E402

from myolattice_shm import LayoutChanged, ShmConsumer, service_name_for  # noqa: E402


def connect(args) -> ShmConsumer:
    deadline = time.monotonic() + args.timeout
    while True:
        try:
            return ShmConsumer(args.service, prefix=args.prefix, root_path=args.root)
        except iox2.PublishSubscribeOpenError as e:
            # DoesNotExist until the publisher has created the service
            if time.monotonic() > deadline:
                raise SystemExit(f"shm service {args.service!r} not available: {e!r}")
            time.sleep(0.02)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--service", default=service_name_for("/", "myolattice"))
    p.add_argument("--prefix", default=None, help="iceoryx2 file prefix")
    p.add_argument("--root", default=None, help="iceoryx2 root folder")
    p.add_argument("--frames", type=int, default=0, help="stop after N frames (0 = never)")
    p.add_argument("--timeout", type=float, default=10.0, help="seconds without a frame before giving up")
    p.add_argument("--json", action="store_true", help="print frames as JSON lines")
    args = p.parse_args()

    consumer = connect(args)
    print(f"connected to {args.service!r}", file=sys.stderr, flush=True)
    n = 0
    try:
        while args.frames == 0 or n < args.frames:
            try:
                frame = consumer.wait(args.timeout)
            except LayoutChanged as e:
                print(f"layout changed: {e.old} -> {e.new}", file=sys.stderr, flush=True)
                continue
            if frame is None:
                print(f"no frame for {args.timeout} s", file=sys.stderr)
                return 1
            h = frame.header
            if args.json:
                out = {
                    "sequence": h.sequence,
                    "session_id": h.session_id,
                    "recv_time_ns": time.time_ns(),
                    "publish_time_ns": h.publish_time_ns,
                    "step": h.step,
                    "time": h.time,
                    "force": list(h.force),
                    "volume": h.volume,
                    "volume_error": h.volume_error,
                    "muscle_tendon_length": h.muscle_tendon_length,
                    "joint_torques": frame.joint_torques,
                    "control_points": frame.control_points.tolist(),
                    "fibres": {k: frame.fibres[k].tolist() for k in frame.fibres.dtype.names},
                }
                print(json.dumps(out), flush=True)
            else:
                print(
                    f"seq {h.sequence:>8} t {h.time:9.4f} s force [{h.force[0]:9.3f} {h.force[1]:9.3f} "
                    f"{h.force[2]:9.3f}] N dV/V0 {h.volume_error:+.2e} mean activation "
                    f"{frame.fibres['activation'].mean():.3f}",
                    flush=True,
                )
            n += 1
    finally:
        consumer.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
