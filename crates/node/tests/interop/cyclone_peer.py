#!/usr/bin/env python3
"""Interoperability test of `gtd node` against Eclipse Cyclone DDS (run by `cargo xtask ros2`).

An independent DDS implementation that ROS 2 itself ships (rmw_cyclonedds_cpp) plays the
robot: it publishes a real cloud as sensor_msgs/msg/PointCloud2 on `rt/points` with the ROS 2
type names, from this process, over the loopback interface, and subscribes to everything gtd
publishes. Checks (each failure exits non-zero with the reason):

1. the graspability values received equal those of `gtd detect` on the same file (same
   multiset), the targets are as many as in its targets.json;
2. every output carries the input's stamp and frame_id; markers, poses (targets.json's grasp
   poses) and TF arrive;
3. a malformed message (point_step too small for its fields) is logged with its field and
   skipped, and the node keeps running;
4. 20 frames at 10 Hz: all received, every one either processed or dropped for a newer one
   (no backlog: the last frame's outputs arrive, stamps never go back), latency per frame
   reported by the node's log and its diagnostics;
5. SIGINT stops the node cleanly (exit 0);
6. with the default input QoS (ROS's sensor-data profile, best effort) a best-effort Cyclone
   publisher is heard too, and SIGTERM stops the node cleanly;
7. graph presence (what `ros2 node list` / `ros2 node info` read): the node announces itself on
   `ros_discovery_info` (rmw_dds_common/msg/ParticipantEntitiesInfo, transient local, received
   by a reader created after the node) with its name and namespace; the participant GID is the
   GUID of the participant Cyclone discovered, and the reader / writer GIDs are exactly the
   GUIDs of the node's endpoints in Cyclone's DCPSSubscription / DCPSPublication builtin
   topics; in Jazzy's layout (uint8[16]) for the first node and Humble's (char[24]) for the
   second (`--ros-distro humble`, whose `--params-file` values get_parameters returns);
8. parameters over the rcl_interfaces services with rmw_cyclonedds_cpp's request header
   (`rq/gtd/<service>Request`, `rr/gtd/<service>Reply`): list_parameters names every config
   key, get_parameters, get_parameter_types and describe_parameters type them, a valid
   set_parameters shows in the next published frame and as changed_parameters on
   `rt/parameter_events`, an invalid value is refused with the validation's reason and changes
   nothing (set_parameters_atomically: all or none), an unknown name, a wrong type and a
   request claiming 2^31 names get errors (or no reply) and the node keeps answering;
   describe_parameters gives the config's ranges (matching.graspability_threshold [0, 1],
   grid.voxel_size from the smallest positive double, matching.tsv [0, 2^32 - 1], none for
   matching.ground_threshold) and a set outside one is refused with a reason naming the
   parameter and the range, nothing applied.

Usage: cyclone_peer.py --gtd BIN --cloud FILE.pcd --preset NAME --work DIR
"""

import argparse
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from dataclasses import dataclass

# Loopback only, unicast discovery to the well-known ports of 127.0.0.1 (the loopback interface
# has no multicast in containers; a CI VM's may, but this does not rely on it).
CYCLONE_LOOPBACK = """<CycloneDDS><Domain id="any"><General>
<Interfaces><NetworkInterface name="lo"/></Interfaces><AllowMulticast>false</AllowMulticast>
</General><Discovery><ParticipantIndex>auto</ParticipantIndex>
<MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
<Peers><Peer address="127.0.0.1"/></Peers></Discovery></Domain></CycloneDDS>"""
os.environ.setdefault("CYCLONEDDS_URI", CYCLONE_LOOPBACK)

import numpy as np  # noqa: E402
from cyclonedds.core import Policy, Qos  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.builtin import (BuiltinDataReader, BuiltinTopicDcpsPublication,  # noqa: E402
                                BuiltinTopicDcpsSubscription)
from cyclonedds.idl.types import array, float32, float64, int32, int64, sequence, uint8, uint32, uint64  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

try:  # the C layer's write of a serialized sample (what DataWriter.write calls after serializing)
    from cyclonedds._clayer import ddspy_write  # noqa: E402
except ImportError:  # another cyclonedds version: serialize at write time
    ddspy_write = None


# --- ROS 2 message types with the DDS type names rmw registers (Jazzy layouts) ---
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time
    frame_id: str


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str
    offset: uint32
    datatype: uint8
    count: uint32


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header
    height: uint32
    width: uint32
    fields: sequence[PointField]
    is_bigendian: bool
    point_step: uint32
    row_step: uint32
    data: sequence[uint8]
    is_dense: bool


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64
    y: float64
    z: float64


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64
    y: float64
    z: float64
    w: float64


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point
    orientation: Quaternion


@dataclass
class PoseArray(IdlStruct, typename="geometry_msgs::msg::dds_::PoseArray_"):
    header: Header
    poses: sequence[Pose]


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3
    rotation: Quaternion


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header
    child_frame_id: str
    transform: Transform


@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped]


@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: float32
    g: float32
    b: float32
    a: float32


@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header
    format: str
    data: sequence[uint8]


@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: float32
    v: float32


@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str
    data: sequence[uint8]


@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header
    ns: str
    id: int32
    type: int32
    action: int32
    pose: Pose
    scale: Vector3
    color: ColorRGBA
    lifetime: Duration
    frame_locked: bool
    points: sequence[Point]
    colors: sequence[ColorRGBA]
    texture_resource: str
    texture: CompressedImage
    uv_coordinates: sequence[UVCoordinate]
    text: str
    mesh_resource: str
    mesh_file: MeshFile
    mesh_use_embedded_materials: bool


@dataclass
class MarkerArray(IdlStruct, typename="visualization_msgs::msg::dds_::MarkerArray_"):
    markers: sequence[Marker]


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str
    value: str


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue]


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header
    status: sequence[DiagnosticStatus]


# rmw_dds_common: the graph information of `ros_discovery_info` (Jazzy: Gid is uint8[16];
# Humble: char[24], which rosidl maps to uint8 too).
@dataclass
class GidJazzy(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: array[uint8, 16]


@dataclass
class NodeEntitiesInfoJazzy(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: str
    node_name: str
    reader_gid_seq: sequence[GidJazzy]
    writer_gid_seq: sequence[GidJazzy]


@dataclass
class ParticipantEntitiesInfoJazzy(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    gid: GidJazzy
    node_entities_info_seq: sequence[NodeEntitiesInfoJazzy]


@dataclass
class GidHumble(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: array[uint8, 24]


@dataclass
class NodeEntitiesInfoHumble(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: str
    node_name: str
    reader_gid_seq: sequence[GidHumble]
    writer_gid_seq: sequence[GidHumble]


@dataclass
class ParticipantEntitiesInfoHumble(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    gid: GidHumble
    node_entities_info_seq: sequence[NodeEntitiesInfoHumble]


# rcl_interfaces services. rmw_cyclonedds_cpp puts a request header (the last 8 bytes of the
# client's GUID, a 64-bit sequence number) ahead of each request and reply: here as two fields.
@dataclass
class ParameterValue(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterValue_"):
    type: uint8
    bool_value: bool
    integer_value: int64
    double_value: float64
    string_value: str
    byte_array_value: sequence[uint8]
    bool_array_value: sequence[bool]
    integer_array_value: sequence[int64]
    double_array_value: sequence[float64]
    string_array_value: sequence[str]


def pvalue(kind, **kw):
    v = ParameterValue(kind, False, 0, 0.0, "", [], [], [], [], [])
    for k, x in kw.items():
        setattr(v, k, x)
    return v


@dataclass
class Parameter(IdlStruct, typename="rcl_interfaces::msg::dds_::Parameter_"):
    name: str
    value: ParameterValue


@dataclass
class SetParametersResult(IdlStruct, typename="rcl_interfaces::msg::dds_::SetParametersResult_"):
    successful: bool
    reason: str


@dataclass
class ListParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Request_"):
    client: array[uint8, 8]
    seq: int64
    prefixes: sequence[str]
    depth: uint64


@dataclass
class ListParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::ListParameters_Response_"):
    client: array[uint8, 8]
    seq: int64
    names: sequence[str]
    prefixes: sequence[str]


@dataclass
class GetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    client: array[uint8, 8]
    seq: int64
    names: sequence[str]


@dataclass
class GetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Response_"):
    client: array[uint8, 8]
    seq: int64
    values: sequence[ParameterValue]


@dataclass
class GetParameterTypesRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameterTypes_Request_"):
    client: array[uint8, 8]
    seq: int64
    names: sequence[str]


@dataclass
class GetParameterTypesResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameterTypes_Response_"):
    client: array[uint8, 8]
    seq: int64
    types: sequence[uint8]


@dataclass
class SetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Request_"):
    client: array[uint8, 8]
    seq: int64
    parameters: sequence[Parameter]


@dataclass
class SetParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::SetParameters_Response_"):
    client: array[uint8, 8]
    seq: int64
    results: sequence[SetParametersResult]


@dataclass
class HugeGetParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::GetParameters_Request_"):
    client: array[uint8, 8]
    seq: int64
    claimed_names: uint32
    tail: array[uint8, 8]


@dataclass
class FloatingPointRange(IdlStruct, typename="rcl_interfaces::msg::dds_::FloatingPointRange_"):
    from_value: float64
    to_value: float64
    step: float64


@dataclass
class IntegerRange(IdlStruct, typename="rcl_interfaces::msg::dds_::IntegerRange_"):
    from_value: int64
    to_value: int64
    step: uint64


@dataclass
class ParameterDescriptor(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterDescriptor_"):
    name: str
    type: uint8
    description: str
    additional_constraints: str
    read_only: bool
    dynamic_typing: bool
    floating_point_range: sequence[FloatingPointRange, 1]
    integer_range: sequence[IntegerRange, 1]


@dataclass
class DescribeParametersRequest(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Request_"):
    client: array[uint8, 8]
    seq: int64
    names: sequence[str]


@dataclass
class DescribeParametersResponse(IdlStruct, typename="rcl_interfaces::srv::dds_::DescribeParameters_Response_"):
    client: array[uint8, 8]
    seq: int64
    descriptors: sequence[ParameterDescriptor]


@dataclass
class SetParametersAtomicallyRequest(IdlStruct,
                                     typename="rcl_interfaces::srv::dds_::SetParametersAtomically_Request_"):
    client: array[uint8, 8]
    seq: int64
    parameters: sequence[Parameter]


@dataclass
class SetParametersAtomicallyResponse(IdlStruct,
                                      typename="rcl_interfaces::srv::dds_::SetParametersAtomically_Response_"):
    client: array[uint8, 8]
    seq: int64
    result: SetParametersResult


@dataclass
class ParameterEvent(IdlStruct, typename="rcl_interfaces::msg::dds_::ParameterEvent_"):
    stamp: Time
    node: str
    new_parameters: sequence[Parameter]
    changed_parameters: sequence[Parameter]
    deleted_parameters: sequence[Parameter]


P_BOOL, P_INTEGER, P_DOUBLE, P_STRING = 1, 2, 3, 4
CLIENT = [0x67, 0x74, 0x64, 0x74, 0x65, 0x73, 0x74, 0x31]


class ParamClient:
    SERVICES = {
        "list_parameters": (ListParametersRequest, ListParametersResponse),
        "get_parameters": (GetParametersRequest, GetParametersResponse),
        "get_parameter_types": (GetParameterTypesRequest, GetParameterTypesResponse),
        "set_parameters": (SetParametersRequest, SetParametersResponse),
        "describe_parameters": (DescribeParametersRequest, DescribeParametersResponse),
        "set_parameters_atomically": (SetParametersAtomicallyRequest, SetParametersAtomicallyResponse),
    }

    def __init__(self, dp, node_fqn):
        qos = Qos(Policy.Reliability.Reliable(1_000_000_000), Policy.History.KeepLast(10))
        self.ends = {}
        for srv, (rq, rr) in self.SERVICES.items():
            self.ends[srv] = (DataWriter(dp, Topic(dp, f"rq{node_fqn}/{srv}Request", rq), qos=qos),
                              DataReader(dp, Topic(dp, f"rr{node_fqn}/{srv}Reply", rr), qos=qos), rq)
        self.seq = 0

    def wait_matched(self, node, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            check(node.poll() is None, f"gtd node exited early with {node.returncode}")
            if all(w.get_publication_matched_status().current_count >= 1
                   and r.get_subscription_matched_status().current_count >= 1
                   for w, r, _ in self.ends.values()):
                return
            time.sleep(0.1)
        raise Failure(f"parameter services not matched within {timeout} s")

    def call(self, srv, node, *args, timeout=10, raw=None):
        w, r, rq = self.ends[srv]
        self.seq += 1
        if raw is None:
            w.write(rq(CLIENT, self.seq, *args))
        else:
            write(w, raw(self.seq))
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for s in r.take(N=10):
                if isinstance(s, IdlStruct) and s.seq == self.seq:
                    check(list(s.client) == CLIENT, f"{srv}: reply header {list(s.client)} is not the request's")
                    return s
            check(node.poll() is None, f"gtd node exited with {node.returncode} during {srv}")
            time.sleep(0.02)
        return None


def check_parameters(peer, node, gtd, preset, frame_id, xyz, ref_targets, timeout):
    """8: list / get / types / set (valid, invalid, hostile) from Cyclone."""
    c = ParamClient(peer.dp, "/gtd")
    events = DataReader(peer.dp, Topic(peer.dp, "rt/parameter_events", ParameterEvent),
                        qos=Qos(Policy.Reliability.Reliable(1_000_000_000), Policy.History.KeepLast(1000)))
    c.wait_matched(node, 30)
    end = time.monotonic() + 30
    while events.get_subscription_matched_status().current_count < 1 and time.monotonic() < end:
        time.sleep(0.05)
    check(events.get_subscription_matched_status().current_count >= 1, "rt/parameter_events: no writer matched")
    keys = subprocess.run([gtd, "config", "--preset", preset], capture_output=True, text=True, check=True).stdout
    config_keys = set()
    section = ""
    for line in keys.splitlines():
        line = line.strip()
        if line.startswith("["):
            section = line.strip("[]") + "."
        elif "=" in line and not line.startswith("#"):
            config_keys.add(section + line.split("=")[0].strip())
    names = c.call("list_parameters", node, [], 0)
    check(names is not None, "list_parameters: no reply")
    check(set(names.names) == config_keys,
          f"list_parameters: {sorted(set(names.names) ^ config_keys)} differ from `gtd config`'s keys")
    got = c.call("get_parameters", node, ["matching.graspability_threshold", "matching.tsv", "method", "no.such"])
    v = got.values
    check([x.type for x in v] == [P_DOUBLE, P_INTEGER, P_STRING, 0]
          and v[0].double_value == 0.8 and v[1].integer_value == 120 and v[2].string_value == "gtd",
          f"get_parameters: {v}")
    d = c.call("describe_parameters", node, ["preset", "grid.voxel_size", "matching.graspability_threshold",
                                             "matching.tsv", "matching.ground_threshold"]).descriptors
    check(len(d) == 5 and d[0].read_only and not d[1].read_only and d[1].type == P_DOUBLE
          and d[1].name == "grid.voxel_size" and d[1].description,
          f"describe_parameters: {d}")
    # Ranges: what a config accepts, closed (an open `> 0` as the smallest positive double), step 0.
    ranges = [([(r.from_value, r.to_value, r.step) for r in x.floating_point_range],
               [(r.from_value, r.to_value, r.step) for r in x.integer_range]) for x in d]
    check(ranges[0] == ([], []), f"describe_parameters: preset has a range: {ranges[0]}")
    check(ranges[1] == ([(5e-324, sys.float_info.max, 0.0)], []) and "> 0" in d[1].additional_constraints,
          f"describe_parameters: grid.voxel_size range {ranges[1]}, constraints {d[1].additional_constraints!r}")
    check(ranges[2] == ([(0.0, 1.0, 0.0)], []),
          f"describe_parameters: matching.graspability_threshold range {ranges[2]}")
    check(ranges[3] == ([], [(0, 2**32 - 1, 0)]), f"describe_parameters: matching.tsv range {ranges[3]}")
    check(ranges[4] == ([], []) and "finite" in d[4].additional_constraints,
          f"describe_parameters: matching.ground_threshold (no bound) has {ranges[4]}")
    types = c.call("get_parameter_types", node, ["curvature.enabled", "orientation.up"]).types
    check(list(types) == [P_BOOL, 8], f"get_parameter_types: {list(types)}")
    log(f"list_parameters: {len(names.names)} names = `gtd config`'s keys; get_parameters / "
        f"get_parameter_types typed (threshold 0.8 double, tsv 120 integer); describe_parameters: "
        f"preset read-only, grid.voxel_size double ({d[1].description!r}); ranges: graspability_threshold "
        f"[0, 1], voxel_size [5e-324, max double] ({d[1].additional_constraints!r}), tsv [0, 2^32 - 1], "
        f"ground_threshold none")

    def set_(name, value):
        r = c.call("set_parameters", node, [Parameter(name, value)])
        check(r is not None and len(r.results) == 1, f"set_parameters {name}: {r}")
        return r.results[0]

    bad = set_("grid.voxel_size", pvalue(P_DOUBLE, double_value=-0.01))
    check(not bad.successful and "voxel_size" in bad.reason, f"invalid voxel size accepted or unexplained: {bad}")
    unknown = set_("no.such", pvalue(P_DOUBLE, double_value=1.0))
    check(not unknown.successful and "not declared" in unknown.reason, f"unknown name: {unknown}")
    wrong = set_("matching.tsv", pvalue(P_STRING, string_value="many"))
    check(not wrong.successful and "type" in wrong.reason, f"wrong type: {wrong}")
    ro = set_("preset", pvalue(P_STRING, string_value="scenario1"))
    check(not ro.successful and "read-only" in ro.reason, f"preset: {ro}")
    # Outside a declared range: refused before anything is applied, the reason naming the
    # parameter and the range (as rclcpp checks ranges).
    high = set_("matching.graspability_threshold", pvalue(P_DOUBLE, double_value=1.5))
    check(not high.successful and "matching.graspability_threshold" in high.reason and "[0, 1]" in high.reason,
          f"graspability_threshold 1.5 (outside [0, 1]): {high}")
    low = set_("matching.tsv", pvalue(P_INTEGER, integer_value=-1))
    check(not low.successful and "matching.tsv" in low.reason and "[0, 4294967295]" in low.reason,
          f"tsv -1 (outside [0, 4294967295]): {low}")
    kept = c.call("get_parameters", node, ["matching.graspability_threshold", "matching.tsv"]).values
    check((kept[0].double_value, kept[1].integer_value) == (0.8, 120),
          f"after the sets outside the ranges: {kept}")
    # A request claiming 2^31 names in a few bytes (a type of that name with this layout, from a
    # participant of its own): no reply, and the node keeps running.
    hostile_dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    hw = DataWriter(hostile_dp, Topic(hostile_dp, "rq/gtd/get_parametersRequest", HugeGetParametersRequest),
                    qos=Qos(Policy.Reliability.Reliable(1_000_000_000), Policy.History.KeepLast(10)))
    end = time.monotonic() + 30
    while hw.get_publication_matched_status().current_count < 1 and time.monotonic() < end:
        time.sleep(0.05)
    c.seq += 1
    hw.write(HugeGetParametersRequest(CLIENT, c.seq, 2**31, [0] * 8))
    huge = c.call("get_parameters", node, ["grid.voxel_size"])
    check(huge is not None and huge.seq == c.seq, "no reply after the huge request")
    _, r, _ = c.ends["get_parameters"]
    check(not any(isinstance(x, IdlStruct) and x.seq == c.seq - 1 for x in r.take(N=10)),
          "the huge request was answered")
    still = c.call("get_parameters", node, ["grid.voxel_size"])
    check(still is not None and still.values[0].double_value == 0.01,
          f"after the refused sets grid.voxel_size is {still}")
    log(f"refused with reasons: voxel_size -0.01 ({bad.reason!r}); unknown ({unknown.reason!r}); "
        f"wrong type ({wrong.reason!r}); preset read-only; outside a range ({high.reason!r}; "
        f"{low.reason!r}), nothing applied; a request claiming 2^31 names "
        f"unanswered; the node still answers")

    atomic = c.call("set_parameters_atomically", node,
                    [Parameter("matching.tsv", pvalue(P_INTEGER, integer_value=100)),
                     Parameter("grid.voxel_size", pvalue(P_DOUBLE, double_value=0.0))]).result
    tsv = c.call("get_parameters", node, ["matching.tsv"]).values[0].integer_value
    check(not atomic.successful and "voxel_size" in atomic.reason and tsv == 120,
          f"set_parameters_atomically with one invalid value: {atomic}, tsv now {tsv}")
    log(f"set_parameters_atomically (tsv 100, voxel_size 0): refused as a whole ({atomic.reason!r}), tsv still 120")
    ok = set_("matching.graspability_threshold", pvalue(P_DOUBLE, double_value=0.95))
    check(ok.successful, f"valid set refused: {ok}")
    now = c.call("get_parameters", node, ["matching.graspability_threshold"]).values[0].double_value
    check(now == 0.95, f"graspability_threshold reads {now} after the set")
    seen = []
    end = time.monotonic() + 10
    while time.monotonic() < end:
        seen += [e for e in events.take(N=100) if isinstance(e, IdlStruct)]
        changed = [p for e in seen for p in e.changed_parameters]
        if changed:
            break
        time.sleep(0.05)
    check(all(e.node == "/gtd" for e in seen), f"parameter_events from {[e.node for e in seen]}")
    check([(p.name, p.value.double_value) for p in changed] == [("matching.graspability_threshold", 0.95)],
          f"parameter_events: changed {changed} (only the accepted set may show)")
    log("parameter_events: the accepted set as changed_parameters of /gtd, nothing for the refused ones")
    for k in peer.got:
        peer.got[k].clear()
    peer.points.write(cloud_message(xyz, 300, 0, frame_id))
    peer.wait_for(lambda: any(stamp_of(x.header) == (300, 0) for x in peer.got["poses"]),
                  "the frame after the set", node, timeout)
    poses = next(x for x in peer.got["poses"] if stamp_of(x.header) == (300, 0)).poses
    check(len(poses) < len(ref_targets),
          f"graspability_threshold 0.95: {len(poses)} targets, as many as at 0.8 ({len(ref_targets)})")
    log(f"set matching.graspability_threshold 0.8 -> 0.95: the next frame has {len(poses)} targets "
        f"(was {len(ref_targets)})")


FLOAT32 = 7


class Failure(Exception):
    pass


def check(cond, message):
    if not cond:
        raise Failure(message)


def log(message):
    print(f"cyclone_peer: {message}", flush=True)


# --- input: the x y z of a PCD file (ascii, binary or binary_compressed) ---
def lzf_decompress(data, size):
    """LZF (liblzf's format, as PCL writes binary_compressed)."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        ctrl = data[i]
        i += 1
        if ctrl < 32:
            out += data[i:i + ctrl + 1]
            i += ctrl + 1
            continue
        length = ctrl >> 5
        if length == 7:
            length += data[i]
            i += 1
        ref = len(out) - ((ctrl & 0x1F) << 8) - data[i] - 1
        i += 1
        length += 2
        check(ref >= 0, "LZF back reference before the start")
        if ref + length <= len(out):
            out += out[ref:ref + length]
        else:
            for k in range(length):
                out.append(out[ref + k])
    check(len(out) == size, f"LZF: {len(out)} bytes, header says {size}")
    return bytes(out)


def read_pcd_xyz(path):
    with open(path, "rb") as f:
        header = {}
        while True:
            line = f.readline()
            check(line, f"{path}: PCD header ends before DATA")
            parts = line.decode("ascii", "replace").strip().split()
            if not parts or parts[0].startswith("#"):
                continue
            header[parts[0].upper()] = parts[1:]
            if parts[0].upper() == "DATA":
                break
        body = f.read()
    names, sizes, types = header["FIELDS"], header["SIZE"], header["TYPE"]
    counts = header.get("COUNT", ["1"] * len(names))
    n = int(header["POINTS"][0])
    kinds = {"F": "f", "I": "i", "U": "u"}
    dtype = np.dtype([
        (f"f{i}_{name}", f"<{kinds[t]}{s}", (int(c),)) if int(c) > 1 else (f"f{i}_{name}", f"<{kinds[t]}{s}")
        for i, (name, s, t, c) in enumerate(zip(names, sizes, types, counts))
    ])
    mode = header["DATA"][0]
    if mode == "binary":
        rows = np.frombuffer(body, dtype=dtype, count=n)
        col = lambda k: rows[f"f{names.index(k)}_{k}"].astype(np.float32)  # noqa: E731
        xyz = np.stack([col("x"), col("y"), col("z")], axis=1)
    elif mode == "binary_compressed":
        import struct
        csize, usize = struct.unpack_from("<II", body, 0)
        raw = lzf_decompress(body[8:8 + csize], usize)
        # Column-major: every point's first field, then the second, ...
        cols, off = {}, 0
        for name, sz, t, c in zip(names, sizes, types, counts):
            width = int(sz) * int(c)
            if name in ("x", "y", "z"):
                check(int(c) == 1, f"{path}: field {name} has count {c}")
                cols[name] = np.frombuffer(raw, dtype=f"<{kinds[t]}{sz}", count=n, offset=off).astype(np.float32)
            off += width * n
        xyz = np.stack([cols["x"], cols["y"], cols["z"]], axis=1)
    elif mode == "ascii":
        table = np.loadtxt(body.decode().splitlines(), ndmin=2)
        xyz = table[:, [names.index("x"), names.index("y"), names.index("z")]].astype(np.float32)
    else:
        raise Failure(f"{path}: DATA {mode} is not a PCD data mode")
    return xyz


def read_ply_column(path, column):
    """One column of a binary little-endian PLY vertex table as written by gtd."""
    with open(path, "rb") as f:
        props, n = [], None
        check(f.readline().strip() == b"ply", f"{path}: not a PLY file")
        while True:
            line = f.readline().decode("ascii").strip()
            if line.startswith("format"):
                check(line.split()[1] == "binary_little_endian", f"{path}: {line}")
            elif line.startswith("element vertex"):
                n = int(line.split()[2])
            elif line.startswith("element"):
                check(n is None or not props, f"{path}: a second element before vertex data")
            elif line.startswith("property"):
                p = line.split()
                props.append((p[2], p[1]))
            elif line == "end_header":
                break
        types = {"double": "<f8", "float": "<f4", "uchar": "u1", "int": "<i4", "uint": "<u4",
                 "char": "i1", "short": "<i2", "ushort": "<u2"}
        dtype = np.dtype([(name, types[t]) for name, t in props])
        rows = np.frombuffer(f.read(dtype.itemsize * n), dtype=dtype, count=n)
    return rows[column]


def cloud_message(xyz, sec, nanosec, frame_id, point_step=12):
    n = len(xyz)
    fields = [PointField("x", 0, FLOAT32, 1), PointField("y", 4, FLOAT32, 1), PointField("z", 8, FLOAT32, 1)]
    data = np.ascontiguousarray(xyz, dtype="<f4").tobytes()
    return PointCloud2(Header(Time(sec, nanosec), frame_id), 1, n, fields, False,
                       point_step, point_step * n, data, True)


def float32_field(msg, name):
    f = next((f for f in msg.fields if f.name == name), None)
    check(f is not None and f.datatype == FLOAT32, f"graspability map: no FLOAT32 field `{name}`")
    data = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    rows = data.reshape(msg.width * msg.height, msg.point_step)
    return rows[:, f.offset:f.offset + 4].copy().view("<f4").ravel()


def serialized(writer, sample):
    """`sample` serialized once as DataWriter.write does (pure-Python CDR of a large uint8
    sequence takes ~0.1 s, too slow to pace 10 Hz), or the sample itself as a fallback."""
    if ddspy_write is None:
        return sample
    ser = sample.serialize(use_version_2=writer._use_version_2)
    return ser.ljust((len(ser) + 3) & ~3, b"\0")


def write(writer, prepared):
    if isinstance(prepared, bytes):
        check(ddspy_write(writer._ref, prepared) >= 0, "writing a prepared sample failed")
    else:
        writer.write(prepared)


class Peer:
    def __init__(self, domain):
        self.dp = DomainParticipant(domain)
        best_effort = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5))
        reliable = Qos(Policy.Reliability.Reliable(1_000_000_000), Policy.History.KeepLast(100))
        self.points = DataWriter(self.dp, Topic(self.dp, "rt/points", PointCloud2), qos=reliable)
        self.readers = {
            "map": DataReader(self.dp, Topic(self.dp, "rt/gtd/graspability_map", PointCloud2), qos=reliable),
            "targets": DataReader(self.dp, Topic(self.dp, "rt/gtd/targets", MarkerArray), qos=reliable),
            "poses": DataReader(self.dp, Topic(self.dp, "rt/gtd/target_poses", PoseArray), qos=reliable),
            "tf": DataReader(self.dp, Topic(self.dp, "rt/tf", TFMessage), qos=reliable),
            "diagnostics": DataReader(self.dp, Topic(self.dp, "rt/diagnostics", DiagnosticArray),
                                      qos=best_effort),
        }
        self.got = {k: [] for k in self.readers}

    def wait_matched(self, node, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            check(node.poll() is None, f"gtd node exited early with {node.returncode}")
            writers_ok = self.points.get_publication_matched_status().current_count >= 1
            readers_ok = all(r.get_subscription_matched_status().current_count >= 1
                             for r in self.readers.values())
            if writers_ok and readers_ok:
                return
            time.sleep(0.1)
        raise Failure(f"no discovery with gtd node within {timeout} s (Cyclone on lo, unicast peers)")

    def drain(self):
        for k, r in self.readers.items():
            for s in r.take(N=100):
                if isinstance(s, IdlStruct):
                    self.got[k].append(s)

    def wait_for(self, pred, what, node, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.drain()
            if pred():
                return
            check(node.poll() is None, f"gtd node exited early with {node.returncode} while waiting for {what}")
            time.sleep(0.02)
        raise Failure(f"timed out after {timeout} s waiting for {what}")


def check_graph(dp, info_type, gid_size, node, name, namespace, timeout=30):
    """7: the node's `ros_discovery_info` against what Cyclone discovered of its endpoints."""
    # rmw's QoS; a reader created now, after the node published: transient local must deliver.
    qos = Qos(Policy.Reliability.Reliable(1_000_000_000), Policy.Durability.TransientLocal,
              Policy.History.KeepLast(1))
    reader = DataReader(dp, Topic(dp, "ros_discovery_info", info_type), qos=qos)
    pubs = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    subs = BuiltinDataReader(dp, BuiltinTopicDcpsSubscription)
    endpoints = {}
    info = None
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        check(node.poll() is None, f"gtd node exited early with {node.returncode}")
        for s in reader.take(N=100):
            if isinstance(s, IdlStruct) and any(n.node_name == name for n in s.node_entities_info_seq):
                info = s
        for r, kind in ((pubs, "writer"), (subs, "reader")):
            for e in r.take(N=1000):
                if hasattr(e, "topic_name"):
                    endpoints[e.key.bytes] = (kind, e.topic_name, e.participant_key.bytes)
        if info is not None:
            gid = bytes(info.gid.data)
            ours = {k: v for k, v in endpoints.items() if v[2] == gid[:16]}
            if sum(1 for v in ours.values() if v[1] != "ros_discovery_info") >= 6:
                break
        time.sleep(0.1)
    check(info is not None, f"no ParticipantEntitiesInfo naming node `{name}` on ros_discovery_info "
          f"within {timeout} s")
    gid = bytes(info.gid.data)
    check(len(gid) == gid_size and gid[16:] == bytes(gid_size - 16),
          f"participant gid {gid.hex()}: not a GUID padded to {gid_size} bytes")
    check(gid[12:16] == bytes([0, 0, 1, 0xC1]), f"participant gid {gid.hex()}: not a participant GUID")
    check(len(info.node_entities_info_seq) == 1, f"{len(info.node_entities_info_seq)} nodes announced")
    n = info.node_entities_info_seq[0]
    check((n.node_namespace, n.node_name) == (namespace, name),
          f"announced node {n.node_namespace!r} {n.node_name!r}, started as {namespace!r} {name!r}")
    ours = {k: v for k, v in endpoints.items() if v[2] == gid[:16] and v[1] != "ros_discovery_info"}
    for kind, seq in (("reader", n.reader_gid_seq), ("writer", n.writer_gid_seq)):
        gids = [bytes(g.data) for g in seq]
        check(all(len(g) == gid_size and g[16:] == bytes(gid_size - 16) for g in gids),
              f"{kind} gids not GUIDs padded to {gid_size} bytes: {[g.hex() for g in gids]}")
        announced = {g[:16] for g in gids}
        discovered = {k for k, v in ours.items() if v[0] == kind}
        check(announced == discovered and len(gids) == len(announced),
              f"{kind} gids {sorted(g.hex() for g in announced)} are not the node's {kind}s Cyclone "
              f"discovered: {sorted((ours[k][1], k.hex()) for k in discovered)}")
    topics = sorted(ours[g[:16]][1] for g in (bytes(x.data) for x in n.writer_gid_seq))
    log(f"ros_discovery_info ({gid_size}-byte gids): node {namespace.rstrip('/')}/{name}, "
        f"{len(n.reader_gid_seq)} reader(s), {len(n.writer_gid_seq)} writer(s) = Cyclone's "
        f"discovery ({', '.join(topics)})")


def stamp_of(header):
    return (header.stamp.sec, header.stamp.nanosec)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--gtd", required=True)
    ap.add_argument("--cloud", required=True)
    ap.add_argument("--preset", required=True)
    ap.add_argument("--work", required=True)
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--rate", type=float, default=10.0)
    ap.add_argument("--timeout", type=float, default=300.0)
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    frame_id = "lidar_link"

    # The file-based reference run.
    ref_dir = os.path.join(a.work, "file-run")
    subprocess.run([a.gtd, "detect", a.cloud, "--preset", a.preset, "-o", ref_dir, "-q"], check=True)
    ref_values = read_ply_column(os.path.join(ref_dir, "graspability_map.ply"), "graspability")
    import json
    with open(os.path.join(ref_dir, "targets.json")) as f:
        ref_targets = json.load(f)
    ref_targets = ref_targets["targets"] if isinstance(ref_targets, dict) else ref_targets
    log(f"file run: {len(ref_values)} map voxels, {len(ref_targets)} targets")

    xyz = read_pcd_xyz(a.cloud)
    log(f"{a.cloud}: {len(xyz)} points, PointCloud2 of {xyz.nbytes} data bytes")

    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_LOCALHOST_ONLY="1")
    node_log_path = os.path.join(a.work, "node.log")
    node_log = open(node_log_path, "w")
    node = subprocess.Popen([a.gtd, "node", "--preset", a.preset, "--input", "/points", "--reliable"],
                            stdout=node_log, stderr=subprocess.STDOUT, env=env)
    try:
        peer = Peer(domain)
        peer.wait_matched(node, 60)
        log("discovered gtd node: 1 writer and 5 readers matched")
        check_graph(peer.dp, ParticipantEntitiesInfoJazzy, 16, node, "gtd", "/")

        # 1 + 2: one frame, compared with the file run.
        peer.points.write(cloud_message(xyz, 7, 123456789, frame_id))
        peer.wait_for(lambda: all(peer.got[k] for k in ("map", "targets", "poses", "tf")),
                      "the outputs of the first frame", node, a.timeout)
        m = peer.got["map"][0]
        got_values = float32_field(m, "graspability")
        check(Counter(got_values.tolist()) == Counter(ref_values.astype(np.float32).tolist()),
              f"graspability values differ from the file run: {len(got_values)} received, "
              f"{len(ref_values)} in graspability_map.ply")
        log(f"graspability map: {len(got_values)} values, same multiset as the file run")
        for k in ("map", "poses"):
            h = peer.got[k][0].header
            check(stamp_of(h) == (7, 123456789) and h.frame_id == frame_id,
                  f"{k}: header {h} is not the input's")
        markers = peer.got["targets"][0].markers
        check(markers and markers[0].action == 3, "targets: the first marker is not DELETEALL")
        check(all(stamp_of(mk.header) == (7, 123456789) and mk.header.frame_id == frame_id for mk in markers),
              "targets: a marker header is not the input's")
        check(ref_targets, "the file run found no targets: pick a cloud with targets")
        check(len(markers) == 1 + 3 * len(ref_targets),
              f"targets: {len(markers)} markers for {len(ref_targets)} targets")
        poses = peer.got["poses"][0].poses
        check(len(poses) == len(ref_targets), f"poses: {len(poses)} for {len(ref_targets)} targets")
        for p, t in zip(poses, ref_targets):
            # targets.json's grasp pose (method gtd; the MCAP's too), else the best voxel.
            want = t["pose"]["input"]["position"] if "pose" in t else t["input"]["best"]
            check(np.allclose([p.position.x, p.position.y, p.position.z], [want["x"], want["y"], want["z"]],
                              atol=1e-9), f"pose {p.position} is not target {t['rank']}'s pose in targets.json {want}")
            if "pose" in t:
                # The pose's z axis is the grasp pose's approach (out of the surface).
                approach = t["pose"]["input"]["approach"]
                q = p.orientation
                z = [2 * (q.x * q.z + q.w * q.y), 2 * (q.y * q.z - q.w * q.x), 1 - 2 * (q.x * q.x + q.y * q.y)]
                check(np.allclose(z, [approach["x"], approach["y"], approach["z"]], atol=1e-9),
                      f"pose {p.orientation}: z axis {z} is not target {t['rank']}'s approach {approach}")
        tf = peer.got["tf"][0].transforms
        check(len(tf) == 1 and tf[0].header.frame_id == frame_id and tf[0].child_frame_id == "gtd_terrain"
              and stamp_of(tf[0].header) == (7, 123456789), f"tf: {tf}")
        log(f"stamps and frame_id preserved; {len(markers)} markers, {len(poses)} poses, TF {frame_id} -> gtd_terrain")

        # 3: a malformed message, then 4: 20 frames at 10 Hz.
        bad = cloud_message(xyz[:100], 8, 0, frame_id, point_step=2)
        bad.row_step = 12 * 100  # the data is really 12-byte points: only point_step lies
        peer.points.write(bad)
        for k in peer.got:
            peer.got[k].clear()
        period = 1.0 / a.rate
        burst = [serialized(peer.points, cloud_message(xyz, 100 + i, 0, frame_id)) for i in range(a.frames)]
        start = time.monotonic()
        for i, prepared in enumerate(burst):
            while time.monotonic() < start + i * period:
                time.sleep(0.001)
            write(peer.points, prepared)
        sent_s = time.monotonic() - start
        log(f"sent {a.frames} frames in {sent_s:.2f} s")
        last = (100 + a.frames - 1, 0)
        peer.wait_for(lambda: any(stamp_of(x.header) == last for x in peer.got["map"]),
                      "the outputs of the last frame", node, a.timeout)
        want_received = 1 + 1 + a.frames

        def diag_values():
            for d in reversed(peer.got["diagnostics"]):
                for s in d.status:
                    return {kv.key: kv.value for kv in s.values}
            return {}

        def settled():
            v = diag_values()
            return (v and int(v["frames_received"]) == want_received
                    and int(v["frames_processed"]) + int(v["frames_dropped"]) == want_received - 1)

        peer.wait_for(settled, "diagnostics accounting for every frame", node, 30)
        v = diag_values()
        stamps = [stamp_of(x.header) for x in peer.got["map"]]
        check(all(a_ < b for a_, b in zip(stamps, stamps[1:])), f"map stamps go back: {stamps}")
        check(all(s[0] >= 100 for s in stamps), f"a map of the malformed or an old frame: {stamps}")
        check(int(v["messages_malformed"]) == 1, f"diagnostics: {v}")
        for k in ("targets", "poses", "tf"):
            check(len(peer.got[k]) == len(stamps), f"{k}: {len(peer.got[k])} messages for {len(stamps)} maps")
        processed_burst = len(stamps)
        dropped = int(v["frames_dropped"])
        log(f"burst: {a.frames} sent, {processed_burst} processed, {dropped} dropped for a newer frame, "
            f"latency mean {v['latency_mean_ms']} ms, max {v['latency_max_ms']} ms, "
            f"detect {v['detect_last_ms']} ms")
        check_parameters(peer, node, a.gtd, a.preset, frame_id, xyz, ref_targets, a.timeout)
        processed_burst += 1
    except Failure as e:
        node.send_signal(signal.SIGINT)
        node.wait(30)
        node_log.close()
        sys.stdout.write(open(node_log_path).read())
        log(f"FAILED: {e}")
        return 1
    finally:
        if node.poll() is None:
            node.send_signal(signal.SIGINT)

    # 5: clean shutdown.
    try:
        rc = node.wait(60)
    except subprocess.TimeoutExpired:
        node.kill()
        log("FAILED: gtd node did not stop within 60 s of SIGINT")
        return 1
    node_log.close()
    text = open(node_log_path).read()
    try:
        check(rc == 0, f"gtd node exited with {rc} on SIGINT")
        bad_lines = [ln for ln in text.splitlines() if "skipped a malformed message: /points" in ln]
        bad_requests = [ln for ln in text.splitlines() if "skipped a malformed message: /gtd/get_parameters" in ln]
        check(len(bad_requests) == 1, f"the huge request is not logged once: {bad_requests}")
        check(len(bad_lines) == 1 and "point_step" in bad_lines[0] and "message 1" in bad_lines[0],
              f"the malformed message is not logged once with its field: {bad_lines}")
        lat = [float(x) for x in re.findall(r"latency ([0-9.]+) ms", text)]
        check(len(lat) == 1 + processed_burst, f"{len(lat)} latency lines for {1 + processed_burst} frames")
        log("latency per processed frame [ms]: " + " ".join(f"{x:.1f}" for x in lat))
        log(f"node log: {bad_lines[0].strip()}")
        log(f"node log: {bad_requests[0].strip()}")
    except Failure as e:
        sys.stdout.write(text)
        log(f"FAILED: {e}")
        return 1
    # 6: default (best-effort) input QoS, SIGTERM.
    params_file = os.path.join(a.work, "params.yaml")
    with open(params_file, "w") as f:
        f.write("/**:\n  ros__parameters:\n    matching:\n      graspability_threshold: 0.9\n"
                "      tsv: 100\n")
    node = subprocess.Popen([a.gtd, "node", "--preset", a.preset, "-q", "--ros-distro", "humble",
                             "--params-file", params_file],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    try:
        peer.points = DataWriter(peer.dp, Topic(peer.dp, "rt/points", PointCloud2),
                                 qos=Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(1)))
        for k in peer.got:
            peer.got[k].clear()
        peer.wait_matched(node, 60)
        # A participant of its own: its `rmw_dds_common` types are Humble's.
        check_graph(DomainParticipant(domain), ParticipantEntitiesInfoHumble, 24, node, "gtd", "/")
        c = ParamClient(peer.dp, "/gtd")
        c.wait_matched(node, 30)
        v = c.call("get_parameters", node, ["matching.graspability_threshold", "matching.tsv"]).values
        check((v[0].double_value, v[1].integer_value) == (0.9, 100), f"--params-file: {v}")
        log("--params-file (/**: ros__parameters:): graspability_threshold 0.9, tsv 100 in effect")
        # Best effort may lose a fragment of a large sample: resend until a map comes back.
        sent = 0
        end = time.monotonic() + a.timeout
        while not peer.got["map"] and time.monotonic() < end:
            if sent < 5:
                peer.points.write(cloud_message(xyz, 200 + sent, 0, frame_id))
                sent += 1
            peer.wait_for(lambda: True, "", node, 1)
            time.sleep(1.0)
        check(peer.got["map"], "best effort: no map came back")
        stamps = [stamp_of(m.header) for m in peer.got["map"]]
        check(all(200 <= s[0] < 200 + sent for s in stamps), f"best effort: stamps {stamps}")
        node.send_signal(signal.SIGTERM)
        rc = node.wait(60)
        check(rc == 0, f"gtd node exited with {rc} on SIGTERM")
        log(f"best-effort input: {sent} sent, maps of {stamps} received; SIGTERM: exit 0")
    except (Failure, subprocess.TimeoutExpired) as e:
        log(f"FAILED: {e}")
        return 1
    finally:
        if node.poll() is None:
            node.kill()
    log("passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
