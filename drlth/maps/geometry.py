"""OpenDRIVE 1.4 plan-view geometry: evaluate the reference line at arc lengths.

Each ``<geometry>`` record starts at ``(x, y)`` with heading ``hdg`` and runs for
``length`` metres of arc. The supported primitives are

- ``line``: straight, heading constant;
- ``arc``: constant curvature :math:`\\kappa`,
  :math:`x(u) = x_0 + (\\sin(h + \\kappa u) - \\sin h) / \\kappa`,
  :math:`y(u) = y_0 - (\\cos(h + \\kappa u) - \\cos h) / \\kappa`;
- ``spiral``: curvature linear in arc length (Euler/clothoid),
  :math:`\\kappa(u) = \\kappa_0 + (\\kappa_1 - \\kappa_0) u / L`, position integrated
  numerically from the closed-form heading :math:`h + \\kappa_0 u + \\tfrac12 \\kappa' u^2`;
- ``poly3``: local lateral offset :math:`v(u) = a + b u + c u^2 + d u^3` in the
  frame of the record start, ``u`` along the start heading;
- ``paramPoly3``: :math:`u(p), v(p)` cubic in ``p``, ``pRange`` ``arcLength``
  (p in metres) or ``normalized`` (p in [0, 1]).

For ``poly3`` and ``paramPoly3`` the parameter is not arc length, so the curve
is sampled densely and arc length is inverted by interpolation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Step of the dense sampling used for numerical integration / inversion [m].
_DENSE_STEP = 0.02


@dataclass(frozen=True)
class Geometry:
    """One ``<planView><geometry>`` record.

    :param s: start arc length along the road reference line [m].
    :param x: world x of the record start [m].
    :param y: world y of the record start [m].
    :param hdg: heading at the start [rad].
    :param length: arc length of the record [m].
    :param kind: ``line``, ``arc``, ``spiral``, ``poly3`` or ``paramPoly3``.
    :param params: the primitive's attributes (``curvature``; ``curvStart``,
        ``curvEnd``; ``a``..``d``; ``aU``..``dV`` and ``pRange``).
    """

    s: float
    x: float
    y: float
    hdg: float
    length: float
    kind: str
    params: dict = field(default_factory=dict)

    def evaluate(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position and heading at local arc lengths ``u`` [m], shape [N] each.

        :returns: ``(x, y, hdg)``, world frame [m, m, rad], shape [N] each.
        """
        u = np.clip(np.asarray(u, dtype=np.float64), 0.0, self.length)
        fn = _EVALUATORS[self.kind]
        return fn(self, u)


def _line(g: Geometry, u: np.ndarray):
    c, s = np.cos(g.hdg), np.sin(g.hdg)
    return g.x + u * c, g.y + u * s, np.full_like(u, g.hdg)


def _arc(g: Geometry, u: np.ndarray):
    k = float(g.params.get("curvature", 0.0))
    if abs(k) < 1e-12:
        return _line(g, u)
    h = g.hdg + k * u
    x = g.x + (np.sin(h) - np.sin(g.hdg)) / k
    y = g.y - (np.cos(h) - np.cos(g.hdg)) / k
    return x, y, h


def _spiral(g: Geometry, u: np.ndarray):
    k0 = float(g.params.get("curvStart", 0.0))
    k1 = float(g.params.get("curvEnd", 0.0))
    dk = (k1 - k0) / g.length if g.length > 0 else 0.0
    n = max(int(np.ceil(g.length / _DENSE_STEP)), 1) + 1
    uf = np.linspace(0.0, g.length, n)
    hf = g.hdg + k0 * uf + 0.5 * dk * uf**2
    # Integral of cos/sin over each short step, exact for a heading linear across the step.
    hm = 0.5 * (hf[1:] + hf[:-1])
    du = np.diff(uf)
    dh = np.diff(hf)
    sinc = np.sinc(dh / (2.0 * np.pi))  # sin(dh/2)/(dh/2)
    xf = np.concatenate([[0.0], np.cumsum(du * np.cos(hm) * sinc)])
    yf = np.concatenate([[0.0], np.cumsum(du * np.sin(hm) * sinc)])
    x = g.x + np.interp(u, uf, xf)
    y = g.y + np.interp(u, uf, yf)
    return x, y, g.hdg + k0 * u + 0.5 * dk * u**2


def _local_curve(g: Geometry, uu: np.ndarray, vv: np.ndarray, du: np.ndarray, dv: np.ndarray, u):
    """Shared tail of poly3 / paramPoly3: invert arc length, rotate to world."""
    seg = np.hypot(np.diff(uu), np.diff(vv))
    sf = np.concatenate([[0.0], np.cumsum(seg)])
    lu = np.interp(u, sf, uu)
    lv = np.interp(u, sf, vv)
    ldu = np.interp(u, sf, du)
    ldv = np.interp(u, sf, dv)
    c, s = np.cos(g.hdg), np.sin(g.hdg)
    x = g.x + lu * c - lv * s
    y = g.y + lu * s + lv * c
    return x, y, g.hdg + np.arctan2(ldv, ldu)


def _poly3(g: Geometry, u: np.ndarray):
    a, b, c, d = (float(g.params.get(k, 0.0)) for k in "abcd")
    # u along the start heading never exceeds arc length, so [0, length] suffices.
    n = max(int(np.ceil(g.length / _DENSE_STEP)), 1) + 1
    uu = np.linspace(0.0, g.length, n)
    vv = a + b * uu + c * uu**2 + d * uu**3
    dv = b + 2 * c * uu + 3 * d * uu**2
    return _local_curve(g, uu, vv, np.ones_like(uu), dv, u)


def _param_poly3(g: Geometry, u: np.ndarray):
    p_ = g.params
    au, bu, cu, du_ = (float(p_.get(k, 0.0)) for k in ("aU", "bU", "cU", "dU"))
    av, bv, cv, dv_ = (float(p_.get(k, 0.0)) for k in ("aV", "bV", "cV", "dV"))
    p_max = g.length if p_.get("pRange", "normalized") == "arcLength" else 1.0
    n = max(int(np.ceil(g.length / _DENSE_STEP)), 1) + 1
    pp = np.linspace(0.0, p_max, n)
    uu = au + bu * pp + cu * pp**2 + du_ * pp**3
    vv = av + bv * pp + cv * pp**2 + dv_ * pp**3
    duu = bu + 2 * cu * pp + 3 * du_ * pp**2
    dvv = bv + 2 * cv * pp + 3 * dv_ * pp**2
    return _local_curve(g, uu, vv, duu, dvv, u)


_EVALUATORS = {
    "line": _line,
    "arc": _arc,
    "spiral": _spiral,
    "poly3": _poly3,
    "paramPoly3": _param_poly3,
}

#: Names of the supported plan-view primitives.
GEOMETRY_KINDS = tuple(_EVALUATORS)


@dataclass(frozen=True)
class Poly3:
    """A cubic record ``a + b ds + c ds^2 + d ds^3`` valid from ``s`` on.

    Used for ``laneOffset`` (``s`` absolute along the road) and lane ``width`` /
    ``border`` (``s`` = ``sOffset`` from the lane-section start).
    """

    s: float
    a: float
    b: float
    c: float
    d: float


def eval_piecewise(
    records: tuple[Poly3, ...],
    s: np.ndarray,
    s_end: float | None = None,
    s_start: float | None = None,
) -> np.ndarray:
    """Evaluate a piecewise cubic (records sorted by ``s``) at ``s`` [m] -> [N].

    Before the first record the first record is used (extrapolated); no records
    gives zeros. ``s_end``: the end of the interval being sampled; a record that
    starts at or after it is not used, so a sample exactly at a section end takes
    the section's own record (the left limit), not the next section's.
    ``s_start``: likewise, samples before it use the record valid at ``s_start``
    (extrapolated), so derivatives taken across a section start stay in the section.
    """
    s = np.asarray(s, dtype=np.float64)
    if not records:
        return np.zeros_like(s)
    starts = np.array([r.s for r in records])
    idx = np.searchsorted(starts, s, side="right") - 1
    if s_end is not None:
        idx = np.minimum(idx, np.searchsorted(starts, s_end, side="left") - 1)
    if s_start is not None:
        idx = np.maximum(idx, np.searchsorted(starts, s_start, side="right") - 1)
    idx = np.clip(idx, 0, len(records) - 1)
    coef = np.array([[r.a, r.b, r.c, r.d] for r in records])[idx]  # [N, 4]
    ds = s - starts[idx]
    return coef[:, 0] + ds * (coef[:, 1] + ds * (coef[:, 2] + ds * coef[:, 3]))


def eval_plan_view(geoms: tuple[Geometry, ...], s: np.ndarray):
    """Reference line at road arc lengths ``s`` [m], shape [N].

    :returns: ``(x, y, hdg)`` [m, m, rad], each [N].
    """
    s = np.asarray(s, dtype=np.float64)
    x = np.empty_like(s)
    y = np.empty_like(s)
    h = np.empty_like(s)
    starts = np.array([g.s for g in geoms])
    idx = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(geoms) - 1)
    for i in np.unique(idx):
        m = idx == i
        g = geoms[i]
        x[m], y[m], h[m] = g.evaluate(s[m] - g.s)
    return x, y, h
