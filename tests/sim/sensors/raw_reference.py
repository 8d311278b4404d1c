"""Slow, obviously-correct references of the raw sensors' geometry (one ray at a time)."""

from __future__ import annotations

import math

import numpy as np

from drlth.sim.sensors.camera import camera_tables
from drlth.sim.sensors.raster import trace_occluders
from drlth.sim.sensors.raw.appearance import block_info
from drlth.sim.sensors.raw.config import SceneClass


def _disc_span(ox, oy, dx, dy, cx, cy, r):
    """Parameters [t0, t1] where o + t d (2-D) is inside the circle, or None."""
    qx, qy = cx - ox, cy - oy
    a = dx * dx + dy * dy
    b = dx * qx + dy * qy
    c = qx * qx + qy * qy - r * r
    disc = b * b - a * c
    if disc < 0:
        return None
    sq = math.sqrt(disc)
    return (b - sq) / a, (b + sq) / a


def _box_span(ox, oy, dx, dy, box):
    """Parameters [t0, t1] where o + t d (2-D) is inside the oriented box, or None."""
    cx, cy, yaw, hl, hw = (float(v) for v in box[:5])
    c, s = math.cos(yaw), math.sin(yaw)
    lx, ly = c * (ox - cx) + s * (oy - cy), -s * (ox - cx) + c * (oy - cy)
    ldx, ldy = c * dx + s * dy, -s * dx + c * dy
    t0, t1 = -math.inf, math.inf
    for o, d, h in ((lx, ldx, hl), (ly, ldy, hw)):
        if d == 0:
            if abs(o) > h:
                return None
            continue
        a, b = (-h - o) / d, (h - o) / d
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return (t0, t1) if t0 <= t1 else None


def _height_span(z0, dz, top, lo, hi):
    """Parameters within [lo, hi] where z0 + t dz lies in [0, top], or None."""
    if dz == 0:
        return (lo, hi) if 0 <= z0 <= top else None
    a, b = (0 - z0) / dz, (top - z0) / dz
    t0, t1 = max(lo, min(a, b)), min(hi, max(a, b))
    return (t0, t1) if t0 <= t1 else None


def ref_semantic(pose, discs, boxes, dcls, bcls, drivable, origin, res, sensor, width, height):
    """Semantic image without buildings: ground, cylinders, prisms and sky, per pixel."""
    t = camera_tables(width, height, sensor.camera_hfov_deg, sensor.camera_pitch_deg,
                      sensor.camera_x, sensor.camera_y, sensor.camera_height,
                      sensor.camera_range, 4)  # fmt: skip
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    cx = x + c * sensor.camera_x - s * sensor.camera_y
    cy = y + s * sensor.camera_x + c * sensor.camera_y
    h = sensor.camera_height
    out = np.zeros(width * height, np.uint8)
    for p in range(width * height):
        dx = c * t.dx[p] - s * t.dy[p]
        dy = s * t.dx[p] + c * t.dy[p]
        dz = t.dz[p]
        best, cls = math.inf, SceneClass.NONE
        if dz < -1e-12:
            best = h / -dz
            col = math.floor((cx + best * dx - origin[0]) / res)
            row = math.floor((cy + best * dy - origin[1]) / res)
            inside = 0 <= row < drivable.shape[0] and 0 <= col < drivable.shape[1]
            cls = SceneClass.DRIVABLE if inside and drivable[row, col] else SceneClass.GROUND
        for i, d in enumerate(discs):
            if d[2] <= 0:
                continue
            span = _disc_span(cx, cy, dx, dy, float(d[0]), float(d[1]), float(d[2]))
            if span is None:
                continue
            span = _height_span(h, dz, float(d[3]), max(span[0], 0.0), span[1])
            if span is not None and span[0] < best:
                best, cls = span[0], dcls[i]
        for i, b in enumerate(boxes):
            if b[3] <= 0:
                continue
            span = _box_span(cx, cy, dx, dy, b)
            if span is None:
                continue
            span = _height_span(h, dz, float(b[5]), max(span[0], 0.0), span[1])
            if span is not None and span[0] < best:
                best, cls = span[0], bcls[i]
        out[p] = cls
    return out.reshape(height, width)


def ref_lidar(pose, discs, boxes, dcls, bcls, rig, seed):
    """Each beam on its own: the nearest of ground, wall (exact DDA), cylinders and prisms.

    :returns: horizontal distance from the sensor [R, C] (inf: no return) and labels [R, C].
    """
    lt = rig.lidar_tables
    sc = rig.scene
    x, y, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    ox, oy = x + c * lt.mount_x, y + s * lt.mount_x
    h = lt.mount_h
    nr, nc = len(lt.tan_e), len(lt.az_c)
    dist = np.full((nr, nc), np.inf)
    lab = np.zeros((nr, nc), np.uint8)
    for j in range(nc):
        ux = c * lt.az_c[j] - s * lt.az_s[j]
        uy = s * lt.az_c[j] + c * lt.az_s[j]
        gx, gy = (ox - sc.ox) / sc.res, (oy - sc.oy) / sc.res
        tmax = lt.max_range / sc.res
        tw = trace_occluders(gx, gy, ux, uy, tmax, sc.clear)
        wall = None
        if tw < tmax:
            col = min(max(math.floor(gx + (tw + 1e-7) * ux), 0), sc.clear.shape[1] - 1)
            row = min(max(math.floor(gy + (tw + 1e-7) * uy), 0), sc.clear.shape[0] - 1)
            wcls, wh, *_ = block_info(np.uint64(seed), col, row, sc.block, rig.weather_ranges)
            wall = (tw * sc.res, wcls, wh)
        for r in range(nr):
            te = lt.tan_e[r]
            dmax = lt.d_max[r]
            cands = []  # (distance, rank: the kernel's order wins a tie, label)
            if te < 0 and h / -te <= dmax:
                cands.append((h / -te, 0, "ground"))
            if wall is not None and wall[0] <= dmax and h + wall[0] * te <= wall[2]:
                cands.append((wall[0], 1, wall[1]))
            for i, d in enumerate(discs):
                if d[2] <= 0:
                    continue
                span = _disc_span(ox, oy, ux, uy, float(d[0]), float(d[1]), float(d[2]))
                if span is None or span[0] < 0:
                    continue
                span = _height_span(h, te, float(d[3]), span[0], min(span[1], dmax))
                if span is not None:
                    cands.append((span[0], 2 + i, dcls[i]))
            for i, b in enumerate(boxes):
                if b[3] <= 0:
                    continue
                span = _box_span(ox, oy, ux, uy, b)
                if span is None or span[0] < 0:  # behind, or the sensor inside
                    continue
                span = _height_span(h, te, float(b[5]), span[0], min(span[1], dmax))
                if span is not None:
                    cands.append((span[0], 2 + len(discs) + i, bcls[i]))
            cands = [cd for cd in cands if cd[0] <= dmax]
            if not cands:
                continue
            d, _, what = min(cands)
            if d < lt.min_range * lt.cos_e[r]:
                continue
            dist[r, j] = d
            if what == "ground":
                px, py = ox + d * ux, oy + d * uy
                col = math.floor((px - sc.ox) / sc.res)
                row = math.floor((py - sc.oy) / sc.res)
                inside = 0 <= row < sc.code.shape[0] and 0 <= col < sc.code.shape[1]
                drivable = inside and sc.code[row, col] == 1
                lab[r, j] = SceneClass.DRIVABLE if drivable else SceneClass.GROUND
            else:
                lab[r, j] = what
    return dist, lab
