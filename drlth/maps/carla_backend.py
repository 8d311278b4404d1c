"""OpenDRIVE -> TownMap through the ``carla`` client package's offline map API.

Optional: needs ``pip install drlth[carla]``. ``carla.Map(name, xodr)`` parses
the file; lanes are traced with ``next_until_lane_end``, neighbouring lanes
(shoulders, sidewalks, ...) reached with ``get_left_lane``/``get_right_lane``,
and successors come from ``get_topology``. CARLA works in Unreal coordinates:
``y_odr = -y_carla`` and ``yaw_odr = -radians(yaw_carla)``.

Known limit: a non-driving lane is only rasterised where it lies on the same
side of the road as a driving lane (CARLA exposes no iterator over all lanes).
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from drlth.errors import MapError
from drlth.maps.assemble import LANE_SURFACE, ConvertConfig, GraphLane, assemble_town
from drlth.maps.opendrive import OpenDrive
from drlth.maps.town import Surface


def _import_carla():
    try:
        import carla
    except ImportError:
        raise MapError(
            "the carla backend needs the carla package (pip install 'drlth[carla]')"
        ) from None
    return carla


def _pose(wp) -> tuple[float, float, float]:
    t = wp.transform
    return t.location.x, -t.location.y, -math.radians(t.rotation.yaw)


def _key(wp) -> tuple[int, int, int]:
    return (wp.road_id, wp.section_id, wp.lane_id)


def convert_with_carla(
    xodr: str, od: OpenDrive, name: str, config: ConvertConfig, source: str
) -> tuple:
    """Convert with CARLA's parser; same output layout as the built-in backend.

    :param xodr: the file text; ``od``: its parse (only used for counts).
    :raises MapError: carla missing or the file rejected by CARLA.
    """
    carla = _import_carla()
    for road in od.roads.values():
        # libcarla crashes the process on a lane section without its <center> lane
        if not all(sec.has_center for sec in road.sections):
            raise MapError(f"{source}: road {road.id!r} has a laneSection without <center>")
    try:
        cmap = carla.Map(name, xodr)
        topology = cmap.get_topology()
    except RuntimeError as exc:
        raise MapError(f"{source}: carla could not parse the map ({exc})") from None
    if not topology:
        raise MapError(f"{source}: carla found no driving lane")
    starts = {}
    for a, b in topology:
        starts.setdefault(_key(a), a)
        starts.setdefault(_key(b), b)
    step = config.point_step
    graph_lanes: list[GraphLane] = []
    side_samples: dict[tuple, list] = defaultdict(list)  # key -> [(s, x, y, yaw, w, type, junc)]
    for key, wp in starts.items():
        path = [wp, *wp.next_until_lane_end(step)]
        path = [p for p in path if _key(p) == key] or [wp]
        pose = np.array([_pose(p) for p in path])  # [n, 3]
        widths = np.array([p.lane_width for p in path])
        graph_lanes.append(
            GraphLane(
                str(key[0]), key[1], key[2], bool(wp.is_junction), pose[:, :2], widths, pose[:, 2]
            )
        )
        for p in path:
            x, y, yaw = _pose(p)
            side_samples[key].append(
                (p.s, x, y, yaw, p.lane_width, str(p.lane_type).lower(), p.is_junction)
            )
            for nb_fn in ("get_left_lane", "get_right_lane"):
                nb = getattr(p, nb_fn)()
                while nb is not None and nb.lane_id * key[2] > 0 and _key(nb) not in starts:
                    x, y, yaw = _pose(nb)
                    side_samples[_key(nb)].append(
                        (nb.s, x, y, yaw, nb.lane_width, str(nb.lane_type).lower(), p.is_junction)
                    )
                    nb = getattr(nb, nb_fn)()
    strips = []
    for key, rows in side_samples.items():
        rows = sorted(set(rows))
        if len(rows) < 2:
            continue
        arr = np.array([r[:5] for r in rows], dtype=np.float64)
        code = LANE_SURFACE.get(rows[0][5], Surface.VOID)
        if code == Surface.DRIVING and rows[0][6]:
            code = Surface.JUNCTION
        if code == Surface.VOID:
            continue
        nrm = np.stack([-np.sin(arr[:, 3]), np.cos(arr[:, 3])], axis=1)
        half = 0.5 * arr[:, 4:5]
        left = arr[:, 1:3] + half * nrm
        right = arr[:, 1:3] - half * nrm
        heading = np.nan
        if code == Surface.DRIVING and key in starts and rows[0][5] != "bidirectional":
            # a waypoint's yaw already is the lane's travel direction
            u = np.exp(1j * arr[:, 3])
            heading = np.angle(u[1:] + u[:-1])
        strips.append((left, right, int(code), heading))
    index = {(gl.road, gl.section, gl.lane_id): i for i, gl in enumerate(graph_lanes)}
    edges = set()
    for a, b in topology:
        ka = index[(str(a.road_id), a.section_id, a.lane_id)]
        kb = index[(str(b.road_id), b.section_id, b.lane_id)]
        if ka != kb:  # CARLA reports a dead end as a lane followed by itself
            edges.add((ka, kb))
    road_index = {rid: i for i, rid in enumerate(od.roads)}
    for gl in graph_lanes:
        road_index.setdefault(gl.road, len(road_index))
    town, dropped = assemble_town(name, graph_lanes, edges, strips, config.resolution, road_index)
    meta = {
        "backend": "carla",
        "roads": len(od.roads),
        "junctions": len(od.junctions),
        "dropped_links": dropped,
    }
    return town, meta
