"""What both OpenDRIVE backends share: lane types, the options, graph lanes, assembly.

:mod:`drlth.maps.convert` (the built-in reader) and :mod:`drlth.maps.carla_backend` (CARLA's
parser) each turn a map into graph lanes, successor edges and surface strips;
:func:`assemble_town` builds the :class:`~drlth.maps.town.TownMap` of either.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drlth.errors import MapError
from drlth.maps.raster import rasterize
from drlth.maps.town import Surface, TownMap

#: Lane types that carry directed vehicle traffic (graph lanes, DRIVING cells).
DIRECTED_TYPES = frozenset({"driving", "entry", "exit", "onRamp", "offRamp", "connectingRamp"})

#: OpenDRIVE lane type -> Surface code; anything else is VOID.
LANE_SURFACE: dict[str, Surface] = {
    **{t: Surface.DRIVING for t in DIRECTED_TYPES},
    "bidirectional": Surface.DRIVING,  # drivable, but no single travel direction
    "shoulder": Surface.SHOULDER,
    "border": Surface.SHOULDER,
    "curb": Surface.SHOULDER,
    "stop": Surface.SHOULDER,
    "restricted": Surface.SHOULDER,
    "biking": Surface.SHOULDER,
    "sidewalk": Surface.SIDEWALK,
    "walking": Surface.SIDEWALK,
    "parking": Surface.PARKING,
    "median": Surface.VOID,
    "none": Surface.VOID,
}

POINT_STEP = 0.5  # target lane-centre point spacing [m]
MAX_LINK_GAP = 1.0  # lane ends farther apart than this are not linked [m]
MARGIN = 2.0  # raster margin around the mapped area [m]


@dataclass(frozen=True)
class ConvertConfig:
    """Options of the conversion.

    :param resolution: raster cell size [m] (0.25 or finer).
    :param point_step: target spacing of lane-centre points [m] (<= 1).
    """

    resolution: float = 0.25
    point_step: float = POINT_STEP

    def __post_init__(self) -> None:
        if not 0.01 <= self.resolution <= 0.25:
            raise MapError(f"resolution must be in [0.01, 0.25] m, got {self.resolution}")
        if not 0.05 <= self.point_step <= 1.0:
            raise MapError(f"point_step must be in [0.05, 1] m, got {self.point_step}")


@dataclass
class GraphLane:
    """One graph lane: a driving lane of one lane section, its centre points in travel order."""

    road: str
    section: int
    lane_id: int
    in_junction: bool
    xy: np.ndarray  # [n, 2] travel order
    width: np.ndarray  # [n]
    yaw: np.ndarray  # [n] travel direction [rad]


def road_key(rid: str, index: int) -> int:
    """The int road key of OpenDRIVE road ``rid`` (``index``: its position in the file)."""
    try:
        return int(rid)
    except ValueError:
        return -(index + 1)  # non-numeric ids: a stable negative stand-in


def assemble_town(
    name: str,
    graph_lanes: list[GraphLane],
    edges: set[tuple[int, int]],
    strips: list,
    resolution: float,
    road_index: dict[str, int],
) -> tuple[TownMap, int]:
    """Build the TownMap arrays of both backends; returns the map and the number of dropped
    edges (successor links whose lane ends lie more than :data:`MAX_LINK_GAP` apart)."""
    if not graph_lanes:
        raise MapError(f"map {name!r} has no driving lane")  # nothing to route on
    xy_list, s_list, yaw_list, w_list, lengths = [], [], [], [], []
    for gl in graph_lanes:
        d = np.diff(gl.xy, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        s = np.concatenate([[0.0], np.cumsum(seg)])
        yaw = gl.yaw
        xy_list.append(gl.xy)
        s_list.append(s)
        yaw_list.append(yaw)
        w_list.append(gl.width)
        lengths.append(s[-1])
    counts = np.array([len(x) for x in xy_list])
    lane_offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int32)
    starts = np.array([gl.xy[0] for gl in graph_lanes])
    ends = np.array([gl.xy[-1] for gl in graph_lanes])
    kept = sorted(e for e in edges if np.hypot(*(ends[e[0]] - starts[e[1]])) <= MAX_LINK_GAP)
    dropped = len(edges) - len(kept)
    L = len(graph_lanes)
    succ_counts = np.bincount(np.array([a for a, _ in kept], dtype=np.int64), minlength=L)
    succ_offsets = np.concatenate([[0], np.cumsum(succ_counts)]).astype(np.int32)
    succ = np.array([b for _, b in kept], dtype=np.int32)

    pts = np.concatenate([np.concatenate([lft, rgt]) for lft, rgt, _, _ in strips])
    lo = np.floor((pts.min(axis=0) - MARGIN) / resolution) * resolution
    hi = pts.max(axis=0) + MARGIN
    shape_x, shape_y = (np.ceil((hi - lo) / resolution)).astype(int)
    surface, heading = rasterize(strips, lo, resolution, (int(shape_y), int(shape_x)))
    town = TownMap(
        name=name,
        origin=lo,
        resolution=resolution,
        surface=surface,
        lane_heading=heading,
        lane_offsets=lane_offsets,
        lane_xy=np.concatenate(xy_list),
        lane_s=np.concatenate(s_list),
        lane_yaw=np.concatenate(yaw_list),
        lane_width=np.concatenate(w_list),
        lane_length=np.array(lengths),
        lane_in_junction=np.array([gl.in_junction for gl in graph_lanes]),
        lane_road=np.array([road_key(gl.road, road_index[gl.road]) for gl in graph_lanes]),
        lane_id=np.array([gl.lane_id for gl in graph_lanes]),
        lane_section=np.array([gl.section for gl in graph_lanes]),
        succ_offsets=succ_offsets,
        succ=succ,
    )
    return town, dropped
