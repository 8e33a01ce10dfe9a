"""What the interop scripts share: the gtd binary and work folder from the command line, a
simulated scene, and `gtd detect` runs compared byte for byte with a reference run."""
import filecmp
import os
import subprocess
import sys

import numpy as np

# Every run detects with the same preset; report.json (timings, file names) and pictures are
# not compared.
DETECT = ('--preset', 'scenario4-prescan')


class Interop:
    """`python SCRIPT GTD_BINARY WORK_DIR`: runs in WORK_DIR, collects failures."""

    def __init__(self, what):
        if len(sys.argv) != 3:
            sys.exit(f'usage: python {sys.argv[0]} GTD_BINARY WORK_DIR')
        self.what, self.binary = what, os.path.abspath(sys.argv[1])
        os.makedirs(sys.argv[2], exist_ok=True)
        os.chdir(sys.argv[2])
        self.failures, self.cases, self.compared = [], 0, None

    def gtd(self, *args):
        r = subprocess.run([self.binary, *args], capture_output=True, text=True)
        return r.returncode, r.stderr.strip()[:400]

    def scene(self):
        """The rocks:3 scene sampled by `gtd simulate`: its float32 points (n × 3)."""
        rc, err = self.gtd('simulate', '--scene', 'rocks:3', '--density', '10000',
                           '--noise', '0.001', '-o', 'scene.pcd')
        assert rc == 0, err
        raw = open('scene.pcd', 'rb').read()
        body = raw[raw.index(b'DATA binary\n') + len(b'DATA binary\n'):]
        return np.frombuffer(body, dtype='<f4').reshape(-1, 3).copy()

    def detect(self, path):
        """`gtd detect path` into out-PATH (must succeed); the output folder."""
        out = f'out-{path}'
        rc, err = self.gtd('detect', path, '-o', out, *DETECT)
        assert rc == 0, f'{path}: {err}'
        if self.compared is None:
            self.compared = sorted(f for f in os.listdir(out)
                                   if f != 'report.json' and not f.startswith('.')
                                   and not f.endswith(('.png', '.html')))
        return out

    def check(self, path, reference_out):
        """`gtd detect path` must give the outputs in reference_out, byte for byte."""
        self.cases += 1
        out = f'out-{path}'
        rc, err = self.gtd('detect', path, '-o', out, *DETECT)
        if rc != 0:
            self.failures.append(f'{path}: exit {rc}: {err}')
            return
        differ = [f for f in self.compared
                  if not filecmp.cmp(f'{reference_out}/{f}', f'{out}/{f}', shallow=False)]
        if differ:
            self.failures.append(f'{path}: outputs differ from {reference_out}: {differ}')

    def finish(self, points, min_cases):
        print(f'{self.what}: {self.cases} files ({points} points each), '
              f'{len(self.compared or [])} outputs compared, {len(self.failures)} failures')
        for f in self.failures:
            print('  FAIL', f)
        if self.cases < min_cases:
            print(f'  FAIL only {self.cases} of {min_cases} files were checked')
        sys.exit(1 if self.failures or self.cases < min_cases else 0)


def write_ascii_pcd(path, xyz):
    """An ASCII PCD of float64 points, each coordinate in round-trip digits."""
    n = len(xyz)
    with open(path, 'w') as f:
        f.write('VERSION 0.7\nFIELDS x y z\nSIZE 8 8 8\nTYPE F F F\nCOUNT 1 1 1\n'
                f'WIDTH {n}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {n}\nDATA ascii\n')
        for p in xyz.tolist():
            f.write('%r %r %r\n' % tuple(p))
