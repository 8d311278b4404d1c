"""Find, load and import towns: packaged data plus the user's map directory."""

from __future__ import annotations

import json
import os
import re
from functools import lru_cache
from pathlib import Path

from drlth.errors import MapError
from drlth.maps.assemble import ConvertConfig
from drlth.maps.convert import convert_file
from drlth.maps.town import TownMap, load_npz

#: Directory of the towns shipped in the package.
PACKAGED_DIR = Path(__file__).resolve().parent / "data"

#: The towns of the paper, shipped in the package.
PACKAGED_TOWNS = ("Town01", "Town02", "Town03", "Town07")

_NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")


def user_map_dir() -> Path:
    """``$DRLTH_DATA_DIR/maps``, or ``~/.local/share/drlth/maps``."""
    base = os.environ.get("DRLTH_DATA_DIR")
    root = Path(base).expanduser() if base else Path.home() / ".local" / "share" / "drlth"
    return root / "maps"


def _search_dirs() -> tuple[Path, ...]:
    return (PACKAGED_DIR, user_map_dir())


def list_towns() -> dict[str, Path]:
    """Available towns: name -> ``.npz`` path (user maps override packaged ones)."""
    out: dict[str, Path] = {}
    for d in _search_dirs():
        if d.is_dir():
            for p in sorted(d.glob("*.npz")):
                out[p.stem] = p
    return out


def town_path(name: str) -> Path:
    """The ``.npz`` of a town.

    :raises MapError: unknown name (the message lists the available towns).
    """
    towns = list_towns()
    if name not in towns:
        avail = ", ".join(sorted(towns)) or "none"
        raise MapError(f"unknown town {name!r}; available towns: {avail}")
    return towns[name]


@lru_cache(maxsize=16)
def _load_cached(path: str, mtime_ns: int, name: str) -> TownMap:
    return load_npz(path, name)


def load_town(name: str) -> TownMap:
    """Load a town by name (cached; the arrays are read-only).

    :raises MapError: unknown town or unreadable data.
    """
    p = town_path(name)
    return _load_cached(str(p), p.stat().st_mtime_ns, name)


def town_metadata(name: str) -> dict:
    """The JSON metadata written next to a town's data ({} when absent)."""
    p = town_path(name).with_suffix(".json")
    if not p.is_file():
        return {}
    try:
        return json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise MapError(f"cannot read map metadata {p}: {exc}") from None


def import_map(
    xodr: str | Path,
    name: str,
    resolution: float = 0.25,
    backend: str = "builtin",
    out_dir: str | Path | None = None,
) -> Path:
    """Convert an OpenDRIVE file and store it as town ``name``.

    :param out_dir: target directory (default :func:`user_map_dir`).
    :returns: the written ``.npz`` path.
    :raises MapError: bad name, bad file, conversion failure.
    """
    if not _NAME_RE.match(name):
        raise MapError(
            f"invalid map name {name!r}: use letters, digits, '_', '-', '.' (max 64 chars)"
        )
    town, meta = convert_file(xodr, name, ConvertConfig(resolution=resolution), backend)
    out = Path(out_dir) if out_dir is not None else user_map_dir()
    path = out / f"{name}.npz"
    try:
        town.save(path, meta)
    except OSError as exc:
        raise MapError(f"cannot write map data to {path}: {exc}") from None
    return path
