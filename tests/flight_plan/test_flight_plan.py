"""Flight plans (autopilot/mission/flight_plan*.py): C2 joins, derivatives, margins, timing, landing.

Truths used: boundary conditions solved independently (numpy linear solve of the quintic's
6x6 system), central finite differences of the sampled reference, hand-computed profile
times (accelerate / cruise / decelerate with peak acceleration 1.5 dv/T), and the helix's own
closed form at t = 0 and t = D.
"""
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from autopilot.mission.flight_plan import (BlendMargin, FlightPlanError, HelixSegment, quintic_coeffs,
                                        smoothstep5)
from autopilot.mission.flight_plan_build import (LandStep, PlanOptions, ReturnStep, SpeedStep, TakeoffStep,
                                              WaypointStep, build_plan, helix_only_plan, hexafleet_steps, stop_plan)
from contracts.mission_file import load_mission

ROOT = Path(__file__).resolve().parents[2]
MISSION = load_mission(ROOT / "missions" / "plans" / "flight_helix_mission.yaml")
SHORT = dataclasses.replace(MISSION, helix=dataclasses.replace(MISSION.helix, duration_s=12.0))
OFF0 = SHORT.offset(0)
OPT = PlanOptions()


def _full(t, plan):
    s = plan.state(t)
    return np.array([*s.pos_m, s.yaw_rad]), np.array([*s.vel_mps, s.yaw_rate_rps]), np.array([*s.acc_mps2, s.yaw_acc_rps2])


def _hexa_plan():
    return build_plan(hexafleet_steps(SHORT, 7), (OFF0[0], OFF0[1] + 0.5, 0.0), 0.0, OPT, OFF0)


def test_quintic_meets_its_boundary_states_like_a_linear_solve():
    rng = np.random.default_rng(3)
    for _ in range(50):
        p0, v0, a0, p1, v1, a1 = rng.normal(size=6)
        T = rng.uniform(0.2, 5.0)
        A = np.array([[1, 0, 0, 0, 0, 0], [0, 1, 0, 0, 0, 0], [0, 0, 2, 0, 0, 0],
                      [1, T, T**2, T**3, T**4, T**5], [0, 1, 2*T, 3*T**2, 4*T**3, 5*T**4],
                      [0, 0, 2, 6*T, 12*T**2, 20*T**3]])
        ref = np.linalg.solve(A, [p0, v0, a0, p1, v1, a1])
        np.testing.assert_allclose(quintic_coeffs(p0, v0, a0, p1, v1, a1, T), ref, rtol=1e-9, atol=1e-9)


def test_every_junction_is_c2_in_position_velocity_acceleration_and_yaw():
    plan = _hexa_plan()
    assert len(plan.segments) >= 8
    eps = 1e-9
    for a, b in zip(plan.segments, plan.segments[1:]):
        ta = a.end_s
        left = a.state(ta)
        right = b.state(b.start_s)
        for l, r in zip(_flat(left), _flat(right)):
            assert l == pytest.approx(r, abs=1e-9), (a.label, b.label)
        # and through the plan's own lookup on either side of the junction
        pl, vl, al = _full(ta - eps, plan)
        pr, vr, ar = _full(ta + eps, plan)
        np.testing.assert_allclose(pl, pr, atol=1e-7)
        np.testing.assert_allclose(vl, vr, atol=1e-7)
        np.testing.assert_allclose(al, ar, atol=1e-6)


def _flat(s):
    return (*s.pos_m, *s.vel_mps, *s.acc_mps2, s.yaw_rad, s.yaw_rate_rps, s.yaw_acc_rps2)


def test_helix_entry_and_exit_match_the_helix_closed_form():
    plan = _hexa_plan()
    h = SHORT.helix
    entry = next(s for s in plan.segments if s.label == "entry")
    exit_ = next(s for s in plan.segments if s.label == "exit")
    assert entry.end_s == pytest.approx(0.0, abs=1e-12) and exit_.start_s == pytest.approx(h.duration_s)
    w, r, wy, A = h.angular_rate_rps, h.radius_m, h.yaw_angular_rate_rps, h.yaw_amplitude_rad
    for seg, t in ((entry, 0.0), (exit_, h.duration_s)):
        s = seg.state(t)
        a = w * t
        np.testing.assert_allclose(s.pos_m, (r * math.sin(a), r * math.cos(a), h.climb_rate_mps * t), atol=1e-9)
        np.testing.assert_allclose(s.vel_mps, (r * w * math.cos(a), -r * w * math.sin(a), h.climb_rate_mps), atol=1e-9)
        np.testing.assert_allclose(s.acc_mps2, (-r * w * w * math.sin(a), -r * w * w * math.cos(a), 0.0), atol=1e-9)
        assert s.yaw_rad == pytest.approx(A * math.sin(wy * t), abs=1e-9)
        assert s.yaw_rate_rps == pytest.approx(A * wy * math.cos(wy * t), abs=1e-9)
        assert s.yaw_acc_rps2 == pytest.approx(-A * wy * wy * math.sin(wy * t), abs=1e-9)


def test_derivatives_agree_with_finite_differences_everywhere():
    plan = _hexa_plan()
    h = 1e-4
    for t in np.linspace(plan.begin_s + 1e-3, plan.end_s - 1e-3, 997):
        p0, v0, a0 = _full(t, plan)
        pp, vp, _ = _full(t + h, plan)
        pm, vm, _ = _full(t - h, plan)
        np.testing.assert_allclose((pp - pm) / (2 * h), v0, atol=2e-6)
        np.testing.assert_allclose((vp - vm) / (2 * h), a0, atol=2e-5)
        m0, mp, mm = (np.array(plan.sample(x).margins) for x in (t, t + h, t - h))
        np.testing.assert_allclose((mp[:, :2] - mm[:, :2]) / (2 * h), m0[:, 2:], atol=1e-5)


def test_margins_are_positive_c1_and_equal_the_helix_margins_on_the_helix():
    plan = _hexa_plan()
    ts = np.arange(plan.begin_s, plan.end_s, 1e-3)
    M = np.array([plan.sample(t).margins for t in ts])   # (T, 3, 4)
    assert (M[:, :, :2] > 0.05).all()
    # C1: margins and their rates have no jumps larger than what 1 ms of a bounded slope allows
    assert np.abs(np.diff(M[:, :, :2], axis=0)).max() < 2e-3
    assert np.abs(np.diff(M[:, :, 2:], axis=0)).max() < 2e-2
    on = (ts >= 0.0) & (ts < SHORT.helix.duration_s)
    helix_m = np.array([SHORT.sample(t).margins for t in ts[on]])
    np.testing.assert_array_equal(M[on], helix_m)
    transit = (ts < -OPT.entry_s) | (ts > SHORT.helix.duration_s + OPT.entry_s)
    np.testing.assert_array_equal(M[transit][:, :, :2], OPT.transit_margin_m)
    np.testing.assert_array_equal(M[transit][:, :, 2:], 0.0)


def test_blend_is_c1_at_both_window_ends_by_hand():
    anchor = ((0.3, 0.1, 0.2, -0.4),) * 3
    b = BlendMargin(0.5, anchor, 4.0, 0.0, 4.0, True)
    assert b.margins(0.0)[0] == pytest.approx((0.5, 0.5, 0.0, 0.0), abs=1e-12)
    assert b.margins(4.0)[0] == pytest.approx(anchor[0], abs=1e-12)
    assert smoothstep5(0.5) == (0.5, 30 * 0.25 * 0.25)


def test_takeoff_starts_at_rest_on_the_ground_and_climbs_at_the_climb_speed():
    plan = _hexa_plan()
    p, v, a = _full(plan.begin_s, plan)
    np.testing.assert_allclose(p[:3], (0.0, 0.5, -OFF0[2]), atol=1e-12)   # the spawn, without the offset
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(a, 0.0)
    take = [s for s in plan.segments if s.label == "takeoff"]
    vz = max(abs(s.state(s.start_s + 0.5 * s.duration_s).vel_mps[2]) for s in take)
    assert vz == pytest.approx(OPT.climb_mps, rel=1e-9)
    ts = np.arange(plan.begin_s, plan.end_s, 0.01)
    acc = np.array([plan.state(t).acc_mps2 for t in ts if not 0.0 <= t <= SHORT.helix.duration_s])
    assert np.linalg.norm(acc, axis=1).max() <= OPT.accel_mps2 * 1.3


def test_waypoint_timing_at_cruise_speed_and_change_speed_by_hand():
    opt = PlanOptions(cruise_mps=2.0, accel_mps2=1.0, spinup_s=0.0)
    steps = [TakeoffStep(3.0, 0), WaypointStep((20.0, 0.0, 3.0), 0.0, 1), SpeedStep(4.0, 2),
             WaypointStep((20.0, -30.0, 3.0), 2.0, 3), LandStep(None, 4)]
    plan = build_plan(steps, (0.0, 0.0, 0.0), 0.0, opt)
    times = dict((q, t) for t, q in plan.reached)
    # take-off 3 m at 0.5 m/s: accel/decel 1.5*0.5/1 = 0.75 s each covering 0.1875 m, cruise the rest
    t_to = 0.75 + (3.0 - 0.375) / 0.5 + 0.75
    assert times[0] == pytest.approx(t_to, abs=1e-9)
    # 20 m at 2 m/s: T_a = 1.5 * 2 / 1 = 3 s (3 m each), cruise 14 m = 7 s -> D/v + T_a = 13 s
    assert times[1] - times[0] == pytest.approx(20.0 / 2.0 + 3.0, abs=1e-9)
    assert times[2] == times[1]
    # 30 m at 4 m/s: T_a = 6 s (12 m each), cruise 6 m = 1.5 s -> 13.5 s, then a 2 s hold
    assert times[3] - times[2] == pytest.approx(30.0 / 4.0 + 6.0 + 2.0, abs=1e-9)
    s = plan.state(times[1])
    np.testing.assert_allclose(s.pos_m, (20.0, 0.0, 3.0), atol=1e-9)
    assert np.abs(s.vel_mps).max() < 1e-9
    mid = plan.state(times[2] + 6.0 + 0.75)
    assert np.linalg.norm(mid.vel_mps) == pytest.approx(4.0, rel=1e-9)


def test_landing_crosses_the_ground_gently_and_ends_at_rest_on_it():
    plan = _hexa_plan()
    ground = -OFF0[2]
    td = plan.touchdown_s
    s = plan.state(td)
    assert s.pos_m[2] == pytest.approx(ground, abs=1e-9)
    assert s.vel_mps[2] == pytest.approx(-OPT.touchdown_mps, abs=1e-9)
    assert abs(s.acc_mps2[2]) < 1e-9
    end = plan.state(plan.end_s)
    assert end.pos_m[2] == pytest.approx(ground - OPT.press_m, abs=1e-9)
    np.testing.assert_allclose(end.vel_mps, 0.0, atol=1e-9)
    np.testing.assert_allclose(end.acc_mps2, 0.0, atol=1e-9)
    # never below the ground before the touchdown, and the descent never faster than descent_mps
    ts = np.arange(SHORT.helix.duration_s, td, 0.01)
    z = np.array([plan.state(t).pos_m[2] for t in ts])
    vz = np.array([plan.state(t).vel_mps[2] for t in ts])
    assert (z >= ground - 1e-9).all() and vz.min() >= -OPT.descent_mps - 1e-9
    after = plan.sample(plan.end_s + 100.0)
    assert after.pos_m == pytest.approx(end.pos_m) and after.vel_mps == (0.0, 0.0, 0.0)


def test_helix_only_plan_is_bit_identical_with_the_mission():
    plan = helix_only_plan(MISSION, 0)
    for t in (0.0, 0.123, 5.5, 119.999):
        assert plan.sample(t) == MISSION.sample(t)
    end = plan.sample(130.0)
    ref = MISSION.sample(120.0)
    assert end.pos_m == ref.pos_m and end.vel_mps == (0.0, 0.0, 0.0)
    assert [m[:2] for m in end.margins] == [m[:2] for m in ref.margins]


def test_stop_and_return_to_launch_from_mid_helix():
    t = 3.3
    cur = HelixSegment(SHORT).state(t)
    plan = stop_plan([ReturnStep(9)], cur, SHORT.sample(t).margins, OPT, OFF0, (OFF0[0], OFF0[1] + 0.5, 0.0))
    s0 = plan.state(0.0)
    np.testing.assert_allclose(_flat(s0), _flat(cur), atol=1e-12)
    np.testing.assert_allclose(plan.sample(0.0).margins, SHORT.sample(t).margins, atol=1e-12)
    end = plan.state(plan.end_s)
    np.testing.assert_allclose(end.pos_m[:2], (0.0, 0.5), atol=1e-9)
    assert plan.reached[-1][1] == 9 and plan.touchdown_s is not None


def test_bad_options_and_plans_are_loud():
    with pytest.raises(FlightPlanError, match="cruise_mps"):
        PlanOptions(cruise_mps=0.0)
    with pytest.raises(FlightPlanError, match="follows the landing"):
        build_plan([LandStep(), WaypointStep((1.0, 0.0, 1.0))], (0.0, 0.0, 2.0), 0.0)
    with pytest.raises(FlightPlanError, match="not above the ground"):
        build_plan([TakeoffStep(0.05)], (0.0, 0.0, 0.0), 0.0)


def test_a_return_item_goes_to_the_nearest_of_launch_and_rally_points():
    """NAV_RETURN_TO_LAUNCH in a mission: PX4's RTL_TYPE 0, the nearest safe point from where the
    return starts (horizontally), at the current altitude, then the landing there."""
    steps = [TakeoffStep(3.0, 0), WaypointStep((20.0, 0.0, 3.0), 0.0, 1), ReturnStep(2)]
    opt = PlanOptions(spinup_s=0.0)
    far = build_plan(steps, (0.0, 0.0, 0.0), 0.0, opt, rally_w_m=((-40.0, 0.0, 0.0),))
    near = build_plan(steps, (0.0, 0.0, 0.0), 0.0, opt, rally_w_m=((-40.0, 0.0, 0.0), (18.0, 5.0, 0.0)))
    for plan, xy in ((far, (0.0, 0.0)), (near, (18.0, 5.0))):
        end = plan.state(plan.end_s)
        np.testing.assert_allclose(end.pos_m[:2], xy, atol=1e-9)
        assert end.pos_m[2] < 0.0                               # landed (pressed just under the ground)
        ret = [s for s in plan.segments if s.label == "return"]
        assert ret and all(abs(s.state(s.start_s + 0.5 * s.duration_s).pos_m[2] - 3.0) < 1e-9 for s in ret)
