"""Where the BEV network's errors lie: in cells the LiDAR observed or in cells it left empty,
and how far from the nearest wall or obstacle return.

For each scan of a SemanticKITTI-format folder written by ``drlth data export`` (points,
point labels and the simulator's BEV map), it compares

* the BEV target (the simulator's map, ``bev/*.png``) with the points' own rasterised
  classes (:func:`drlth.perception.data.bevtarget.rasterise_points`): how often the target
  calls a cell non-traversable where the LiDAR has free drivable-ground returns, i.e. whether
  the target's occlusion rule hides road the raw LiDAR sees;
* the network's prediction with the target, split into *observed* cells (at least one
  labelled point) and *unobserved* ones, with the IoU of each class;
* the distance [cells] from each observed traversable cell to the nearest cell holding an
  obstacle point, for the cells the network gets right and those it misses.

    python tools/bev_diagnose.py checkpoints/perception/bevnet/network /tmp/pd/Town07/lidar

Prints one JSON object per folder.
"""

from __future__ import annotations

import argparse
import json

import numpy as np


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("network", help="a BEV network checkpoint directory")
    p.add_argument("folders", nargs="+", help="SemanticKITTI-format folders with bev/ maps")
    a = p.parse_args(argv)

    import scipy.ndimage as nd
    import torch

    from drlth.perception.checkpoint import load_network
    from drlth.perception.data.bevtarget import rasterise_points
    from drlth.perception.data.classes import IGNORE, PointClass
    from drlth.perception.datasets import point_set
    from drlth.perception.trainconfig import PointData

    torch.set_num_threads(1)
    net = load_network(a.network)
    net.eval()
    S, c = net.cfg.grid_size, net.cfg.cell
    for root in a.folders:
        scans = point_set(PointData(root=root, target="maps"), net.cfg, 0, classes=True)
        conf = {k: np.zeros((2, 2), np.int64) for k in ("observed", "unobserved")}
        lidar_free = lidar_free_target_0 = target_1 = target_1_lidar_not_free = 0
        dist = {"hit": [], "miss": []}
        for i in range(len(scans)):
            pts, target = scans.get(i)  # the points of the grid, the simulator's map
            cls = scans.classes_of(i)
            seen = rasterise_points(pts, cls, S, c, IGNORE)
            lidar_free += int((seen == 1).sum())
            lidar_free_target_0 += int(((seen == 1) & (target == 0)).sum())
            target_1 += int((target == 1).sum())
            target_1_lidar_not_free += int(((seen == 0) & (target == 1)).sum())
            with torch.no_grad():
                pred = (net(torch.from_numpy(pts)[None])[0, 0] > 0).numpy().astype(np.int64)
            obs = seen != IGNORE
            valid = target != IGNORE
            for k, m in (("observed", obs & valid), ("unobserved", ~obs & valid)):
                np.add.at(conf[k], (target[m].astype(np.int64), pred[m]), 1)
            ob = cls == PointClass.OBSTACLE
            walls = rasterise_points(pts[ob], cls[ob], S, c, IGNORE) != IGNORE
            d = nd.distance_transform_edt(~walls) if walls.any() else np.full(walls.shape, np.inf)
            road = obs & (target == 1)
            dist["hit"] += d[road & (pred == 1)].tolist()
            dist["miss"] += d[road & (pred == 0)].tolist()
        out = {
            "folder": root,
            "scans": len(scans),
            "lidar_free_cells_target_0": round(lidar_free_target_0 / max(lidar_free, 1), 4),
            "target_1_cells_lidar_not_free": round(target_1_lidar_not_free / max(target_1, 1), 4),
        }
        for k, cm in conf.items():
            iou = [cm[j, j] / max(cm[j, :].sum() + cm[:, j].sum() - cm[j, j], 1) for j in (0, 1)]
            out[k] = {
                "cells": int(cm.sum()),
                "iou_not_traversable": round(float(iou[0]), 3),
                "iou_traversable": round(float(iou[1]), 3),
                "traversable_missed": int(cm[1, 0]),
                "false_traversable": int(cm[0, 1]),
            }
        for k, v in dist.items():
            q = np.percentile(v, [10, 50, 90]).round(1).tolist() if v else None
            out[f"road_cells_{k}_wall_distance_p10_50_90"] = q
        print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
