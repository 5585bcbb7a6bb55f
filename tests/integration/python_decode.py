#!/usr/bin/env python3
"""Python clients can decode what the C++ codec sends.

Runs transport_sample_writer (one encoded message of every stylecast type), then decodes each
record with the protoc-generated modules (PYTHONPATH=build/python) and checks its content and
that Python re-encodes the exact bytes C++ wrote.

Exit codes: 0 pass, 1 fail, 77 skip (this Python lacks zmq or protobuf).
"""
import argparse
import math
import os
import struct
import subprocess
import sys

SKIP = 77

try:
    import zmq  # noqa: F401  clients subscribe with it; without it this is not a client's Python
    from google.protobuf import __version__ as protobuf_version
except ImportError as error:
    print(f"SKIP: {sys.executable} lacks a client dependency: {error}")
    sys.exit(SKIP)

try:
    from stylecast.msgs import pose_pb2, prediction_pb2, skeleton_pb2, status_pb2, style_pb2
except ImportError as error:
    print(f"FAIL: generated modules not importable ({error}); build the stylecast_msgs_python target "
          "and set PYTHONPATH=build/python")
    sys.exit(1)

TYPES = {cls.DESCRIPTOR.full_name: cls for cls in (
    skeleton_pb2.Skeleton, pose_pb2.PoseFrame, style_pb2.StyleDemo,
    prediction_pb2.PredictedWindow, status_pb2.NodeStatus)}
TOPIC_TYPES = {
    "pose": "stylecast.msgs.PoseFrame",
    "skeleton": "stylecast.msgs.Skeleton",
    "style": "stylecast.msgs.StyleDemo",
    "prediction": "stylecast.msgs.PredictedWindow",
    "status": "stylecast.msgs.NodeStatus",
}


class CheckFailed(Exception):
    pass


def check(condition, what):
    if not condition:
        raise CheckFailed(what)


def read_records(path):
    """[topic][type][payload] records as written by transport_sample_writer."""
    with open(path, "rb") as f:
        data = f.read()
    records, at = [], 0

    def u32():
        nonlocal at
        check(at + 4 <= len(data), f"{path}: truncated at byte {at}")
        (value,) = struct.unpack_from("<I", data, at)
        at += 4
        return value

    while at < len(data):
        frames = []
        for _ in range(u32()):
            size = u32()
            check(at + size <= len(data), f"{path}: frame of {size} bytes runs past the end")
            frames.append(data[at:at + size])
            at += size
        records.append(frames)
    return records


def check_quaternions(values, what):
    check(len(values) % 4 == 0, f"{what}: {len(values)} values is not a multiple of 4")
    for i in range(0, len(values), 4):
        norm = math.sqrt(sum(v * v for v in values[i:i + 4]))
        check(abs(norm - 1.0) < 1e-9, f"{what}: quaternion {i // 4} has norm {norm}")


def check_skeleton(m):
    check([j.name for j in m.joints] == ["Hips", "Spine", "Head", "LeftLeg"], "skeleton joint names")
    check([j.parent for j in m.joints] == [-1, 0, 1, 0], "skeleton parents")
    check(m.joints[1].offset.y == 10.5, "Spine offset")
    check(m.joints[2].HasField("end_site") and not m.joints[1].HasField("end_site"), "end sites")
    check(m.joints[0].rotation_order == skeleton_pb2.ROTATION_ORDER_ZXY, "rotation order")
    check(m.length_unit == skeleton_pb2.LENGTH_UNIT_CENTIMETER, "length unit")
    check(m.up_axis == skeleton_pb2.UP_AXIS_Y, "up axis")
    check(abs(m.frame_time_s - 1 / 30) < 1e-15, "frame time")
    check(m.stable_id != 0, "stable_id")


def check_pose(m, skeleton_id):
    check(m.skeleton_id == skeleton_id, "pose skeleton_id is the skeleton's stable_id")
    check(m.frame_index == 42 and m.joint_count == 4, "pose frame index / joint count")
    check(len(m.rotations_wxyz) == 4 * m.joint_count, "rotations count")
    check_quaternions(m.rotations_wxyz, "pose rotations")
    check((m.root_position.x, m.root_position.y, m.root_position.z) == (10.0, 90.0, -5.0), "root position")
    check(m.header.capture_time.seconds == 1704067200 and m.header.capture_time.nanos == 500_000_000,
          "capture time")


def check_clip(clip, skeleton_id, frames, what):
    check(clip.skeleton_id == skeleton_id, f"{what} skeleton_id")
    check(clip.frame_count == frames, f"{what} frame count")
    check(len(clip.root_positions) == 3 * clip.frame_count, f"{what} root positions")
    check(len(clip.rotations_wxyz) == 4 * clip.joint_count * clip.frame_count, f"{what} rotations")
    check_quaternions(clip.rotations_wxyz, f"{what} rotations")


def check_style(m, skeleton_id, seen):
    kind = m.WhichOneof("request")
    check(kind is not None, "style demo has a request")
    seen.add(kind)
    if kind == "demonstration":
        check(m.style_name == "proud", "style name")
        check_clip(m.demonstration, skeleton_id, 5, "demonstration")
    elif kind == "preset":
        check(m.preset == "elderly", "preset name")


def check_window(m, skeleton_id):
    check(m.first_frame_index == 43, "first frame index")
    check_clip(m.frames, skeleton_id, 3, "predicted frames")
    check(len(m.joint_positions) == 3 * m.frames.joint_count * m.frames.frame_count, "joint positions count")
    check(m.joint_positions[0] == m.frames.root_positions[0], "root joint position follows the translation")
    check(m.model_id == "test-model@0", "model id")
    check(m.style.source == style_pb2.STYLE_SOURCE_PRESET and m.style.name == "elderly", "style in use")
    check(m.compute_latency.ToMicroseconds() == 3500, "compute latency")


def check_status(m):
    check(len(m.subjects) == 1, "one subject")
    s = m.subjects[0]
    check((s.subject_id, s.frames_in, s.windows_out) == ("S1", 1200, 118), "subject counters")
    check(s.rejected[0].reason == status_pb2.REJECT_REASON_NON_FINITE and s.rejected[0].count == 2, "rejections")
    check(s.current_style.source == style_pb2.STYLE_SOURCE_HISTORY, "current style")
    check(s.compute_latency.p99.ToMicroseconds() == 6400, "latency p99")
    check(m.unattributed_rejected[0].reason == status_pb2.REJECT_REASON_BAD_TOPIC, "unattributed rejections")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--writer", required=True, help="path of the transport_sample_writer binary")
    parser.add_argument("--work-dir", required=True, help="where to write the samples file")
    args = parser.parse_args()

    path = os.path.join(args.work_dir, "transport_samples.bin")
    subprocess.run([args.writer, path], check=True)
    records = read_records(path)

    decoded = {}
    styles_seen = set()
    skeleton_id = None
    try:
        check(len(records) == 7, f"expected 7 records, got {len(records)}")
        for frames in records:
            check(len(frames) == 3, f"record of {len(frames)} frames")
            topic, type_name, payload = frames[0].decode(), frames[1].decode(), frames[2]
            kind, _, name = topic.partition("/")
            check(TOPIC_TYPES.get(kind) == type_name, f"{topic} carries {type_name}")
            cls = TYPES[type_name]
            message = cls.FromString(payload)
            where = f"{topic} ({type_name})"
            if kind != "status":
                check(message.header.subject_id == name, f"{where}: subject")
            check(message.header.publisher_id == "sample-writer", f"{where}: publisher id")
            check(message.SerializeToString() == payload, f"{where}: Python re-encodes different bytes")
            if type_name == "stylecast.msgs.Skeleton":
                check_skeleton(message)
                skeleton_id = message.stable_id
            elif type_name == "stylecast.msgs.PoseFrame":
                check_pose(message, skeleton_id)
            elif type_name == "stylecast.msgs.StyleDemo":
                check_style(message, skeleton_id, styles_seen)
            elif type_name == "stylecast.msgs.PredictedWindow":
                check_window(message, skeleton_id)
            else:
                check_status(message)
            decoded[type_name] = decoded.get(type_name, 0) + 1
        check(set(decoded) == set(TYPES), f"types decoded: {sorted(decoded)}")
        check(styles_seen == {"demonstration", "preset", "clear"}, f"style requests: {sorted(styles_seen)}")
    except CheckFailed as failure:
        print(f"FAIL: {failure}")
        return 1
    print(f"PASS: decoded {len(records)} messages of {len(decoded)} types with protobuf {protobuf_version}: "
          + ", ".join(f"{t.rsplit('.', 1)[1]}={n}" for t, n in sorted(decoded.items())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
