"""CARLA's own OpenDRIVE parser (``carla.Map``, offline) as the oracle for the packaged towns."""

from __future__ import annotations

import math

import numpy as np
import pytest
from maps_testdata import xodr_source

from drlth.maps import PACKAGED_TOWNS, load_town

carla = pytest.importorskip("carla")


def _carla_map(name):
    return carla.Map(name, xodr_source(name).read_text())


def _key_index(town):
    keys = zip(town.lane_road.tolist(), town.lane_section.tolist(), town.lane_id.tolist())
    return {k: i for i, k in enumerate(keys)}


def _sccs(n, edges):
    """Strongly connected components (iterative Kosaraju) -> component label per node."""
    fwd = [[] for _ in range(n)]
    bwd = [[] for _ in range(n)]
    for a, b in edges:
        fwd[a].append(b)
        bwd[b].append(a)
    order, seen = [], [False] * n
    for r in range(n):
        if seen[r]:
            continue
        stack = [(r, 0)]
        seen[r] = True
        while stack:
            v, i = stack.pop()
            if i < len(fwd[v]):
                stack.append((v, i + 1))
                w = fwd[v][i]
                if not seen[w]:
                    seen[w] = True
                    stack.append((w, 0))
            else:
                order.append(v)
    label = [-1] * n
    c = 0
    for r in reversed(order):
        if label[r] >= 0:
            continue
        stack = [r]
        label[r] = c
        while stack:
            v = stack.pop()
            for w in bwd[v]:
                if label[w] < 0:
                    label[w] = c
                    stack.append(w)
        c += 1
    return label


def _partition(label):
    groups = {}
    for v, c in enumerate(label):
        groups.setdefault(c, set()).add(v)
    return {frozenset(g) for g in groups.values()}


@pytest.mark.parametrize("name", PACKAGED_TOWNS)
def test_lane_graph_equals_carla_topology(name):
    town = load_town(name)
    cmap = _carla_map(name)
    index = _key_index(town)
    key = lambda w: (w.road_id, w.section_id, w.lane_id)
    carla_edges, carla_lanes = set(), set()
    for a, b in cmap.get_topology():
        ka, kb = index[key(a)], index[key(b)]  # every CARLA lane is one of ours
        carla_lanes |= {ka, kb}
        if ka != kb:  # CARLA reports a dead end as a lane followed by itself
            carla_edges.add((ka, kb))
    ours = {(k, int(j)) for k in range(town.num_lanes) for j in town.successors(k)}
    assert carla_lanes == set(range(town.num_lanes))
    assert ours == carla_edges
    assert _partition(_sccs(town.num_lanes, ours)) == _partition(_sccs(town.num_lanes, carla_edges))
    # the towns' road networks are one big strongly connected component
    label = _sccs(town.num_lanes, ours)
    assert np.bincount(label).max() > 0.9 * town.num_lanes


@pytest.mark.parametrize("name", PACKAGED_TOWNS)
def test_lane_points_widths_yaw_match_carla_waypoints(name):
    town = load_town(name)
    index = _key_index(town)
    wps = _carla_map(name).generate_waypoints(3.0)
    pos_err, width_err, yaw_err = [], [], []
    for w in wps:
        sl = town.lane_slice(index[(w.road_id, w.section_id, w.lane_id)])
        pts = town.lane_xy[sl].astype(np.float64)
        p = np.array([w.transform.location.x, -w.transform.location.y])  # Unreal y is flipped
        a, ab = pts[:-1], np.diff(pts, axis=0)
        l2 = np.maximum((ab**2).sum(1), 1e-12)
        t = np.clip(((p - a) * ab).sum(1) / l2, 0.0, 1.0)
        d = np.hypot(*(a + t[:, None] * ab - p).T) if len(pts) > 1 else np.hypot(*(pts - p).T)
        i = int(np.argmin(d))
        pos_err.append(d[i])
        ti = t[i] if len(pts) > 1 else 0.0
        wid = town.lane_width[sl]
        width_err.append(abs((1 - ti) * wid[i] + ti * wid[min(i + 1, len(wid) - 1)] - w.lane_width))
        yw = town.lane_yaw[sl].astype(np.float64)
        u = (1 - ti) * np.exp(1j * yw[i]) + ti * np.exp(1j * yw[min(i + 1, len(yw) - 1)])
        yaw_carla = -math.radians(w.transform.rotation.yaw)
        yaw_err.append(abs(np.angle(u * np.exp(-1j * yaw_carla))))
    pos_err, width_err, yaw_err = map(np.asarray, (pos_err, width_err, yaw_err))
    assert len(wps) > 500
    assert pos_err.max() < 0.03  # [m]
    assert width_err.max() < 0.01  # [m]; widths vary along some lanes (cubic vs linear interp)
    assert np.quantile(yaw_err, 0.99) < 0.01 and yaw_err.max() < 0.1  # [rad]
