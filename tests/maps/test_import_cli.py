"""Bad map files give MapError (never a traceback); import round-trip through the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest
from maps_testdata import synth_text

from drlth.cli.main import main
from drlth.errors import MapError
from drlth.maps import ConvertConfig, convert_file, list_towns, load_town

BAD_FILES = {
    "empty": ("", "empty"),
    "blank": ("   \n", "empty"),
    "garbage": ("this is not xml", "not valid XML"),
    "binary": (b"\xff\xfe\x00\x01", "UTF-8"),
    "truncated": (synth_text()[:500], "not valid XML"),
    "wrong_root": ("<kml><road/></kml>", "expected <OpenDRIVE>"),
    "no_roads": ("<OpenDRIVE><header/></OpenDRIVE>", "no <road>"),
    "entity": (
        '<?xml version="1.0"?><!DOCTYPE x [<!ENTITY a "aaaa">]><OpenDRIVE>&a;</OpenDRIVE>',
        "DTD",
    ),
    "bad_number": (synth_text().replace('length="20.0" id="1"', 'length="abc" id="1"'), "number"),
    "no_lanes": (
        '<OpenDRIVE><road id="1" length="5"><planView><geometry s="0" x="0" y="0" hdg="0" '
        'length="5"><line/></geometry></planView></road></OpenDRIVE>',
        "no <lanes>",
    ),
    "only_sidewalk": (
        '<OpenDRIVE><road id="1" length="5"><planView><geometry s="0" x="0" y="0" hdg="0" '
        'length="5"><line/></geometry></planView><lanes><laneSection s="0"><right>'
        '<lane id="-1" type="sidewalk"><width sOffset="0" a="2"/></lane></right>'
        "</laneSection></lanes></road></OpenDRIVE>",
        "no driving lane",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_bad_file_is_map_error_naming_file(tmp_path, case, capsys):
    content, message = BAD_FILES[case]
    p = tmp_path / f"{case}.xodr"
    if isinstance(content, bytes):
        p.write_bytes(content)
    else:
        p.write_text(content)
    with pytest.raises(MapError, match=message):
        convert_file(p, "x")
    # the CLI prints one line naming the file, exit code 2, no traceback
    rc = main(["maps", "import", str(p), "--name", "bad"])
    err = capsys.readouterr().err
    assert rc == 2 and "Traceback" not in err and err.startswith("drlth: error:")
    if case not in ("only_sidewalk",):
        assert str(p) in err


def test_missing_file(tmp_path, capsys):
    rc = main(["maps", "import", str(tmp_path / "nope.xodr"), "--name", "n"])
    assert rc == 2 and "not found" in capsys.readouterr().err


def test_import_round_trip(tmp_path, monkeypatch, synth_xodr, capsys):
    monkeypatch.setenv("DRLTH_DATA_DIR", str(tmp_path / "data"))
    assert main(["maps", "import", str(synth_xodr), "--name", "Synth", "--resolution", "0.2"]) == 0
    assert (tmp_path / "data" / "maps" / "Synth.npz").is_file()
    assert "Synth" in list_towns()
    town = load_town("Synth")
    ref, _ = convert_file(synth_xodr, "Synth", ConvertConfig(resolution=0.2))
    for field in ("surface", "lane_xy", "succ", "succ_offsets", "lane_section"):
        np.testing.assert_array_equal(getattr(town, field), getattr(ref, field))
    np.testing.assert_array_equal(town.lane_heading, ref.lane_heading)  # NaNs compare equal
    assert town.resolution == 0.2
    capsys.readouterr()
    assert main(["maps", "info", "Synth", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["lanes"] == 8 and info["resolution"] == 0.2
    assert info["areas_m2"]["junction"] == pytest.approx(70.0, rel=0.03)
    assert info["total_lane_length_m"] == pytest.approx(4 * 10 + 21.75 + 18.25 + 20, abs=0.01)
    assert (
        len(json.loads(open(tmp_path / "data" / "maps" / "Synth.json").read())["source_sha256"])
        == 64
    )
    assert main(["maps", "list"]) == 0
    out = capsys.readouterr().out
    assert "Synth" in out and "Town02" in out


def test_bad_name_and_backend(tmp_path, monkeypatch, synth_xodr, capsys):
    monkeypatch.setenv("DRLTH_DATA_DIR", str(tmp_path))
    assert main(["maps", "import", str(synth_xodr), "--name", "../evil"]) == 2
    assert "invalid map name" in capsys.readouterr().err
    with pytest.raises(MapError, match="unknown map backend"):
        convert_file(synth_xodr, "x", backend="nope")
    with pytest.raises(MapError, match="resolution"):
        ConvertConfig(resolution=0.5)
