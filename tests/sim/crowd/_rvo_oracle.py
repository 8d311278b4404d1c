"""Helpers that run the same state through pyrvo (the RVO2 C++ core), the ORCA oracle."""

from __future__ import annotations

import numpy as np

pyrvo = __import__("pytest").importorskip("pyrvo")


def make_sim(params, polygons=(), default_radius=0.3, default_speed=1.0):
    """An RVOSimulator with the given params and obstacles (processed)."""
    sim = pyrvo.RVOSimulator(
        params.dt, params.neighbor_dist, params.max_neighbors, params.time_horizon,
        params.time_horizon_obst, default_radius, default_speed,
    )  # fmt: skip
    for poly in polygons:
        sim.add_obstacle([(float(x), float(y)) for x, y in poly])
    sim.process_obstacles()
    return sim


def add_agents(sim, params, pos, vel, pref, radius, max_speed):
    """Add agents ([M, 2] / [M] float32 arrays) with their preferred velocities."""
    for i in range(len(pos)):
        sim.add_agent(
            (float(pos[i, 0]), float(pos[i, 1])), params.neighbor_dist, params.max_neighbors,
            params.time_horizon, params.time_horizon_obst, float(radius[i]),
            float(max_speed[i]), (float(vel[i, 0]), float(vel[i, 1])),
        )  # fmt: skip
        sim.set_agent_pref_velocity(i, (float(pref[i, 0]), float(pref[i, 1])))


def rvo_new_velocities(params, pos, vel, pref, radius, max_speed, polygons=()):
    """pyrvo's velocities after one do_step: float32 [M, 2]."""
    sim = make_sim(params, polygons)
    add_agents(sim, params, pos, vel, pref, radius, max_speed)
    sim.do_step()
    return np.array([sim.get_agent_velocity(i).to_tuple() for i in range(len(pos))], np.float32)
