"""SemanticKITTI-format folders: LiDAR scans with per-point labels (read and write).

Layout (SemanticKITTI's own; drlth's export writes the same)::

    ROOT/sequences/<NN>/velodyne/<frame:06d>.bin    float32 x, y, z [m], remission; 16 B/point
    ROOT/sequences/<NN>/labels/<frame:06d>.label    uint32 per point: semantic id (lower 16
                                                    bits), instance id (upper 16)
    ROOT/sequences/<NN>/bev/<frame:06d>.png         drlth only, optional: the 64x64 BEV target
                                                    (uint8 0 / 1 / 255), e.g. the simulator's map
    ROOT/drlth_meta.csv                             optional tags (key <NN>/<frame:06d>)

Both binary files are little-endian, as KITTI's are. Points are in the sensor frame (x
forward, y left, z up), which is the axes of drlth's robot frame. SemanticKITTI's other files
(``poses.txt``, ``calib.txt``, ``times.txt``) are not needed and not written.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drlth.errors import ConfigError, SensorDataError
from drlth.perception.data.classes import SEMANTIC_KITTI_LUT, unknown_ids
from drlth.perception.data.frames import LidarFrame
from drlth.perception.data.meta import read_meta, write_meta

POINT_DTYPE = np.dtype("<f4")
LABEL_DTYPE = np.dtype("<u4")
POINT_BYTES = 4 * POINT_DTYPE.itemsize


@dataclass(frozen=True)
class PointSample:
    """One scan of a SemanticKITTI-format folder."""

    key: str
    """``<sequence>/<frame>``"""
    points: Path
    labels: Path | None
    bev: Path | None
    town: str = ""
    weather: str = ""


def scan_semantic_kitti(
    root: str | Path,
    sequences: Sequence[str] = (),
    labels: bool = True,
    bev: bool = False,
) -> list[PointSample]:
    """The scans of ``root/sequences/<NN>`` for ``sequences`` (empty: all), sorted by key.

    :param labels: every scan must have its ``.label`` file (and no label file its scan).
    :param bev: every scan must have its ``bev/*.png`` target.
    :raises ConfigError: ``root/sequences`` or a named sequence is missing, or no scan.
    :raises SensorDataError: a scan without its label (or BEV) file, or a label without its
        scan.
    """
    root = Path(root)
    seq_dir = root / "sequences"
    if not seq_dir.is_dir():
        raise ConfigError(
            f"SemanticKITTI-format folder: {seq_dir} does not exist (expected "
            "ROOT/sequences/<NN>/velodyne/*.bin and ROOT/sequences/<NN>/labels/*.label)"
        )
    names = (
        sorted(sequences) if sequences else sorted(p.name for p in seq_dir.iterdir() if p.is_dir())
    )
    meta = read_meta(root)
    out: list[PointSample] = []
    for seq in names:
        d = seq_dir / seq
        if not (d / "velodyne").is_dir():
            raise ConfigError(f"SemanticKITTI-format folder: {d / 'velodyne'} does not exist")
        scans = {p.stem: p for p in (d / "velodyne").glob("*.bin")}
        labs = {p.stem: p for p in (d / "labels").glob("*.label")} if labels else {}
        maps = {p.stem: p for p in (d / "bev").glob("*.png")} if bev else {}
        if labels:
            _pairs(d, scans, labs, ".bin", ".label")
        if bev:
            missing = sorted(set(scans) - set(maps))
            if missing:
                raise SensorDataError(
                    f"{d}: {len(missing)} scan(s) without a bev/*.png target (first: {missing[0]})"
                )
        for stem in sorted(scans):
            key = f"{seq}/{stem}"
            town, weather = meta.get(key, ("", ""))
            out.append(PointSample(key, scans[stem], labs.get(stem), maps.get(stem), town, weather))
    if not out:
        raise ConfigError(f"SemanticKITTI-format folder {root}: no velodyne/*.bin scan")
    return out


def _pairs(d: Path, scans: dict, labs: dict, a: str, b: str) -> None:
    no_b = sorted(set(scans) - set(labs))
    no_a = sorted(set(labs) - set(scans))
    parts = []
    if no_b:
        parts.append(f"{len(no_b)} scan(s) without a {b} file (first: {no_b[0]})")
    if no_a:
        parts.append(f"{len(no_a)} {b} file(s) without a {a} scan (first: {no_a[0]})")
    if parts:
        raise SensorDataError(f"{d}: " + "; ".join(parts))


def read_points(path: str | Path) -> np.ndarray:
    """float32 ``[N, 4]`` (x, y, z, remission) of a KITTI ``.bin`` scan.

    :raises SensorDataError: a size that is not a whole number of 16-byte points (a
        truncated file), or a point holding NaN or Inf.
    """
    path = Path(path)
    data = path.read_bytes()
    if len(data) % POINT_BYTES:
        raise SensorDataError(
            f"{path}: {len(data)} bytes is not a whole number of {POINT_BYTES}-byte points "
            "(x, y, z, remission as float32): truncated or not a KITTI scan"
        )
    pts = np.frombuffer(data, POINT_DTYPE).reshape(-1, 4).astype(np.float32)
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        raise SensorDataError(
            f"{path}: {int(bad.sum())} point(s) hold NaN or Inf (first: point "
            f"{int(np.flatnonzero(bad)[0])})"
        )
    return pts


def read_labels(path: str | Path, n_points: int | None = None) -> np.ndarray:
    """uint32 ``[N]`` labels of a SemanticKITTI ``.label`` file.

    :raises SensorDataError: a size that is not a multiple of 4 bytes, or not ``n_points``.
    """
    path = Path(path)
    data = path.read_bytes()
    if len(data) % LABEL_DTYPE.itemsize:
        raise SensorDataError(f"{path}: {len(data)} bytes is not a whole number of uint32 labels")
    lab = np.frombuffer(data, LABEL_DTYPE).astype(np.uint32)
    if n_points is not None and lab.shape[0] != n_points:
        raise SensorDataError(f"{path}: {lab.shape[0]} labels for a scan of {n_points} points")
    return lab


def point_classes(labels: np.ndarray, where: str = "") -> np.ndarray:
    """uint8 :class:`~.classes.PointClass` of each SemanticKITTI label (lower 16 bits).

    :raises SensorDataError: a semantic id outside the SemanticKITTI table.
    """
    sem = (labels & 0xFFFF).astype(np.int64)
    out = SEMANTIC_KITTI_LUT[sem]
    if (out < 0).any():
        raise SensorDataError(
            f"{where or 'labels'}: semantic ids outside the SemanticKITTI table: "
            f"{unknown_ids(out, sem)}"
        )
    return out.astype(np.uint8)


def read_bev(path: str | Path, size: int) -> np.ndarray:
    """uint8 ``[S, S]`` BEV target (0 / 1 / 255) of a ``bev/*.png``.

    :raises SensorDataError: not ``size`` x ``size``, not single-channel, or other values.
    """
    from PIL import Image

    try:
        with Image.open(path) as im:
            if im.mode not in ("L", "P"):
                raise SensorDataError(
                    f"{path}: BEV target must be an 8-bit grey PNG, got {im.mode}"
                )
            a = np.asarray(im, np.uint8)
    except OSError as exc:
        raise SensorDataError(f"{path} is not a readable image ({exc})") from None
    if a.shape != (size, size):
        raise SensorDataError(
            f"{path}: BEV target is {a.shape[1]}x{a.shape[0]}, expected {size}x{size}"
        )
    if not np.isin(a, (0, 1, 255)).all():
        raise SensorDataError(f"{path}: BEV target values must be 0, 1 or 255")
    return a


def load_scan(sample: PointSample) -> tuple[np.ndarray, np.ndarray | None]:
    """``(points float32 [N, 4], labels uint32 [N] or None)`` of ``sample``."""
    pts = read_points(sample.points)
    lab = read_labels(sample.labels, pts.shape[0]) if sample.labels is not None else None
    return pts, lab


class SemanticKittiWriter:
    """Writes :class:`~.frames.LidarFrame`\\ s into a SemanticKITTI-format folder.

    Scans are ``sequences/<seq:02d>/velodyne/<index:06d>.bin`` with their ``.label`` (and
    ``bev/*.png`` when the frame carries a map); :meth:`close` merges the tags into
    ``drlth_meta.csv``.
    """

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self._meta: list[tuple[str, str, str]] = []

    def write(self, frame: LidarFrame, seq: int, index: int) -> str:
        """Write one scan; returns its key."""
        from PIL import Image

        if not 0 <= seq <= 99:
            raise ConfigError(f"sequence {seq}: SemanticKITTI sequences are numbered 00-99")
        name = f"{seq:02d}"
        d = self.root / "sequences" / name
        for sub in ("velodyne", "labels") + (("bev",) if frame.bev is not None else ()):
            (d / sub).mkdir(parents=True, exist_ok=True)
        stem = f"{index:06d}"
        (d / "velodyne" / f"{stem}.bin").write_bytes(frame.points.astype(POINT_DTYPE).tobytes())
        (d / "labels" / f"{stem}.label").write_bytes(frame.labels.astype(LABEL_DTYPE).tobytes())
        if frame.bev is not None:
            Image.fromarray(frame.bev, "L").save(d / "bev" / f"{stem}.png")
        key = f"{name}/{stem}"
        self._meta.append((key, frame.town, frame.weather))
        return key

    def close(self) -> None:
        """Merge the tags of the scans written into ``drlth_meta.csv``."""
        if self._meta:
            write_meta(self.root, self._meta)
            self._meta = []

    def __enter__(self) -> SemanticKittiWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
