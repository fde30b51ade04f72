"""Plan files: items JSON round trip (NaN and user commands verbatim), mission YAML <-> Mission,
one-line errors naming file and key."""
from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from contracts.config_error import ConfigError
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.mission_items import Item, decode_plan, encode_plan
from contracts.mission_file import load_mission, parse_mission
from gcs.plan_file import items_to_json, load_items_json, load_plan, mission_to_dict, save_plan

REPO = Path(__file__).resolve().parents[2]
HELIX = REPO / "missions" / "plans" / "paper_helix.yaml"


def _fields(it):
    vals = (it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1, it.param2, it.param3,
            it.param4, it.x, it.y, it.z, it.mission_type)
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in vals)


def test_yaml_plan_is_the_documented_encoding():
    items = load_plan(HELIX)
    # helix, timing, 6 bounds, 4 sines (x/y lower and upper have one each), 4 offsets
    assert [it.command for it in items[:3]] == [31000, 31013, 31010]
    assert len(items) == 1 + 1 + 6 + 4 + 4
    assert items[0].param1 == 0.5 and items[1].param3 == 30.0   # radius, duration


def test_items_json_round_trip_keeps_nan_and_user_commands(tmp_path):
    nav = Item(0, 0, 0, M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 16, 0, 1, math.nan, 2.5, math.nan, -1.0,
               473977420, 85455940, 10.0, 0)
    items = encode_plan(load_mission(HELIX), before=[nav])
    p = tmp_path / "plan.json"
    p.write_text(items_to_json(items))
    assert "NaN" not in p.read_text() and "null" in p.read_text()
    back = load_items_json(p)
    assert [_fields(a) for a in back] == [_fields(b) for b in items]
    mission, navs = decode_plan(back)
    assert mission == decode_plan(items)[0] and len(navs) == 1


def test_save_yaml_of_a_downloaded_plan_reloads_to_the_same_mission(tmp_path):
    items = load_plan(HELIX)
    out = tmp_path / "down.yaml"
    save_plan(out, items)
    assert load_mission(out) == decode_plan(items)[0]
    m = load_mission(HELIX)
    assert parse_mission(mission_to_dict(m)) == m


def test_save_yaml_refuses_nav_items(tmp_path):
    nav = Item(0, 0, 0, 6, 16, 0, 1, 0, 0, 0, 0, 0, 0, 0.0, 0)   # GLOBAL_RELATIVE_ALT_INT: a waypoint it flies
    with pytest.raises(ConfigError, match=r"nav item.*save it as \.json"):
        save_plan(tmp_path / "x.yaml", encode_plan(load_mission(HELIX), after=[nav]))


@pytest.mark.parametrize("edit, key", [
    (lambda d: d["helix"].pop("radius_m") and d["helix"].update(radius=1.0), "radius"),
    (lambda d: d["envelope"].pop("z"), "'z'"),
    (lambda d: d["helix"].update(duration_s="long"), "helix.duration_s"),
    (lambda d: d["envelope"]["x"]["upper"].update(constant_m=-2.0), "envelope.x"),
])
def test_bad_mission_yaml_is_one_line_naming_file_and_key(tmp_path, edit, key):
    d = yaml.safe_load(HELIX.read_text())
    edit(d)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError) as e:
        load_plan(p)
    msg = str(e.value)
    assert "\n" not in msg and str(p) in msg and key in msg, msg


@pytest.mark.parametrize("text, key", [
    ('{"items": [{"seq": 0, "frame": 2}]}', "items[0]: missing key 'command'"),
    ('{"items": [{"seq": 0, "frame": 2, "command": 16, "param1": "x"}]}', "items[0].param1"),
    ('{"items": [{"seq": -1, "frame": 2, "command": 16}]}', "items[0].seq"),
    ('{"items": [], "extra": 1}', "unknown key 'extra'"),
    ('{"items": [', "not a readable JSON file"),
])
def test_bad_items_json_names_file_and_key(tmp_path, text, key):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(ConfigError) as e:
        load_plan(p)
    assert str(p) in str(e.value) and key in str(e.value), str(e.value)


def test_unknown_plan_type(tmp_path):
    with pytest.raises(ConfigError, match="unknown plan file type"):
        load_plan(tmp_path / "plan.txt")
