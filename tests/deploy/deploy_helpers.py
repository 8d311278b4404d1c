"""Helpers of the deployment tests: paths, a scripted policy, fresh inputs."""

from dataclasses import replace
from pathlib import Path

import numpy as np

from drlth.deploy.config import load_robot
from drlth.deploy.types import BevMap, FpvMask, Goal, Odometry, Scan

ROOT = Path(__file__).resolve().parents[2]
CHECKPOINT = ROOT / "checkpoints" / "drlth-town02"
SIM_ROBOT = ROOT / "configs" / "robot" / "sim.yaml"


def sim_robot(**safety):
    """The simulator's robot YAML, with safety fields replaced."""
    r = load_robot(SIM_ROBOT)
    return replace(r, safety=replace(r.safety, **safety)) if safety else r


class ScriptedPolicy:
    """A policy backend that returns a fixed command and records its calls."""

    def __init__(self, v=1.0, w=0.4, raise_on=None):
        self.v, self.w, self.raise_on = v, w, raise_on or set()
        self.calls = []  # (first, goal) per call
        self.resets = 0

    def reset(self):
        self.resets += 1

    def step(self, fpv, bev, velocity, goal, first):
        self.calls.append((bool(first), goal.copy()))
        if len(self.calls) in self.raise_on:
            raise RuntimeError("boom")
        return self.v, self.w


def free_scan(t):
    """A scan that sees nothing (every beam at range_max)."""
    return Scan(t, np.full(360, 15.0, np.float32), 0.0, 2 * np.pi / 360, 0.0, 15.0)


def feed(nav, t, fpv=True, bev=True, scan=True, odom=True, goal=True):
    """Fresh inputs at time t (the sources not switched off)."""
    if fpv:
        nav.update(FpvMask(t, np.ones((84, 84), np.uint8)))
    if bev:
        nav.update(BevMap(t, np.ones((64, 64), np.uint8)))
    if scan:
        nav.update(free_scan(t))
    if odom:
        nav.update(Odometry(t, 0.0, 0.0, 0.0, 0.5, 0.0))
    if goal:
        nav.update(Goal(t, 20.0, 0.0))
