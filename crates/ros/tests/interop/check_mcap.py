"""Decodes an MCAP written by `gtd detect BAG --mcap-out` with the independent Python readers
`mcap` + `mcap-ros2-support` (which parse the `ros2msg` schemas themselves) and checks it
against the run's summary.json.

Usage: python check_mcap.py OUT.mcap SUMMARY.json
"""
import json
import struct
import sys
from collections import Counter

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

TYPES = {
    '/gtd/graspability_map': 'sensor_msgs/msg/PointCloud2',
    '/gtd/targets': 'visualization_msgs/msg/MarkerArray',
    '/gtd/target_poses': 'geometry_msgs/msg/PoseArray',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/gtd/curvature_map': 'sensor_msgs/msg/PointCloud2',
}
# Topics every run writes (the curvature map only with --curvature-topic).
REQUIRED = ['/gtd/graspability_map', '/gtd/targets', '/gtd/target_poses', '/tf']


def main(mcap_path, summary_path):
    summary = json.load(open(summary_path))
    entries = summary['messages']
    failures = []
    checks = 0

    def check(cond, what):
        nonlocal checks
        checks += 1
        if not cond:
            failures.append(what)

    counts = Counter()
    with open(mcap_path, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, ros in reader.iter_decoded_messages():
            topic = channel.topic
            if topic not in TYPES:
                continue
            check(schema.name == TYPES[topic] and schema.encoding == 'ros2msg', f'{topic} schema')
            k = counts[topic]
            counts[topic] += 1
            e = entries[k]
            header = ros.transforms[0].header if topic == '/tf' else (
                ros.markers[1].header if topic == '/gtd/targets' and len(ros.markers) > 1 else
                getattr(ros, 'header', None))
            if header is not None:
                check(header.frame_id == e['frame_id'], f'{topic} {k} frame_id')
                check((header.stamp.sec, header.stamp.nanosec) ==
                      (e['stamp']['sec'], e['stamp']['nanosec']), f'{topic} {k} stamp')
            if topic == '/gtd/graspability_map':
                names = [fl.name for fl in ros.fields]
                check(names == ['x', 'y', 'z', 'rgb', 'graspability', 'ground', 'interp'],
                      f'map fields {names}')
                check(ros.width * ros.height == e['pivots'], f'map {k} count')
                off = names.index('graspability')
                g = [struct.unpack_from('<f', bytes(ros.data), i * ros.point_step + ros.fields[off].offset)[0]
                     for i in range(ros.width)]
                check(all(0.0 <= v <= 1.0 for v in g), f'map {k} graspability range')
                goff = ros.fields[names.index('ground')].offset
                ground = [bytes(ros.data)[i * ros.point_step + goff] for i in range(ros.width)]
                graspable = sum(v >= summary['threshold'] and not gr for v, gr in zip(g, ground))
                check(graspable == e['graspable'], f'map {k}: {graspable} graspable, {e["graspable"]} expected')
                ioff = ros.fields[names.index('interp')].offset
                interp = [bytes(ros.data)[i * ros.point_step + ioff] for i in range(ros.width)]
                check(all(v in (0, 1) for v in interp), f'map {k} interp flags')
            elif topic == '/gtd/targets':
                check(len(ros.markers) == 1 + 3 * e['targets'], f'markers {k} count')
                check(ros.markers[0].action == 3, 'first marker DELETEALL')
                kinds = [m.type for m in ros.markers[1:4]]
                check(e['targets'] == 0 or kinds == [2, 0, 9], f'marker kinds {kinds}')
                check(all(m.text.startswith('#') for m in ros.markers[3::3]), 'rank texts')
                # The arrow (the second marker of a target) ends at the pose position.
                for t in range(e['targets']):
                    arrow, pose_marker = ros.markers[2 + 3 * t], ros.markers[1 + 3 * t]
                    end, p = arrow.points[1], pose_marker.pose.position
                    check(abs(end.x - p.x) + abs(end.y - p.y) + abs(end.z - p.z) < 1e-9,
                          f'markers {k} target {t} arrow end')
            elif topic == '/gtd/target_poses':
                check(len(ros.poses) == e['targets'], f'poses {k} count')
                for p in ros.poses:
                    q = p.orientation
                    check(abs(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 - 1) < 1e-9, 'pose unit quaternion')
            elif topic == '/gtd/curvature_map':
                names = [fl.name for fl in ros.fields]
                check(names == ['x', 'y', 'z', 'rgb', 'k1', 'k2'], f'curvature fields {names}')
            elif topic == '/tf':
                check(ros.transforms[0].child_frame_id == 'gtd_terrain', 'tf child frame')
                q = ros.transforms[0].transform.rotation
                check(abs(q.x ** 2 + q.y ** 2 + q.z ** 2 + q.w ** 2 - 1) < 1e-9, 'tf unit quaternion')
    for topic in REQUIRED:
        check(counts[topic] == len(entries), f'{topic}: {counts[topic]} messages, {len(entries)} expected')
    check(counts['/gtd/curvature_map'] in (0, len(entries)), 'curvature map on every message or none')
    for f in failures:
        print('FAILED:', f)
    print(f'ros-interop: {checks - len(failures)} passed, {len(failures)} failed')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1], sys.argv[2]))
