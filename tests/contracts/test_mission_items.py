"""Mission <-> MISSION_ITEM_INT (MISSION_ITEMS.md): field layout, round trips, rejections."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from ground_wire import wire

from contracts.config_error import ConfigError
from contracts.ground.dialect import mavlink2
from contracts.ground.mission_items import (PlanError, decode_plan, encode_mission, encode_plan, readdress,
                                            renumber)
from contracts.mission import AxisEnvelope, Bound, Helix, Mission, SineTerm
from contracts.mission_file import load_mission

PAPER = Path(__file__).resolve().parents[2] / "missions" / "plans" / "paper_helix.yaml"


def f32(v: float) -> float:
    return float(np.float32(v))


def over_wire(items):
    return [wire(it, 255, 190) for it in items]


def expected_after_wire(m: Mission) -> Mission:
    """Independent re-derivation of the documented precision: float32 fields, 1e-4 m centre x/y."""
    h = m.helix
    helix = Helix((round(h.centre_m[0] * 1e4) / 1e4, round(h.centre_m[1] * 1e4) / 1e4, f32(h.centre_m[2])),
                  f32(h.radius_m), f32(h.angular_rate_rps), f32(h.phase_rad), f32(h.climb_rate_mps),
                  f32(h.yaw_amplitude_rad), f32(h.yaw_angular_rate_rps), f32(h.duration_s))

    def b(x: Bound) -> Bound:
        return Bound(f32(x.constant_m), f32(x.rate_mps),
                     tuple(SineTerm(f32(s.amplitude_m), f32(s.angular_rate_rps), f32(s.phase_rad)) for s in x.sines))

    env = tuple(AxisEnvelope(b(e.lower), b(e.upper)) for e in m.envelope)
    offs = tuple(tuple(f32(v) for v in o) for o in m.offsets_m)
    return Mission(helix, env, offs)


def test_paper_mission_round_trip_is_exact_to_float32():
    m = load_mission(PAPER)
    back, nav = decode_plan(over_wire(encode_plan(m)))
    assert nav == []
    assert back == expected_after_wire(m)
    # and the documented bound: phase pi/2 survives to within 2^-24 relative
    assert abs(back.envelope[0].upper.sines[0].phase_rad - math.pi / 2) <= 2**-24 * math.pi / 2


def test_helix_item_fields_by_hand():
    m = Mission(Helix(centre_m=(1.2345, -2.00005, 3.25), radius_m=0.75, angular_rate_rps=0.25, phase_rad=0.5,
                      climb_rate_mps=0.125, yaw_amplitude_rad=0.5, yaw_angular_rate_rps=2.0, duration_s=12.0),
                (AxisEnvelope(Bound(-2.0), Bound(3.0, sines=(SineTerm(0.1, 1.0, 0.0), SineTerm(0.2, 2.0, 0.3)))),
                 AxisEnvelope(Bound(-5.0), Bound(5.0)),
                 AxisEnvelope(Bound(1.0, 0.125), Bound(6.0, 0.125))),
                ((0.0, 0.0, 0.0), (1.5, -1.5, 0.25)))
    it = encode_mission(m, first_seq=3)
    h = it[0]
    assert (h.seq, h.command, h.frame) == (3, 31000, mavlink2.MAV_FRAME_LOCAL_NED)
    assert (h.param1, h.param2, h.param3, h.param4) == (0.75, 0.25, 0.5, 0.125)
    # NED centre of W (1.2345, -2.00005, 3.25): east = +2.00005 m; * 1e4 rounds half to even -> 20000
    assert (h.x, h.y, h.z) == (12345, 20000, -3.25)
    t = it[1]
    assert (t.command, t.frame, t.param1, t.param2, t.param3) == (31013, 2, 0.5, 2.0, 12.0)
    hdr = it[3]   # x upper header: after x lower header (no sines)
    assert (hdr.command, hdr.param1, hdr.param2, hdr.param3, hdr.x) == (31010, 0.0, 1.0, 3.0, 2)
    s1 = it[5]
    assert (s1.command, s1.param1, s1.param2, s1.param3, s1.param4, s1.x, s1.z) == (31011, 0.0, 1.0, 0.2, 2.0, 1, 0.3)
    off = it[-1]
    assert (off.command, off.param1, off.param2, off.param3, off.param4) == (31012, 1.0, 1.5, -1.5, 0.25)
    assert [i.seq for i in it] == list(range(3, 3 + len(it)))
    assert all(i.frame == 2 for i in it[1:])


def random_mission(rng: np.random.Generator) -> Mission:
    helix = Helix(centre_m=tuple(rng.uniform(-1000, 1000, 3)), radius_m=rng.uniform(0.1, 2.0),
                  angular_rate_rps=rng.uniform(0.1, 2.0), phase_rad=rng.uniform(-3, 3),
                  climb_rate_mps=rng.uniform(-1, 1), yaw_amplitude_rad=rng.uniform(-1, 1),
                  yaw_angular_rate_rps=rng.uniform(0, 1), duration_s=rng.uniform(1, 5))
    envs = []
    for a in range(3):
        c = helix.centre_m[a]
        rate = helix.climb_rate_mps if a == 2 else 0.0
        def sines():
            return tuple(SineTerm(rng.uniform(-0.2, 0.2), rng.uniform(0, 3), rng.uniform(-3, 3))
                         for _ in range(rng.integers(0, 4)))
        envs.append(AxisEnvelope(Bound(c - 5.0 - rng.uniform(0, 1), rate, sines()),
                                 Bound(c + 5.0 + rng.uniform(0, 1), rate, sines())))
    offs = tuple(tuple(rng.uniform(-10, 10, 3)) for _ in range(rng.integers(0, 5)))
    return Mission(helix, (envs[0], envs[1], envs[2]), offs)


def test_random_missions_round_trip_within_documented_precision():
    rng = np.random.default_rng(5)
    for _ in range(40):
        m = random_mission(rng)
        back, _ = decode_plan(over_wire(encode_plan(m)))
        assert back == expected_after_wire(m)
        for a in range(2):
            assert abs(back.helix.centre_m[a] - m.helix.centre_m[a]) <= 5e-5 + 1e-12
        assert abs(back.helix.radius_m - m.helix.radius_m) <= 2**-24 * abs(m.helix.radius_m)


def nav(cmd: int, frame: int = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, p=(math.nan,) * 4, x=0, y=0, z=10.0):
    return mavlink2.MAVLink_mission_item_int_message(1, 1, 0, frame, cmd, 0, 1, *p, x, y, z, 0)


def test_nav_items_kept_verbatim_with_nan_around_the_block():
    before = [nav(22, z=2.5), nav(178, frame=2, p=(1.0, 2.0, -1.0, math.nan), z=0.0)]
    after = [nav(16, p=(0.0, math.nan, 0.0, math.nan), x=473977420, y=85455940, z=7.0), nav(21), nav(20)]
    m = load_mission(PAPER)
    sent = over_wire(encode_plan(m, before, after))
    mission, navs = decode_plan(sent)
    assert mission == expected_after_wire(m)
    assert [n.command for n in navs] == [22, 178, 16, 21, 20]
    for got, ref in zip(navs, [sent[0], sent[1], sent[-3], sent[-2], sent[-1]]):
        assert got is ref
    assert math.isnan(navs[0].param1) and navs[2].x == 473977420 and navs[3].z == 10.0


def test_plain_nav_plan_has_no_mission():
    mission, navs = decode_plan(over_wire(renumber([nav(22), nav(16), nav(21)])))
    assert mission is None and [n.seq for n in navs] == [0, 1, 2]


def _paper_items():
    return over_wire(encode_plan(load_mission(PAPER)))


def _edit(items, k, **fields):
    it = items[k]
    d = {f: getattr(it, f) for f in ("seq", "frame", "command", "current", "autocontinue", "param1", "param2",
                                      "param3", "param4", "x", "y", "z", "mission_type")}
    d.update(fields)
    out = list(items)
    out[k] = mavlink2.MAVLink_mission_item_int_message(it.target_system, it.target_component, **d)
    return out


# paper plan layout: 0 helix, 1 timing, 2 x-lo, 3 sine, 4 x-up, 5 sine, 6 y-lo, 7, 8 y-up, 9, 10 z-lo, 11 z-up,
# 12..15 offsets
CASES = [
    ("nan helix param2", lambda it: _edit(it, 0, param2=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM2, 0),
    ("inf helix z", lambda it: _edit(it, 0, z=math.inf), mavlink2.MAV_MISSION_INVALID_PARAM7, 0),
    ("nan sine phase", lambda it: _edit(it, 3, z=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM7, 3),
    ("nan timing duration", lambda it: _edit(it, 1, param3=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM3, 1),
    ("nan bound rate", lambda it: _edit(it, 10, param4=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM4, 10),
    ("nan offset dx", lambda it: _edit(it, 13, param2=math.nan), mavlink2.MAV_MISSION_INVALID_PARAM2, 13),
    ("unknown user cmd", lambda it: _edit(it, 15, command=31014), mavlink2.MAV_MISSION_UNSUPPORTED, 15),
    ("unknown cmd", lambda it: _edit(it, 15, command=183), mavlink2.MAV_MISSION_UNSUPPORTED, 15),
    ("seq mismatch", lambda it: _edit(it, 5, seq=6), mavlink2.MAV_MISSION_INVALID_SEQUENCE, 6),
    ("bound wrong frame", lambda it: _edit(it, 2, frame=mavlink2.MAV_FRAME_LOCAL_NED),
     mavlink2.MAV_MISSION_UNSUPPORTED_FRAME, 2),
    ("helix wrong frame", lambda it: _edit(it, 0, frame=mavlink2.MAV_FRAME_MISSION),
     mavlink2.MAV_MISSION_UNSUPPORTED_FRAME, 0),
    ("axis 3", lambda it: _edit(it, 10, param1=3.0), mavlink2.MAV_MISSION_INVALID_PARAM1, 10),
    ("side 0.5", lambda it: _edit(it, 10, param2=0.5), mavlink2.MAV_MISSION_INVALID_PARAM2, 10),
    ("duplicate bound", lambda it: _edit(it, 11, param2=0.0), mavlink2.MAV_MISSION_INVALID, 11),
    ("missing bound", lambda it: renumber(it[:11] + it[12:]), mavlink2.MAV_MISSION_INVALID, None),
    ("missing timing", lambda it: renumber(it[:1] + it[2:]), mavlink2.MAV_MISSION_INVALID, None),
    ("second helix", lambda it: renumber(it + it[:1]), mavlink2.MAV_MISSION_INVALID, 16),
    ("sine count mismatch", lambda it: _edit(it, 2, x=2), mavlink2.MAV_MISSION_INVALID_SEQUENCE, 4),
    ("sine detached", lambda it: renumber(it[:3] + it[4:] + it[3:4]), mavlink2.MAV_MISSION_INVALID_SEQUENCE, 3),
    ("block not contiguous", lambda it: renumber(it[:2] + [nav(16)] + it[2:]),
     mavlink2.MAV_MISSION_INVALID_SEQUENCE, 3),
    ("item before helix", lambda it: renumber(it[1:2] + it[:1] + it[2:]), mavlink2.MAV_MISSION_INVALID_SEQUENCE, 0),
    ("offsets out of order", lambda it: _edit(it, 13, param1=2.0), mavlink2.MAV_MISSION_INVALID_SEQUENCE, 13),
    ("wrong mission_type", lambda it: _edit(it, 7, mission_type=1), mavlink2.MAV_MISSION_INVALID, 7),
    # check_mission problems -> the field concerned
    ("negative radius", lambda it: _edit(it, 0, param1=-0.5), mavlink2.MAV_MISSION_INVALID_PARAM1, 0),
    ("zero duration", lambda it: _edit(it, 1, param3=0.0), mavlink2.MAV_MISSION_INVALID_PARAM3, 1),
    ("yaw amplitude pi", lambda it: _edit(it, 1, param1=3.2), mavlink2.MAV_MISSION_INVALID_PARAM1, 1),
    ("x upper below lower", lambda it: _edit(it, 4, param3=-1.0), mavlink2.MAV_MISSION_INVALID_PARAM3, 4),
    ("z lower above reference at start", lambda it: _edit(it, 10, param3=0.1),
     mavlink2.MAV_MISSION_INVALID_PARAM3, 10),
    ("y upper falls onto the reference later", lambda it: _edit(it, 8, param4=-0.1),
     mavlink2.MAV_MISSION_INVALID_PARAM3, 8),
    ("y lower rises onto the reference later", lambda it: _edit(it, 6, param4=0.1),
     mavlink2.MAV_MISSION_INVALID_PARAM3, 6),
]


@pytest.mark.parametrize("name,mutate,code,seq", CASES, ids=[c[0] for c in CASES])
def test_rejections_carry_mission_result_code_and_seq(name, mutate, code, seq):
    items = mutate(_paper_items())
    with pytest.raises(PlanError) as err:
        decode_plan(items)
    assert err.value.result == code, err.value
    assert err.value.seq == seq
    assert isinstance(err.value, ConfigError) and "\n" not in str(err.value) and err.value.reason


def test_the_untouched_paper_plan_is_accepted_so_the_cases_above_are_real():
    mission, _ = decode_plan(_paper_items())
    assert mission is not None


def test_encoder_refuses_a_centre_beyond_int32():
    m = load_mission(PAPER)
    far = Mission(Helix(centre_m=(3e5, 0.0, 0.0)), m.envelope)
    with pytest.raises(ConfigError, match="helix.centre_m"):
        encode_mission(far)


def test_readdress_keeps_every_field():
    it = nav(16, p=(1.0, math.nan, 3.0, 4.0), x=5, y=6, z=7.0)
    r = readdress(it, 9, 8, seq=4)
    assert (r.target_system, r.target_component, r.seq) == (9, 8, 4)
    assert (r.command, r.frame, r.param1, r.param3, r.param4, r.x, r.y, r.z) == (16, it.frame, 1.0, 3.0, 4.0, 5, 6, 7.0)
    assert math.isnan(r.param2)
