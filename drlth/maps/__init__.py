"""Maps: OpenDRIVE -> :class:`TownMap` (rasters + lane-centre graph), packaged towns.

Typical use::

    from drlth.maps import load_town
    town = load_town("Town02")
    town.surface_at([[10.0, -5.0]])

This package never imports torch; the ``carla`` backend is optional.
"""

from drlth.maps.assemble import ConvertConfig
from drlth.maps.convert import CONVERTER_VERSION, convert_file, convert_opendrive
from drlth.maps.opendrive import parse_opendrive, read_opendrive
from drlth.maps.registry import (
    PACKAGED_TOWNS,
    import_map,
    list_towns,
    load_town,
    town_metadata,
    user_map_dir,
)
from drlth.maps.town import Surface, TownMap

__all__ = [
    "CONVERTER_VERSION",
    "PACKAGED_TOWNS",
    "ConvertConfig",
    "Surface",
    "TownMap",
    "convert_file",
    "convert_opendrive",
    "import_map",
    "list_towns",
    "load_town",
    "parse_opendrive",
    "read_opendrive",
    "town_metadata",
    "user_map_dir",
]
