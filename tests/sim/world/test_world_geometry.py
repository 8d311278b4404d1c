"""Exact collision geometry of the rotated robot box, against a brute-force sampling oracle."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drlth.sim.geometry import OrientedBox, box_box_overlap, box_off_grid, disc_box_distance


def _box_points(cx, cy, yaw, hl, hw, n=60):
    u, v = np.meshgrid(np.linspace(-hl, hl, n), np.linspace(-hw, hw, n))
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([cx + c * u - s * v, cy + s * u + c * v], -1).reshape(-1, 2)


def test_disc_box_distance_hand_values():
    # robot box 2.2 x 1.5 at the origin facing +x
    assert disc_box_distance(3.1, 0.0, 0.5, 0, 0, 0.0, 1.1, 0.75) == np.float64(1.5)
    assert disc_box_distance(0.0, 2.0, 0.25, 0, 0, 0.0, 1.1, 0.75) == np.float64(1.0)
    # same box turned by 90 deg: the long side now lies along y
    assert math.isclose(disc_box_distance(0.0, 2.0, 0.25, 0, 0, math.pi / 2, 1.1, 0.75), 0.65)
    # corner: distance to (1.1, 0.75)
    d = disc_box_distance(2.1, 1.75, 0.0, 0, 0, 0.0, 1.1, 0.75)
    assert math.isclose(d, math.sqrt(2.0))
    assert disc_box_distance(0.5, 0.0, 0.1, 0, 0, 0.0, 1.1, 0.75) < 0


@settings(max_examples=150, deadline=None)
@given(
    st.floats(-4, 4), st.floats(-4, 4), st.floats(-math.pi, math.pi),
    st.floats(-4, 4), st.floats(-4, 4), st.floats(-math.pi, math.pi),
    st.floats(0.2, 2.5), st.floats(0.1, 1.0),
)  # fmt: skip
def test_box_box_overlap_agrees_with_sampling(ax, ay, ayaw, bx, by, byaw, bhl, bhw):
    got = box_box_overlap(OrientedBox(ax, ay, ayaw, 1.1, 0.75), OrientedBox(bx, by, byaw, bhl, bhw))
    pts = _box_points(bx, by, byaw, bhl, bhw)
    d = [disc_box_distance(p[0], p[1], 0.0, ax, ay, ayaw, 1.1, 0.75) for p in pts]
    sampled = min(d) < 0
    margin = min(abs(x) for x in d)
    if margin > 0.1:  # away from grazing contact the sampled answer is exact
        assert got == sampled


def test_box_off_grid_detects_a_corner_over_the_edge():
    allowed = np.zeros((40, 40), np.uint8)
    allowed[10:30, 10:30] = 1  # 5 m x 5 m drivable square at 0.25 m cells, origin 0
    assert not box_off_grid(OrientedBox(5.0, 5.0, 0.0, 1.1, 0.75), allowed, 0.0, 0.0, 0.25, 0.25)
    # rotate by 45 deg near the edge: the corner pokes out although the centre is inside
    assert box_off_grid(
        OrientedBox(6.3, 5.0, math.pi / 4, 1.1, 0.75), allowed, 0.0, 0.0, 0.25, 0.25
    )
    assert not box_off_grid(OrientedBox(6.3, 5.0, 0.0, 1.1, 0.75), allowed, 0.0, 0.0, 0.25, 0.25)
