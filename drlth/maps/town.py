"""``TownMap``: the rasters and lane graph of one town (see docs/ARCHITECTURE.md).

Storage: one ``.npz`` (``np.savez_compressed``, read with ``allow_pickle=False``)
holding the array fields, plus a ``.json`` beside it with the metadata (source
sha256, resolution, bounds, counts, converter version).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields
from enum import IntEnum
from pathlib import Path

import numpy as np

from drlth.errors import MapError


class Surface(IntEnum):
    """Surface code of a raster cell (``TownMap.surface``)."""

    VOID = 0
    DRIVING = 1
    SHOULDER = 2
    SIDEWALK = 3
    PARKING = 4
    JUNCTION = 5  # driving area inside a junction


#: Array fields of a TownMap: name -> (dtype, number of dimensions).
ARRAY_FIELDS: dict[str, tuple[type, int]] = {
    "origin": (np.float64, 1),
    "surface": (np.uint8, 2),
    "lane_heading": (np.float16, 2),
    "lane_offsets": (np.int32, 1),
    "lane_xy": (np.float32, 2),
    "lane_s": (np.float32, 1),
    "lane_yaw": (np.float32, 1),
    "lane_width": (np.float32, 1),
    "lane_length": (np.float32, 1),
    "lane_in_junction": (np.bool_, 1),
    "lane_road": (np.int32, 1),
    "lane_id": (np.int32, 1),
    "lane_section": (np.int32, 1),
    "succ_offsets": (np.int32, 1),
    "succ": (np.int32, 1),
}

_DRIVABLE = (Surface.DRIVING, Surface.SHOULDER, Surface.PARKING, Surface.JUNCTION)


@dataclass(frozen=True, eq=False)
class TownMap:
    """Rasters and lane-centre graph of a town; all arrays are read-only.

    Shapes: ``surface``/``lane_heading`` [Y, X]; ``lane_offsets``/``succ_offsets``
    [L+1] (CSR); ``lane_xy`` [P, 2]; ``lane_s``/``lane_yaw``/``lane_width`` [P];
    ``lane_length``/``lane_in_junction``/``lane_road``/``lane_id``/``lane_section`` [L];
    ``succ`` [S]. ``lane_section`` (0-based lane-section index within the road, as
    CARLA's ``section_id``) extends the ARCHITECTURE.md table.
    Cell (row, col) covers world x in ``origin[0] + col*r .. +r`` and y in
    ``origin[1] + row*r .. +r`` (row grows with y).
    """

    name: str
    origin: np.ndarray  # float64 [2], world x, y of the corner of cell (0, 0) [m]
    resolution: float  # [m / cell]
    surface: np.ndarray  # uint8 [Y, X], Surface codes
    lane_heading: np.ndarray  # float16 [Y, X], travel direction [rad], NaN where none
    lane_offsets: np.ndarray  # int32 [L+1]
    lane_xy: np.ndarray  # float32 [P, 2] lane-centre points [m]
    lane_s: np.ndarray  # float32 [P] arc length from the lane start [m]
    lane_yaw: np.ndarray  # float32 [P] travel direction [rad]
    lane_width: np.ndarray  # float32 [P] [m]
    lane_length: np.ndarray  # float32 [L] [m]
    lane_in_junction: np.ndarray  # bool [L]
    lane_road: np.ndarray  # int32 [L] OpenDRIVE road id
    lane_id: np.ndarray  # int32 [L] OpenDRIVE lane id
    lane_section: np.ndarray  # int32 [L] index of the lane section in its road (extension)
    succ_offsets: np.ndarray  # int32 [L+1]
    succ: np.ndarray  # int32 [S]

    def __post_init__(self) -> None:
        for name, (dtype, ndim) in ARRAY_FIELDS.items():
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and not value.flags.writeable and value.dtype == dtype:
                arr = value  # already frozen: share it
            else:
                arr = np.array(value, dtype=dtype, order="C")  # own copy, then freeze
                arr.flags.writeable = False
            if arr.ndim != ndim:
                raise MapError(f"town {self.name!r}: field {name} has {arr.ndim} dims, not {ndim}")
            object.__setattr__(self, name, arr)
        object.__setattr__(self, "resolution", float(self.resolution))
        L = self.num_lanes
        if self.surface.shape != self.lane_heading.shape:
            raise MapError(f"town {self.name!r}: surface and lane_heading shapes differ")
        if (
            len(self.succ_offsets) != L + 1
            or self.lane_offsets[-1] != len(self.lane_xy)
            or self.succ_offsets[-1] != len(self.succ)
        ):
            raise MapError(f"town {self.name!r}: inconsistent CSR lane arrays")

    @property
    def num_lanes(self) -> int:
        """Number of lanes L."""
        return len(self.lane_offsets) - 1

    @property
    def shape(self) -> tuple[int, int]:
        """Raster shape (Y, X)."""
        return self.surface.shape  # type: ignore[return-value]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """World extent of the rasters ``(xmin, ymin, xmax, ymax)`` [m]."""
        ny, nx = self.surface.shape
        x0, y0 = float(self.origin[0]), float(self.origin[1])
        return (x0, y0, x0 + nx * self.resolution, y0 + ny * self.resolution)

    @property
    def drivable(self) -> np.ndarray:
        """bool [Y, X]: DRIVING, SHOULDER, PARKING or JUNCTION."""
        return np.isin(self.surface, np.array(_DRIVABLE, dtype=np.uint8))

    @property
    def walkable(self) -> np.ndarray:
        """bool [Y, X]: drivable or SIDEWALK."""
        return self.drivable | (self.surface == Surface.SIDEWALK)

    def world_to_cell(self, xy: np.ndarray) -> np.ndarray:
        """World points [..., 2] -> int64 cells [..., 2] as (row, col); may lie outside."""
        xy = np.asarray(xy, dtype=np.float64)
        col = np.floor((xy[..., 0] - self.origin[0]) / self.resolution)
        row = np.floor((xy[..., 1] - self.origin[1]) / self.resolution)
        return np.stack([row, col], axis=-1).astype(np.int64)

    def cell_center(self, rc: np.ndarray) -> np.ndarray:
        """Cells [..., 2] (row, col) -> world xy [..., 2] of the cell centres [m]."""
        rc = np.asarray(rc)
        x = self.origin[0] + (rc[..., 1] + 0.5) * self.resolution
        y = self.origin[1] + (rc[..., 0] + 0.5) * self.resolution
        return np.stack([x, y], axis=-1)

    def surface_at(self, xy: np.ndarray) -> np.ndarray:
        """Surface codes uint8 [...] at world points [..., 2]; VOID outside the raster."""
        rc = self.world_to_cell(xy)
        ny, nx = self.surface.shape
        inside = (rc[..., 0] >= 0) & (rc[..., 0] < ny) & (rc[..., 1] >= 0) & (rc[..., 1] < nx)
        r = np.clip(rc[..., 0], 0, ny - 1)
        c = np.clip(rc[..., 1], 0, nx - 1)
        return np.where(inside, self.surface[r, c], np.uint8(Surface.VOID)).astype(np.uint8)

    def lane_points(self, k: int) -> np.ndarray:
        """Centre points float32 [n, 2] of lane k, in travel direction."""
        return self.lane_xy[self.lane_offsets[k] : self.lane_offsets[k + 1]]

    def lane_slice(self, k: int) -> slice:
        """Slice of lane k into the per-point arrays (``lane_xy``, ``lane_s`` ...)."""
        return slice(int(self.lane_offsets[k]), int(self.lane_offsets[k + 1]))

    def successors(self, k: int) -> np.ndarray:
        """Indices int32 [n] of the lanes that start where lane k ends."""
        return self.succ[self.succ_offsets[k] : self.succ_offsets[k + 1]]

    def surface_areas(self) -> dict[str, float]:
        """Area per surface name [m^2] (VOID excluded)."""
        counts = np.bincount(self.surface.ravel(), minlength=len(Surface))
        cell = self.resolution**2
        return {s.name.lower(): float(counts[s] * cell) for s in Surface if s != Surface.VOID}

    def save(self, npz_path: str | Path, metadata: dict) -> None:
        """Write ``<path>.npz`` (compressed) and the ``.json`` metadata beside it."""
        npz_path = Path(npz_path)
        npz_path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {k: getattr(self, k) for k in ARRAY_FIELDS}
        arrays["resolution"] = np.array(self.resolution)
        np.savez_compressed(npz_path, **arrays)
        meta = dict(metadata)
        meta.update(name=self.name, resolution=self.resolution, bounds=list(self.bounds))
        npz_path.with_suffix(".json").write_text(json.dumps(meta, indent=2) + "\n")


def load_npz(npz_path: str | Path, name: str) -> TownMap:
    """Read a TownMap written by :meth:`TownMap.save` (``allow_pickle=False``).

    :raises MapError: missing or corrupt file, missing fields.
    """
    npz_path = Path(npz_path)
    try:
        with np.load(npz_path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise MapError(f"cannot read map data {npz_path}: {exc}") from None
    missing = [k for k in (*ARRAY_FIELDS, "resolution") if k not in data]
    if missing:
        raise MapError(f"map data {npz_path} lacks the fields {missing}")
    kwargs = {k: data[k] for k in ARRAY_FIELDS}
    return TownMap(name=name, resolution=float(data["resolution"]), **kwargs)


def town_fields() -> tuple[str, ...]:
    """Names of the TownMap dataclass fields."""
    return tuple(f.name for f in fields(TownMap))
