"""Top-down RGB rendering of the world, with the BEV and FPV panels beside it.

Pure NumPy (no torch, no GUI): a window of the town raster around the robot,
agents by class, the robot and its route, north up.
"""

from __future__ import annotations

import math

import numpy as np

#: Surface colours (VOID, DRIVING, SHOULDER, SIDEWALK, PARKING, JUNCTION).
SURFACE_RGB = np.array(
    [
        [38, 70, 38],  # void: green-grey (buildings, grass)
        [90, 90, 95],  # driving
        [120, 115, 105],  # shoulder
        [175, 170, 160],  # sidewalk
        [105, 100, 120],  # parking
        [100, 100, 108],  # junction
    ],
    np.uint8,
)
CLASS_RGB = {
    "pedestrian": (235, 90, 60),
    "cyclist": (250, 200, 40),
    "vehicle": (70, 140, 230),
    "static": (150, 60, 160),
    "robot": (40, 230, 120),
    "route": (40, 200, 230),
    "goal": (255, 255, 255),
}


def _fill_polygon(img, poly_px, color) -> None:
    """Fill a convex polygon given in pixel coordinates (x right, y down)."""
    h, w = img.shape[:2]
    x0 = max(int(math.floor(poly_px[:, 0].min())), 0)
    x1 = min(int(math.ceil(poly_px[:, 0].max())), w - 1)
    y0 = max(int(math.floor(poly_px[:, 1].min())), 0)
    y1 = min(int(math.ceil(poly_px[:, 1].max())), h - 1)
    if x1 < x0 or y1 < y0:
        return
    ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
    px, py = xs + 0.5, ys + 0.5
    inside = np.ones(px.shape, bool)
    n = len(poly_px)
    area = 0.0
    for i in range(n):
        a, b = poly_px[i], poly_px[(i + 1) % n]
        area += a[0] * b[1] - b[0] * a[1]
    sign = 1.0 if area >= 0 else -1.0
    for i in range(n):
        a, b = poly_px[i], poly_px[(i + 1) % n]
        cross = (b[0] - a[0]) * (py - a[1]) - (b[1] - a[1]) * (px - a[0])
        inside &= sign * cross >= 0
    img[ys[inside], xs[inside]] = color


def _fill_disc(img, cx, cy, r, color) -> None:
    h, w = img.shape[:2]
    x0, x1 = max(int(cx - r - 1), 0), min(int(cx + r + 1), w - 1)
    y0, y1 = max(int(cy - r - 1), 0), min(int(cy + r + 1), h - 1)
    if x1 < x0 or y1 < y0:
        return
    ys, xs = np.mgrid[y0 : y1 + 1, x0 : x1 + 1]
    m = (xs + 0.5 - cx) ** 2 + (ys + 0.5 - cy) ** 2 <= max(r, 0.7) ** 2
    img[ys[m], xs[m]] = color


def _box_corners(cx, cy, yaw, hl, hw) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    pts = np.array([[hl, hw], [-hl, hw], [-hl, -hw], [hl, -hw]])
    return np.stack([cx + c * pts[:, 0] - s * pts[:, 1], cy + s * pts[:, 0] + c * pts[:, 1]], 1)


def render_topdown(world, e: int = 0, size_m: float = 60.0, px_per_m: float = 8.0) -> np.ndarray:
    """RGB image [H, W, 3] of a ``size_m`` square window centred on env ``e``'s robot, north up."""
    town = world.town
    res = float(town.resolution)
    n = int(round(size_m * px_per_m))
    cx, cy = world.robot_pose[e, 0], world.robot_pose[e, 1]
    # pixel centres -> world -> raster cells
    u = (np.arange(n) + 0.5) / px_per_m - size_m / 2
    wx = cx + u[None, :]
    wy = cy - u[:, None]  # image rows go south
    col = np.floor((wx - town.origin[0]) / res).astype(np.int64)
    row = np.floor((wy - town.origin[1]) / res).astype(np.int64)
    ny, nx = town.surface.shape
    inside = (row >= 0) & (row < ny) & (col >= 0) & (col < nx)
    surf = np.zeros((n, n), np.uint8)
    rr = np.broadcast_to(row, (n, n))
    cc = np.broadcast_to(col, (n, n))
    surf[inside] = town.surface[rr[inside], cc[inside]]
    img = SURFACE_RGB[np.minimum(surf, len(SURFACE_RGB) - 1)].copy()

    def to_px(xy):
        xy = np.atleast_2d(xy)
        return np.stack(
            [(xy[:, 0] - cx + size_m / 2) * px_per_m, (cy - xy[:, 1] + size_m / 2) * px_per_m], 1
        )

    route = world.routes[e]
    if route is not None:
        for p in to_px(route.points):
            _fill_disc(img, p[0], p[1], 0.12 * px_per_m, CLASS_RGB["route"])
        G = int(world.n_subgoals[e])
        for k in range(int(world.subgoal_index[e]), G):
            q = to_px(world.subgoals[e, k])[0]
            _fill_disc(img, q[0], q[1], 0.35 * px_per_m, CLASS_RGB["goal"])
    for j in np.nonzero(world.static_active[e])[0]:
        b = world.static_box[e, j]
        _fill_polygon(img, to_px(_box_corners(*b)), CLASS_RGB["static"])
    tr = world.traffic
    for j in np.nonzero(tr.veh_active[e])[0]:
        corners = _box_corners(
            tr.veh_pos[e, j, 0], tr.veh_pos[e, j, 1], tr.veh_yaw[e, j],
            0.5 * tr.veh_length[e, j], 0.5 * tr.veh_width[e, j],
        )  # fmt: skip
        _fill_polygon(img, to_px(corners), CLASS_RGB["vehicle"])
    for j in np.nonzero(tr.cyc_active[e])[0]:
        p = to_px(tr.cyc_pos[e, j])[0]
        _fill_disc(img, p[0], p[1], tr.cyc_radius[e, j] * px_per_m, CLASS_RGB["cyclist"])
    for j in np.nonzero(world.ped_active[e])[0]:
        p = to_px(world.ped_pos[e, j])[0]
        _fill_disc(img, p[0], p[1], world.ped_radius[e, j] * px_per_m, CLASS_RGB["pedestrian"])
    cfg = world.config
    x, y, yaw = world.robot_pose[e]
    rc = _box_corners(x, y, yaw, 0.5 * cfg.robot_length, 0.5 * cfg.robot_width)
    _fill_polygon(img, to_px(rc), CLASS_RGB["robot"])
    nose = to_px(np.array([x + 0.9 * math.cos(yaw), y + 0.9 * math.sin(yaw)]))[0]
    _fill_disc(img, nose[0], nose[1], 0.25 * px_per_m, (0, 0, 0))
    return img


def _mask_panel(mask: np.ndarray, height: int) -> np.ndarray:
    scale = max(1, height // mask.shape[0])
    big = np.kron(mask.astype(np.uint8), np.ones((scale, scale), np.uint8))
    rgb = np.stack([big * 230, big * 230, big * 230], -1).astype(np.uint8)
    rgb[big == 0] = (25, 25, 35)
    out = np.zeros((height, rgb.shape[1], 3), np.uint8)
    out[: rgb.shape[0]] = rgb[:height]
    return out


def render_panels(core, e: int = 0) -> np.ndarray:
    """Top-down view with the current BEV (top) and FPV (bottom) panels on its right."""
    top = render_topdown(core.world, e)
    h = top.shape[0]
    bev = _mask_panel(core.bev[e, -1], h // 2)
    fpv = _mask_panel(core.fpv[e, -1], h - h // 2)
    width = max(bev.shape[1], fpv.shape[1])
    side = np.zeros((h, width, 3), np.uint8)
    side[: bev.shape[0], : bev.shape[1]] = bev
    side[bev.shape[0] :, : fpv.shape[1]] = fpv
    sep = np.full((h, 4, 3), 255, np.uint8)
    return np.concatenate([top, sep, side], axis=1)
