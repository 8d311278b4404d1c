"""BEV targets from labelled points: the 64x64 map the BEV network learns, where no map is given.

Grid: the simulator's BEV map (``drlth.sim.sensors.bev``; :class:`~drlth.perception.bevnet.
BevNetConfig`): ``S`` cells of side ``c``, heading-up, row 0 the farthest ahead, column 0 the
far left, the sensor at the centre. A point at (x, y) falls in row ``floor(S/2 - x/c)``,
column ``floor(S/2 - y/c)``, the same formula as :func:`drlth.perception.bevnet.point_cells`.

Rule per cell, with ``n_D``, ``n_G``, ``n_O`` the drivable-ground, other-ground and obstacle
points in it (:class:`~.classes.PointClass`; ignored points do not count):

* **1** (free drivable) when ``n_D > 0``, ``n_O = 0`` and ``n_D >= n_G``;
* **0** when the cell has any other labelled point;
* ``empty`` when it has none: 255 (ignored by the loss and the mIoU, the default) or 0.

*Decision*: the simulator's geometric map also marks cells between the returns (cells that
the LiDAR ray crossed before its return), which a rasterisation of points cannot know; a
16-ring scan leaves most cells beyond a few metres without a point. Marking those cells 0
would teach the network rings, so by default they are left out of the loss and the
network fills them from context. Where the exact map the policy drives on is known (drlth's
export writes the simulator's map as ``bev/*.png``), train on it instead (``target: maps``).
Any obstacle point makes its cell 0, whatever its height (a branch over the road included),
as the simulator's map is 0 under any agent or obstacle.
"""

from __future__ import annotations

import numpy as np

from drlth.perception.data.classes import IGNORE, PointClass


def point_cells_np(points: np.ndarray, size: int, cell: float) -> np.ndarray:
    """int64 ``[N]`` flat cell ``row * S + col`` of each point, -1 outside the grid."""
    u = size / 2 - points[:, 0].astype(np.float64) / cell  # row coordinate (forward is up)
    v = size / 2 - points[:, 1].astype(np.float64) / cell  # column coordinate (left is left)
    i, j = np.floor(u), np.floor(v)
    inside = (i >= 0) & (i < size) & (j >= 0) & (j < size)
    return np.where(inside, i * size + j, -1).astype(np.int64)


def rasterise_points(
    points: np.ndarray, classes: np.ndarray, size: int, cell: float, empty: int = IGNORE
) -> np.ndarray:
    """uint8 ``[S, S]`` BEV target of labelled points (the rule of the module docstring).

    :param points: ``[N, >= 2]`` x forward, y left [m].
    :param classes: uint8 ``[N]`` :class:`~.classes.PointClass`.
    :param empty: the value of a cell without labelled points (255 or 0).
    """
    flat = point_cells_np(points, size, cell)
    keep = (flat >= 0) & (classes != PointClass.IGNORE)
    n = np.bincount(flat[keep] * 4 + classes[keep], minlength=size * size * 4)
    n = n.reshape(size * size, 4)  # [S*S, PointClass]
    d, g, o = n[:, PointClass.DRIVABLE], n[:, PointClass.OTHER_GROUND], n[:, PointClass.OBSTACLE]
    free = (d > 0) & (o == 0) & (d >= g)
    out = np.where(d + g + o > 0, free.astype(np.uint8), np.uint8(empty)).astype(np.uint8)
    return out.reshape(size, size)


def crop_to_grid(points: np.ndarray, size: int, cell: float) -> np.ndarray:
    """Boolean ``[N]``: the points that fall inside the grid."""
    return point_cells_np(points, size, cell) >= 0


def mirror_points(points: np.ndarray) -> np.ndarray:
    """The scan mirrored left-right (y -> -y): its BEV map is the original's columns reversed
    (for cells, not a point on a column border, which moves to the neighbouring cell)."""
    out = points.copy()
    out[:, 1] = -out[:, 1]
    return out


def raise_other_ground(
    points: np.ndarray, classes: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """The scan with its other-ground returns (sidewalk, kerb, terrain) turned into wall
    returns: the BEV training's ``walls`` augmentation (docs/PERCEPTION.md, "Why the BEV
    network fails off Town02").

    Each other-ground point keeps its x and y and takes the height and remission of an
    obstacle point of the same scan drawn from ``rng``, so that walls stand where the
    sidewalk was, flush with the road, as they do along Town07's roads. The scan's BEV target
    is kept as it is: a cell of sidewalk returns is not traversable, sidewalk or wall. A scan
    without other-ground or without obstacle points comes back unchanged (as a copy).

    :param points: float32 ``[N, >= 4]`` x, y, z, remission, ...
    :param classes: uint8 ``[N]`` :class:`~.classes.PointClass`.
    """
    out = np.array(points, copy=True)
    ground = np.flatnonzero(classes == PointClass.OTHER_GROUND)
    walls = np.flatnonzero(classes == PointClass.OBSTACLE)
    if len(ground) and len(walls):
        src = walls[rng.integers(0, len(walls), len(ground))]
        out[ground, 2:4] = points[src, 2:4]
    return out
