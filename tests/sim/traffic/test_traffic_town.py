"""Traffic on a real packaged town (skipped when drlth.maps cannot load it)."""

from __future__ import annotations

import numpy as np
import pytest

from drlth.sim.geometry import disc_box_distance
from drlth.sim.traffic import (
    LaneGraph,
    TrafficState,
    boxes_overlap,
    place_static_obstacles,
    spawn_cyclists,
    spawn_vehicles,
    step_traffic,
    write_env,
)


@pytest.fixture(scope="module")
def town():
    maps = pytest.importorskip("drlth.maps")
    try:
        return maps.load_town("Town02")
    except Exception as exc:  # the maps stage may not be ready
        pytest.skip(f"Town02 not loadable: {exc}")


def test_town02_task2_traffic_runs_without_contacts(town):
    g = LaneGraph.from_town(town)
    rng = np.random.default_rng(0)
    n_env, n_veh, n_cyc = 2, 12, 8
    st = TrafficState.empty(n_env, n_veh, n_cyc)
    boxes = np.zeros((n_env, 6, 6), np.float32)
    for e in range(n_env):
        sb, sh = place_static_obstacles(town, rng, 4, 2)
        boxes[e, :, :5] = sb
        boxes[e, :, 5] = sh
        vs = spawn_vehicles(g, rng, n_veh, min_gap=8.0)
        cs = spawn_cyclists(g, rng, n_cyc, keep_clear=[(x, y, 3.0) for x, y in vs.pos])
        write_env(st, e, seed=100 + e, vehicles=vs, cyclists=cs, initial_speed=0.5)
    speeds = []
    for k in range(600):  # 30 s
        step_traffic(g, st, 0.05, boxes=boxes)
        speeds.append(float(st.veh_speed.mean()))
        if k % 10:
            continue
        vb = st.vehicle_boxes()
        for e in range(n_env):
            for i in range(n_veh):
                for j in range(i + 1, n_veh):
                    assert not boxes_overlap(vb[e, i, :5], vb[e, j, :5])
                for b in boxes[e]:
                    assert not boxes_overlap(vb[e, i, :5], b[:5])
                for c in range(n_cyc):
                    x, y = st.cyc_pos[e, c]
                    assert disc_box_distance(x, y, st.cyc_radius[e, c], *vb[e, i, :5]) > 0.0
    assert np.all(np.isfinite(st.veh_pos)) and np.all(np.isfinite(st.cyc_pos))
    assert np.mean(speeds[-200:]) > 2.0  # traffic flows, no gridlock
    assert st.veh_nchg.max() > 0  # vehicles did turn onto successor lanes
    # vehicles stay on the lane centres
    d = np.hypot(
        st.veh_pos[..., None, 0] - g.lane_xy[None, None, :, 0],
        st.veh_pos[..., None, 1] - g.lane_xy[None, None, :, 1],
    ).min(-1)
    assert d.max() < 1.0
