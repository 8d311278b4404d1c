"""The Navigator's watchdog on a simulated clock: stale, missing and invalid inputs, a
raising policy, a stalled loop, and recovery. The command is never NaN."""

import math

import numpy as np
import pytest
from deploy_helpers import ScriptedPolicy, feed, free_scan, sim_robot

from drlth.deploy.navigator import Navigator
from drlth.deploy.types import BevMap, CameraImage, FpvMask, Odometry, Scan, State

PERIOD = 0.1


def nav_with(**kw):
    pol = ScriptedPolicy(**kw)
    return Navigator(sim_robot(), pol), pol


def run_until_ok(nav, t0=0.0, steps=3):
    t = t0
    for _ in range(steps):
        feed(nav, t)
        cmd = nav.step(t)
        t = round(t + PERIOD, 9)
    return cmd, t


def test_fresh_inputs_give_the_policy_command():
    nav, pol = nav_with(v=1.0, w=0.4)
    cmd, _ = run_until_ok(nav)
    assert (cmd.v, cmd.w, cmd.state) == (1.0, 0.4, State.OK)
    assert [c[0] for c in pol.calls] == [True, False, False]  # history starts once
    # the goal (20, 0) seen from (0, 0, yaw 0): distance 20, bearing 0
    assert np.allclose(pol.calls[-1][1], [20.0, 1.0, 0.0])


def test_missing_inputs_are_an_error():
    nav, _ = nav_with()
    feed(nav, 0.0, bev=False)
    cmd = nav.step(0.0)
    assert cmd.is_zero and cmd.state is State.ERROR
    assert any(r.startswith("bev: no data") for r in cmd.reasons)


@pytest.mark.parametrize("source", ["fpv", "scan", "odom"])
def test_stale_source_gives_zero_within_one_period(source):
    nav, pol = nav_with()
    cmd, t = run_until_ok(nav)
    last_fresh = t - PERIOD
    timeout = getattr(nav.robot.timeouts, f"{source}_s")
    first_zero = None
    while t < last_fresh + timeout + 3 * PERIOD:
        feed(nav, t, **{source: False})
        cmd = nav.step(t)
        if cmd.is_zero:
            first_zero = first_zero if first_zero is not None else t
            assert cmd.state is State.ERROR and any(f"{source}: stale" in r for r in cmd.reasons)
        else:
            assert t - last_fresh <= timeout + 1e-9  # moving only while fresh
        t = round(t + PERIOD, 9)
    assert first_zero is not None
    assert first_zero - (last_fresh + timeout) <= PERIOD + 1e-9
    # recovery: valid data again -> a command again, with the history restarted
    n = len(pol.calls)
    feed(nav, t)
    cmd = nav.step(t)
    assert cmd.state is State.OK and cmd.v == 1.0
    assert pol.calls[n][0] is True


@pytest.mark.parametrize(
    ("msg", "source"),
    [
        (Odometry(0.3, math.nan, 0.0, 0.0, 0.5, 0.0), "odom"),
        (Odometry(0.3, 0.0, 0.0, 0.0, math.inf, 0.0), "odom"),
        (FpvMask(0.3, np.full((84, 84), np.nan)), "fpv"),
        (FpvMask(0.3, np.ones((80, 84), np.uint8)), "fpv"),
        (BevMap(0.3, np.full((64, 64), 2, np.uint8)), "bev"),
        (Scan(0.3, np.full(360, np.nan, np.float32), 0.0, 0.01745, 0.0, 15.0), "scan"),
        (Scan(0.3, np.full(360, 5.0, np.float32), math.inf, 0.01745, 0.0, 15.0), "scan"),
    ],
)
def test_nan_inf_and_malformed_inputs_give_zero_never_nan(msg, source):
    nav, _ = nav_with()
    run_until_ok(nav)
    feed(nav, 0.3)
    assert nav.update(msg) is False
    cmd = nav.step(0.3)
    assert cmd.is_zero and cmd.state is State.ERROR
    assert any(r.startswith(f"{source}:") for r in cmd.reasons)
    assert math.isfinite(cmd.v) and math.isfinite(cmd.w)
    # the fault clears when the source sends valid data again
    feed(nav, 0.4)
    assert nav.step(0.4).state is State.OK


def test_inf_scan_returns_are_no_returns_not_faults():
    nav, _ = nav_with()
    run_until_ok(nav)
    feed(nav, 0.3, scan=False)
    assert nav.update(Scan(0.3, np.full(360, np.inf, np.float32), 0.0, 0.01745, 0.0, 15.0))
    assert nav.step(0.3).state is State.OK


def test_policy_that_raises_or_returns_nan_gives_zero_then_recovers():
    nav, pol = nav_with(raise_on={3})
    cmd, t = run_until_ok(nav, steps=2)
    feed(nav, t)
    cmd = nav.step(t)
    assert cmd.is_zero and cmd.state is State.ERROR
    assert "policy: RuntimeError: boom" in cmd.reasons
    t += PERIOD
    feed(nav, t)
    cmd = nav.step(t)
    assert cmd.state is State.OK and pol.calls[-1][0] is True  # history restarted
    pol.v = math.nan
    t += PERIOD
    feed(nav, t)
    cmd = nav.step(t)
    assert cmd.is_zero and cmd.state is State.ERROR and "non-finite" in cmd.reasons[0]


def test_stalled_loop():
    nav, pol = nav_with()
    cmd, t = run_until_ok(nav)  # last tick at 0.2
    # a publisher timer keeps sending; the last command becomes too old -> zero
    assert nav.command_for_publish(0.5).v == 1.0
    late = nav.command_for_publish(0.75)
    assert late.is_zero and late.state is State.ERROR and "old" in late.reasons[0]
    # the loop comes back after 0.55 s: this tick is an error, the next restarts the history
    feed(nav, 0.75)
    cmd = nav.step(0.75)
    assert cmd.is_zero and "stalled" in cmd.reasons[0]
    feed(nav, 0.85)
    cmd = nav.step(0.85)
    assert cmd.state is State.OK and pol.calls[-1][0] is True


def test_history_by_time_at_the_policy_period():
    nav, pol = nav_with()
    t = 0.0
    for _ in range(8):  # a 20 Hz loop, a 10 Hz policy
        feed(nav, t)
        assert nav.step(t).v == 1.0
        t = round(t + 0.05, 9)
    assert len(pol.calls) == 4


def test_out_of_order_stamp_and_camera_without_perception():
    nav, _ = nav_with()
    run_until_ok(nav)
    assert nav.update(free_scan(0.1)) is False  # older than the last scan (0.2)
    cmd = nav.step(0.3)
    assert cmd.is_zero and any("out-of-order" in r for r in cmd.reasons)
    assert nav.update(CameraImage(0.4, np.zeros((480, 640, 3), np.uint8))) is False
    feed(nav, 0.4, fpv=False)
    cmd = nav.step(0.4)
    assert any("learned perception" in r for r in cmd.reasons)


def test_arrived_gives_zero():
    from drlth.deploy.types import Goal

    nav, _ = nav_with()
    run_until_ok(nav)
    nav.update(Goal(0.3, 1.0, 0.5))  # 1.1 m away < goal_reach_m 1.5
    feed(nav, 0.3, goal=False)
    cmd = nav.step(0.3)
    assert cmd.is_zero and cmd.state is State.ARRIVED


def test_point_cloud_drops_the_ground_and_overhangs():
    from dataclasses import replace

    from drlth.deploy.types import PointCloud

    r = sim_robot()
    r = replace(r, extrinsics=replace(r.extrinsics, lidar=replace(r.extrinsics.lidar, z=0.75)))
    nav = Navigator(r, ScriptedPolicy())
    run_until_ok(nav)
    feed(nav, 0.3, scan=False)
    ground = [(1.3, y, -0.75) for y in np.linspace(-0.5, 0.5, 10)]  # z = 0 in the base frame
    above = [(1.3, y, 2.0) for y in np.linspace(-0.5, 0.5, 10)]  # 2.75 m: over the robot
    assert nav.update(PointCloud(0.3, np.array(ground + above)))
    assert nav.step(0.3).state is State.OK
    feed(nav, 0.4, scan=False)
    obstacle = [(1.3, y, 0.0) for y in (-0.2, 0.0, 0.2)]  # 0.75 m high, 0.2 m ahead
    assert nav.update(PointCloud(0.4, np.array(ground + obstacle)))
    cmd = nav.step(0.4)
    assert cmd.is_zero and cmd.state is State.STOPPED


def test_unreadable_messages_and_a_nan_clock_never_raise():
    nav, _ = nav_with()
    run_until_ok(nav)
    feed(nav, 0.3, odom=False)
    assert nav.update(Odometry(0.3, None, 0.0, 0.0, 0.5, 0.0)) is False  # TypeError inside
    cmd = nav.step(0.3)
    assert cmd.is_zero and any(r.startswith("odom:") for r in cmd.reasons)
    cmd = nav.step(math.nan)
    assert cmd.is_zero and cmd.state is State.ERROR and "clock" in cmd.reasons[0]


def test_clock_jump_back_restarts_without_sticking():
    nav, pol = nav_with()
    run_until_ok(nav, t0=100.0)  # ticks at 100.0 .. 100.2
    cmd = nav.step(5.0)  # a looped bag or a restarted simulation
    assert cmd.is_zero and "jumped back" in cmd.reasons[0]
    n = len(pol.calls)
    feed(nav, 5.1, goal=False)  # older stamps than before the jump are accepted again
    cmd = nav.step(5.1)
    assert cmd.state is State.OK and pol.calls[n][0] is True
