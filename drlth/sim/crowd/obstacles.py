"""Static obstacles for the crowd models, as RVO2 polygon obstacles.

RVO2 represents a static obstacle as a closed polygon whose vertices are listed
counter-clockwise (the free space is on the right of every edge); a polygon of
two vertices is a two-sided line segment. Each vertex stores its point, the
unit direction of the edge that leaves it, the indices of the next and previous
vertices, and whether the polygon is convex at that vertex. RVO2 then builds a
k-d tree over the edges (``KdTree::buildObstacleTree``): an edge that straddles
the supporting line of the chosen split edge is cut in two, which adds a vertex
(marked convex) in the middle of that edge. The cut changes which ORCA lines an
agent gets, so the tree is rebuilt here exactly, in float32, to stay faithful.

Everything lives in padded arrays, one row per environment (see
:class:`ObstacleSet`); a builder turns the world's oriented boxes
``static_box [E, Ms, 5]`` (cx, cy, yaw, half-length, half-width) and any extra
polygon or segment into that structure. Build once per episode (the boxes are
static), then pass the set to every crowd step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from drlth.errors import MapError

RVO_EPSILON = np.float32(1e-5)  # RVO2's tolerance (Vector2.cc)
_ZERO = np.float32(0.0)
_ONE = np.float32(1.0)


@dataclass(frozen=True)
class ObstacleSet:
    """Padded RVO2 obstacle vertices and their k-d tree, for E environments.

    Vertex ``k < count[e]`` of env ``e`` starts the edge ``point[e, k] ->
    point[e, next[e, k]]``. Node ``n < count[e]`` of the tree holds edge
    ``tree_edge[e, n]`` with children ``tree_left/right[e, n]`` (-1: none);
    node 0 is the root. Arrays past ``count[e]`` are padding.

    :ivar point: float32 [E, V, 2] vertex position [m], world frame.
    :ivar direction: float32 [E, V, 2] unit direction of the outgoing edge.
    :ivar next: int32 [E, V] index of the next vertex (counter-clockwise).
    :ivar prev: int32 [E, V] index of the previous vertex.
    :ivar convex: bool [E, V] polygon convex at the vertex (RVO2 ``isConvex_``).
    :ivar polygon: int32 [E, V] id of the polygon the vertex belongs to.
    :ivar closed: bool [E, V] the polygon has an interior (>= 3 input vertices).
    :ivar count: int32 [E] vertices (= edges = tree nodes) per env, cuts included.
    :ivar tree_edge: int32 [E, V] edge (vertex index) held by each tree node.
    :ivar tree_left: int32 [E, V] left child node, -1 when none.
    :ivar tree_right: int32 [E, V] right child node, -1 when none.
    """

    point: np.ndarray
    direction: np.ndarray
    next: np.ndarray
    prev: np.ndarray
    convex: np.ndarray
    polygon: np.ndarray
    closed: np.ndarray
    count: np.ndarray
    tree_edge: np.ndarray
    tree_left: np.ndarray
    tree_right: np.ndarray

    @property
    def num_envs(self) -> int:
        """Number of environments E."""
        return int(self.count.shape[0])

    @property
    def capacity(self) -> int:
        """Padded vertex capacity V."""
        return int(self.point.shape[1])


def empty_obstacles(num_envs: int) -> ObstacleSet:
    """An obstacle set with no obstacle in any of ``num_envs`` environments."""
    e = int(num_envs)
    z2 = np.zeros((e, 0, 2), np.float32)
    zi = np.zeros((e, 0), np.int32)
    zb = np.zeros((e, 0), np.bool_)
    return ObstacleSet(
        z2, z2.copy(), zi, zi.copy(), zb, zi.copy(), zb.copy(), np.zeros(e, np.int32),
        zi.copy(), zi.copy(), zi.copy(),
    )  # fmt: skip


_LOCAL = np.array([[1.0, -1.0], [1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0]])  # box corners [4, 2]


def _box_corners(static_box: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Corners float32 [E, Ms, 4, 2] of every box slot and the used slots bool [E, Ms].

    The arithmetic of :func:`box_polygons` (float64, then rounded to float32), on all
    boxes at once.
    """
    boxes = np.asarray(static_box, dtype=np.float64)
    if boxes.ndim != 3 or boxes.shape[2] != 5:
        raise MapError(f"static_box must have shape (E, Ms, 5), got {boxes.shape}")
    if not np.all(np.isfinite(boxes)):
        raise MapError("static_box holds non-finite values")
    hl, hw = boxes[..., 3:4], boxes[..., 4:5]  # [E, Ms, 1]
    used = (boxes[..., 3] > 0.0) & (boxes[..., 4] > 0.0)
    c, s = np.cos(boxes[..., 2:3]), np.sin(boxes[..., 2:3])
    lx, ly = _LOCAL[:, 0] * hl, _LOCAL[:, 1] * hw  # [E, Ms, 4] box frame
    x = boxes[..., 0:1] + c * lx - s * ly
    y = boxes[..., 1:2] + s * lx + c * ly
    return np.stack([x, y], axis=-1).astype(np.float32), used


def box_polygons(static_box: np.ndarray) -> list[list[np.ndarray]]:
    """Corners of oriented boxes, counter-clockwise, as RVO2 polygons.

    :param static_box: float [E, Ms, 5] = cx, cy, yaw [rad], half-length,
        half-width [m]; a slot with half-length or half-width <= 0 is unused.
    :return: per env, a list of float32 [4, 2] corner arrays (front-right,
        front-left, rear-left, rear-right in the box frame: counter-clockwise).
    """
    corners, used = _box_corners(static_box)
    return [
        [corners[e, m].copy() for m in np.flatnonzero(used[e])] for e in range(corners.shape[0])
    ]


def _raw_from_boxes(
    static_box: np.ndarray, num_envs: int | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """The kernel's raw vertex arrays of boxes only (what the general path of
    :func:`build_obstacles` builds from :func:`box_polygons`, with the same checks)."""
    boxes = np.asarray(static_box, dtype=np.float64)
    if boxes.ndim != 3 or boxes.shape[2] != 5:
        raise MapError(f"static_box must have shape (E, Ms, 5), got {boxes.shape}")
    if not np.all(np.isfinite(boxes)):
        raise MapError("static_box holds non-finite values")
    n_env, n_box = boxes.shape[:2]
    if num_envs is not None and num_envs != n_env:
        raise MapError(f"num_envs={num_envs} but the obstacles cover {n_env} envs")
    yaw = boxes[..., 2]
    raw = np.zeros((n_env, max(4 * n_box, 1), 2), np.float32)
    raw_poly = np.full((n_env, max(4 * n_box, 1)), -1, np.int32)
    raw_count = np.zeros(n_env, np.int32)
    bad_env, bad_pid, n_raw = _raw_kernel(
        boxes, np.cos(yaw), np.sin(yaw), _LOCAL, raw, raw_poly, raw_count
    )
    if bad_env >= 0:
        raise MapError(f"obstacle polygon {bad_pid} of env {bad_env} has a zero-length edge")
    return raw, raw_poly, raw_count, n_raw


@njit(cache=True)
def _raw_kernel(boxes, c, s, local, raw, raw_poly, raw_count):
    """Corners of the used boxes (the float64 arithmetic of :func:`box_polygons`, rounded
    to float32) packed into raw / raw_poly / raw_count, and the zero-length-edge check of
    the general path (float32 ``sum(edge * edge) == 0``).

    :return: (env, polygon) of the first zero-length edge or (-1, -1), and n_raw (the
        largest vertex count of an env).
    """
    n_raw = 0
    for e in range(boxes.shape[0]):
        k = 0
        pid = 0
        for m in range(boxes.shape[1]):
            hl = boxes[e, m, 3]
            hw = boxes[e, m, 4]
            if hl <= 0.0 or hw <= 0.0:
                continue
            cx = boxes[e, m, 0]
            cy = boxes[e, m, 1]
            ce = c[e, m]
            se = s[e, m]
            for v in range(4):
                lx = local[v, 0] * hl
                ly = local[v, 1] * hw
                raw[e, k + v, 0] = np.float32(cx + ce * lx - se * ly)
                raw[e, k + v, 1] = np.float32(cy + se * lx + ce * ly)
            for v in range(4):
                w = (v + 1) % 4
                ex = raw[e, k + w, 0] - raw[e, k + v, 0]
                ey = raw[e, k + w, 1] - raw[e, k + v, 1]
                if ex * ex + ey * ey == _ZERO:
                    return e, pid, n_raw
            for v in range(4):
                raw_poly[e, k + v] = pid
            k += 4
            pid += 1
        raw_count[e] = k
        n_raw = max(n_raw, k)
    return -1, -1, n_raw


def build_obstacles(
    static_box: np.ndarray | None = None,
    polygons: Sequence[Sequence[np.ndarray]] | None = None,
    num_envs: int | None = None,
) -> ObstacleSet:
    """Build the RVO2 obstacle structure (vertices and k-d tree) of E environments.

    Per env the polygons are added in this order: the boxes (slot order), then
    ``polygons[e]`` (each a [K, 2] array, K >= 2, counter-clockwise for a closed
    polygon, K == 2 for a two-sided segment; an open polyline is a list of
    segments). This matches adding them to an ``RVOSimulator`` in the same order
    and calling ``processObstacles``.

    :param static_box: float [E, Ms, 5] oriented boxes (see :func:`box_polygons`).
    :param polygons: per env, extra polygons or segments [K, 2] [m].
    :param num_envs: E, required when neither input is given.
    :raises MapError: malformed boxes or polygons (wrong shape, NaN, < 2 vertices,
        zero-length edge), or inputs that disagree on E.
    """
    if static_box is not None and polygons is None:
        # boxes only (every episode reset): the same arrays without per-polygon Python
        return _build_raw(*_raw_from_boxes(static_box, num_envs))
    per_env: list[list[np.ndarray]] | None = None
    if static_box is not None:
        per_env = box_polygons(static_box)
    if polygons is not None:
        if per_env is None:
            per_env = [[] for _ in range(len(polygons))]
        if len(polygons) != len(per_env):
            raise MapError(f"polygons cover {len(polygons)} envs but static_box has {len(per_env)}")
        for e, polys in enumerate(polygons):
            for k, poly in enumerate(polys):
                arr = np.asarray(poly, dtype=np.float32)
                if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 2:
                    raise MapError(
                        f"obstacle polygon {k} of env {e} must have shape (K>=2, 2), "
                        f"got {arr.shape}"
                    )
                if not np.all(np.isfinite(arr)):
                    raise MapError(f"obstacle polygon {k} of env {e} holds non-finite values")
                per_env[e].append(arr)
    if per_env is None:
        if num_envs is None:
            raise MapError("build_obstacles needs static_box, polygons or num_envs")
        return empty_obstacles(num_envs)
    if num_envs is not None and num_envs != len(per_env):
        raise MapError(f"num_envs={num_envs} but the obstacles cover {len(per_env)} envs")

    n_env = len(per_env)
    n_raw = max([sum(len(p) for p in polys) for polys in per_env] + [0])
    raw = np.zeros((n_env, max(n_raw, 1), 2), np.float32)
    raw_poly = np.full((n_env, max(n_raw, 1)), -1, np.int32)
    raw_count = np.zeros(n_env, np.int32)
    for e, polys in enumerate(per_env):
        k = 0
        for pid, poly in enumerate(polys):
            edges = np.roll(poly, -1, axis=0) - poly
            if np.any(np.sum(edges * edges, axis=1) == 0.0):
                raise MapError(f"obstacle polygon {pid} of env {e} has a zero-length edge")
            raw[e, k : k + len(poly)] = poly
            raw_poly[e, k : k + len(poly)] = pid
            k += len(poly)
        raw_count[e] = k
    return _build_raw(raw, raw_poly, raw_count, n_raw)


def _build_raw(
    raw: np.ndarray, raw_poly: np.ndarray, raw_count: np.ndarray, n_raw: int
) -> ObstacleSet:
    n_env = raw.shape[0]
    # Cuts add vertices; the worst case is quadratic, so grow on overflow.
    cap = max(8, 4 * n_raw + 16)
    while True:
        arrays = _alloc(n_env, cap)
        ok = _build_kernel(raw, raw_poly, raw_count, arrays)
        if ok:
            return ObstacleSet(*arrays)
        cap *= 2


class ObstacleArrays(NamedTuple):
    """The arrays of an :class:`ObstacleSet` that :func:`_build_kernel` fills, in its
    field order (E environments, a capacity of V vertices; out)."""

    point: np.ndarray  #: float32 [E, V, 2]
    direction: np.ndarray  #: float32 [E, V, 2]
    next: np.ndarray  #: int32 [E, V]
    prev: np.ndarray  #: int32 [E, V]
    convex: np.ndarray  #: bool [E, V]
    polygon: np.ndarray  #: int32 [E, V]
    closed: np.ndarray  #: bool [E, V]
    count: np.ndarray  #: int32 [E]
    tree_edge: np.ndarray  #: int32 [E, V]
    tree_left: np.ndarray  #: int32 [E, V]
    tree_right: np.ndarray  #: int32 [E, V]


def _alloc(n_env: int, cap: int) -> ObstacleArrays:
    return ObstacleArrays(
        np.zeros((n_env, cap, 2), np.float32),  # point
        np.zeros((n_env, cap, 2), np.float32),  # direction
        np.full((n_env, cap), -1, np.int32),  # next
        np.full((n_env, cap), -1, np.int32),  # prev
        np.zeros((n_env, cap), np.bool_),  # convex
        np.full((n_env, cap), -1, np.int32),  # polygon
        np.zeros((n_env, cap), np.bool_),  # closed
        np.zeros(n_env, np.int32),  # count
        np.full((n_env, cap), -1, np.int32),  # tree_edge
        np.full((n_env, cap), -1, np.int32),  # tree_left
        np.full((n_env, cap), -1, np.int32),  # tree_right
    )


@njit(cache=True)
def left_of(ax, ay, bx, by, cx, cy):
    """RVO2 ``leftOf(a, b, c)`` = det(a - c, b - a): > 0 when c is left of a->b."""
    return (ax - cx) * (by - ay) - (ay - cy) * (bx - ax)


@njit(cache=True)
def _pair_less(a_l, a_r, b_l, b_r):
    # (max, min) of (a_l, a_r) < (max, min) of (b_l, b_r), lexicographically.
    amax, amin = max(a_l, a_r), min(a_l, a_r)
    bmax, bmin = max(b_l, b_r), min(b_l, b_r)
    return amax < bmax or (amax == bmax and amin < bmin)


@njit(cache=True)
def _build_kernel(raw, raw_poly, raw_count, out):
    """Fill vertices (RVOSimulator::addObstacle) and the k-d tree of every env into ``out``
    (an :class:`ObstacleArrays`) from the ``raw_count[e]`` first vertices ``raw`` (float32
    [E, N, 2]) of each env and their polygon ids ``raw_poly`` (int32 [E, N]).

    :return: False when a buffer overflowed (the caller retries larger).
    """
    point, direction, nxt, prv, convex, polygon, closed, count = out[:8]
    tree_edge, tree_left, tree_right = out[8:]
    cap = point.shape[1]
    n_env = raw.shape[0]
    # Sub-lists of edge ids live in one bump-allocated buffer, grown on demand.
    buf = np.empty(cap * 4 + 64, np.int32)
    stack = np.empty((cap + 1, 3), np.int32)  # (start, length, node)
    for e in range(n_env):
        n = raw_count[e]
        if n > cap:
            return False
        # --- vertices, as RVOSimulator::addObstacle ---
        s = 0
        while s < n:
            pid = raw_poly[e, s]
            k = 1
            while s + k < n and raw_poly[e, s + k] == pid:
                k += 1
            for i in range(k):
                v = s + i
                vn = s + (i + 1) % k
                vp = s + (i - 1 + k) % k
                point[e, v, 0] = raw[e, v, 0]
                point[e, v, 1] = raw[e, v, 1]
                nxt[e, v] = vn
                prv[e, v] = vp
                dx = raw[e, vn, 0] - raw[e, v, 0]
                dy = raw[e, vn, 1] - raw[e, v, 1]
                inv = _ONE / np.sqrt(dx * dx + dy * dy)
                direction[e, v, 0] = dx * inv
                direction[e, v, 1] = dy * inv
                if k == 2:
                    convex[e, v] = True
                else:
                    convex[e, v] = (
                        left_of(
                            raw[e, vp, 0], raw[e, vp, 1], raw[e, v, 0], raw[e, v, 1],
                            raw[e, vn, 0], raw[e, vn, 1],
                        )
                        >= _ZERO
                    )  # fmt: skip
                polygon[e, v] = pid
                closed[e, v] = k > 2
            s += k
        count[e] = n
        if n == 0:
            continue
        # --- k-d tree, as KdTree::buildObstacleTreeRecursive (left subtree first) ---
        for i in range(n):
            buf[i] = i
        top = n  # first free slot of buf
        n_nodes = 1
        sp = 0
        stack[0, 0] = 0
        stack[0, 1] = n
        stack[0, 2] = 0
        sp = 1
        while sp > 0:
            sp -= 1
            start = stack[sp, 0]
            size = stack[sp, 1]
            node = stack[sp, 2]
            optimal = 0
            min_left = size
            min_right = size
            for i in range(size):
                left_size = 0
                right_size = 0
                i1 = buf[start + i]
                i2 = nxt[e, i1]
                for j in range(size):
                    if i == j:
                        continue
                    j1 = buf[start + j]
                    j2 = nxt[e, j1]
                    a = left_of(
                        point[e, i1, 0], point[e, i1, 1], point[e, i2, 0], point[e, i2, 1],
                        point[e, j1, 0], point[e, j1, 1],
                    )  # fmt: skip
                    b = left_of(
                        point[e, i1, 0], point[e, i1, 1], point[e, i2, 0], point[e, i2, 1],
                        point[e, j2, 0], point[e, j2, 1],
                    )  # fmt: skip
                    if a >= -RVO_EPSILON and b >= -RVO_EPSILON:
                        left_size += 1
                    elif a <= RVO_EPSILON and b <= RVO_EPSILON:
                        right_size += 1
                    else:
                        left_size += 1
                        right_size += 1
                    if not _pair_less(left_size, right_size, min_left, min_right):
                        break
                if _pair_less(left_size, right_size, min_left, min_right):
                    min_left = left_size
                    min_right = right_size
                    optimal = i
            if top + min_left + min_right > buf.shape[0]:
                grown = np.empty(2 * buf.shape[0] + min_left + min_right, np.int32)
                for q in range(top):  # a loop: a slice copy compiles Numba's shape-error path
                    grown[q] = buf[q]
                buf = grown
            lstart = top
            rstart = top + min_left
            top += min_left + min_right
            lc = 0
            rc = 0
            i1 = buf[start + optimal]
            i2 = nxt[e, i1]
            for j in range(size):
                if j == optimal:
                    continue
                j1 = buf[start + j]
                j2 = nxt[e, j1]
                a = left_of(
                    point[e, i1, 0], point[e, i1, 1], point[e, i2, 0], point[e, i2, 1],
                    point[e, j1, 0], point[e, j1, 1],
                )  # fmt: skip
                b = left_of(
                    point[e, i1, 0], point[e, i1, 1], point[e, i2, 0], point[e, i2, 1],
                    point[e, j2, 0], point[e, j2, 1],
                )  # fmt: skip
                if a >= -RVO_EPSILON and b >= -RVO_EPSILON:
                    buf[lstart + lc] = j1
                    lc += 1
                elif a <= RVO_EPSILON and b <= RVO_EPSILON:
                    buf[rstart + rc] = j1
                    rc += 1
                else:
                    # Cut edge j1 -> j2 where it crosses the line of edge i1 -> i2.
                    nv = count[e]
                    if nv >= cap:
                        return False
                    ix = point[e, i2, 0] - point[e, i1, 0]
                    iy = point[e, i2, 1] - point[e, i1, 1]
                    num = ix * (point[e, j1, 1] - point[e, i1, 1]) - iy * (
                        point[e, j1, 0] - point[e, i1, 0]
                    )
                    den = ix * (point[e, j1, 1] - point[e, j2, 1]) - iy * (
                        point[e, j1, 0] - point[e, j2, 0]
                    )
                    t = num / den
                    point[e, nv, 0] = point[e, j1, 0] + t * (point[e, j2, 0] - point[e, j1, 0])
                    point[e, nv, 1] = point[e, j1, 1] + t * (point[e, j2, 1] - point[e, j1, 1])
                    direction[e, nv, 0] = direction[e, j1, 0]
                    direction[e, nv, 1] = direction[e, j1, 1]
                    nxt[e, nv] = j2
                    prv[e, nv] = j1
                    convex[e, nv] = True
                    polygon[e, nv] = polygon[e, j1]
                    closed[e, nv] = closed[e, j1]
                    nxt[e, j1] = nv
                    prv[e, j2] = nv
                    count[e] = nv + 1
                    if a > _ZERO:
                        buf[lstart + lc] = j1
                        buf[rstart + rc] = nv
                    else:
                        buf[rstart + rc] = j1
                        buf[lstart + lc] = nv
                    lc += 1
                    rc += 1
            tree_edge[e, node] = i1
            if min_right > 0:
                tree_right[e, node] = n_nodes
                stack[sp, 0] = rstart
                stack[sp, 1] = min_right
                stack[sp, 2] = n_nodes
                sp += 1
                n_nodes += 1
            if min_left > 0:
                tree_left[e, node] = n_nodes
                stack[sp, 0] = lstart
                stack[sp, 1] = min_left
                stack[sp, 2] = n_nodes
                sp += 1
                n_nodes += 1
    return True
