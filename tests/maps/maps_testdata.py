"""Test data of the maps tests: a small hand-written OpenDRIVE file, the CARLA sources."""

from __future__ import annotations

import os
from pathlib import Path

#: The CARLA .xodr sources, shipped xz-compressed with the tests (MIT, see LICENSE there).
XODR_DIR = Path(__file__).resolve().parents[1] / "data" / "carla_maps"

# Road 1: line, 20 m, heading 0, from (0, 0); two lane sections (split at 10 m).
#   left: 1 driving 3.5 m, 2 sidewalk 2 m; right: -1 driving 3.5 m, -2 shoulder 0.5 m,
#   -3 sidewalk 2 m.
# Road 2: arc of curvature 0.05 (radius 20 m), 20 m long, starting at road 1's end.
#   Same lanes. Its successor is junction 100.
# Road 3: connecting road of junction 100, a 10 m line continuing road 2's end
#   heading, one right driving lane -1 (3.5 m, entered from road 2 lane -1) and one
#   left driving lane 1 (leaves the junction into road 2 lane 1).
SYNTH_XODR = """<?xml version="1.0" encoding="UTF-8"?>
<OpenDRIVE>
  <header revMajor="1" revMinor="4" name="synth"/>
  <road name="r1" length="20.0" id="1" junction="-1">
    <link><successor elementType="road" elementId="2" contactPoint="start"/></link>
    <planView>
      <geometry s="0" x="0" y="0" hdg="0" length="20"><line/></geometry>
    </planView>
    <lanes>
      <laneOffset s="0" a="0" b="0" c="0" d="0"/>
      <laneSection s="0">
        <left>
          <lane id="2" type="sidewalk"><width sOffset="0" a="2" b="0" c="0" d="0"/></lane>
          <lane id="1" type="driving"><link><successor id="1"/></link>
            <width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
        </left>
        <center><lane id="0" type="none"/></center>
        <right>
          <lane id="-1" type="driving"><link><successor id="-1"/></link>
            <width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
          <lane id="-2" type="shoulder"><width sOffset="0" a="0.5" b="0" c="0" d="0"/></lane>
          <lane id="-3" type="sidewalk"><width sOffset="0" a="2" b="0" c="0" d="0"/></lane>
        </right>
      </laneSection>
      <laneSection s="10">
        <left>
          <lane id="1" type="driving"><link><predecessor id="1"/><successor id="1"/></link>
            <width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
          <lane id="2" type="sidewalk"><width sOffset="0" a="2" b="0" c="0" d="0"/></lane>
        </left>
        <center><lane id="0" type="none"/></center>
        <right>
          <lane id="-1" type="driving"><link><predecessor id="-1"/><successor id="-1"/></link>
            <width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
          <lane id="-2" type="shoulder"><width sOffset="0" a="0.5" b="0" c="0" d="0"/></lane>
          <lane id="-3" type="sidewalk"><width sOffset="0" a="2" b="0" c="0" d="0"/></lane>
        </right>
      </laneSection>
    </lanes>
  </road>
  <road name="r2" length="20.0" id="2" junction="-1">
    <link>
      <predecessor elementType="road" elementId="1" contactPoint="end"/>
      <successor elementType="junction" elementId="100"/>
    </link>
    <planView>
      <geometry s="0" x="20" y="0" hdg="0" length="20"><arc curvature="0.05"/></geometry>
    </planView>
    <lanes>
      <laneSection s="0">
        <left>
          <lane id="1" type="driving"><link><predecessor id="1"/></link>
            <width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
          <lane id="2" type="sidewalk"><width sOffset="0" a="2" b="0" c="0" d="0"/></lane>
        </left>
        <center><lane id="0" type="none"/></center>
        <right>
          <lane id="-1" type="driving"><link><predecessor id="-1"/></link>
            <width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
          <lane id="-2" type="shoulder"><width sOffset="0" a="0.5" b="0" c="0" d="0"/></lane>
          <lane id="-3" type="sidewalk"><width sOffset="0" a="2" b="0" c="0" d="0"/></lane>
        </right>
      </laneSection>
    </lanes>
  </road>
  <road name="c3" length="10.0" id="3" junction="100">
    <link>
      <predecessor elementType="road" elementId="2" contactPoint="end"/>
    </link>
    <planView>
      <geometry s="0" x="{x3}" y="{y3}" hdg="1.0" length="10"><line/></geometry>
    </planView>
    <lanes>
      <laneSection s="0">
        <left>
          <lane id="1" type="driving"><link><predecessor id="1"/></link>
            <width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
        </left>
        <center><lane id="0" type="none"/></center>
        <right>
          <lane id="-1" type="driving"><link><predecessor id="-1"/></link>
            <width sOffset="0" a="3.5" b="0" c="0" d="0"/></lane>
        </right>
      </laneSection>
    </lanes>
  </road>
  <junction id="100" name="j">
    <connection id="0" incomingRoad="2" connectingRoad="3" contactPoint="start">
      <laneLink from="-1" to="-1"/>
    </connection>
  </junction>
</OpenDRIVE>
"""

#: End of road 2 (arc of radius 20 m turning 1 rad, from (20, 0) heading 0).
ARC_END = (20.0 + 20.0 * 0.8414709848078965, 20.0 * (1.0 - 0.5403023058681398))


def synth_text() -> str:
    """The synthetic map's XML."""
    return SYNTH_XODR.replace("{x3}", repr(ARC_END[0])).replace("{y3}", repr(ARC_END[1]))


def xodr_source(town: str) -> Path:
    """The CARLA source of a packaged town, decompressed once into a cache next to the tests."""
    import lzma
    import tempfile

    packed = XODR_DIR / f"{town}.xodr.xz"
    if not packed.is_file():
        raise FileNotFoundError(f"CARLA source {packed} is missing from the test data")
    out = Path(tempfile.gettempdir()) / "drlth-test-xodr" / f"{town}.xodr"
    if not out.is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(f".tmp{os.getpid()}")
        tmp.write_bytes(lzma.decompress(packed.read_bytes()))
        os.replace(tmp, out)
    return out
