"""WeightedDraw reproduces Generator.choice(n, p=w) draw for draw (spawning relies on it)."""

import numpy as np
import pytest

from drlth.sim.rng import WeightedDraw


@pytest.mark.parametrize("n", [1, 2, 7, 300])
def test_weighted_draw_equals_numpy_choice(n):
    w = np.random.default_rng(n).random(n) + 0.01
    w[0] = 0.0 if n > 1 else w[0]  # a zero weight is never drawn by either
    w /= w.sum()
    draw = WeightedDraw(w)
    a = np.random.default_rng(5)
    b = np.random.default_rng(5)
    got = [draw(a) for _ in range(5000)]
    ref = [int(b.choice(n, p=w)) for _ in range(5000)]
    assert got == ref
    # the generators are left in the same state
    assert a.random() == b.random()
