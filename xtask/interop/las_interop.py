"""LAS and LAZ written by the independent Python `laspy` (LAZ through `lazrs`) in every point
format of LAS 1.2, 1.3 and 1.4, georeferenced (UTM-size offsets, 1 mm scale), some with extra
bytes, VLRs and EVLRs, and LAZ GPS times from two interleaved flight lines (sequence switches in
the GPS-time coder): `gtd detect` on each must give byte-identical outputs to `gtd detect` on
the same f64 points as an ASCII PCD (x = X·scale + offset, as the LAS specification defines).

usage: python las_interop.py GTD_BINARY WORK_DIR      (needs laspy, lazrs, numpy)
"""
import laspy
import numpy as np
from laspy.vlrs.vlrlist import VLRList

from interop_common import Interop, write_ascii_pcd

run = Interop('las interop')
pts = run.scene().astype(np.float64)
n = len(pts)
scale = np.array([0.001, 0.001, 0.001])
offset = np.array([512000.0, 5123000.0, 300.0])
ints = np.round((pts + np.array([512345.678, 5123456.789, 312.345]) - offset) / scale)
ints = ints.astype(np.int64)
xyz = ints * scale + offset
write_ascii_pcd('reference.pcd', xyz)
reference = run.detect('reference.pcd')
rng = np.random.default_rng(7)
for version, formats in (('1.2', range(4)), ('1.3', range(6)), ('1.4', range(11))):
    for fmt in formats:
        for compress in (False, True):
            if compress and fmt in (4, 5, 9, 10):
                continue  # lazrs writes no waveform formats
            extra = fmt in (3, 7)
            header = laspy.LasHeader(point_format=fmt, version=version)
            if extra:
                header.add_extra_dims([laspy.ExtraBytesParams('range', 'f8'),
                                       laspy.ExtraBytesParams('ring', 'u2')])
            header.scales, header.offsets = scale, offset
            las = laspy.LasData(header)
            las.X, las.Y, las.Z = ints[:, 0], ints[:, 1], ints[:, 2]
            las.intensity = rng.integers(0, 65535, n, dtype=np.uint16)
            names = las.point_format.dimension_names
            if 'gps_time' in names:
                i = np.arange(n)
                las.gps_time = np.where(i % 2 == 0, 1000.0 + i * 1e-5, 4.0e8 + i * 1e-5)
            if 'red' in names:
                las.red = rng.integers(0, 65535, n, dtype=np.uint16)
            if extra:
                las.range = rng.random(n)
                las.ring = rng.integers(0, 128, n, dtype=np.uint16)
                las.vlrs.append(laspy.VLR('gtd_test', 1, 'a VLR gtd ignores', b'\x01' * 100))
                if version == '1.4':
                    las.evlrs = VLRList([laspy.VLR('gtd_test', 2, 'an EVLR gtd ignores',
                                                   b'\x02' * 70000)])
            name = f"v{version}-f{fmt}{'-extra' if extra else ''}.{'laz' if compress else 'las'}"
            if compress:
                las.write(name, laz_backend=laspy.LazBackend.Lazrs)
            else:
                las.write(name)
            back = laspy.read(name)
            assert np.array_equal(np.stack([back.x, back.y, back.z], 1), xyz), name
            run.check(name, reference)
run.finish(n, min_cases=36)
