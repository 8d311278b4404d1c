"""Where pedestrians may walk: the walk levels of a town (the CARLA-like walker model).

CARLA's walkers follow its navigation mesh: sidewalks, crosswalks and the crossings at
junctions; a world parameter (``set_pedestrians_cross_factor``) lets a share of them
cross the road elsewhere. drlth derives the same areas from the OpenDRIVE rasters
(:class:`~drlth.maps.town.Surface`) as one ``uint8`` raster of *walk levels*:

===== ============== ==========================================================
level name           cells
===== ============== ==========================================================
0     not walkable   buildings, grass, void (``Surface.VOID``)
1     sidewalk       ``Surface.SIDEWALK``: homes and goals lie here
2     shoulder       ``Surface.SHOULDER`` and the outer ``edge_m`` of a road with
                     no sidewalk, outside the crosswalks: the road edge, where
                     a town has no sidewalk near the route (Town07)
3     crosswalk      road cells (driving, shoulder, parking) within
                     ``crosswalk_m`` of a junction: the crossings at junctions
4     road           every other drivable cell, the junction boxes included
===== ============== ==========================================================

A pedestrian carries a permission (its largest allowed level): 3 while it walks on
sidewalks, shoulders and crosswalks, 4 on a leg that crosses the road between
crossings (drawn with probability ``ScenarioConfig.cross_factor``) and in the
crowded-road variant (``crowd: road``), where every walkable cell is open to everyone
as in the first build. The kernels test ``0 < level <= permission``
(:func:`drlth.sim.geometry.point_walkable`). Homes are drawn on sidewalks first and on
shoulders only when a pedestrian's attempts found no sidewalk spot, and anywhere
walkable (as the road crowd) when they found no shoulder spot either; a pedestrian's
goals lie on cells no higher than its home's level (sidewalk walkers stay on
sidewalks).
"""

from __future__ import annotations

import numpy as np

from drlth.maps.town import Surface

WALK_NONE = 0
WALK_SIDEWALK = 1
WALK_SHOULDER = 2
WALK_CROSSWALK = 3
WALK_ROAD = 4

#: Permission of a pedestrian on sidewalks and crosswalks, and on a crossing leg.
PERM_SIDEWALK = WALK_CROSSWALK
PERM_ROAD = WALK_ROAD

#: Crowd modes of :class:`~drlth.sim.scenario.ScenarioConfig` and their kernel codes.
CROWD_MODES = {"road": 0, "sidewalk": 1}


def _dilate(mask: np.ndarray, n: int) -> np.ndarray:
    """Binary dilation of ``mask`` by a square of half-width ``n`` cells (separable)."""
    out = mask.copy()
    for axis in (0, 1):
        acc = out.copy()
        for k in range(1, n + 1):
            fwd = np.zeros_like(out)
            bwd = np.zeros_like(out)
            if axis == 0:
                fwd[k:] = out[:-k]
                bwd[:-k] = out[k:]
            else:
                fwd[:, k:] = out[:, :-k]
                bwd[:, :-k] = out[:, k:]
            acc |= fwd | bwd
        out = acc
    return out


def walk_levels(
    surface: np.ndarray, resolution: float, crosswalk_m: float = 4.0, edge_m: float = 1.0
) -> np.ndarray:
    """The walk-level raster ``uint8 [Y, X]`` of a town's surface raster (module docstring).

    :param surface: ``TownMap.surface`` codes.
    :param resolution: cell size [m].
    :param crosswalk_m: depth of the crosswalk band in front of each junction [m]
        (Chebyshev distance on the raster, so the band is about that deep).
    :param edge_m: road cells within this distance of a non-walkable cell (a road without
        a sidewalk) count as shoulder: the road edge where such a road's walkers go [m].
    """
    surface = np.asarray(surface)
    levels = np.zeros(surface.shape, np.uint8)
    road = np.isin(
        surface,
        np.array([Surface.DRIVING, Surface.SHOULDER, Surface.PARKING, Surface.JUNCTION], np.uint8),
    )
    levels[road] = WALK_ROAD
    levels[surface == Surface.SHOULDER] = WALK_SHOULDER
    junction = surface == Surface.JUNCTION
    n_edge = max(1, int(round(edge_m / resolution)))
    edge = _dilate(surface == Surface.VOID, n_edge) & road & ~junction
    levels[edge] = WALK_SHOULDER
    n = max(0, int(round(crosswalk_m / resolution)))
    if n and junction.any():
        band = _dilate(junction, n) & road & ~junction
        levels[band] = WALK_CROSSWALK
    levels[surface == Surface.SIDEWALK] = WALK_SIDEWALK
    levels.flags.writeable = False
    return levels
