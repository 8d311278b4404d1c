"""Cityscapes-format folders: RGB images with label images (read and write).

Layout (Cityscapes' own; drlth's export writes the same, one ``city`` per town)::

    ROOT/leftImg8bit/<split>/<city>/<city>_<seq>_<frame>_leftImg8bit.png    RGB, 8 bit
    ROOT/gtFine/<split>/<city>/<city>_<seq>_<frame>_gtFine_labelIds.png     labelIds, 8 bit
    ROOT/drlth_meta.csv                                                     optional tags

A frame's key is ``<split>/<city>/<city>_<seq>_<frame>``. Every image needs its label image
of the same size, and every label image its image. Labels are read as Cityscapes labelIds and
mapped with :mod:`.classes` (to traversable 0 / 1 / 255, or to the 19 trainIds).

Resizing (:func:`load_pair`): an optional centre crop to the target's aspect ratio, then the
image is resized bilinearly (PIL, antialiased) and the labelIds by nearest neighbour, before
they are mapped (so no id is ever interpolated).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from drlth.errors import ConfigError, SensorDataError
from drlth.perception.data.classes import (
    CITYSCAPES_TRAINID_LUT,
    CITYSCAPES_TRAVERSABLE_LUT,
    unknown_ids,
)
from drlth.perception.data.frames import CameraFrame
from drlth.perception.data.meta import read_meta, write_meta

IMAGE_DIR = "leftImg8bit"
LABEL_DIR = "gtFine"
IMAGE_SUFFIX = "_leftImg8bit.png"
LABEL_SUFFIX = "_gtFine_labelIds.png"

LabelSpace = Literal["traversable", "cityscapes"]


@dataclass(frozen=True)
class ImageSample:
    """One image / label pair of a Cityscapes-format folder."""

    key: str
    """``<split>/<city>/<stem>``"""
    image: Path
    label: Path
    size: tuple[int, int]
    """(height, width) [pixels] of both files"""
    town: str = ""
    weather: str = ""


def _png_size(path: Path) -> tuple[int, int]:
    from PIL import Image

    try:
        with Image.open(path) as im:
            w, h = im.size
    except (OSError, ValueError) as exc:
        raise SensorDataError(f"{path} is not a readable image ({exc})") from None
    return h, w


def scan_cityscapes(
    root: str | Path, split: str = "train", cities: Sequence[str] = ()
) -> list[ImageSample]:
    """The image / label pairs of ``root`` for ``split`` (and ``cities``; empty: all), sorted
    by key. Only file headers are read.

    :raises ConfigError: ``root``, its split folders or a named city do not exist, or no image.
    :raises SensorDataError: an image without a label image (or the other way round), or an
        image and its label of different sizes.
    """
    root = Path(root)
    img_dir, lab_dir = root / IMAGE_DIR / split, root / LABEL_DIR / split
    for d in (root, img_dir, lab_dir):
        if not d.is_dir():
            raise ConfigError(
                f"Cityscapes-format folder: {d} does not exist (expected "
                f"ROOT/{IMAGE_DIR}/{split}/<city>/*{IMAGE_SUFFIX} and "
                f"ROOT/{LABEL_DIR}/{split}/<city>/*{LABEL_SUFFIX})"
            )
    names = sorted(cities) if cities else sorted(p.name for p in img_dir.iterdir() if p.is_dir())
    meta = read_meta(root)
    samples: list[ImageSample] = []
    for city in names:
        ci, cl = img_dir / city, lab_dir / city
        if not ci.is_dir():
            raise ConfigError(f"Cityscapes-format folder: no city {city!r} in {img_dir}")
        images = {p.name[: -len(IMAGE_SUFFIX)]: p for p in ci.glob(f"*{IMAGE_SUFFIX}")}
        labels = {p.name[: -len(LABEL_SUFFIX)]: p for p in cl.glob(f"*{LABEL_SUFFIX}")}
        no_label = sorted(set(images) - set(labels))
        no_image = sorted(set(labels) - set(images))
        if no_label or no_image:
            parts = []
            if no_label:
                parts.append(
                    f"{len(no_label)} image(s) without {LABEL_SUFFIX} (first: {no_label[0]})"
                )
            if no_image:
                parts.append(
                    f"{len(no_image)} label(s) without {IMAGE_SUFFIX} (first: {no_image[0]})"
                )
            raise SensorDataError(f"{root}: {split}/{city}: " + "; ".join(parts))
        for stem in sorted(images):
            hw_i, hw_l = _png_size(images[stem]), _png_size(labels[stem])
            if hw_i != hw_l:
                raise SensorDataError(
                    f"{images[stem]} is {hw_i[1]}x{hw_i[0]} but its label image is "
                    f"{hw_l[1]}x{hw_l[0]} (W x H)"
                )
            key = f"{split}/{city}/{stem}"
            town, weather = meta.get(key, ("", ""))
            samples.append(ImageSample(key, images[stem], labels[stem], hw_i, town, weather))
    if not samples:
        raise ConfigError(f"Cityscapes-format folder {root}: no *{IMAGE_SUFFIX} in {img_dir}")
    return samples


def read_rgb(path: str | Path) -> np.ndarray:
    """uint8 ``[H, W, 3]`` of an RGB (or RGBA, alpha dropped) PNG.

    :raises SensorDataError: unreadable, or neither RGB nor RGBA.
    """
    from PIL import Image

    try:
        with Image.open(path) as im:
            if im.mode not in ("RGB", "RGBA"):
                raise SensorDataError(f"{path}: expected an RGB image, got mode {im.mode}")
            return np.asarray(im.convert("RGB"), dtype=np.uint8)
    except OSError as exc:
        raise SensorDataError(f"{path} is not a readable image ({exc})") from None


def read_label_ids(path: str | Path) -> np.ndarray:
    """uint8 ``[H, W]`` labelIds of an 8-bit (``L`` or palette) label PNG; 16-bit images with
    values below 256 are accepted too.

    :raises SensorDataError: unreadable, colour, or values above 255.
    """
    from PIL import Image

    try:
        with Image.open(path) as im:
            if im.mode in ("L", "P"):
                return np.asarray(im, dtype=np.uint8)
            if im.mode in ("I", "I;16"):
                a = np.asarray(im)
                if a.max(initial=0) > 255:
                    raise SensorDataError(f"{path}: label ids above 255 ({int(a.max())})")
                return a.astype(np.uint8)
            raise SensorDataError(
                f"{path}: expected a single-channel labelIds image, got mode {im.mode}"
            )
    except OSError as exc:
        raise SensorDataError(f"{path} is not a readable image ({exc})") from None


def map_labels(
    label_ids: np.ndarray, space: LabelSpace = "traversable", where: str = ""
) -> np.ndarray:
    """labelIds -> uint8 traversable (0, 1, 255 ignore) or Cityscapes trainIds (0-18, 255).

    :raises SensorDataError: an id outside the Cityscapes table (naming them and ``where``).
    """
    lut = CITYSCAPES_TRAVERSABLE_LUT if space == "traversable" else CITYSCAPES_TRAINID_LUT
    out = lut[label_ids]
    if (out < 0).any():
        raise SensorDataError(
            f"{where or 'label image'}: ids outside the Cityscapes table: "
            f"{unknown_ids(out, label_ids)} (convert other label sets to Cityscapes labelIds)"
        )
    return out.astype(np.uint8)


def centre_crop_box(h: int, w: int, th: int, tw: int) -> tuple[int, int, int, int]:
    """(left, top, right, bottom) of the largest centred box of ``th:tw`` aspect in h x w."""
    if w * th > h * tw:  # too wide
        cw = round(h * tw / th)
        left = (w - cw) // 2
        return left, 0, left + cw, h
    ch = round(w * th / tw)
    top = (h - ch) // 2
    return 0, top, w, top + ch


def resize_pair(
    rgb: np.ndarray, label_ids: np.ndarray, size: tuple[int, int] | None, crop: str = "none"
) -> tuple[np.ndarray, np.ndarray]:
    """``rgb`` and ``label_ids`` brought to ``size`` = (height, width) (None: unchanged).

    :param crop: ``none`` (stretch) or ``center`` (centre crop to the aspect ratio first).
    """
    from PIL import Image

    if size is None or tuple(size) == rgb.shape[:2]:
        return rgb, label_ids
    th, tw = size
    im, lab = Image.fromarray(rgb), Image.fromarray(label_ids)
    if crop == "center":
        box = centre_crop_box(rgb.shape[0], rgb.shape[1], th, tw)
        im, lab = im.crop(box), lab.crop(box)
    elif crop != "none":
        raise ConfigError(f"crop must be 'none' or 'center', got {crop!r}")
    im = im.resize((tw, th), Image.Resampling.BILINEAR, reducing_gap=None)
    lab = lab.resize((tw, th), Image.Resampling.NEAREST)
    return np.asarray(im, np.uint8), np.asarray(lab, np.uint8)


def load_pair(
    sample: ImageSample,
    size: tuple[int, int] | None = None,
    crop: str = "none",
    space: LabelSpace = "traversable",
) -> tuple[np.ndarray, np.ndarray]:
    """``(rgb uint8 [H, W, 3], labels uint8 [H, W])`` of ``sample`` at ``size``, the labels
    mapped to ``space``."""
    rgb = read_rgb(sample.image)
    ids = read_label_ids(sample.label)
    if rgb.shape[:2] != ids.shape:
        raise SensorDataError(
            f"{sample.image} is {rgb.shape[1]}x{rgb.shape[0]} but its label image is "
            f"{ids.shape[1]}x{ids.shape[0]} (W x H)"
        )
    rgb, ids = resize_pair(rgb, ids, size, crop)
    return rgb, map_labels(ids, space, str(sample.label))


class CityscapesWriter:
    """Writes :class:`~.frames.CameraFrame`\\ s into a Cityscapes-format folder.

    :param root: the dataset root (created if missing).
    :param split: ``train``, ``val``, ``test`` or any folder name.

    Frames are named ``<city>_<seq:06d>_<frame:06d>``; :meth:`close` (or leaving a ``with``
    block) merges the town and weather tags into ``drlth_meta.csv``.
    """

    def __init__(self, root: str | Path, split: str = "train") -> None:
        self.root = Path(root)
        self.split = split
        self._meta: list[tuple[str, str, str]] = []

    def write(self, frame: CameraFrame, city: str, seq: int, index: int) -> str:
        """Write one frame; returns its key."""
        from PIL import Image

        if not city or "/" in city or "_" in city:
            raise ConfigError(f"city {city!r}: must be a non-empty name without '/' or '_'")
        stem = f"{city}_{seq:06d}_{index:06d}"
        di = self.root / IMAGE_DIR / self.split / city
        dl = self.root / LABEL_DIR / self.split / city
        di.mkdir(parents=True, exist_ok=True)
        dl.mkdir(parents=True, exist_ok=True)
        Image.fromarray(frame.rgb, "RGB").save(di / f"{stem}{IMAGE_SUFFIX}")
        Image.fromarray(frame.label, "L").save(dl / f"{stem}{LABEL_SUFFIX}")
        key = f"{self.split}/{city}/{stem}"
        self._meta.append((key, frame.town, frame.weather))
        return key

    def close(self) -> None:
        """Merge the tags of the frames written into ``drlth_meta.csv``."""
        if self._meta:
            write_meta(self.root, self._meta)
            self._meta = []

    def __enter__(self) -> CityscapesWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
