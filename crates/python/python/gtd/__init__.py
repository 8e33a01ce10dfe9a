"""gtd: graspable target detection for legged climbing robots (SRL-GTD) on numpy arrays.

The detector and its stages are the Rust extension ``gtd.gtd`` (re-exported here); ``gtd.tiles``
runs maps larger than memory tile by tile, in-process or on a Dask cluster.
"""

from .gtd import *  # noqa: F401,F403 (the extension's public API)
from .gtd import __version__  # noqa: F401
from . import tiles  # noqa: F401
