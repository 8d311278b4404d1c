"""Raw RGB camera: the label image equals the FPV mask, the geometry against a per-pixel
reference, determinism, the per-episode look and the weather."""

import math

import numpy as np
import pytest
from raw_reference import ref_semantic
from sensor_scenes import ORIGIN, RES, make_rig, observe_one, random_agents, random_map

from drlth.sim.sensors import SensorConfig
from drlth.sim.sensors.raw import RawCameraConfig, RawSensorConfig, RawSensorRig, SceneClass

MD, MB = 25, 6
DCLS = np.array([SceneClass.PEDESTRIAN] * 20 + [SceneClass.CYCLIST] * 5, np.uint8)
BCLS = np.array([SceneClass.VEHICLE] * 3 + [SceneClass.PARKED_CAR] * 2 + [SceneClass.BARRIER])


def _scene(seed, occluders=True):
    rng = np.random.default_rng(seed)
    drivable, occ = random_map(rng, occluders=occluders)
    discs, boxes = random_agents(rng, nd=MD, nb=MB, spread=12.0)
    pose = (rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-math.pi, math.pi))
    return drivable, occ, discs, boxes, pose


def _raw_rig(drivable, occ, size=84, sensor=None):
    cfg = RawSensorConfig(camera=RawCameraConfig(width=size, height=size))
    return RawSensorRig.from_rasters(drivable, occ, ORIGIN, RES, cfg, sensor,
                                     disc_classes=DCLS, box_classes=BCLS)  # fmt: skip


def _render(rig, poses, discs, boxes, weather=0, seed=1, step=0, **kw):
    e = len(poses)
    return rig.render(
        np.asarray(poses, float), np.asarray(discs, np.float32), np.asarray(boxes, np.float32),
        np.full(e, weather), np.full(e, seed, np.uint64), np.full(e, step), **kw,
    )  # fmt: skip


@pytest.mark.parametrize("seed", [10, 11, 12, 13, 14, 15])
def test_label_equals_the_fpv_mask(seed):
    drivable, occ, discs, boxes, pose = _scene(seed)
    fpv, _, _ = observe_one(make_rig(drivable, occ), pose, discs, boxes)
    f = _render(_raw_rig(drivable, occ), [pose], [discs], [boxes])
    np.testing.assert_array_equal(f.label[0], fpv)
    assert 100 < fpv.sum() < 84 * 84 - 100  # both classes are there


def test_label_equals_the_fpv_mask_at_the_teachers_size():
    # the FPV mask at 168x168 with its occluder rays scaled as the camera scales them
    drivable, occ, discs, boxes, pose = _scene(16)
    sensor = SensorConfig(fpv_width=168, fpv_height=168, camera_occluder_rays=512)
    fpv, _, _ = observe_one(make_rig(drivable, occ, sensor), pose, discs, boxes)
    f = _render(_raw_rig(drivable, occ, 168), [pose], [discs], [boxes])
    assert f.rgb.shape == (1, 168, 168, 3)
    np.testing.assert_array_equal(f.label[0], fpv)


def test_label_is_the_same_in_every_weather():
    drivable, occ, discs, boxes, pose = _scene(17)
    rig = _raw_rig(drivable, occ)
    labels = [_render(rig, [pose], [discs], [boxes], weather=w).label[0] for w in range(4)]
    for lab in labels[1:]:
        np.testing.assert_array_equal(lab, labels[0])


@pytest.mark.parametrize("seed", [20, 21])
def test_semantic_image_matches_a_per_pixel_reference(seed):
    drivable, occ, discs, boxes, pose = _scene(seed, occluders=False)
    f = _render(_raw_rig(drivable, occ), [pose], [discs], [boxes])
    ref = ref_semantic(pose, discs, boxes, DCLS, BCLS, drivable, ORIGIN, RES, SensorConfig(),
                       84, 84)  # fmt: skip
    np.testing.assert_array_equal(f.semantic[0], ref)
    assert {SceneClass.PEDESTRIAN, SceneClass.DRIVABLE, SceneClass.NONE} <= set(ref.ravel())


def test_semantic_image_agrees_with_the_label():
    drivable, occ, discs, boxes, pose = _scene(22)
    f = _render(_raw_rig(drivable, occ), [pose], [discs], [boxes])
    sem, lab = f.semantic[0], f.label[0]
    assert (sem[lab == 1] == SceneClass.DRIVABLE).all()
    assert (sem == SceneClass.BUILDING).sum() + (sem == SceneClass.VEGETATION).sum() > 100


def test_walls_hide_the_ground_and_stand_between_ground_and_sky():
    # a wall of void cells across the road 12 m ahead of the robot
    drivable = np.ones((160, 160), bool)
    occ = np.zeros((160, 160), np.uint8)
    occ[:, 128:132] = 1  # x in [12, 13) m
    drivable[occ == 1] = False
    f = _render(_raw_rig(drivable, occ), [(0.0, 0.0, 0.0)], [np.zeros((MD, 4))],
                [np.zeros((MB, 6))])  # fmt: skip
    sem = f.semantic[0]
    col = sem[:, 42]  # the centre column, top to bottom: sky, wall, ground
    top = np.flatnonzero(col != SceneClass.NONE)[0]
    wall = col[top:]
    first_ground = top + np.flatnonzero(wall == SceneClass.DRIVABLE)[0]
    assert top > 0 and (col[:top] == SceneClass.NONE).all()
    assert np.isin(col[top:first_ground], [SceneClass.BUILDING, SceneClass.VEGETATION]).all()
    assert (col[first_ground:] == SceneClass.DRIVABLE).all()
    # the wall's foot: the ground point of the first ground row lies before the wall
    v = first_ground
    b = (v + 0.5 - 42) / (42 / math.tan(math.radians(45)))
    p = math.radians(10)
    dist = 1.2 * (math.cos(p) - b * math.sin(p)) / (b * math.cos(p) + math.sin(p))
    assert 10.9 - 2.0 < dist < 10.9  # the wall is 10.9 m from the camera (1.1 m ahead)


def test_same_seed_same_images_any_batch():
    drivable, occ, discs, boxes, pose = _scene(23)
    rig = _raw_rig(drivable, occ)
    a = _render(rig, [pose], [discs], [boxes], weather=3, seed=5, step=7)
    b = _render(rig, [pose], [discs], [boxes], weather=3, seed=5, step=7)
    np.testing.assert_array_equal(a.rgb, b.rgb)
    np.testing.assert_array_equal(a.points, b.points)
    # the same env in the middle of a batch, rendered in parallel
    _, _, d2, b2, p2 = _scene(24)
    e = rig.render(
        np.array([p2, pose, p2], float), np.stack([d2, discs, d2]), np.stack([b2, boxes, b2]),
        np.array([0, 3, 1]), np.array([9, 5, 9], np.uint64), np.array([1, 7, 1]),
    )  # fmt: skip
    for name in ("rgb", "label", "semantic", "points", "point_labels"):
        np.testing.assert_array_equal(getattr(e, name)[1], getattr(a, name)[0])
    s = _render(rig, [pose], [discs], [boxes], weather=3, seed=5, step=7, parallel=False)
    np.testing.assert_array_equal(s.rgb, a.rgb)


def test_a_new_episode_seed_gives_a_new_look():
    drivable, occ, discs, boxes, pose = _scene(25, occluders=False)  # (heights vary too)
    rig = _raw_rig(drivable, occ)
    frames = [_render(rig, [pose], [discs], [boxes], seed=s) for s in (1, 2, 3, 4)]
    ground = frames[0].semantic[0] == SceneClass.DRIVABLE
    # the same scene (same classes), other colours: the road's mean colour moves well
    # beyond the noise (about 1 level)
    means = np.array([f.rgb[0][ground].mean(0) for f in frames])  # [4, 3]
    assert (means.max(0) - means.min(0)).max() > 8.0
    for f in frames[1:]:
        np.testing.assert_array_equal(f.semantic, frames[0].semantic)


def test_weather_changes_the_image_as_modelled():
    drivable, occ, discs, boxes, pose = _scene(26, occluders=False)
    rig = _raw_rig(drivable, occ)
    seeds = range(1, 9)
    lum = {}
    for w in range(4):
        vals = [
            _render(rig, [pose], [discs], [boxes], weather=w, seed=s).rgb[0].mean() for s in seeds
        ]
        lum[w] = float(np.mean(vals))
    assert lum[1] < 0.5 * lum[0]  # night is dark
    f = _render(rig, [pose], [discs], [boxes], weather=2, seed=3)
    sem = f.semantic[0]
    # fog: far ground is near the fog's colour, near ground is not
    img = f.rgb[0].astype(float)
    near = img[-10:][sem[-10:] != SceneClass.NONE]
    rows = np.flatnonzero((sem == SceneClass.DRIVABLE).any(1))
    far = img[rows[0] : rows[0] + 3][sem[rows[0] : rows[0] + 3] == SceneClass.DRIVABLE]
    sky = img[sem == SceneClass.NONE]
    assert np.abs(far.mean(0) - sky.mean(0)).max() < np.abs(near.mean(0) - sky.mean(0)).max()
    # rain: streaks and noise change from one step to the next; the label does not
    a = _render(rig, [pose], [discs], [boxes], weather=3, seed=3, step=1)
    b = _render(rig, [pose], [discs], [boxes], weather=3, seed=3, step=2)
    assert (a.rgb != b.rgb).any(axis=-1).mean() > 0.3
    np.testing.assert_array_equal(a.label, b.label)
