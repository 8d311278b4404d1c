"""Slow, obviously-correct references for the sensor kernels (per ray / cell / pixel).

Written independently of the kernels: world-frame geometry, brute force over
every agent and every occluder cell, rotation matrices instead of tables.
"""

from __future__ import annotations

import math

import numpy as np

BIG = 1e18


def ray_circle(o, d, c, r):
    """Smallest t >= 0 with |o + t d - c| = r (d unit); inf if none; 0 if o inside."""
    oc = np.asarray(o, float) - np.asarray(c, float)
    if oc @ oc <= r * r:
        return 0.0
    b = oc @ d
    disc = b * b - (oc @ oc - r * r)
    if disc < 0:
        return math.inf
    t = -b - math.sqrt(disc)
    return t if t >= 0 else math.inf


def box_corners(cx, cy, yaw, hl, hw):
    """[4, 2] corners, counter-clockwise."""
    u = np.array([math.cos(yaw), math.sin(yaw)])
    v = np.array([-math.sin(yaw), math.cos(yaw)])
    c = np.array([cx, cy])
    return np.array(
        [c + hl * u + hw * v, c - hl * u + hw * v, c - hl * u - hw * v, c + hl * u - hw * v]
    )


def inside_box(p, cx, cy, yaw, hl, hw):
    dx, dy = p[0] - cx, p[1] - cy
    lx = math.cos(yaw) * dx + math.sin(yaw) * dy
    ly = -math.sin(yaw) * dx + math.cos(yaw) * dy
    return abs(lx) <= hl and abs(ly) <= hw


def ray_segment(o, d, a, b):
    """t >= 0 where the ray o + t d crosses segment ab; inf if none."""
    e = b - a
    m = np.array([[d[0], -e[0]], [d[1], -e[1]]])
    det = np.linalg.det(m)
    if abs(det) < 1e-14:
        return math.inf
    t, s = np.linalg.solve(m, a - o)
    if t >= 0 and -1e-12 <= s <= 1 + 1e-12:
        return t
    return math.inf


def ray_box(o, d, box):
    cx, cy, yaw, hl, hw = box[:5]
    if inside_box(o, cx, cy, yaw, hl, hw):
        return 0.0
    q = box_corners(cx, cy, yaw, hl, hw)
    return min(ray_segment(o, d, q[i], q[(i + 1) % 4]) for i in range(4))


def ray_cells(o, d, cells_lo, res, tmax):
    """First entry t of the ray into any axis-aligned cell [lo, lo + res]^2 (vectorised)."""
    if len(cells_lo) == 0:
        return math.inf
    lo = cells_lo
    hi = cells_lo + res
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = np.full(len(lo), -np.inf)
        t1 = np.full(len(lo), np.inf)
        for ax in range(2):
            if d[ax] != 0:
                a = (lo[:, ax] - o[ax]) / d[ax]
                b = (hi[:, ax] - o[ax]) / d[ax]
                t0 = np.maximum(t0, np.minimum(a, b))
                t1 = np.minimum(t1, np.maximum(a, b))
            else:
                out = (o[ax] < lo[:, ax]) | (o[ax] > hi[:, ax])
                t0 = np.where(out, np.inf, t0)
    hit = (t0 <= t1) & (t1 >= 0) & (t0 <= tmax)
    if not hit.any():
        return math.inf
    return float(np.maximum(t0[hit], 0.0).min())


def occluder_cells(occluder, origin, res):
    """World coordinates of the lower-left corners of every occluder cell, [N, 2]."""
    rows, cols = np.nonzero(occluder)
    return np.stack([origin[0] + cols * res, origin[1] + rows * res], axis=1).astype(float)


def ref_lidar(pose, discs, boxes, occluder, origin, res, beams, max_range):
    """Ranges [R] of one environment."""
    x, y, yaw = pose
    o = np.array([x, y], float)
    cells = occluder_cells(occluder, origin, res)
    out = np.empty(beams)
    for k in range(beams):
        a = yaw + 2 * math.pi * k / beams
        d = np.array([math.cos(a), math.sin(a)])
        best = max_range
        for disc in discs:
            if disc[2] > 0:
                best = min(best, ray_circle(o, d, disc[:2], disc[2]))
        for box in boxes:
            if box[3] > 0:
                best = min(best, ray_box(o, d, box))
        best = min(best, ray_cells(o, d, cells, res, max_range))
        out[k] = best
    return out


def lookup(raster, origin, res, p):
    col = math.floor((p[0] - origin[0]) / res)
    row = math.floor((p[1] - origin[1]) / res)
    if 0 <= row < raster.shape[0] and 0 <= col < raster.shape[1]:
        return int(raster[row, col])
    return 0


def inside_any(p, discs, boxes):
    for disc in discs:
        if disc[2] > 0 and (p[0] - disc[0]) ** 2 + (p[1] - disc[1]) ** 2 <= disc[2] ** 2:
            return True
    for box in boxes:
        if box[3] > 0 and inside_box(p, *box[:5]):
            return True
    return False


def ref_bev(pose, discs, boxes, drivable, occluder, origin, res, ranges, size, cell):
    """BEV [S, S] of one environment given its (clean) LiDAR ranges."""
    x, y, yaw = pose
    rot = np.array([[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]])
    beams = len(ranges)
    out = np.zeros((size, size), np.uint8)
    for i in range(size):
        for j in range(size):
            fwd = (size / 2 - 0.5 - i) * cell
            left = (size / 2 - 0.5 - j) * cell
            w = np.array([x, y]) + rot @ np.array([fwd, left])
            dist = math.hypot(fwd, left)
            k = int(np.rint(math.atan2(left, fwd) / (2 * math.pi / beams))) % beams
            ok = (
                lookup(drivable, origin, res, w)
                and not lookup(occluder, origin, res, w)
                and dist < ranges[k]
                and not inside_any(w, discs, boxes)
            )
            out[i, j] = 1 if ok else 0
    return out


def ref_fpv(pose, discs, boxes, drivable, occluder, origin, res, cfg, exact_occluders=True):
    """FPV [H, W] of one environment, one pixel at a time.

    Occluders are tested exactly along each pixel's own ground segment.
    """
    x, y, yaw = pose
    w_, h_ = cfg.fpv_width, cfg.fpv_height
    f = (w_ / 2) / math.tan(math.radians(cfg.camera_hfov_deg) / 2)
    p = math.radians(cfg.camera_pitch_deg)
    # camera-to-robot rotation: columns = camera x (right), y (down), z (forward)
    # a camera looking along robot +x, then pitched down about the robot's y axis
    base = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    pitch = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    r_cam = pitch @ base
    cyaw, syaw = math.cos(yaw), math.sin(yaw)
    rz = np.array([[cyaw, -syaw, 0], [syaw, cyaw, 0], [0, 0, 1.0]])
    cam = np.array([x, y, 0.0]) + rz @ np.array([cfg.camera_x, cfg.camera_y, cfg.camera_height])
    cells = occluder_cells(occluder, origin, res)
    out = np.zeros((h_, w_), np.uint8)
    for v in range(h_):
        for u in range(w_):
            dc = np.array([(u + 0.5 - w_ / 2) / f, (v + 0.5 - h_ / 2) / f, 1.0])
            d = rz @ (r_cam @ dc)  # world frame
            if d[2] >= -1e-12:
                continue
            tg = cam[2] / -d[2]
            g = cam + tg * d
            hd = math.hypot(d[0], d[1])
            if tg * hd > cfg.camera_range:
                continue
            if not lookup(drivable, origin, res, g[:2]) or lookup(occluder, origin, res, g[:2]):
                continue
            d2 = d[:2] / hd  # unit horizontal direction, parameter = horizontal distance
            sg = tg * hd
            if exact_occluders and ray_cells(cam[:2], d2, cells, res, sg) < sg:
                continue
            blocked = False
            for disc in discs:
                if disc[2] <= 0:
                    continue
                blocked |= _hits_prism(cam, d, tg, disc[3], _circle_interval(cam, d, disc))
            for box in boxes:
                if box[3] <= 0:
                    continue
                blocked |= _hits_prism(cam, d, tg, box[5], _box_interval(cam, d, box))
            if not blocked:
                out[v, u] = 1
    return out


def _circle_interval(cam, d, disc):
    """[t_in, t_out] where the 3-D ray's horizontal projection is inside the disc."""
    ox, oy = cam[0] - disc[0], cam[1] - disc[1]
    a = d[0] ** 2 + d[1] ** 2
    b = 2 * (ox * d[0] + oy * d[1])
    c = ox * ox + oy * oy - disc[2] ** 2
    q = b * b - 4 * a * c
    if q < 0:
        return None
    return (-b - math.sqrt(q)) / (2 * a), (-b + math.sqrt(q)) / (2 * a)


def _box_interval(cam, d, box):
    cx, cy, yaw, hl, hw = box[:5]
    c, s = math.cos(yaw), math.sin(yaw)
    ox = c * (cam[0] - cx) + s * (cam[1] - cy)
    oy = -s * (cam[0] - cx) + c * (cam[1] - cy)
    dx = c * d[0] + s * d[1]
    dy = -s * d[0] + c * d[1]
    lo, hi = -math.inf, math.inf
    for o_, d_, h in ((ox, dx, hl), (oy, dy, hw)):
        if d_ == 0:
            if abs(o_) > h:
                return None
            continue
        a, b = sorted(((-h - o_) / d_, (h - o_) / d_))
        lo, hi = max(lo, a), min(hi, b)
    return (lo, hi) if lo <= hi else None


def _hits_prism(cam, d, tg, height, interval):
    """Does the segment t in [0, tg] pass through footprint x [0, height]?"""
    if interval is None:
        return False
    t_in, t_out = interval
    # z(t) = cam_z + t d_z is decreasing; z <= height from t_h on
    t_h = (cam[2] - height) / -d[2]
    return max(t_in, 0.0, t_h) <= min(t_out, tg)
