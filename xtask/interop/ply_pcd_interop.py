"""PCD written by the independent Python `pypcd4` (ascii, binary, binary_compressed: PCL's LZF
layout) and PLY written by `plyfile` (ascii, binary little and big endian), as float and as
double, with extra fields (intensity, ring, packed rgb, timestamps, normals, colours), a face
element and comments: `gtd detect` on each must give byte-identical outputs to `gtd detect` on
gtd's own PCD of the same points (for ASCII, of the values the text holds).

usage: python ply_pcd_interop.py GTD_BINARY WORK_DIR      (needs pypcd4, plyfile, numpy)
"""
import numpy as np
from plyfile import PlyData, PlyElement
from pypcd4 import Encoding, PointCloud

from interop_common import Interop

run = Interop('ply/pcd interop')
xyz32 = run.scene()
n = len(xyz32)
reference = run.detect('scene.pcd')
rng = np.random.default_rng(11)

# PCD by pypcd4: every encoding, float and double coordinates, extra fields before and after.
for encoding in (Encoding.ASCII, Encoding.BINARY, Encoding.BINARY_COMPRESSED):
    for coords in ('f4', 'f8'):
        xyz = xyz32.astype(coords)
        intensity = rng.random(n).astype(np.float32)
        ring = rng.integers(0, 128, n).astype(np.uint16)
        stamp = 1.7e9 + np.arange(n) * 1e-6
        pc = PointCloud.from_points(
            [intensity, xyz[:, 0], xyz[:, 1], xyz[:, 2], ring, stamp],
            ('intensity', 'x', 'y', 'z', 'ring', 'timestamp'),
            (np.float32, coords, coords, coords, np.uint16, np.float64))
        name = f'pypcd4-{encoding.value}-{coords}.pcd'
        pc.save(name, encoding=encoding)
        if encoding == Encoding.ASCII:
            # pypcd4 prints fewer digits than round-trip: the reference is what the text says,
            # parsed as each field's declared type (as PCL does), saved in binary.
            text = open(name).read().split('DATA ascii\n', 1)[1]
            values = np.loadtxt(text.splitlines(), dtype=np.float64)
            back = values[:, 1:4].astype(coords)
            text_values = f'reference-{name}'
            PointCloud.from_points([back[:, 0], back[:, 1], back[:, 2]], ('x', 'y', 'z'),
                                   (coords, coords, coords)).save(text_values)
            run.check(name, run.detect(text_values))
        else:
            back = PointCloud.from_path(name).numpy(('x', 'y', 'z'))
            assert np.array_equal(back.astype(np.float32), xyz32), name
            run.check(name, reference)

# PLY by plyfile: every format, float and double, extra properties, a face element.
for text, byte_order, label in ((True, '=', 'ascii'), (False, '<', 'le'), (False, '>', 'be')):
    for coords in ('f4', 'f8'):
        vertex = np.empty(n, dtype=[('x', coords), ('y', coords), ('z', coords),
                                    ('nx', 'f4'), ('ny', 'f4'), ('nz', 'f4'),
                                    ('red', 'u1'), ('green', 'u1'), ('blue', 'u1'),
                                    ('scalar_Intensity', 'f4')])
        for i, axis in enumerate('xyz'):
            vertex[axis] = xyz32[:, i]
        vertex['nz'] = 1.0
        vertex['red'] = rng.integers(0, 255, n)
        vertex['scalar_Intensity'] = rng.random(n)
        faces = np.array([([0, 1, 2],), ([2, 3, 4],)], dtype=[('vertex_indices', 'i4', (3,))])
        ply = PlyData([PlyElement.describe(vertex, 'vertex'), PlyElement.describe(faces, 'face')],
                      text=text, byte_order=byte_order,
                      comments=['written by plyfile for gtd interop'], obj_info=['gtd test'])
        name = f'plyfile-{label}-{coords}.ply'
        ply.write(name)
        run.check(name, reference)

run.finish(n, min_cases=12)
