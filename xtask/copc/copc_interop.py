"""The independent side of `cargo xtask copc` (docs/METHOD.md "Tiles", "COPC").

write POINTS.bin SCALE CAP OUT.copc.laz OUT.laz
    POINTS.bin: float64 little-endian x y z per point. Builds an octree (each point in the
    first node on its path from the root with fewer than CAP points, deepest level 10),
    writes it as COPC 1.0 with copclib (point format 6, one LAZ chunk per node), then reads
    that file back with laspy as plain LAZ and writes the same integers, scale, offset and
    order as a plain LAZ 1.4 file without COPC records (laspy + lazrs).

query OUT.copc.laz BOXES.json OUT.json
    BOXES.json: a list of [xmin, ymin, xmax, ymax] in the file's integer units. For each box:
    the keys of the nodes copclib selects (FileReader.GetNodesIntersectBox, every level) and
    the integer X Y Z of the points laspy's CopcReader.query returns for that 2-D box.
"""

import json
import sys

import copclib
import laspy
import numpy as np

MAX_LEVEL = 10

RECORD = np.dtype(
    [
        ("X", "<i4"),
        ("Y", "<i4"),
        ("Z", "<i4"),
        ("intensity", "<u2"),
        ("returns", "u1"),
        ("flags", "u1"),
        ("classification", "u1"),
        ("user_data", "u1"),
        ("scan_angle", "<i2"),
        ("point_source_id", "<u2"),
        ("gps_time", "<f8"),
    ]
)


def write(points_bin, scale, cap, copc_path, laz_path):
    xyz = np.fromfile(points_bin, dtype="<f8").reshape(-1, 3)
    offset = xyz.min(axis=0)
    ints = np.round((xyz - offset) / scale).astype(np.int64)
    values = ints * scale + offset
    # The root cube anchored at the points' minimum, its side their largest extent: the COPC
    # spec's cube (info VLR: centre ± half size) is then also the one copclib derives from
    # the header's bounds (Box(key, header): header min + key · span / 2^level).
    vmin, vmax = values.min(axis=0), values.max(axis=0)
    half = float((vmax - vmin).max() / 2)
    center = vmin + half
    cube_min = vmin
    # Octree: per level, the first `cap` remaining points of each cell (input order) stay.
    level_of = np.full(len(xyz), -1)
    cell_of = np.zeros((len(xyz), 3), dtype=np.int64)
    remaining = np.arange(len(xyz))
    for level in range(MAX_LEVEL + 1):
        cells = 1 << level
        side = 2 * half / cells
        c = np.clip(np.floor((values[remaining] - cube_min) / side).astype(np.int64), 0, cells - 1)
        if level == MAX_LEVEL:
            keep = np.ones(len(remaining), dtype=bool)
        else:
            flat = (c[:, 0] * cells + c[:, 1]) * cells + c[:, 2]
            order = np.argsort(flat, kind="stable")
            sorted_flat = flat[order]
            starts = np.searchsorted(sorted_flat, sorted_flat, side="left")
            rank = np.empty(len(remaining), dtype=np.int64)
            rank[order] = np.arange(len(remaining)) - starts
            keep = rank < cap
        level_of[remaining[keep]] = level
        cell_of[remaining[keep]] = c[keep]
        remaining = remaining[~keep]
        if len(remaining) == 0:
            break
    cfg = copclib.CopcConfigWriter(
        6, copclib.Vector3(scale, scale, scale), copclib.Vector3(*offset)
    )
    writer = copclib.FileWriter(copc_path, cfg)
    header = writer.copc_config.las_header
    info = writer.copc_config.copc_info
    info.center_x, info.center_y, info.center_z = (float(v) for v in center)
    info.halfsize = half
    info.spacing = 2 * half / 64
    keys = np.column_stack([level_of, cell_of])
    node_keys, inverse = np.unique(keys, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    order = np.argsort(inverse, kind="stable")
    bounds = np.searchsorted(inverse[order], np.arange(len(node_keys) + 1))
    for k, key in enumerate(node_keys):
        members = order[bounds[k] : bounds[k + 1]]
        rec = np.zeros(len(members), dtype=RECORD)
        rec["X"], rec["Y"], rec["Z"] = (ints[members, a] for a in range(3))
        rec["returns"] = 0x11
        data = copclib.VectorChar(np.frombuffer(rec.tobytes(), dtype=np.int8))
        writer.AddNode(copclib.VoxelKey(*(int(v) for v in key)), data)
    header.min = copclib.Vector3(*(float(v) for v in values.min(axis=0)))
    header.max = copclib.Vector3(*(float(v) for v in values.max(axis=0)))
    writer.Close()
    # The same points, in the COPC file's order, as plain LAZ.
    copc = laspy.read(copc_path)
    plain = laspy.LasHeader(point_format=6, version="1.4")
    plain.offsets = copc.header.offsets
    plain.scales = copc.header.scales
    out = laspy.LasData(plain)
    out.X, out.Y, out.Z = copc.X, copc.Y, copc.Z
    out.return_number = np.ones(len(copc.X), dtype=np.uint8)
    out.number_of_returns = np.ones(len(copc.X), dtype=np.uint8)
    out.write(laz_path)
    print(f"copc_interop: {len(xyz)} points in {len(node_keys)} nodes, {copc_path}, {laz_path}")


def query(copc_path, boxes_json, out_json):
    boxes = json.load(open(boxes_json))
    reader = copclib.FileReader(copc_path)
    header = reader.copc_config.las_header
    scale, offset = header.scale, header.offset
    results = []
    with laspy.CopcReader.open(copc_path) as lr:
        for b in boxes:
            x0, y0 = b[0] * scale.x + offset.x, b[1] * scale.y + offset.y
            x1, y1 = b[2] * scale.x + offset.x, b[3] * scale.y + offset.y
            big = 1e300
            nodes = reader.GetNodesIntersectBox(copclib.Box(x0, y0, -big, x1, y1, big))
            keys = sorted([n.key.d, n.key.x, n.key.y, n.key.z] for n in nodes)
            pts = lr.query(bounds=laspy.copc.Bounds(mins=np.array([x0, y0]), maxs=np.array([x1, y1])))
            xyz = np.column_stack([pts.X, pts.Y, pts.Z]).astype(np.int64)
            results.append({"nodes": keys, "points": sorted(xyz.tolist())})
    json.dump(results, open(out_json, "w"))
    print(f"copc_interop: {len(boxes)} boxes queried")


if __name__ == "__main__":
    if sys.argv[1] == "write":
        write(sys.argv[2], float(sys.argv[3]), int(sys.argv[4]), sys.argv[5], sys.argv[6])
    elif sys.argv[1] == "query":
        query(sys.argv[2], sys.argv[3], sys.argv[4])
    else:
        sys.exit(__doc__)
