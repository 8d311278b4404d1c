"""A pure-Python OpenDRIVE 1.4 reader (``xml.etree``) into plain frozen records.

Only what the map conversion needs is read: the plan view, ``laneOffset``,
lane sections with their lanes (type, ``width`` or ``border`` polynomials, lane
links), road links and junction connections with ``laneLink``. Elevation,
superelevation, road marks and objects are ignored (the simulator is planar).

Files that declare a DTD or entities are refused outright: a map never needs
them, and refusing them rules out entity-expansion attacks.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from drlth.errors import MapError
from drlth.maps.geometry import GEOMETRY_KINDS, Geometry, Poly3


@dataclass(frozen=True)
class Lane:
    """One ``<lane>`` of a lane section.

    :param id: signed lane id (negative: right of the reference line, travels with s).
    :param type: OpenDRIVE lane type, e.g. ``driving``, ``sidewalk``.
    :param widths: ``width`` records (``s`` relative to the section start).
    :param borders: ``border`` records, used only when there are no widths.
    :param predecessor: lane id linked at the section start, or None.
    :param successor: lane id linked at the section end, or None.
    """

    id: int
    type: str
    widths: tuple[Poly3, ...]
    borders: tuple[Poly3, ...]
    predecessor: int | None
    successor: int | None


@dataclass(frozen=True)
class LaneSection:
    """One ``<laneSection>``: lanes valid from ``s`` to ``s_end`` [m] along the road."""

    s: float
    s_end: float
    left: tuple[Lane, ...]  # ids 1, 2, ... (inner to outer)
    right: tuple[Lane, ...]  # ids -1, -2, ... (inner to outer)
    has_center: bool = True  # the mandatory <center> lane is present

    def lane(self, lane_id: int) -> Lane | None:
        """The lane with this id, or None."""
        side = self.left if lane_id > 0 else self.right
        for ln in side:
            if ln.id == lane_id:
                return ln
        return None


@dataclass(frozen=True)
class RoadLink:
    """A road's ``predecessor`` / ``successor``: another road or a junction."""

    element_type: str  # "road" or "junction"
    element_id: str
    contact_point: str | None  # "start" / "end" for roads


@dataclass(frozen=True)
class Road:
    """One ``<road>``: geometry, lanes and links."""

    id: str
    length: float
    junction: str  # "-1" when not a junction connecting road
    predecessor: RoadLink | None
    successor: RoadLink | None
    geometries: tuple[Geometry, ...]
    lane_offsets: tuple[Poly3, ...]  # absolute s
    sections: tuple[LaneSection, ...]

    @property
    def in_junction(self) -> bool:
        """True for a connecting road inside a junction."""
        return self.junction not in ("-1", "")


@dataclass(frozen=True)
class Connection:
    """A junction ``<connection>`` with its ``laneLink`` pairs ``(from, to)``."""

    incoming_road: str
    connecting_road: str
    contact_point: str
    lane_links: tuple[tuple[int, int], ...]


@dataclass(frozen=True)
class Junction:
    """One ``<junction>`` and its connections."""

    id: str
    connections: tuple[Connection, ...]


@dataclass(frozen=True)
class OpenDrive:
    """A parsed OpenDRIVE file."""

    roads: dict[str, Road]
    junctions: dict[str, Junction]
    rev: tuple[int, int]


def _num(el: ET.Element, key: str, where: str, default: float | None = None) -> float:
    raw = el.get(key)
    if raw is None:
        if default is not None:
            return default
        raise MapError(f"{where}: <{el.tag}> lacks the attribute {key!r}")
    try:
        return float(raw)
    except ValueError:
        raise MapError(f"{where}: <{el.tag}> attribute {key}={raw!r} is not a number") from None


def _int(raw: str | None, where: str) -> int | None:
    if raw is None or raw == "":
        return None
    try:
        return int(float(raw))
    except ValueError:
        raise MapError(f"{where}: lane id {raw!r} is not an integer") from None


def _poly(el: ET.Element, s_key: str, where: str) -> Poly3:
    return Poly3(
        s=_num(el, s_key, where, 0.0),
        a=_num(el, "a", where, 0.0),
        b=_num(el, "b", where, 0.0),
        c=_num(el, "c", where, 0.0),
        d=_num(el, "d", where, 0.0),
    )


def _road_link(el: ET.Element | None) -> RoadLink | None:
    if el is None:
        return None
    return RoadLink(
        element_type=el.get("elementType", "road"),
        element_id=el.get("elementId", ""),
        contact_point=el.get("contactPoint"),
    )


def _geometry(el: ET.Element, where: str) -> Geometry:
    kind_el = None
    for child in el:
        if child.tag in GEOMETRY_KINDS:
            kind_el = child
            break
    if kind_el is None:
        tags = [c.tag for c in el]
        raise MapError(f"{where}: unsupported or missing plan-view geometry {tags}")
    params: dict = {}
    for k, v in kind_el.attrib.items():
        if k == "pRange":
            params[k] = v
        else:
            params[k] = _num(kind_el, k, where)
    return Geometry(
        s=_num(el, "s", where),
        x=_num(el, "x", where),
        y=_num(el, "y", where),
        hdg=_num(el, "hdg", where),
        length=_num(el, "length", where),
        kind=kind_el.tag,
        params=params,
    )


def _lane(el: ET.Element, where: str) -> Lane:
    lid = _int(el.get("id"), where)
    if lid is None:
        raise MapError(f"{where}: <lane> without an id")
    link = el.find("link")
    pred = succ = None
    if link is not None:
        p, s = link.find("predecessor"), link.find("successor")
        pred = _int(p.get("id"), where) if p is not None else None
        succ = _int(s.get("id"), where) if s is not None else None
    widths = tuple(sorted((_poly(w, "sOffset", where) for w in el.findall("width")), key=_s))
    borders = tuple(sorted((_poly(w, "sOffset", where) for w in el.findall("border")), key=_s))
    return Lane(lid, el.get("type", "none"), widths, borders, pred, succ)


def _s(p: Poly3) -> float:
    return p.s


def _road(el: ET.Element, src: str) -> Road:
    rid = el.get("id", "")
    where = f"{src}: road {rid!r}"
    length = _num(el, "length", where)
    link = el.find("link")
    pred = _road_link(link.find("predecessor")) if link is not None else None
    succ = _road_link(link.find("successor")) if link is not None else None
    pv = el.find("planView")
    geoms = tuple(_geometry(g, where) for g in (pv.findall("geometry") if pv is not None else []))
    if not geoms:
        raise MapError(f"{where} has no plan-view geometry")
    geoms = tuple(sorted(geoms, key=lambda g: g.s))
    lanes = el.find("lanes")
    if lanes is None:
        raise MapError(f"{where} has no <lanes>")
    offsets = tuple(sorted((_poly(o, "s", where) for o in lanes.findall("laneOffset")), key=_s))
    sec_els = sorted(lanes.findall("laneSection"), key=lambda e: _num(e, "s", where))
    sections = []
    for i, sec in enumerate(sec_els):
        s0 = _num(sec, "s", where)
        s1 = _num(sec_els[i + 1], "s", where) if i + 1 < len(sec_els) else length
        left = sec.find("left")
        right = sec.find("right")
        lft = tuple(_lane(x, where) for x in (left.findall("lane") if left is not None else []))
        rgt = tuple(_lane(x, where) for x in (right.findall("lane") if right is not None else []))
        sections.append(
            LaneSection(
                s0,
                s1,
                tuple(sorted(lft, key=lambda ln: ln.id)),
                tuple(sorted(rgt, key=lambda ln: -ln.id)),
                sec.find("center") is not None,
            )
        )
    return Road(rid, length, el.get("junction", "-1"), pred, succ, geoms, offsets, tuple(sections))


def _junction(el: ET.Element, src: str) -> Junction:
    jid = el.get("id", "")
    where = f"{src}: junction {jid!r}"
    conns = []
    for c in el.findall("connection"):
        links = []
        for ll in c.findall("laneLink"):
            f, t = _int(ll.get("from"), where), _int(ll.get("to"), where)
            if f is not None and t is not None:
                links.append((f, t))
        conns.append(
            Connection(
                c.get("incomingRoad", ""),
                c.get("connectingRoad", ""),
                c.get("contactPoint", "start"),
                tuple(links),
            )
        )
    return Junction(jid, tuple(conns))


def parse_opendrive(text: str, source: str = "<string>") -> OpenDrive:
    """Parse OpenDRIVE XML text.

    :param text: the file content.
    :param source: name used in error messages (usually the file path).
    :raises MapError: empty text, DTD/entity declarations, malformed XML, a root
        other than ``<OpenDRIVE>``, no roads, or a malformed record.
    """
    if not text.strip():
        raise MapError(f"{source}: the file is empty")
    head = text[:4096].upper()
    if "<!DOCTYPE" in head or "<!ENTITY" in text.upper():
        raise MapError(f"{source}: DTD / entity declarations are not allowed in a map")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise MapError(f"{source}: not valid XML ({exc})") from None
    if root.tag != "OpenDRIVE":
        raise MapError(f"{source}: root element is <{root.tag}>, expected <OpenDRIVE>")
    header = root.find("header")
    rev = (1, 4)
    if header is not None:
        rev = (int(_num(header, "revMajor", source, 1)), int(_num(header, "revMinor", source, 4)))
    roads = {}
    for r in root.findall("road"):
        road = _road(r, source)
        if road.id in roads:
            raise MapError(f"{source}: duplicate road id {road.id!r}")
        roads[road.id] = road
    if not roads:
        raise MapError(f"{source}: the file defines no <road>")
    junctions = {j.get("id", ""): _junction(j, source) for j in root.findall("junction")}
    return OpenDrive(roads, junctions, rev)


def read_opendrive(path: str | Path) -> tuple[OpenDrive, bytes]:
    """Read and parse an ``.xodr`` file.

    :returns: the parsed map and the raw bytes (for hashing).
    :raises MapError: the file is missing, unreadable, not UTF-8 or not a valid map.
    """
    p = Path(path)
    if not p.is_file():
        raise MapError(f"map file not found: {p}")
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise MapError(f"cannot read map file {p}: {exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise MapError(f"{p}: not a UTF-8 text file (is it an OpenDRIVE .xodr?)") from None
    return parse_opendrive(text, str(p)), raw
