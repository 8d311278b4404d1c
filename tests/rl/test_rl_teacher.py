"""The privileged teacher of the behaviour-cloning warm start (drlth.rl.teacher)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from drlth.envs import make_vec
from drlth.rl.teacher import PrivilegedTeacher, TeacherConfig
from drlth.rl.vecinfo import final_info_value
from drlth.sim.scenario import Route
from drlth.sim.world import WorldConfig


def test_teacher_follows_the_route_polyline_to_the_goal_on_turning_routes():
    # Tuning seeds on which pure pursuit of the 10 m subgoals (the route follower) cut a
    # right turn through the kerb; with the crowd removed only the road remains.
    seeds = [990010, 990015, 990016]
    empty = {"pedestrians": 0, "cyclists": 0, "vehicles": 0, "parked_cars": 0, "barriers": 0}
    env = make_vec("DRLTH/Town02-Task1-v0", num_envs=3, history=1, scenario=empty)
    env.reset(seed=seeds)
    teacher = PrivilegedTeacher(env)
    outcome = [None] * 3
    for _ in range(3000):
        _, _, term, trunc, info = env.step(teacher.act())
        rows = np.flatnonzero(np.asarray(term) | np.asarray(trunc))
        for e, o in zip(rows, final_info_value(info, "outcome", rows, "?")):
            outcome[e] = outcome[e] or str(o)
        if all(outcome):
            break
    env.close()
    assert outcome == ["success"] * 3


def _fake_env(agents: np.ndarray):
    pts = np.stack([np.arange(0.0, 60.0), np.zeros(60)], axis=1)
    route = Route((0,), pts, np.zeros(60), pts[::10], 59.0)
    world = SimpleNamespace(
        num_envs=1,
        config=WorldConfig(),  # the robot's bounds and box
        routes=[route],
        robot_pose=np.array([[0.0, 0.0, 0.0]]),
        robot_v=np.array([1.0]),
        subgoal_index=np.array([1]),
        agents_robot_frame=lambda k, radius: agents[None],
    )
    return SimpleNamespace(core=SimpleNamespace(world=world))


def _agent(px, py, vx, vy, cls=1.0):
    a = np.zeros((32, 7), np.float32)
    a[0] = (px, py, vx, vy, 0.3, cls, 1.0)
    return a


def test_teacher_drives_on_a_free_road_and_stops_for_a_crossing_pedestrian():
    free = PrivilegedTeacher(_fake_env(np.zeros((32, 7), np.float32))).act()[0]
    assert free[0] > 1.9 and abs(free[1]) < 1e-3
    # 3 m ahead, 1.5 m to the right, walking left at 1.2 m/s: in the corridor within 1.5 s
    crossing = PrivilegedTeacher(_fake_env(_agent(3.0, -1.5, 0.0, 1.2))).act()[0]
    assert crossing[0] == 0.0
    # the same pedestrian walking away to the right never enters the corridor
    leaving = PrivilegedTeacher(_fake_env(_agent(3.0, -1.5, 0.0, -1.2))).act()[0]
    assert leaving[0] > 1.9
    # a static obstacle (class 4) is ignored: statics are placed clear of the route
    static = PrivilegedTeacher(_fake_env(_agent(3.0, 0.0, 0.0, 0.0, cls=4.0))).act()[0]
    assert static[0] > 1.9


def test_teacher_steers_around_a_standing_pedestrian_on_the_path():
    t = PrivilegedTeacher(_fake_env(_agent(5.0, 0.0, 0.0, 0.0)))
    t.act()  # sees the block and shifts its path (acts on it from the next step)
    assert t._offset[0] > 1.0  # passes on the left (overtaking side)
    a = t.act()[0]
    assert a[0] > 0.5 and a[1] > 0.05  # drives on, turning left


def _agents(*rows):
    a = np.zeros((32, 7), np.float32)
    for i, r in enumerate(rows):
        a[i] = (*r, 0.3, 1.0, 1.0)  # pedestrians of radius 0.3 m
    return a


def test_evading_teacher_drives_out_of_the_way_of_a_pedestrian_walking_into_it():
    crossing = (3.0, -1.5, 0.0, 1.2)  # the one it stops for, as above
    rear = (-1.2, -0.9, 1.0, 0.6)  # from behind on the right, reaching the robot in ~1.5 s

    def act(agents, evade_s):
        env = _fake_env(agents)
        env.core.world.robot_v[:] = 0.0
        return PrivilegedTeacher(env, TeacherConfig(evade_s=evade_s)).act()[0]

    # stopped for the crossing pedestrian: the first teacher stays, and is hit from behind
    assert act(_agents(crossing, rear), 0.0)[0] == 0.0
    # the evading teacher moves on, but not at full speed into the crossing pedestrian
    v = act(_agents(crossing, rear), 1.5)[0]
    assert 0.5 <= v < 1.5
    # with no one walking into it, it keeps the first teacher's commands
    assert act(_agents(crossing), 1.5)[0] == 0.0
    np.testing.assert_array_equal(act(_agents(rear), 1.5), act(_agents(rear), 0.0))


def test_a_car_in_the_next_lane_blocks_only_the_disc_teacher():
    # a 4.5 x 1.9 m car standing 8 m ahead: its disc (the half diagonal, 2.44 m) reaches
    # into the corridor from 3.5 m to the side, its body (half width 0.95 m) does not
    def act(py, vehicle_lateral_m):
        a = np.zeros((32, 7), np.float32)
        a[0] = (8.0, py, 0.0, 0.0, 2.44, 3.0, 1.0)
        env = _fake_env(a)
        env.core.world.robot_v[:] = 0.0
        cfg = TeacherConfig(vehicle_lateral_m=vehicle_lateral_m)
        return PrivilegedTeacher(env, cfg).act()[0]

    assert act(3.5, None)[0] == 0.0
    assert act(3.5, 1.2)[0] > 1.9
    # the same car 1 m to the side stops both
    assert act(1.0, None)[0] == 0.0 and act(1.0, 1.2)[0] == 0.0


def _turn_env(sign: float):
    """A route straight along x to (10, 0), then turning left (sign 1) or right (-1); the
    robot at (7, 0) driving at 2 m/s with subgoal 1 = (10, 0) current."""
    pts = np.concatenate(
        [
            np.stack([np.arange(0.0, 10.0), np.zeros(10)], axis=1),
            np.stack([np.full(11, 10.0), sign * np.arange(0.0, 11.0)], axis=1),
        ]
    )
    yaw = np.where(np.arange(len(pts)) < 10, 0.0, sign * np.pi / 2)
    route = Route((0,), pts, yaw, pts[[0, 10, 20]], 20.0)
    world = SimpleNamespace(
        num_envs=1,
        config=WorldConfig(),  # the robot's bounds and box
        routes=[route],
        robot_pose=np.array([[7.0, 0.0, 0.0]]),
        robot_v=np.array([2.0]),
        subgoal_index=np.array([1]),
        agents_robot_frame=lambda k, radius: np.zeros((1, 32, 7), np.float32),
    )
    return SimpleNamespace(core=SimpleNamespace(world=world))


def test_teacher_labels_depend_on_the_route_only_up_to_the_current_subgoal():
    from drlth.rl.teacher import TeacherConfig

    # Capped (the default): the student sees subgoal 1 straight ahead either way, and the
    # labels agree (straight on); the uncapped teacher already turns towards the unseen leg.
    left, right = (PrivilegedTeacher(_turn_env(s)).act()[0] for s in (1.0, -1.0))
    np.testing.assert_array_equal(left, right)
    assert left[1] == 0.0 and left[0] > 1.0
    free = TeacherConfig(subgoal_cap_m=None)
    left, right = (PrivilegedTeacher(_turn_env(s), free).act()[0] for s in (1.0, -1.0))
    assert left[1] > 0.1 and right[1] < -0.1
    # once subgoal 2 is current, the capped teacher turns
    env = _turn_env(1.0)
    env.core.world.subgoal_index[0] = 2
    assert PrivilegedTeacher(env).act()[0][1] > 0.1
