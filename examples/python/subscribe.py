#!/usr/bin/python3
"""Print the predicted windows a stylecast node publishes (prediction/<subject>).

    /usr/bin/python3 examples/python/subscribe.py tcp://127.0.0.1:5556 [--count N] [--duration S]

Needs Debian's python3-zmq and python3-protobuf, and the message modules protoc generates
from msgs/*.proto: the build writes them to build/python (found automatically, or put it on
PYTHONPATH); without them this script runs protoc itself into a temporary directory.
One line per window: subject, first predicted frame index, frames m, latency (publish time
minus the capture time of the last observed frame; the node's compute latency), and the
position of joint 0 (--joint J: another) in the first predicted frame (skeleton length unit,
world frame).
Exit codes: 0 done (--count windows, --duration over, or Ctrl-C after at least one window),
1 no window received, 2 bad arguments or the message modules cannot be found or made.
"""
import argparse
import atexit
import os
import shutil
import subprocess
import sys
import tempfile
import time

REPO = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def import_messages():
    """The protoc-generated module for PredictedWindow: from PYTHONPATH, build/python, or protoc."""
    try:
        from stylecast.msgs import prediction_pb2
        return prediction_pb2
    except ImportError:
        pass
    built = os.path.join(REPO, "build", "python")
    if os.path.isdir(os.path.join(built, "stylecast", "msgs")):
        sys.path.insert(0, built)
    else:
        out = tempfile.mkdtemp(prefix="stylecast-py-")
        atexit.register(shutil.rmtree, out, ignore_errors=True)
        msgs = os.path.join(REPO, "msgs")
        protos = [os.path.join(msgs, f) for f in sorted(os.listdir(msgs)) if f.endswith(".proto")]
        # The same virtual path as msgs/CMakeLists.txt: the files import "stylecast/msgs/...".
        subprocess.run(["protoc", "--proto_path=stylecast/msgs=" + msgs, "--proto_path=/usr/include",
                        "--python_out=" + out] + protos, check=True)
        sys.path.insert(0, out)
    from stylecast.msgs import prediction_pb2
    return prediction_pb2


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("endpoint", help="the node's --pub endpoint, e.g. tcp://127.0.0.1:5556")
    parser.add_argument("--count", type=int, default=0, help="stop after N windows (0: no limit)")
    parser.add_argument("--duration", type=float, default=0, help="stop after S seconds (0: until Ctrl-C)")
    parser.add_argument("--subject", default="", help="only this subject (default: all)")
    parser.add_argument("--joint", type=int, default=0,
                        help="joint whose position is printed (default 0; Bandai-Namco's joint 0 is a fixed origin, 1 the hips)")
    args = parser.parse_args()

    import zmq
    try:
        prediction_pb2 = import_messages()
    except (ImportError, OSError, subprocess.CalledProcessError) as e:
        print(f"subscribe.py: cannot load the stylecast message modules: {e}", file=sys.stderr)
        return 2

    socket = zmq.Context.instance().socket(zmq.SUB)
    socket.connect(args.endpoint)
    # ZeroMQ matches by prefix: "prediction/S1" also matches "prediction/S10", so check exactly.
    wanted = ("prediction/" + args.subject) if args.subject else "prediction/"
    socket.setsockopt(zmq.SUBSCRIBE, wanted.encode())
    print(f"subscribe.py: listening on {args.endpoint} for {wanted}", file=sys.stderr, flush=True)

    received = 0
    deadline = time.monotonic() + args.duration if args.duration > 0 else None
    try:
        while args.count == 0 or received < args.count:
            timeout_ms = 200 if deadline is None else max(0, int((deadline - time.monotonic()) * 1000))
            if deadline is not None and timeout_ms == 0:
                break
            if not socket.poll(min(timeout_ms, 200)):
                continue
            frames = socket.recv_multipart()
            if len(frames) != 3 or frames[1] != b"stylecast.msgs.PredictedWindow":
                continue  # not a stylecast prediction (the C++ codec checks much more)
            topic = frames[0].decode(errors="replace")
            if args.subject and topic != wanted:
                continue
            window = prediction_pb2.PredictedWindow.FromString(frames[2])
            h = window.header
            latency_ms = (h.publish_time.ToNanoseconds() - h.capture_time.ToNanoseconds()) / 1e6
            compute_ms = window.compute_latency.ToNanoseconds() / 1e6
            joints = window.frames.joint_count
            j = min(max(args.joint, 0), joints - 1)
            x, y, z = window.joint_positions[3 * j:3 * j + 3]
            # Positions are in the skeleton's unit and up axis unless the node was asked for
            # others (stylecast-node --units m --up z): position_unit and position_up_axis say.
            unit = window.position_unit or "skeleton units"
            up = {0: "the skeleton's up", 1: "y up", 2: "z up"}.get(window.position_up_axis, "?")
            root = ""
            if len(window.root_trajectory) >= 3:  # the hips' path; its first predicted point
                rx, ry, rz = window.root_trajectory[0:3]
                root = f" root ({rx:.3f}, {ry:.3f}, {rz:.3f})"
            spread = ""
            if len(window.joint_spread) == joints * window.frames.frame_count:
                # A node started with --spread: sigma of every joint and frame (position_unit);
                # the truth lies within 2 sigma about 95% of the time.
                first, last = window.joint_spread[j], window.joint_spread[-joints + j]
                spread = f" sigma {first:.3f}..{last:.3f}"
            print(f"window {h.subject_id} first_frame {window.first_frame_index} m {window.frames.frame_count} "
                  f"latency {latency_ms:.2f} ms (compute {compute_ms:.2f} ms) "
                  f"joint{j} ({x:.3f}, {y:.3f}, {z:.3f}){root} {unit}, {up}{spread} style {window.style.name or '-'}",
                  flush=True)
            received += 1
    except KeyboardInterrupt:
        pass
    print(f"subscribe.py: {received} windows", file=sys.stderr, flush=True)
    return 0 if received > 0 else 1


if __name__ == "__main__":
    sys.exit(main())
