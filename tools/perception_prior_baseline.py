"""The fixed-mask baseline of an FPV data set: every pixel predicted traversable where most
training label images are (one mask for every frame), scored by the mIoU of
``drlth perception eval`` (all frames and per weather tag).

``python tools/perception_prior_baseline.py TRAIN_ROOT EVAL_ROOT [EVAL_ROOT ...]`` with
Cityscapes-format roots (``drlth data export``'s ``OUT/camera``); the training frames are
split ``train``, the evaluated ones ``--split`` (``val`` by default). A network that does
not beat this has learned little beyond where the road usually is.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("train")
    ap.add_argument("eval", nargs="+")
    ap.add_argument("--split", default="val")
    args = ap.parse_args()

    from drlth.perception.data import load_pair, scan_cityscapes
    from drlth.perception.metrics import confusion_matrix, mean_iou

    labels = [load_pair(s)[1] for s in scan_cityscapes(args.train, "train")]
    prior = (np.mean(labels, axis=0) >= 0.5).astype(np.uint8)  # [H, W]
    for root in args.eval:
        groups: dict[str, np.ndarray] = defaultdict(lambda: np.zeros((2, 2), np.int64))
        for s in scan_cityscapes(root, args.split):
            conf = confusion_matrix(prior, load_pair(s)[1])
            groups["all"] += conf
            groups[s.weather or "untagged"] += conf
        print(json.dumps({"data": root, **{k: round(mean_iou(v), 4) for k, v in groups.items()}}))


if __name__ == "__main__":
    main()
