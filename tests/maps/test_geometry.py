"""Plan-view primitives against closed-form values and independent integrations."""

from __future__ import annotations

import numpy as np
import pytest

from drlth.maps.geometry import Geometry, Poly3, eval_piecewise, eval_plan_view


def test_line_closed_form():
    g = Geometry(s=0.0, x=1.0, y=2.0, hdg=0.5, length=10.0, kind="line")
    x, y, h = g.evaluate(np.array([0.0, 4.0, 10.0]))
    np.testing.assert_allclose(x, 1.0 + np.array([0, 4, 10]) * np.cos(0.5), atol=1e-12)
    np.testing.assert_allclose(y, 2.0 + np.array([0, 4, 10]) * np.sin(0.5), atol=1e-12)
    np.testing.assert_allclose(h, 0.5)


@pytest.mark.parametrize("k", [0.1, -0.05])
def test_arc_closed_form(k):
    # A quarter-ish arc from the origin heading +x: centre at (0, 1/k).
    g = Geometry(s=0.0, x=0.0, y=0.0, hdg=0.0, length=12.0, kind="arc", params={"curvature": k})
    u = np.linspace(0, 12, 7)
    x, y, h = g.evaluate(u)
    r = 1.0 / k
    np.testing.assert_allclose(x, r * np.sin(k * u), atol=1e-12)
    np.testing.assert_allclose(y, r * (1 - np.cos(k * u)), atol=1e-12)
    np.testing.assert_allclose(h, k * u, atol=1e-12)
    np.testing.assert_allclose(np.hypot(x, y - r), abs(r), atol=1e-12)  # on the circle


def test_spiral_matches_fresnel():
    special = pytest.importorskip("scipy.special")
    # Clothoid from curvature 0 to 0.2 over 15 m: kappa = a u, a = 0.2/15, heading a u^2/2.
    length, k1 = 15.0, 0.2
    a = k1 / length
    g = Geometry(0.0, 0.0, 0.0, 0.0, length, "spiral", {"curvStart": 0.0, "curvEnd": k1})
    u = np.linspace(0, length, 11)
    x, y, h = g.evaluate(u)
    # x = int cos(a t^2/2) dt = sqrt(pi/a) C(u sqrt(a/pi)); scipy's fresnel returns (S, C).
    scale = np.sqrt(np.pi / a)
    S, C = special.fresnel(u / scale)
    np.testing.assert_allclose(x, scale * C, atol=1e-5)  # 10 um
    np.testing.assert_allclose(y, scale * S, atol=1e-5)
    np.testing.assert_allclose(h, 0.5 * a * u**2, atol=1e-12)


def test_spiral_constant_curvature_is_arc():
    arc = Geometry(0, 3.0, -1.0, 0.3, 20.0, "arc", {"curvature": 0.07})
    spi = Geometry(0, 3.0, -1.0, 0.3, 20.0, "spiral", {"curvStart": 0.07, "curvEnd": 0.07})
    u = np.linspace(0, 20, 9)
    for a, b in zip(arc.evaluate(u), spi.evaluate(u)):
        np.testing.assert_allclose(a, b, atol=1e-7)


def test_poly3_lies_on_cubic_and_has_arc_length():
    c = 0.02
    g = Geometry(0, 0.0, 0.0, 0.0, 10.0, "poly3", {"a": 0.0, "b": 0.0, "c": c, "d": 0.0})
    x, y, h = g.evaluate(np.array([0.0, 5.0, 10.0]))
    np.testing.assert_allclose(y, c * x**2, atol=1e-5)  # on v = c u^2 (hdg 0: u = x)
    # arc length of v = c u^2 from 0 to X, closed form
    X = x[2]
    q = np.sqrt(1 + 4 * c**2 * X**2)
    arc = 0.5 * X * q + np.arcsinh(2 * c * X) / (4 * c)
    assert arc == pytest.approx(10.0, abs=1e-4)
    assert h[2] == pytest.approx(np.arctan(2 * c * X), abs=1e-4)


def test_param_poly3_normalized_and_arclength_are_the_line():
    line = Geometry(0, 1.0, 1.0, 1.2, 8.0, "line")
    pn = Geometry(0, 1.0, 1.0, 1.2, 8.0, "paramPoly3", {"bU": 8.0, "pRange": "normalized"})
    pa = Geometry(0, 1.0, 1.0, 1.2, 8.0, "paramPoly3", {"bU": 1.0, "pRange": "arcLength"})
    u = np.array([0.0, 3.0, 8.0])
    for g in (pn, pa):
        for a, b in zip(line.evaluate(u), g.evaluate(u)):
            np.testing.assert_allclose(a, b, atol=1e-9)


def test_plan_view_chains_records():
    g1 = Geometry(0.0, 0.0, 0.0, 0.0, 10.0, "line")
    g2 = Geometry(10.0, 10.0, 0.0, 0.0, 5.0, "arc", {"curvature": 0.1})
    x, y, h = eval_plan_view((g1, g2), np.array([5.0, 10.0, 15.0]))
    np.testing.assert_allclose(x, [5.0, 10.0, 10.0 + 10 * np.sin(0.5)], atol=1e-12)
    np.testing.assert_allclose(y, [0.0, 0.0, 10 * (1 - np.cos(0.5))], atol=1e-12)


def test_piecewise_left_limit_at_section_end():
    recs = (Poly3(0.0, 1.0, 0.5, 0.0, 0.0), Poly3(2.0, 7.0, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(eval_piecewise(recs, np.array([1.0, 2.0, 3.0])), [1.5, 7.0, 7.0])
    # sampling a section that ends at 2.0: its end takes the first record's value
    np.testing.assert_allclose(eval_piecewise(recs, np.array([2.0]), s_end=2.0), [2.0])
