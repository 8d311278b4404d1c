"""Class tables: Cityscapes ``labelIds`` -> FPV traversable, SemanticKITTI ids -> BEV classes.

The FPV mask and the BEV map of drlth mark *free drivable ground* (DESIGN.md section 4,
``drlth.sim.sensors.camera``, ``drlth.sim.sensors.bev``): the map cells of
``TownMap.drivable`` (DRIVING, SHOULDER, PARKING, JUNCTION) that no agent or obstacle
covers. Sidewalks are **not** drivable: a robot that leaves the drivable area ends its
episode with the ``offroad`` collision (``drlth.sim.geometry.COLLISION_CLASSES``), and the
policy was trained on masks in which sidewalks are 0. The tables below follow that
definition, so that a network trained on real Cityscapes or SemanticKITTI data gives the
masks the shipped policy expects:

* traversable (1): Cityscapes ``road`` (7, lane markings included, as Cityscapes labels
  them) and ``parking`` (9, drivable as ``Surface.PARKING`` is); SemanticKITTI ``road``
  (40), ``parking`` (44) and ``lane-marking`` (60);
* not traversable (0): every other labelled class, ``sidewalk`` (8; SemanticKITTI 48),
  ``ground`` (6), ``terrain``, ``rail track`` and all objects included;
* ignored (255): pixels that are not scene content (Cityscapes ``unlabeled``, ``ego
  vehicle``, ``rectification border``, ``out of roi``) and SemanticKITTI ``unlabeled`` (0)
  and ``outlier`` (1). 255 in a label image is also read as "ignore" (the void value many
  conversion tools write).

An id that is in neither table is a :class:`~drlth.errors.SensorDataError`: a label set
from another dataset must be converted, not silently read as "not traversable".
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np

IGNORE = 255
"""Label value of an ignored pixel or cell (``drlth.perception.distill.IGNORE_INDEX``)."""


class CityscapesClass(NamedTuple):
    """One row of the Cityscapes label table."""

    id: int
    """value in ``*_gtFine_labelIds.png``"""
    name: str
    train_id: int
    """Cityscapes' 19-class training id (255: not trained on)"""
    traversable: int
    """ours: 1 traversable, 0 not, 255 ignored"""


#: The Cityscapes label definitions (ids 0-33 of cityscapesScripts' ``labels.py``; the
#: license plate, id -1, is not written to labelIds images) with our traversable column.
CITYSCAPES_CLASSES: tuple[CityscapesClass, ...] = (
    CityscapesClass(0, "unlabeled", 255, IGNORE),
    CityscapesClass(1, "ego vehicle", 255, IGNORE),
    CityscapesClass(2, "rectification border", 255, IGNORE),
    CityscapesClass(3, "out of roi", 255, IGNORE),
    CityscapesClass(4, "static", 255, 0),
    CityscapesClass(5, "dynamic", 255, 0),
    CityscapesClass(6, "ground", 255, 0),
    CityscapesClass(7, "road", 0, 1),
    CityscapesClass(8, "sidewalk", 1, 0),
    CityscapesClass(9, "parking", 255, 1),
    CityscapesClass(10, "rail track", 255, 0),
    CityscapesClass(11, "building", 2, 0),
    CityscapesClass(12, "wall", 3, 0),
    CityscapesClass(13, "fence", 4, 0),
    CityscapesClass(14, "guard rail", 255, 0),
    CityscapesClass(15, "bridge", 255, 0),
    CityscapesClass(16, "tunnel", 255, 0),
    CityscapesClass(17, "pole", 5, 0),
    CityscapesClass(18, "polegroup", 255, 0),
    CityscapesClass(19, "traffic light", 6, 0),
    CityscapesClass(20, "traffic sign", 7, 0),
    CityscapesClass(21, "vegetation", 8, 0),
    CityscapesClass(22, "terrain", 9, 0),
    CityscapesClass(23, "sky", 10, 0),
    CityscapesClass(24, "person", 11, 0),
    CityscapesClass(25, "rider", 12, 0),
    CityscapesClass(26, "car", 13, 0),
    CityscapesClass(27, "truck", 14, 0),
    CityscapesClass(28, "bus", 15, 0),
    CityscapesClass(29, "caravan", 255, 0),
    CityscapesClass(30, "trailer", 255, 0),
    CityscapesClass(31, "train", 16, 0),
    CityscapesClass(32, "motorcycle", 17, 0),
    CityscapesClass(33, "bicycle", 18, 0),
)

#: Number of Cityscapes training classes (trainIds 0-18).
CITYSCAPES_TRAIN_CLASSES = 19

#: ``teacher_groups`` of :func:`drlth.perception.distill.distillation_loss` for a teacher
#: with the 19 Cityscapes classes: student class 0 (not traversable) <- every trainId but
#: road, class 1 (traversable) <- road (trainId 0). Parking has no trainId.
CITYSCAPES_TRAINID_GROUPS: tuple[tuple[int, ...], tuple[int, ...]] = (
    tuple(range(1, CITYSCAPES_TRAIN_CLASSES)),
    (0,),
)


class PointClass(IntEnum):
    """Our classes of a LiDAR point, from its SemanticKITTI id (:data:`SEMANTIC_KITTI_CLASSES`)."""

    IGNORE = 0
    """unlabeled or outlier: left out of the BEV target"""
    DRIVABLE = 1
    """drivable ground: road, parking, lane marking"""
    OTHER_GROUND = 2
    """ground the robot must not drive on: sidewalk, other ground, terrain"""
    OBSTACLE = 3
    """anything that stands on the ground: vehicles, people, structures, vegetation, poles"""


_I, _D, _G, _O = (
    PointClass.IGNORE,
    PointClass.DRIVABLE,
    PointClass.OTHER_GROUND,
    PointClass.OBSTACLE,
)

#: SemanticKITTI semantic ids (the lower 16 bits of a ``.label`` value; ``semantic-kitti.yaml``)
#: -> (name, our :class:`PointClass`).
SEMANTIC_KITTI_CLASSES: dict[int, tuple[str, PointClass]] = {
    0: ("unlabeled", _I),
    1: ("outlier", _I),
    10: ("car", _O),
    11: ("bicycle", _O),
    13: ("bus", _O),
    15: ("motorcycle", _O),
    16: ("on-rails", _O),
    18: ("truck", _O),
    20: ("other-vehicle", _O),
    30: ("person", _O),
    31: ("bicyclist", _O),
    32: ("motorcyclist", _O),
    40: ("road", _D),
    44: ("parking", _D),
    48: ("sidewalk", _G),
    49: ("other-ground", _G),
    50: ("building", _O),
    51: ("fence", _O),
    52: ("other-structure", _O),
    60: ("lane-marking", _D),
    70: ("vegetation", _O),
    71: ("trunk", _O),
    72: ("terrain", _G),
    80: ("pole", _O),
    81: ("traffic-sign", _O),
    99: ("other-object", _O),
    252: ("moving-car", _O),
    253: ("moving-bicyclist", _O),
    254: ("moving-person", _O),
    255: ("moving-motorcyclist", _O),
    256: ("moving-on-rails", _O),
    257: ("moving-bus", _O),
    258: ("moving-truck", _O),
    259: ("moving-other-vehicle", _O),
}


class SimClass(NamedTuple):
    """The ids a rendered surface or object is written with."""

    cityscapes_id: int
    """Cityscapes labelId of its pixels"""
    kitti_id: int
    """SemanticKITTI id of its points (-1: gives no LiDAR return)"""


#: What the raw-sensor renderer of ``drlth.sim`` draws -> the ids of the export formats
#: (``drlth data export``). Drivable map surfaces (DRIVING, JUNCTION, SHOULDER) are
#: ``road``, PARKING is ``parking``; kerbs belong to the sidewalk, as Cityscapes labels them.
SIM_CLASSES: dict[str, SimClass] = {
    "road": SimClass(7, 40),
    "lane_marking": SimClass(7, 60),
    "parking": SimClass(9, 44),
    "sidewalk": SimClass(8, 48),
    "kerb": SimClass(8, 48),
    "grass": SimClass(22, 72),
    "building": SimClass(11, 50),
    "sky": SimClass(23, -1),
    "pedestrian": SimClass(24, 30),
    "cyclist": SimClass(25, 31),
    "vehicle": SimClass(26, 10),
    "parked_car": SimClass(26, 10),
    "barrier": SimClass(4, 99),
    "void": SimClass(0, 0),
}


def _lut(pairs: dict[int, int], size: int, missing: int) -> np.ndarray:
    lut = np.full(size, missing, np.int32)
    for k, v in pairs.items():
        lut[k] = v
    return lut


_UNKNOWN = -1
#: labelId (0-255) -> traversable 0 / 1 / 255, -1 for an id outside the table.
CITYSCAPES_TRAVERSABLE_LUT = _lut(
    {**{c.id: c.traversable for c in CITYSCAPES_CLASSES}, IGNORE: IGNORE}, 256, _UNKNOWN
)
#: labelId (0-255) -> trainId (255 ignore), -1 for an id outside the table.
CITYSCAPES_TRAINID_LUT = _lut(
    {**{c.id: c.train_id for c in CITYSCAPES_CLASSES}, IGNORE: IGNORE}, 256, _UNKNOWN
)
#: SemanticKITTI id (0-65535) -> PointClass, -1 for an id outside the table.
SEMANTIC_KITTI_LUT = _lut({k: int(v[1]) for k, v in SEMANTIC_KITTI_CLASSES.items()}, 1 << 16, -1)


def unknown_ids(mapped: np.ndarray, raw: np.ndarray) -> list[int]:
    """The raw ids (sorted, at most 8) whose mapped value is the unknown marker -1."""
    return sorted(int(v) for v in np.unique(raw[mapped < 0]))[:8]
