"""Cityscapes- and SemanticKITTI-format folders: tiny samples written in those formats, read
back; class tables against hand-built values; bad input is a clear error."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from drlth.errors import ConfigError, SensorDataError
from drlth.perception.data import (
    CITYSCAPES_TRAINID_GROUPS,
    CameraFrame,
    CityscapesWriter,
    LidarFrame,
    PointClass,
    SemanticKittiWriter,
    encode_classes,
    load_pair,
    load_scan,
    map_labels,
    point_classes,
    read_bev,
    read_points,
    scan_cityscapes,
    scan_semantic_kitti,
)
from drlth.perception.data.cityscapes import centre_crop_box, resize_pair
from drlth.perception.data.meta import read_meta

ROAD, SIDEWALK, PARKING, UNLABELED, CAR, SKY = 7, 8, 9, 0, 26, 23


def _frame(rng, h=6, w=10, weather="fog"):
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    label = rng.choice(np.array([ROAD, SIDEWALK, PARKING, UNLABELED, CAR, SKY], np.uint8), (h, w))
    return CameraFrame(rgb, label, town="Town02", weather=weather)


# ------------------------------------------------------------------ class tables
def test_cityscapes_table_hand_values():
    ids = np.array([[7, 8, 9, 0], [1, 26, 6, 255]], np.uint8)
    np.testing.assert_array_equal(
        map_labels(ids), [[1, 0, 1, 255], [255, 0, 0, 255]]
    )  # road, sidewalk, parking, unlabeled / ego vehicle, car, ground, void
    np.testing.assert_array_equal(
        map_labels(ids, "cityscapes"), [[0, 1, 255, 255], [255, 13, 255, 255]]
    )
    (drivable,) = CITYSCAPES_TRAINID_GROUPS[1:]
    assert drivable == (0,) and sorted(CITYSCAPES_TRAINID_GROUPS[0] + drivable) == list(range(19))


def test_unknown_cityscapes_ids_are_refused():
    with pytest.raises(SensorDataError, match=r"outside the Cityscapes table: \[34, 200\]"):
        map_labels(np.array([7, 34, 200], np.uint8), where="x.png")


def test_semantic_kitti_table_hand_values():
    # semantic id in the lower 16 bits, instance in the upper: the instance must not matter
    sem = np.array([40, 44, 60, 48, 72, 10, 30, 50, 0, 1, 252], np.uint32)
    labels = sem | (np.arange(11, dtype=np.uint32) << 16)
    d, g, o, i = (
        PointClass.DRIVABLE,
        PointClass.OTHER_GROUND,
        PointClass.OBSTACLE,
        PointClass.IGNORE,
    )
    np.testing.assert_array_equal(point_classes(labels), [d, d, d, g, g, o, o, o, i, i, o])
    with pytest.raises(SensorDataError, match=r"outside the SemanticKITTI table: \[2\]"):
        point_classes(np.array([40, 2], np.uint32))


def test_encode_classes():
    names = ["road", "sidewalk", "pedestrian", "sky"]
    idx = np.array([[0, 1], [2, 3]])
    np.testing.assert_array_equal(encode_classes(idx, names), [[7, 8], [24, 23]])
    np.testing.assert_array_equal(encode_classes(np.array([0, 2]), names, "kitti"), [40, 30])
    assert encode_classes(np.array([0]), names, "kitti").dtype == np.uint32
    with pytest.raises(SensorDataError, match="no LiDAR return"):
        encode_classes(np.array([3]), names, "kitti")
    with pytest.raises(SensorDataError, match="unknown render classes"):
        encode_classes(idx, ["road", "lava"])


# ------------------------------------------------------------------ Cityscapes
def test_cityscapes_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    frames = [_frame(rng), _frame(rng, weather="night"), _frame(rng, weather="")]
    with CityscapesWriter(tmp_path, "val") as w:
        k0 = w.write(frames[0], "Town02", 3, 120)
        w.write(frames[1], "Town02", 3, 121)
        w.write(frames[2], "Town01", 0, 5)
    assert k0 == "val/Town02/Town02_000003_000120"
    assert (tmp_path / "leftImg8bit/val/Town02/Town02_000003_000120_leftImg8bit.png").is_file()
    assert (tmp_path / "gtFine/val/Town02/Town02_000003_000120_gtFine_labelIds.png").is_file()
    samples = scan_cityscapes(tmp_path, "val")
    assert [s.key for s in samples] == [
        "val/Town01/Town01_000000_000005",
        "val/Town02/Town02_000003_000120",
        "val/Town02/Town02_000003_000121",
    ]
    assert [s.weather for s in samples] == ["", "fog", "night"] and samples[1].size == (6, 10)
    assert [s.key for s in scan_cityscapes(tmp_path, "val", cities=["Town01"])] == [samples[0].key]
    for s, f in zip(samples, [frames[2], frames[0], frames[1]]):
        rgb, lab = load_pair(s)
        np.testing.assert_array_equal(rgb, f.rgb)  # PNG is lossless
        np.testing.assert_array_equal(lab, map_labels(f.label))
        assert set(np.unique(lab)) <= {0, 1, 255}
    # the tags merge: a second writer adds its rows to the same file
    with CityscapesWriter(tmp_path, "train") as w:
        w.write(_frame(rng, weather="rain"), "Town07", 1, 1)
    meta = read_meta(tmp_path)
    assert len(meta) == 4 and meta["train/Town07/Town07_000001_000001"] == ("Town02", "rain")


def test_resize_nearest_labels_and_centre_crop():
    ids = np.full((4, 8), SIDEWALK, np.uint8)
    ids[:, :4] = ROAD
    rgb = np.zeros((4, 8, 3), np.uint8)
    rgb[..., 0] = np.arange(8, dtype=np.uint8) * 30
    small_rgb, small = resize_pair(rgb, ids, (2, 4))
    np.testing.assert_array_equal(small, [[7, 7, 8, 8], [7, 7, 8, 8]])  # ids never blended
    assert small_rgb.shape == (2, 4, 3)
    assert centre_crop_box(4, 8, 1, 1) == (2, 0, 6, 4)
    assert centre_crop_box(8, 4, 1, 2) == (0, 3, 4, 5)
    crgb, cids = resize_pair(rgb, ids, (4, 4), crop="center")
    np.testing.assert_array_equal(cids[0], [7, 7, 8, 8])
    np.testing.assert_array_equal(crgb[0, :, 0], [60, 90, 120, 150])  # columns 2..5
    with pytest.raises(ConfigError, match="crop must be"):
        resize_pair(rgb, ids, (4, 4), crop="zoom")


def _write_pair(root, split, city, stem, rgb_hw=(4, 6), lab_hw=(4, 6), lab_mode="L"):
    di = root / "leftImg8bit" / split / city
    dl = root / "gtFine" / split / city
    di.mkdir(parents=True, exist_ok=True)
    dl.mkdir(parents=True, exist_ok=True)
    if rgb_hw is not None:
        Image.fromarray(np.zeros((*rgb_hw, 3), np.uint8)).save(di / f"{stem}_leftImg8bit.png")
    if lab_hw is not None:
        lab = np.full(lab_hw, ROAD, np.uint8)
        img = Image.fromarray(lab) if lab_mode == "L" else Image.fromarray(np.stack([lab] * 3, -1))
        img.save(dl / f"{stem}_gtFine_labelIds.png")


def test_cityscapes_bad_input(tmp_path):
    with pytest.raises(ConfigError, match="does not exist"):
        scan_cityscapes(tmp_path / "nowhere")
    (tmp_path / "leftImg8bit" / "train").mkdir(parents=True)
    with pytest.raises(ConfigError, match=r"gtFine/train does not exist"):
        scan_cityscapes(tmp_path)
    (tmp_path / "gtFine" / "train").mkdir(parents=True)
    with pytest.raises(ConfigError, match="no \\*_leftImg8bit.png"):
        scan_cityscapes(tmp_path)
    _write_pair(tmp_path, "train", "a", "a_000000_000000")
    assert len(scan_cityscapes(tmp_path)) == 1
    with pytest.raises(ConfigError, match="no city 'b'"):
        scan_cityscapes(tmp_path, cities=["b"])
    _write_pair(tmp_path, "train", "a", "a_000000_000001", lab_hw=None)
    with pytest.raises(SensorDataError, match=r"1 image\(s\) without _gtFine_labelIds.png"):
        scan_cityscapes(tmp_path)
    _write_pair(tmp_path, "train", "a", "a_000000_000001", lab_hw=(4, 5))
    with pytest.raises(SensorDataError, match=r"is 6x4 but its label image is 5x4"):
        scan_cityscapes(tmp_path)
    _write_pair(tmp_path, "train", "a", "a_000000_000001", lab_mode="RGB")
    s = scan_cityscapes(tmp_path)[1]
    with pytest.raises(SensorDataError, match="single-channel labelIds image, got mode RGB"):
        load_pair(s)
    _write_pair(tmp_path, "train", "a", "a_000000_000002", rgb_hw=None)
    with pytest.raises(SensorDataError, match=r"label\(s\) without _leftImg8bit.png"):
        scan_cityscapes(tmp_path)


def test_camera_frame_checks():
    rgb = np.zeros((4, 6, 3), np.uint8)
    with pytest.raises(SensorDataError, match="label is 5x4 but the image is 6x4"):
        CameraFrame(rgb, np.zeros((4, 5), np.uint8))
    with pytest.raises(SensorDataError, match="rgb must be uint8"):
        CameraFrame(rgb.astype(np.float32), np.zeros((4, 6), np.uint8))
    with pytest.raises(SensorDataError, match="ids outside the Cityscapes table"):
        CameraFrame(rgb, np.full((4, 6), 40, np.uint8))


# ------------------------------------------------------------------ SemanticKITTI
def _lidar(rng, n=50, bev=False, weather="rain"):
    pts = (rng.normal(size=(n, 4)) * [5, 5, 1, 0.2]).astype(np.float32)
    sem = rng.choice(np.array([40, 48, 10, 30, 0], np.uint32), n)
    labels = sem | (rng.integers(0, 5, n).astype(np.uint32) << 16)
    m = rng.choice(np.array([0, 1, 255], np.uint8), (64, 64)) if bev else None
    return LidarFrame(pts, labels, m, town="Town03", weather=weather)


def test_semantic_kitti_round_trip(tmp_path):
    rng = np.random.default_rng(1)
    frames = [_lidar(rng, bev=True), _lidar(rng, n=0, bev=True), _lidar(rng, bev=True)]
    with SemanticKittiWriter(tmp_path) as w:
        assert w.write(frames[0], 0, 0) == "00/000000"
        w.write(frames[1], 0, 1)
        w.write(frames[2], 8, 7)
    assert (tmp_path / "sequences/08/velodyne/000007.bin").stat().st_size == 50 * 16
    assert (tmp_path / "sequences/08/labels/000007.label").stat().st_size == 50 * 4
    samples = scan_semantic_kitti(tmp_path, bev=True)
    assert [s.key for s in samples] == ["00/000000", "00/000001", "08/000007"]
    assert samples[2].weather == "rain" and samples[2].town == "Town03"
    assert [s.key for s in scan_semantic_kitti(tmp_path, ["08"])] == ["08/000007"]
    for s, f in zip(samples, frames):
        pts, lab = load_scan(s)
        np.testing.assert_array_equal(pts, f.points)
        np.testing.assert_array_equal(lab, f.labels)
        np.testing.assert_array_equal(read_bev(s.bev, 64), f.bev)
    # the bytes are KITTI's: little-endian float32 quadruples
    raw = np.fromfile(tmp_path / "sequences/00/velodyne/000000.bin", "<f4").reshape(-1, 4)
    np.testing.assert_array_equal(raw, frames[0].points)


def test_semantic_kitti_bad_input(tmp_path):
    with pytest.raises(ConfigError, match="sequences does not exist"):
        scan_semantic_kitti(tmp_path)
    rng = np.random.default_rng(2)
    with SemanticKittiWriter(tmp_path) as w:
        w.write(_lidar(rng), 0, 0)
    with pytest.raises(ConfigError, match="velodyne does not exist"):
        scan_semantic_kitti(tmp_path, ["05"])
    with pytest.raises(SensorDataError, match="without a bev"):
        scan_semantic_kitti(tmp_path, bev=True)
    seq = tmp_path / "sequences" / "00"
    (seq / "velodyne" / "000001.bin").write_bytes(np.zeros((3, 4), "<f4").tobytes())
    with pytest.raises(SensorDataError, match=r"1 scan\(s\) without a .label"):
        scan_semantic_kitti(tmp_path)
    assert len(scan_semantic_kitti(tmp_path, labels=False)) == 2  # unlabelled scans are fine
    (seq / "labels" / "000001.label").write_bytes(np.zeros(2, "<u4").tobytes())
    s = scan_semantic_kitti(tmp_path)[1]
    with pytest.raises(SensorDataError, match="2 labels for a scan of 3 points"):
        load_scan(s)
    bin0 = seq / "velodyne" / "000000.bin"
    bin0.write_bytes(bin0.read_bytes()[:-5])
    with pytest.raises(SensorDataError, match="truncated"):
        read_points(bin0)
    bad = np.zeros((4, 4), "<f4")
    bad[2, 1] = np.nan
    bin0.write_bytes(bad.tobytes())
    with pytest.raises(SensorDataError, match=r"1 point\(s\) hold NaN or Inf \(first: point 2\)"):
        read_points(bin0)


def test_lidar_frame_checks():
    pts = np.zeros((3, 4), np.float32)
    lab = np.full(3, 40, np.uint32)
    with pytest.raises(SensorDataError, match="2 labels for 3 points"):
        LidarFrame(pts, lab[:2])
    pts[1, 2] = np.inf
    with pytest.raises(SensorDataError, match="NaN or Inf"):
        LidarFrame(pts, lab)
    with pytest.raises(SensorDataError, match=r"points must be \[N, 4\]"):
        LidarFrame(np.zeros((3, 3), np.float32), lab)
    with pytest.raises(SensorDataError, match="bev must be square"):
        LidarFrame(np.zeros((3, 4), np.float32), lab, np.full((64, 64), 2, np.uint8))
