"""Shared fixtures: the `gtd` CLI (the Rust side every result is compared with), the real data,
and a small PLY reader for the CLI's maps.

The CLI is found as $GTD_BIN, else <repo>/target/release/gtd, else <repo>/target/debug/gtd.
The real clouds are in $GTD_DATA_DIR, else <repo>/../shared/data. When either is missing the
tests that need it are skipped locally, and fail when CI is set (CI has both).
"""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[3]


def _missing(what):
    if os.environ.get("CI"):
        pytest.fail(f"{what} (required when CI is set)")
    pytest.skip(what)


@pytest.fixture(scope="session")
def gtd_bin():
    candidates = [os.environ.get("GTD_BIN")] if os.environ.get("GTD_BIN") else []
    candidates += [str(REPO / "target" / "release" / "gtd"), str(REPO / "target" / "debug" / "gtd")]
    for c in candidates:
        if c and Path(c).is_file() and os.access(c, os.X_OK):
            return c
    _missing(f"the gtd CLI was not found (tried {', '.join(candidates)}); build it with `cargo build --release`")


@pytest.fixture(scope="session")
def cli(gtd_bin):
    """Runs the CLI; returns the CompletedProcess (check=False so error tests can inspect it)."""

    def run(*args, check=True):
        proc = subprocess.run([gtd_bin, *map(str, args)], capture_output=True, text=True)
        if check and proc.returncode != 0:
            raise AssertionError(f"gtd {' '.join(map(str, args))} failed: {proc.stderr}")
        return proc

    return run


@pytest.fixture(scope="session")
def data_dir():
    d = Path(os.environ.get("GTD_DATA_DIR", REPO.parent / "shared" / "data"))
    if not (d / "artificial_rocks.pcd").is_file():
        _missing(f"real data not found: {d / 'artificial_rocks.pcd'} (set GTD_DATA_DIR)")
    return d


PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}


def read_ply(path):
    """The vertex table of a binary little-endian PLY (as the CLI writes it) as a structured
    array, and its comment lines."""
    raw = Path(path).read_bytes()
    end = raw.index(b"end_header\n") + len(b"end_header\n")
    header = raw[:end].decode("ascii").splitlines()
    assert header[0] == "ply" and header[1] == "format binary_little_endian 1.0", header[:2]
    fields, count, comments, in_vertex = [], None, [], False
    for line in header[2:]:
        parts = line.split()
        if parts[0] == "comment":
            comments.append(line[len("comment "):])
        elif parts[0] == "element":
            in_vertex = parts[1] == "vertex"
            if in_vertex:
                count = int(parts[2])
        elif parts[0] == "property" and in_vertex:
            fields.append((parts[2], "<" + PLY_TYPES[parts[1]]))
    table = np.frombuffer(raw, dtype=np.dtype(fields), count=count, offset=end)
    return table, comments


def write_ascii_pcd(path, points):
    """A minimal ascii PCD of (N, 3) points."""
    points = np.asarray(points, dtype=np.float64)
    lines = [
        "VERSION .7", "FIELDS x y z", "SIZE 8 8 8", "TYPE F F F", "COUNT 1 1 1",
        f"WIDTH {len(points)}", "HEIGHT 1", "VIEWPOINT 0 0 0 1 0 0 0",
        f"POINTS {len(points)}", "DATA ascii",
    ]
    lines += [" ".join(repr(float(v)) for v in p) for p in points]
    Path(path).write_text("\n".join(lines) + "\n")
