"""Raw-sensor scene: ground materials, kerbs, road paint, street lights, the look per seed."""

import numpy as np

from drlth.maps import load_town
from drlth.maps.town import Surface
from drlth.sim.sensors.raw.appearance import (
    A_GROUND,
    A_LIDAR_RANGE,
    A_SUN,
    A_VISIBILITY,
    N_APPEARANCE,
    appearance,
    weather_ranges,
)
from drlth.sim.sensors.raw.config import RawSensorConfig
from drlth.sim.sensors.raw.scene import (
    M_KERB,
    M_ROAD,
    M_SIDEWALK,
    M_VOID,
    P_NONE,
    P_WHITE,
    P_YELLOW,
    materials,
    road_paint,
    street_lights,
)
from drlth.sim.walkers import walk_levels


def test_materials_mark_the_kerb():
    s = np.full((6, 6), Surface.SIDEWALK, np.uint8)
    s[:, :2] = Surface.DRIVING
    s[:, 5] = Surface.VOID
    m = materials(s)
    assert (m[:, :2] == M_ROAD).all() and (m[:, 2] == M_KERB).all()
    assert (m[:, 3:5] == M_SIDEWALK).all() and (m[:, 5] == M_VOID).all()


def test_town02_paint_lies_on_the_road_and_has_all_kinds():
    town = load_town("Town02")
    walk = walk_levels(town.surface, town.resolution, 4.0)
    paint = road_paint(town, walk)
    assert paint.shape == (2 * town.surface.shape[0], 2 * town.surface.shape[1])
    on = np.kron(town.drivable, np.ones((2, 2), bool))
    assert (paint[~on] == P_NONE).all()
    road = on.sum()
    white = (paint == P_WHITE).sum() / road
    yellow = (paint == P_YELLOW).sum() / road
    assert 0.01 < white < 0.2 and 0.003 < yellow < 0.05, (white, yellow)
    # zebra stripes: about half of the crosswalk band's paint cells
    band = np.kron(walk == 3, np.ones((2, 2), bool))
    zebra = (paint[band] == P_WHITE).mean()
    assert 0.3 < zebra < 0.7


def test_street_lights_stand_on_kerbs_about_one_per_square():
    town = load_town("Town02")
    mat = materials(np.asarray(town.surface))
    light, lamps = street_lights(mat, town.origin, town.resolution, 28.0, 4.5)
    col = np.floor((lamps[:, 0] - town.origin[0]) / town.resolution).astype(int)
    row = np.floor((lamps[:, 1] - town.origin[1]) / town.resolution).astype(int)
    assert (mat[row, col] == M_KERB).all()
    area = mat.size * town.resolution**2
    assert 0.2 < len(lamps) / (area / 28.0**2) < 1.0
    assert (light[row, col] == 255).all()
    far = np.ones_like(light, bool)
    for r, c in zip(row, col):
        far[max(r - 56, 0) : r + 57, max(c - 56, 0) : c + 57] = False
    assert (light[far] == 0).all()  # pools end at 3 radii (54 cells)


def test_the_look_is_fixed_by_the_seed_and_the_weather():
    wr = weather_ranges(RawSensorConfig())
    rows = {}
    for seed in (1, 2):
        for w in range(4):
            a = np.zeros(N_APPEARANCE)
            appearance(np.uint64(seed), w, wr, a)
            b = np.zeros(N_APPEARANCE)
            appearance(np.uint64(seed), w, wr, b)
            np.testing.assert_array_equal(a, b)
            rows[seed, w] = a
    assert not np.allclose(
        rows[1, 0][A_GROUND : A_GROUND + 21], rows[2, 0][A_GROUND : A_GROUND + 21]
    )
    assert abs(np.linalg.norm(rows[1, 0][A_SUN : A_SUN + 3]) - 1.0) < 1e-12
    assert 12.0 <= rows[1, 2][A_VISIBILITY] <= 35.0  # fog's visibility range
    assert 80.0 <= rows[1, 3][A_VISIBILITY] <= 200.0  # rain's haze
    assert 7.0 <= rows[1, 2][A_LIDAR_RANGE] <= 12.0 and rows[1, 0][A_LIDAR_RANGE] == 15.0
