"""Raw VLP-16-like LiDAR: the column ray cast against a per-beam reference, point labels
against the map and the obstacles, range limits, weather, determinism."""

import math

import numpy as np
import pytest
from raw_reference import ref_lidar
from sensor_scenes import ORIGIN, RES, random_agents, random_map

from drlth.maps import load_town
from drlth.sim.sensors.raw import (
    RawLidarConfig,
    RawSensorConfig,
    RawSensorRig,
    SceneClass,
    cloud,
)
from drlth.sim.sensors.raw.appearance import A_LIDAR_RANGE, N_APPEARANCE, appearance, block_info

MD, MB = 25, 6
DCLS = np.array([SceneClass.PEDESTRIAN] * 20 + [SceneClass.CYCLIST] * 5, np.uint8)
BCLS = np.array([SceneClass.VEHICLE] * 3 + [SceneClass.PARKED_CAR] * 2 + [SceneClass.BARRIER])
EXACT = RawLidarConfig(range_noise=0.0)


def _scene(seed, spread=10.0):
    rng = np.random.default_rng(seed)
    drivable, occ = random_map(rng)
    occ[64:96, 64:96] = 0  # the robot (within 3 m of the origin) stands outside the walls
    discs, boxes = random_agents(rng, nd=MD, nb=MB, spread=spread)
    pose = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi))
    return drivable, occ, discs, boxes, pose


def _rig(drivable, occ, lidar=EXACT):
    return RawSensorRig.from_rasters(drivable, occ, ORIGIN, RES, RawSensorConfig(lidar=lidar),
                                     disc_classes=DCLS, box_classes=BCLS)  # fmt: skip


def _render(rig, pose, discs, boxes, weather=0, seed=1, step=0):
    return rig.render(
        np.asarray([pose], float), np.asarray([discs], np.float32),
        np.asarray([boxes], np.float32), np.array([weather]), np.array([seed], np.uint64),
        np.array([step]), camera=False,
    )  # fmt: skip


@pytest.mark.parametrize("seed", [30, 31])
def test_column_cast_matches_a_per_beam_reference(seed):
    drivable, occ, discs, boxes, pose = _scene(seed)
    rig = _rig(drivable, occ, RawLidarConfig(columns=360, range_noise=0.0))
    f = _render(rig, pose, discs, boxes)
    dist, lab = ref_lidar(pose, discs, boxes, DCLS, BCLS, rig, 1)
    np.testing.assert_array_equal(f.point_labels[0], lab)
    got = np.hypot(f.points[0, ..., 0] - rig.lidar_tables.mount_x, f.points[0, ..., 1])
    hit = lab != SceneClass.NONE
    np.testing.assert_allclose(got[hit], dist[hit], rtol=0, atol=2e-5)
    assert (f.points[0][~hit] == 0).all()
    seen = set(lab.ravel().tolist())
    assert {SceneClass.DRIVABLE, SceneClass.GROUND, SceneClass.PEDESTRIAN} <= seen
    assert seen & {SceneClass.BUILDING, SceneClass.VEGETATION}


def _to_world(pose, pts):
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = pts[:, 0].astype(float), pts[:, 1].astype(float)
    return x + c * px - s * py, y + s * px + c * py


def _check_labels_against_map(rig, pose, discs, boxes, dcls, bcls, drivable, seed=1):
    """Every labelled point lies on what its label says (returns the label counts)."""
    f = _render(rig, pose, discs, boxes, seed=seed)
    pts, lab = cloud(f, 0)
    wx, wy = _to_world(pose, pts)
    sc = rig.scene
    gx, gy = (wx - sc.ox) / sc.res, (wy - sc.oy) / sc.res
    ground = np.isin(lab, [SceneClass.DRIVABLE, SceneClass.GROUND])
    assert (pts[ground, 2] == 0).all()
    # ground: the map's class at the point (points within 1e-4 cell of a cell edge skipped)
    edge = (np.abs(gx - np.round(gx)) < 1e-4) | (np.abs(gy - np.round(gy)) < 1e-4)
    g = ground & ~edge
    col, row = np.floor(gx[g]).astype(int), np.floor(gy[g]).astype(int)
    np.testing.assert_array_equal(lab[g] == SceneClass.DRIVABLE, drivable[row, col])
    assert edge[ground].mean() < 0.01
    # walls: on the boundary of a void cell, below the block's top
    wall = np.isin(lab, [SceneClass.BUILDING, SceneClass.VEGETATION])
    ux, uy = (
        wx[wall] - (pose[0] + math.cos(pose[2]) * rig.lidar_tables.mount_x),
        wy[wall] - (pose[1] + math.sin(pose[2]) * rig.lidar_tables.mount_x),
    )
    n = np.hypot(ux, uy)
    inside_c = np.floor(gx[wall] + 1e-3 * ux / n).astype(int)
    inside_r = np.floor(gy[wall] + 1e-3 * uy / n).astype(int)
    before_c = np.floor(gx[wall] - 1e-3 * ux / n).astype(int)
    before_r = np.floor(gy[wall] - 1e-3 * uy / n).astype(int)
    assert (sc.code[inside_r, inside_c] & 2).all()
    assert not (sc.code[before_r, before_c] & 2).any()
    for c, r, z, lb in zip(inside_c, inside_r, pts[wall, 2], lab[wall]):
        cls, top, *_ = block_info(np.uint64(seed), c, r, sc.block, rig.weather_ranges)
        assert cls == lb and -1e-5 <= z <= top + 1e-5
    # agents: on the surface of a primitive of that class, between its foot and its top
    for k in np.flatnonzero(lab >= SceneClass.PEDESTRIAN):
        on = []
        for d, cl in zip(discs, dcls):
            if cl == lab[k] and d[2] > 0 and pts[k, 2] <= d[3] + 1e-5:
                side = abs(math.hypot(wx[k] - d[0], wy[k] - d[1]) - d[2]) < 1e-4
                top = (
                    abs(pts[k, 2] - d[3]) < 1e-5 and math.hypot(wx[k] - d[0], wy[k] - d[1]) <= d[2]
                )
                on.append(side or top)
        for b, cl in zip(boxes, bcls):
            if cl == lab[k] and b[3] > 0 and pts[k, 2] <= b[5] + 1e-5:
                c, s = math.cos(b[2]), math.sin(b[2])
                lx = c * (wx[k] - b[0]) + s * (wy[k] - b[1])
                ly = -s * (wx[k] - b[0]) + c * (wy[k] - b[1])
                inside = abs(lx) <= b[3] + 1e-4 and abs(ly) <= b[4] + 1e-4
                face = min(abs(abs(lx) - b[3]), abs(abs(ly) - b[4])) < 1e-4
                on.append(inside and (face or abs(pts[k, 2] - b[5]) < 1e-5))
        assert any(on), (k, lab[k], wx[k], wy[k], pts[k])
    return np.bincount(lab, minlength=len(SceneClass))


@pytest.mark.parametrize("seed", [32, 33, 34])
def test_point_labels_agree_with_the_map_random_scenes(seed):
    drivable, occ, discs, boxes, pose = _scene(seed)
    counts = _check_labels_against_map(_rig(drivable, occ), pose, discs, boxes, DCLS, BCLS,
                                       drivable)  # fmt: skip
    assert counts[SceneClass.DRIVABLE] > 500 and counts[SceneClass.GROUND] > 200
    assert counts[SceneClass.PEDESTRIAN] + counts[SceneClass.CYCLIST] > 20


def test_point_labels_agree_with_the_map_in_town02():
    town = load_town("Town02")
    rig = RawSensorRig.from_town(town, RawSensorConfig(lidar=EXACT), disc_classes=DCLS,
                                 box_classes=BCLS)  # fmt: skip
    # on a lane centre, heading along the lane, agents around
    k = 200
    x, y = (float(v) for v in town.lane_xy[k])
    pose = (x, y, float(town.lane_yaw[k]))
    rng = np.random.default_rng(35)
    discs, boxes = random_agents(rng, nd=MD, nb=MB, spread=8.0)
    discs[:, :2] += (x, y)
    boxes[:, :2] += (x, y)
    counts = _check_labels_against_map(rig, pose, discs, boxes, DCLS, BCLS, town.drivable)
    assert counts[SceneClass.DRIVABLE] > 1000 and counts[SceneClass.GROUND] > 100
    assert counts[SceneClass.BUILDING] + counts[SceneClass.VEGETATION] > 100


def test_ranges_within_limits_and_the_vlp16_layout():
    drivable, occ, discs, boxes, pose = _scene(36, spread=5.0)
    rig = _rig(drivable, occ, RawLidarConfig())  # with the range noise
    f = _render(rig, pose, discs, boxes)
    assert f.points.shape == (1, 16, 1800, 4) and f.point_labels.shape == (1, 16, 1800)
    pts, lab = cloud(f, 0)
    slant = np.sqrt((pts[:, 0] - 0.0) ** 2 + pts[:, 1] ** 2 + (pts[:, 2] - 1.1) ** 2)
    assert slant.max() <= 15.0 + 0.02 + 1e-4 and slant.min() >= 0.3 - 0.02
    el = np.degrees(np.arctan2(pts[:, 2] - 1.1, np.hypot(pts[:, 0], pts[:, 1])))
    assert el.min() > -15.5 and el.max() < 15.5
    # the ring at -15 deg meets flat ground 1.1 / tan(15 deg) = 4.105 m away
    ring0 = f.point_labels[0, 0] == SceneClass.DRIVABLE
    d0 = np.hypot(f.points[0, 0, ring0, 0], f.points[0, 0, ring0, 1])
    assert abs(np.median(d0) - 1.1 / math.tan(math.radians(15))) < 0.03
    assert ((f.points[0, :, :, 3] >= 0) & (f.points[0, :, :, 3] <= 1)).all()


def test_rain_drops_and_adds_near_returns_fog_shortens_the_range():
    drivable, occ, discs, boxes, pose = _scene(37)
    rig = _rig(drivable, occ, RawLidarConfig())
    sunny = _render(rig, pose, discs, boxes, weather=0, seed=4, step=3)
    rain = _render(rig, pose, discs, boxes, weather=3, seed=4, step=3)
    fog = _render(rig, pose, discs, boxes, weather=2, seed=4, step=3)
    n_sunny = (sunny.point_labels != SceneClass.NONE).sum()
    noise = rain.point_labels == SceneClass.NOISE
    assert 0.02 < noise.mean() < 0.08  # rain.spurious = 0.05 of all beams
    kept = (rain.point_labels != SceneClass.NONE) & ~noise
    lost = (sunny.point_labels != SceneClass.NONE) & ~kept
    assert 0.1 < lost.sum() / n_sunny < 0.2  # dropout 0.1 plus the spurious replacements
    r = np.linalg.norm(rain.points[0][noise[0]][:, :3] - [0.0, 0.0, 1.1], axis=1)
    assert r.min() >= 0.5 - 0.03 and r.max() <= 4.0 + 0.03
    # fog: the episode's range
    app = np.zeros(N_APPEARANCE)
    appearance(np.uint64(4), 2, rig.weather_ranges, app)
    rf = app[A_LIDAR_RANGE]
    assert 7.0 <= rf <= 12.0
    pts, _ = cloud(fog, 0)
    far = np.linalg.norm(pts[:, :3] - [0.0, 0.0, 1.1], axis=1)
    assert far.max() <= rf + 0.03 and far.max() > 0.7 * rf
    assert (fog.point_labels != SceneClass.NONE).sum() < n_sunny
    # seeded: the same draws again, new ones the next step
    again = _render(rig, pose, discs, boxes, weather=3, seed=4, step=3)
    np.testing.assert_array_equal(again.points, rain.points)
    later = _render(rig, pose, discs, boxes, weather=3, seed=4, step=4)
    assert (later.point_labels != rain.point_labels).any()
