"""OpenDRIVE -> :class:`~drlth.maps.town.TownMap` (the built-in backend).

Each lane of each lane section becomes a *strip*: its two boundary polylines,
sampled at the same reference-line arc lengths, painted into the rasters as
quads (see :mod:`drlth.maps.raster`). The lateral position of a lane boundary
is :math:`t = \\mathrm{laneOffset}(s) \\pm \\sum_j w_j(s)` over the lanes between
it and the centre lane (``+`` left, ``-`` right), and a point at lateral offset
``t`` is :math:`p(s) + t\\,(-\\sin h(s), \\cos h(s))`.

Each driving lane of each lane section is one graph lane. Right-hand traffic:
lanes with a negative id travel with increasing s, positive ids against it.
Successors come from lane-section transitions, road links (road or junction)
and junction ``laneLink`` records; every edge is checked for direction and
for the gap between the two lane ends.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from drlth.errors import MapError
from drlth.maps.assemble import (
    DIRECTED_TYPES,
    LANE_SURFACE,
    ConvertConfig,
    GraphLane,
    assemble_town,
)
from drlth.maps.geometry import eval_piecewise, eval_plan_view
from drlth.maps.opendrive import LaneSection, OpenDrive, Road, read_opendrive
from drlth.maps.town import Surface, TownMap

#: Version of the conversion (stored in the metadata; bump when output changes).
CONVERTER_VERSION = "1.0"


def _section_samples(road: Road, sec: LaneSection, step: float) -> np.ndarray:
    """Reference-line arc lengths [n] for a section, dense enough that every lane
    boundary (not just the reference line) is sampled at <= ``step``."""
    length = max(sec.s_end - sec.s, 0.0)
    n = max(int(np.ceil(length / step)), 1) + 1
    s = np.linspace(sec.s, sec.s_end, n)
    if n > 2 and length > 0:
        _, _, h = eval_plan_view(road.geometries, s)
        kappa = np.abs(np.diff(np.unwrap(h))) / np.diff(s)
        t_max = _max_abs_t(road, sec, s)
        stretch = 1.0 + float(np.max(kappa)) * t_max
        if stretch > 1.05:
            n = max(int(np.ceil(length * stretch / step)), 1) + 1
            s = np.linspace(sec.s, sec.s_end, n)
    return s


def _max_abs_t(road: Road, sec: LaneSection, s: np.ndarray) -> float:
    off = eval_piecewise(road.lane_offsets, s, sec.s_end)
    ds = s - sec.s
    tot_l = sum(_lane_width(ln, ds, 0.0, sec.s_end - sec.s) for ln in sec.left) if sec.left else 0
    tot_r = sum(_lane_width(ln, ds, 0.0, sec.s_end - sec.s) for ln in sec.right) if sec.right else 0
    return float(np.max(np.abs(off) + np.maximum(tot_l, tot_r)))


def _lane_width(lane, ds: np.ndarray, inner, length: float | None = None) -> np.ndarray:
    """Width [m] of a lane at section-relative ``ds`` given its inner boundary
    distance from the centre lane (used for ``border`` records); ``length``: the
    section length (see :func:`eval_piecewise`)."""
    if lane.widths:
        return np.maximum(eval_piecewise(lane.widths, ds, length, 0.0), 0.0)
    if lane.borders:
        return np.maximum(eval_piecewise(lane.borders, ds, length, 0.0) - inner, 0.0)
    return np.zeros_like(ds)


def _lane_frames(road: Road, sec: LaneSection, s: np.ndarray):
    """Per lane of a section: ``(lane, sign, width [n], inner [n, 2], outer [n, 2])``,
    the boundary polylines at reference arc lengths ``s`` [n]."""
    ds = s - sec.s
    x, y, h = eval_plan_view(road.geometries, s)
    off = eval_piecewise(road.lane_offsets, s, sec.s_end, sec.s)
    nrm = np.stack([-np.sin(h), np.cos(h)], axis=1)  # [n, 2] left normal
    ref = np.stack([x, y], axis=1)
    out = []
    for side, sign in ((sec.left, 1.0), (sec.right, -1.0)):
        inner = np.zeros_like(s)  # distance of the lane's inner boundary from the centre lane
        for lane in side:
            w = _lane_width(lane, ds, inner, sec.s_end - sec.s)
            outer = inner + w
            p_in = ref + (off + sign * inner)[:, None] * nrm
            p_out = ref + (off + sign * outer)[:, None] * nrm
            out.append((lane, sign, w, p_in, p_out))
            inner = outer
    return out


_EPS_S = 1e-3  # half step of the centred difference giving lane yaw [m]


def _section_strips(road: Road, si: int, step: float, strips: list, lanes: list) -> None:
    sec = road.sections[si]
    s = _section_samples(road, sec, step)
    frames = _lane_frames(road, sec, s)
    lo = hi = None
    for lane, sign, w, p_in, p_out in frames:
        code = LANE_SURFACE.get(lane.type, Surface.VOID)
        if road.in_junction and code == Surface.DRIVING:
            code = Surface.JUNCTION
        directed = lane.type in DIRECTED_TYPES
        if code != Surface.VOID and float(np.max(w)) > 1e-3 and len(s) > 1:
            heading = np.nan
            if code == Surface.DRIVING and directed:
                d = np.diff(0.5 * (p_in + p_out), axis=0) * (-sign)  # travel direction
                heading = np.arctan2(d[:, 1], d[:, 0])
            strips.append((p_in, p_out, int(code), heading))
        if not directed:
            continue
        if lo is None:  # tangents from a centred difference, valid on degenerate sections too
            lo = {id(f[0]): f for f in _lane_frames(road, sec, s - _EPS_S)}
            hi = {id(f[0]): f for f in _lane_frames(road, sec, s + _EPS_S)}
        f_lo, f_hi = lo[id(lane)], hi[id(lane)]
        tang = 0.5 * (f_hi[3] + f_hi[4]) - 0.5 * (f_lo[3] + f_lo[4])
        centre = 0.5 * (p_in + p_out)
        if sign > 0:  # left lane: travels against s
            centre, wt, tang = centre[::-1], w[::-1], -tang[::-1]
        else:
            wt = w
        yaw = np.arctan2(tang[:, 1], tang[:, 0])
        lanes.append(
            GraphLane(road.id, si, lane.id, road.in_junction, centre.copy(), wt.copy(), yaw)
        )


def _edges(od: OpenDrive, index: dict[tuple[str, int, int], int]) -> set[tuple[int, int]]:
    """Directed successor candidates (a, b) between graph lanes (unchecked gaps)."""
    edges: set[tuple[int, int]] = set()

    def sec_at(road: Road, contact: str | None) -> int:
        return len(road.sections) - 1 if contact == "end" else 0

    def add(a_key, b_road: Road, b_sec: int, b_lane: int | None, contact: str | None):
        # b must start its travel at `contact`: start -> negative id, end -> positive id.
        if b_lane is None or a_key not in index:
            return
        if (contact == "end") != (b_lane > 0):
            return
        b_key = (b_road.id, b_sec, b_lane)
        if b_key in index:
            edges.add((index[a_key], index[b_key]))

    for road in od.roads.values():
        last = len(road.sections) - 1
        for si, sec in enumerate(road.sections):
            for lane in (*sec.left, *sec.right):
                a_key = (road.id, si, lane.id)
                if a_key not in index:
                    continue
                forward = lane.id < 0
                nxt_id = lane.successor if forward else lane.predecessor
                # Within the road: the next lane section in travel direction.
                nsi = si + 1 if forward else si - 1
                if 0 <= nsi <= last:
                    if nxt_id is not None:
                        add(a_key, road, nsi, nxt_id, "start" if forward else "end")
                    continue
                link = road.successor if forward else road.predecessor
                if link is None:
                    continue
                if link.element_type == "road":
                    other = od.roads.get(link.element_id)
                    if other is not None:
                        cp = link.contact_point or "start"
                        add(a_key, other, sec_at(other, cp), nxt_id, cp)
                elif link.element_type == "junction":
                    junc = od.junctions.get(link.element_id)
                    for conn in junc.connections if junc is not None else ():
                        if conn.incoming_road != road.id:
                            continue
                        other = od.roads.get(conn.connecting_road)
                        if other is None:
                            continue
                        cp = conn.contact_point
                        for frm, to in conn.lane_links:
                            if frm == lane.id:
                                add(a_key, other, sec_at(other, cp), to, cp)
        # Entry ends: links declared only on the receiving side (predecessor for
        # negative ids, successor for positive ids) of a road's end sections.
        for si in {0, last}:
            sec = road.sections[si]
            for lane in (*sec.left, *sec.right):
                b_key = (road.id, si, lane.id)
                if b_key not in index:
                    continue
                forward = lane.id < 0
                if forward and si != 0 or not forward and si != last:
                    continue
                link = road.predecessor if forward else road.successor
                prv_id = lane.predecessor if forward else lane.successor
                if link is None or link.element_type != "road" or prv_id is None:
                    continue
                other = od.roads.get(link.element_id)
                if other is None:
                    continue
                cp = link.contact_point or "end"
                # the previous lane must *end* at cp: end -> negative id, start -> positive id
                if (cp == "end") != (prv_id < 0):
                    continue
                a_key = (other.id, sec_at(other, cp), prv_id)
                if a_key in index:
                    edges.add((index[a_key], index[b_key]))
    return edges


def convert_opendrive(
    od: OpenDrive, name: str, config: ConvertConfig | None = None
) -> tuple[TownMap, dict]:
    """Convert a parsed OpenDRIVE map with the built-in reader.

    :returns: the TownMap and a metadata dict (counts, dropped edges).
    :raises MapError: no driving lane, or nothing to rasterise.
    """
    cfg = config or ConvertConfig()
    strips: list = []
    graph_lanes: list[GraphLane] = []
    for road in od.roads.values():
        for si in range(len(road.sections)):
            _section_strips(road, si, cfg.point_step, strips, graph_lanes)
    if not strips:
        raise MapError(f"map {name!r} has no lane with a known surface type")
    index = {(gl.road, gl.section, gl.lane_id): i for i, gl in enumerate(graph_lanes)}
    edges = _edges(od, index)
    road_index = {rid: i for i, rid in enumerate(od.roads)}
    town, dropped = assemble_town(name, graph_lanes, edges, strips, cfg.resolution, road_index)
    meta = {
        "backend": "builtin",
        "roads": len(od.roads),
        "junctions": len(od.junctions),
        "dropped_links": dropped,
    }
    return town, meta


def convert_file(
    path: str | Path, name: str, config: ConvertConfig | None = None, backend: str = "builtin"
) -> tuple[TownMap, dict]:
    """Convert an ``.xodr`` file; the metadata gains source name/sha256, counts, version.

    :param backend: ``builtin`` (this module) or ``carla`` (needs the ``carla`` package).
    :raises MapError: unreadable or invalid file, unknown backend, carla missing.
    """
    cfg = config or ConvertConfig()
    if backend not in ("builtin", "carla"):
        raise MapError(f"unknown map backend {backend!r}; choose builtin or carla")
    od, raw = read_opendrive(path)
    try:
        if backend == "builtin":
            town, meta = convert_opendrive(od, name, cfg)
        else:
            from drlth.maps.carla_backend import convert_with_carla

            town, meta = convert_with_carla(raw.decode("utf-8-sig"), od, name, cfg, str(path))
    except (ValueError, IndexError, ZeroDivisionError, FloatingPointError) as exc:
        if isinstance(exc, MapError):
            raise
        # degenerate records (zero-length roads, inconsistent sections) end up here
        raise MapError(f"{path}: cannot convert the map ({type(exc).__name__}: {exc})") from None
    meta.update(
        source=Path(path).name,
        source_sha256=hashlib.sha256(raw).hexdigest(),
        converter_version=CONVERTER_VERSION,
        lanes=town.num_lanes,
        lane_points=len(town.lane_xy),
        successors=len(town.succ),
        total_lane_length=float(np.sum(town.lane_length)),
        grid_shape=list(town.shape),
        areas=town.surface_areas(),
    )
    return town, meta
