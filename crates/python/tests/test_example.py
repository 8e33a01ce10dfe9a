"""The example script runs (on its synthetic cloud) and checks itself."""

import subprocess
import sys
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "detect_cloud.py"


def test_example_script_runs():
    out = subprocess.run([sys.executable, str(EXAMPLE)], capture_output=True, text=True,
                         check=True).stdout
    assert out.startswith("Detection(120000 points, ")
    assert "target 1: G_P " in out
    assert "stages alone: VoxelGrid(dims=" in out  # exactness of the stages: test_stages.py
