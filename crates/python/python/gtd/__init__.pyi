"""gtd: graspable target detection for legged climbing robots (SRL-GTD) on numpy arrays.

Every function raises ``ValueError`` for bad input, with the message the ``gtd`` CLI prints
after ``gtd: error:``; ``read_cloud`` raises ``OSError`` when the file cannot be read. The GIL
is released while the detector or a stage runs.
"""

from os import PathLike
from typing import Any, Final, Optional, Union

import numpy as np
import numpy.typing as npt

# Maps larger than memory, tile by tile on an engine (Dask, an Executor): gtd.tiles.detect.
from . import tiles as tiles

__version__: Final[str]
PRESETS: Final[list[str]]
"""Parameter presets of thesis Tab. 2-1 (``scenario1`` … ``scenario4-realtime``)."""
GRIPPER_PRESETS: Final[list[str]]
"""Gripper presets: ``scar-e``, ``hubrobo``, ``limbero``."""
CLASS_PEAK: Final[int]
"""``curvature(...)["class"]``: convex peak."""
CLASS_NOT_PEAK: Final[int]
"""``curvature(...)["class"]``: curvature estimated, not a convex peak."""
CLASS_UNCLASSIFIED: Final[int]
"""``curvature(...)["class"]``: too few neighbours or a degenerate neighbourhood."""

Points = npt.ArrayLike
"""An (N, 3) array of coordinates in metres. A C-contiguous float64 array is read without a
copy; float32, strided, integer arrays and sequences are converted."""
Vec3 = tuple[float, float, float]

class GripperParams:
    """Gripper geometry in millimetres and degrees (thesis Tab. 3-2)."""

    def __init__(
        self,
        *,
        palm_diameter: float,
        finger_joint_diameter: float,
        finger_length: float,
        spine_length: float,
        spine_depth: float,
        opening_angle_deg: float,
        closing_angle_deg: float,
        opening_spine_radius: float,
        opening_spine_depth: float,
        grasp_height: float,
    ) -> None:
        """All ten parameters; raises ``ValueError`` naming an invalid one."""
    @staticmethod
    def preset(name: str) -> GripperParams:
        """The preset gripper ``name``: ``scar-e``, ``hubrobo`` or ``limbero``."""
    def replace(self, **changes: float) -> GripperParams:
        """A copy with some parameters changed, validated."""
    def as_dict(self) -> dict[str, float]:
        """The ten parameters as a dict."""
    @property
    def palm_diameter(self) -> float:
        """Ø_P [mm]: palm diameter."""
    @property
    def finger_joint_diameter(self) -> float:
        """Ø_FJ [mm]: distance between two opposite first finger joints."""
    @property
    def finger_length(self) -> float:
        """L_F [mm]: first finger segment."""
    @property
    def spine_length(self) -> float:
        """L_S [mm]: last finger segment (carrying the spine)."""
    @property
    def spine_depth(self) -> float:
        """D_S [mm]: spine length."""
    @property
    def opening_angle_deg(self) -> float:
        """θ_o [deg]: maximum opening angle from the vertical."""
    @property
    def closing_angle_deg(self) -> float:
        """θ_c [deg]: maximum closing angle from the vertical."""
    @property
    def opening_spine_radius(self) -> float:
        """R_os [mm]: palm centre to the furthest spine tip, open."""
    @property
    def opening_spine_depth(self) -> float:
        """D_os [mm]: horizontal plane to the spine tip, open."""
    @property
    def grasp_height(self) -> float:
        """H_c [mm]: closing height, the mask height H_GM (Eq. 3-7)."""

Gripper = Union[str, GripperParams]

class Target:
    """A graspable target: a cluster of graspable voxels near a convex peak."""

    @property
    def rank(self) -> int:
        """1 = best."""
    @property
    def score(self) -> float:
        """G_P of the best voxel."""
    @property
    def members(self) -> int:
        """Number of combined points in the cluster."""
    @property
    def position(self) -> Vec3:
        """Best voxel centre, input frame (method gtd: the palm goes to ``pose_position``)."""
    @property
    def centroid(self) -> Vec3:
        """Cluster centroid, input frame."""
    @property
    def position_terrain(self) -> Vec3:
        """Best voxel centre, terrain frame."""
    @property
    def centroid_terrain(self) -> Vec3:
        """Cluster centroid, terrain frame."""
    @property
    def map_index(self) -> int:
        """Row of ``Detection.map`` holding the best voxel."""
    @property
    def pose_position(self) -> Optional[Vec3]:
        """Method gtd: the grasp pose's position, input frame (where the palm centre goes; the
        position of targets.json's pose, the MCAP's and the live node's PoseArray); None in thesis."""
    @property
    def approach(self) -> Optional[Vec3]:
        """Method gtd: approach direction, input frame (unit, into free space); None in thesis."""
    @property
    def x_axis(self) -> Optional[Vec3]:
        """Method gtd: first axis of the right-handed grasp frame (x, y, approach), input frame."""
    @property
    def y_axis(self) -> Optional[Vec3]:
        """Method gtd: second axis of the grasp frame, input frame."""
    def as_dict(self) -> dict[str, Any]:
        """The target as a plain dict."""

class Detection:
    """Everything one run of the detector produced."""

    @property
    def map(self) -> np.ndarray:
        """The Graspability Map, one row per evaluated voxel, as ``graspability_map.ply``:
        structured array with fields ``x y z`` (voxel centre, input frame, float64),
        ``graspability`` (G_P) ``g_raw`` (float64), ``ssv gsv`` (uint32), ``ground`` (bool),
        ``i j k`` (int32 voxel index). A new array on each access."""
    @property
    def targets(self) -> list[Target]:
        """Ranked targets, best first (empty when the curvature stage is disabled)."""
    @property
    def report(self) -> dict[str, Any]:
        """``report.json`` of ``gtd detect`` as a dict (points per stage, terrain frame, grid,
        mask, pivots, the effective config, ``resolved``: the values the run used for the
        config keys left unset, stage times in ms)."""
    @property
    def terrain_frame(self) -> npt.NDArray[np.float64]:
        """4×4 transform terrain frame → input frame:
        ``p_input = T[:3, :3] @ p_terrain + T[:3, 3]``."""
    @property
    def surface_cloud(self) -> npt.NDArray[np.float64]:
        """The voxelized cloud (downsampled, interpolated if on), terrain frame, (N, 3)."""
    @property
    def curvature(self) -> Optional[np.ndarray]:
        """Per point of ``surface_cloud`` when the curvature stage ran, else ``None``: the
        structured array of ``curvature(...)`` (terrain-frame normals)."""
    @property
    def combined(self) -> npt.NDArray[np.int64]:
        """Rows of ``map`` that passed the combined criterion (graspable, not ground, near a
        convex peak)."""
    @property
    def config(self) -> dict[str, Any]:
        """The effective configuration (the keys of ``gtd config``)."""

def detect(
    points: Points,
    preset: str = "scenario4-prescan",
    gripper: Optional[Gripper] = None,
    **overrides: Any,
) -> Detection:
    """Runs the whole detector on an (N, 3) cloud.

    ``overrides`` are config keys (see ``gtd config``), by dotted path
    (``**{"grid.voxel_size": 0.005}``) or by their last component when it is unique
    (``voxel_size=0.005``, ``h_add=5``, ``interpolate=True``, ``criterion="graspability"``);
    ``None`` unsets an optional key. ``gripper`` is a preset name or a ``GripperParams``.
    Non-finite points are dropped. Raises ``ValueError`` for an unknown or invalid parameter
    and for a cloud the detector refuses.
    """

def config(
    preset: str = "scenario4-prescan",
    gripper: Optional[Gripper] = None,
    **overrides: Any,
) -> dict[str, Any]:
    """The effective configuration ``detect`` would use with these arguments."""

def read_cloud(path: Union[str, PathLike[str]]) -> npt.NDArray[np.float64]:
    """Reads a ``.pcd`` (ascii, binary, binary_compressed) or ``.ply`` cloud as an (N, 3)
    float64 array; non-finite points are dropped. ``OSError`` if the file cannot be read
    (``FileNotFoundError`` if it does not exist), ``ValueError`` if it is not a valid cloud."""

class Plane:
    """Least-squares regression plane (Eq. 2-14, 2-15)."""

    @property
    def centroid(self) -> npt.NDArray[np.float64]:
        """Centroid of the points."""
    @property
    def normal(self) -> npt.NDArray[np.float64]:
        """Unit normal (canonical sign: largest-magnitude component positive)."""
    @property
    def eigenvalues(self) -> npt.NDArray[np.float64]:
        """Eigenvalues of the scatter matrix, ascending (m²)."""

def fit_plane(points: Points) -> Plane:
    """Fits the regression plane of an (N, 3) cloud (at least 3 finite, non-collinear points)."""

class VoxelGrid:
    """A bit-packed occupancy grid (SPEC stage 5)."""

    @staticmethod
    def from_occupancy(
        occupancy: npt.NDArray[np.bool_],
        origin: Vec3,
        voxel_size: float,
        cell_budget: int = ...,
    ) -> VoxelGrid:
        """A grid from a boolean array indexed ``[i, j, k]``."""
    @property
    def dims(self) -> tuple[int, int, int]:
        """``(nx, ny, nz)``."""
    @property
    def origin(self) -> npt.NDArray[np.float64]:
        """Corner of voxel (0, 0, 0): the per-axis minimum of the voxelized points."""
    @property
    def voxel_size(self) -> float:
        """Voxel edge length [m]."""
    @property
    def solid_count(self) -> int:
        """Number of solid voxels."""
    def occupancy(self) -> npt.NDArray[np.bool_]:
        """Boolean array of shape ``dims``, indexed ``[i, j, k]``."""
    def solid_indices(self) -> npt.NDArray[np.int64]:
        """(M, 3) indices of the solid voxels, ``i`` fastest, ``k`` slowest."""
    def centres(self) -> npt.NDArray[np.float64]:
        """(M, 3) centres of the solid voxels, same order as ``solid_indices``."""

def voxelize(points: Points, voxel_size: float, cell_budget: int = ...) -> VoxelGrid:
    """Voxelizes an (N, 3) cloud: origin = per-axis minimum; a grid over ``cell_budget``
    cells (default 2³³) is refused before allocation."""

def gripper_mask(
    gripper: Optional[Gripper] = None,
    voxel_size: float = 0.01,
    h_add: int = 1,
    model: str = "thesis",
    exclude_outside: bool = False,
    counted: bool = False,
) -> npt.NDArray[np.bool_]:
    """The gripper mask (default SCAR-E) as a boolean array ``[x, y, l]`` of shape
    ``(side, side, h_add + H)``: layers ``l < h_add`` are the void layers above the pivot,
    ``l = h_add`` is the pivot (palm) layer, depth grows with ``l``. ``model`` is ``thesis`` or
    ``cylindrical``; with ``counted=True`` the cells that take part in SSV/GSV are returned
    instead of the solid ones (differs only for ``cylindrical`` with ``exclude_outside``)."""

def match(
    grid: VoxelGrid,
    mask: npt.NDArray[np.bool_],
    h_add: int = 1,
    tsv: int = 120,
    counted: Optional[npt.NDArray[np.bool_]] = None,
) -> np.ndarray:
    """Scores every pivot of ``grid`` (solid voxels at least ``side // 2`` from the x/y border)
    against ``mask`` (as ``gripper_mask`` returns it, whose first ``h_add`` layers must be
    empty). Structured array in pivot order (``k`` slowest, ``i`` fastest): ``x y z`` (voxel
    centre, grid frame), ``graspability g_raw`` (float64), ``ssv gsv`` (uint32), ``i j k``
    (int32)."""

def curvature(
    points: Points,
    radius: float = 0.09,
    min_neighbors: int = 12,
    k_min: float = 1.0,
) -> np.ndarray:
    """Per point of an (N, 3) cloud whose +z is the sky (the terrain frame): structured array
    ``k1 k2`` (signed principal curvatures, 1/m, k1 ≥ k2, NaN when unclassified), ``nx ny nz``
    (unit normal, n_z ≥ 0), ``neighbors`` (uint32), ``peak`` (bool), ``class`` (uint8:
    ``CLASS_PEAK``, ``CLASS_NOT_PEAK``, ``CLASS_UNCLASSIFIED``)."""
