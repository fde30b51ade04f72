"""``hexa-gcs report``: figures of merit from logged telemetry alone (pure numpy on VehicleLog).

Per vehicle (sysid s, instance s - 1):
- mission start: sim time t0 = median(t - T_MIS) over the T_MIS samples with T_MIS > 0;
  mission time of a sample = t - t0, used on [0, duration] of the logged plan's helix.
- tracking, from LOCAL_POSITION_NED: e = y - (y_d(t) + delta_s) per axis, RMS and max |e| [m];
  the vehicle's own ERR_* telemetry (s_{n,1}) summarised alongside.
- envelope, from the same samples: normalised margin min((k_b - s1)/k_b, (k_a + s1)/k_a) with
  k_a = y_d - lower, k_b = upper - y_d (autopilot/control/position_blf.py: 1 on the reference, 0 on
  the barrier, < 0 outside), samples outside (lower, upper) and the first such mission time;
  plus the vehicle's VIOL_* (last value) and min MRG_*.
- actuator events per channel (EV_R, EV_P, EV_Y, last values) against TICKS, the
  time-triggered samples: event rate = events / ticks (Table 1 of the paper in spirit).
- neighbour messages NB_TX / NB_RX against one per tick.
- real-time factor = (sim stamp span) / (wall span) over the records (stamps: epoch + sim time;
  wall: the ``.wall`` side file written by ``hexa-gcs log``); None without a side file.
- battery, from BATTERY_STATUS: charge drawn [mAh], energy [J], remaining at the start and the
  end [%], the lowest pack voltage [V] and the highest current [A]; None without a pack;
- estimator, on the raw feed only (the log holds ESTIMATOR_STATUS; None on the state feed): the
  median and largest 1-sigma horizontal / vertical accuracy [m], the largest innovation test
  ratio per check (velocity, horizontal position, height, magnetometer; > 1: rejected), whether
  every ESTIMATOR_STATUS (the vehicle sends them only once aligned) has ATTITUDE, VELOCITY_HORIZ,
  POS_HORIZ_ABS and POS_VERT_ABS set, and the GPS sensor against the estimate: RMS and largest
  horizontal distance [m] between each GPS_RAW_INT fix and LOCAL_POSITION_NED interpolated at
  its stamp (the fixes of the raw feed's gps_raw check, ``gcs/telemetry_check.py``);
- telemetry consistency: every position-bearing message against every other, and the message
  rates (``gcs/telemetry_check.py``);
- failsafe: the STATUSTEXTs of failsafes, breaches, link and neighbour losses with their sim
  times, the flight-mode / armed / system-status changes of the HEARTBEATs, and the vehicle's
  ENV_BRK (envelope-breach episodes) and SIG_DROP (frames refused by signing) counters.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from contracts.ground.dialect import mavlink2
from contracts.ground.mission_items import PlanError, decode_plan
from contracts.ground.modes import mode_from_custom
from contracts.mission import AXES, Mission
from gcs.telemetry_check import gps_fixes_vs_estimate, telemetry_consistency, w_origin
from gcs.tlog_load import VehicleLog


def mission_start_s(log: VehicleLog, until_sim_s: float = math.inf) -> float | None:
    """Sim time [s] at which mission time was 0, from T_MIS before ``until_sim_s`` (a failsafe's
    plan has its own plan time); None when no mission was flown."""
    t, v = log.named.get("T_MIS", (np.zeros(0), np.zeros(0)))
    flying = (v > 0) & (t < until_sim_s)
    if not np.any(flying):
        return None
    return float(np.median(t[flying] - v[flying]))


def _last(log: VehicleLog, name: str) -> float | None:
    s = log.named.get(name)
    return float(s[1][-1]) if s is not None and len(s[1]) else None


def _summary(e: np.ndarray) -> dict[str, list[float]]:
    if e.shape[0] == 0:
        return {"rms_m": [math.nan] * 3, "max_abs_m": [math.nan] * 3}
    return {"rms_m": np.sqrt(np.mean(e * e, axis=0)).tolist(), "max_abs_m": np.max(np.abs(e), axis=0).tolist()}


def reference_w(mission: Mission, offset: np.ndarray, tm: np.ndarray) -> np.ndarray:
    """y_d(t) + delta [m] in W for mission times ``tm`` [s] (n, 3)."""
    return np.array([mission.helix.position(float(t)) for t in tm]).reshape(-1, 3) + offset


def bounds_w(mission: Mission, offset: np.ndarray, tm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) [m] in W per axis for mission times ``tm`` (each (n, 3))."""
    lo = np.array([[e.lower.value(float(t)) for e in mission.envelope] for t in tm]).reshape(-1, 3) + offset
    hi = np.array([[e.upper.value(float(t)) for e in mission.envelope] for t in tm]).reshape(-1, 3) + offset
    return lo, hi


def margin_frac(pos: np.ndarray, ref: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """min((k_b - s1)/k_b, (k_a + s1)/k_a) per sample and axis (position_blf.py)."""
    s1 = pos - ref
    ka, kb = ref - lo, hi - ref
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.minimum((kb - s1) / kb, (ka + s1) / ka)


def decoded_mission(log: VehicleLog) -> tuple[Mission | None, str]:
    """The logged plan's Mission (or None) and a note on why there is none."""
    if not log.plan:
        return None, "no plan in the log"
    try:
        mission, _ = decode_plan(log.plan)
    except PlanError as err:
        return None, f"logged plan does not decode: {err}"
    return mission, "" if mission is not None else "logged plan has no helix"


def vehicle_window(log: VehicleLog, mission: Mission, t0: float,
                   until_sim_s: float = math.inf) -> dict[str, np.ndarray]:
    """Samples of the flown mission: sim t, mission t, position, reference, bounds (arrays);
    ``until_sim_s``: the sim time the vehicle left the mission (a failsafe), if it did."""
    t, pos = log.pos_w
    tm = t - t0
    keep = (tm >= 0.0) & (tm <= mission.helix.duration_s) & (t < until_sim_s)
    k = log.sysid - 1
    offset = np.array(mission.offsets_m[k] if 0 <= k < len(mission.offsets_m) else (0.0, 0.0, 0.0))
    ref = reference_w(mission, offset, tm[keep])
    lo, hi = bounds_w(mission, offset, tm[keep])
    return {"t_s": t[keep], "tm_s": tm[keep], "pos": pos[keep], "ref": ref, "lo": lo, "hi": hi}


def real_time_factor(log: VehicleLog) -> float | None:
    if len(log.wall_s) < 2:
        return None
    dw = log.wall_s[-1] - log.wall_s[0]
    ds = log.stamp_sim_s[-1] - log.stamp_sim_s[0]
    return float(ds / dw) if dw > 0 else None


def vehicle_report(log: VehicleLog) -> dict[str, Any]:
    mission, note = decoded_mission(log)
    fs = failsafe_report(log)
    left = mission_left_s(log)
    t0 = mission_start_s(log, left)
    rep: dict[str, Any] = {"sysid": log.sysid, "file": str(log.path), "records": log.records,
                           "plan_items": len(log.plan), "mission": mission is not None, "note": note,
                           "mission_start_sim_s": t0, "real_time_factor": real_time_factor(log)}
    span = log.stamp_sim_s
    rep["sim_span_s"] = float(span[-1] - span[0]) if len(span) > 1 else None
    if math.isfinite(left):
        rep["note"] = (rep["note"] + "; " if rep["note"] else "") + (
            f"a failsafe took the vehicle off the mission at t_sim {left:.3f} s: the helix figures stop there")
    if mission is not None and t0 is not None:
        w = vehicle_window(log, mission, t0, left)
        e = w["pos"] - w["ref"]
        mrg = margin_frac(w["pos"], w["ref"], w["lo"], w["hi"])
        outside = (w["pos"] <= w["lo"]) | (w["pos"] >= w["hi"])
        first = [float(w["tm_s"][np.argmax(outside[:, a])]) if outside[:, a].any() else None for a in range(3)]
        rep["tracking"] = {"samples": int(e.shape[0]), **_summary(e)}
        rep["envelope"] = {"min_margin": (np.min(mrg, axis=0).tolist() if mrg.shape[0] else [math.nan] * 3),
                           "violation_samples": outside.sum(axis=0).astype(int).tolist(),
                           "first_violation_mission_s": first}
    err_tel = [log.named.get(f"ERR_{a.upper()}", (np.zeros(0), np.zeros(0)))[1] for a in AXES]
    n = min(len(x) for x in err_tel)
    rep["tracking_telemetry"] = {"samples": n, **_summary(np.stack([x[:n] for x in err_tel], axis=1))}
    mrg_tel = [log.named.get(f"MRG_{a.upper()}") for a in AXES]
    rep["envelope_telemetry"] = {
        "min_margin": [float(np.min(m[1])) if m is not None and len(m[1]) else None for m in mrg_tel],
        "violations": [_last(log, f"VIOL_{a.upper()}") for a in AXES]}
    ticks = _last(log, "TICKS")
    ev = {c: _last(log, f"EV_{c}") for c in "RPY"}
    rep["events"] = {"ticks": ticks, "per_channel": ev,
                     "rate": {c: (v / ticks if v is not None and ticks else None) for c, v in ev.items()}}
    tx, rx = _last(log, "NB_TX"), _last(log, "NB_RX")
    rep["neighbours"] = {"tx": tx, "rx": rx, "tx_per_tick": tx / ticks if tx is not None and ticks else None,
                         "rx_per_tick": rx / ticks if rx is not None and ticks else None}
    rep["failsafe"] = fs
    rep["battery"] = battery_report(log)
    rep["estimator"] = estimator_report(log)
    rep["telemetry_consistency"] = telemetry_consistency(log)
    return rep


#: STATUSTEXT words that mark a failsafe-related announcement (autopilot/mission/failsafe.py, sitl_vehicle.py)
FAILSAFE_WORDS = ("failsafe", "geofence", "envelope breach", "link lost", "link regained", "neighbour")


def battery_report(log: VehicleLog) -> dict[str, Any] | None:
    """Battery use over the log (module docstring)."""
    rows = [m for _, m in log.raw.get("BATTERY_STATUS", [])]
    if not rows:
        return None
    return {"consumed_mah": float(rows[-1].current_consumed), "energy_j": float(rows[-1].energy_consumed) * 100.0,
            "remaining_start_pct": int(rows[0].battery_remaining), "remaining_end_pct": int(rows[-1].battery_remaining),
            "min_voltage_v": min(m.voltages[0] for m in rows) / 1000.0,
            "max_current_a": max(m.current_battery for m in rows) / 100.0}


#: the ESTIMATOR_STATUS_FLAGS a valid position estimate has (GROUND_LINK.md: arming wants them)
ESTIMATOR_REQUIRED = (("ATTITUDE", mavlink2.ESTIMATOR_ATTITUDE), ("VEL_HORIZ", mavlink2.ESTIMATOR_VELOCITY_HORIZ),
                      ("POS_HORIZ_ABS", mavlink2.ESTIMATOR_POS_HORIZ_ABS),
                      ("POS_VERT_ABS", mavlink2.ESTIMATOR_POS_VERT_ABS))


def estimator_report(log: VehicleLog) -> dict[str, Any] | None:
    """The raw feed's estimator figures (module docstring); None without ESTIMATOR_STATUS."""
    rows = [m for _, m in log.raw.get("ESTIMATOR_STATUS", [])]
    if not rows:
        return None
    h = np.array([m.pos_horiz_accuracy for m in rows], dtype=float)
    v = np.array([m.pos_vert_accuracy for m in rows], dtype=float)
    need = 0
    for _, bit in ESTIMATOR_REQUIRED:
        need |= bit
    missing = sum(1 for m in rows if m.flags & need != need)
    out: dict[str, Any] = {
        "samples": len(rows),
        "horiz_accuracy_median_m": float(np.median(h)), "horiz_accuracy_max_m": float(np.max(h)),
        "vert_accuracy_median_m": float(np.median(v)), "vert_accuracy_max_m": float(np.max(v)),
        "max_vel_ratio": float(max(m.vel_ratio for m in rows)),
        "max_pos_horiz_ratio": float(max(m.pos_horiz_ratio for m in rows)),
        "max_pos_vert_ratio": float(max(m.pos_vert_ratio for m in rows)),
        "max_mag_ratio": float(max(m.mag_ratio for m in rows)),
        "flags_required": "|".join(name for name, _ in ESTIMATOR_REQUIRED),
        "samples_without_required_flags": missing, "required_flags_always": missing == 0,
        "gps_fixes": 0, "gps_vs_estimate_horiz_rms_m": None, "gps_vs_estimate_horiz_max_m": None}
    origin = w_origin(log)
    fixes = gps_fixes_vs_estimate(log, origin) if origin is not None else []
    if fixes:
        d = np.array([math.hypot(r[1], r[2]) for r in fixes])
        out.update(gps_fixes=len(fixes), gps_vs_estimate_horiz_rms_m=float(np.sqrt(np.mean(d * d))),
                   gps_vs_estimate_horiz_max_m=float(np.max(d)))
    return out


def mission_left_s(log: VehicleLog) -> float:
    """Sim time [s] of the first failsafe action (the vehicle left its mission), inf if none."""
    return min((t for t, x in log.texts if x.startswith("failsafe:")), default=math.inf)


def failsafe_report(log: VehicleLog) -> dict[str, Any]:
    """The failsafe section (module docstring)."""
    texts = [{"t_s": round(t, 3), "text": x} for t, x in log.texts if any(w in x for w in FAILSAFE_WORDS)]
    modes = []
    for t, custom, armed, status in log.modes:
        m = mode_from_custom(custom)
        e = mavlink2.enums["MAV_STATE"].get(status)
        modes.append({"t_s": round(t, 3), "mode": m.name if m else f"custom {custom}", "armed": armed,
                      "system_status": e.name.removeprefix("MAV_STATE_") if e else str(status)})
    return {"texts": texts, "modes": modes, "envelope_breaches": _last(log, "ENV_BRK"),
            "signing_dropped": _last(log, "SIG_DROP"),
            "acted": any(x["text"].startswith("failsafe:") for x in texts)}


def _fmt(v: Any, f: str = ".4f") -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return format(v, f) if isinstance(v, float) else str(v)


#: the axes of the tracking and envelope figures: the controllers' frame W (x north, y west, z up)
AXIS_WORDS = ("north", "west", "up")

#: the printed table: (group title, its column titles); the JSON keys stay as they are
REPORT_COLUMNS = (
    ("vehicle", ("",)),
    ("records", ("",)),
    ("sim time", ("[s]",)),
    ("real-time", ("factor",)),
    ("RMS tracking error [m]", AXIS_WORDS),
    ("min envelope margin", AXIS_WORDS),
    ("samples outside", AXIS_WORDS),
    ("actuator events/tick", ("roll", "pitch", "yaw")),
    ("neighbour msgs/tick", ("sent", "received")),
)

REPORT_LEGEND = (
    "  north/west/up: the controllers' frame W (x north, y west, z up); margin: 1 on the reference, 0 on the "
    "envelope's edge, < 0 outside;",
    "  real-time factor: sim seconds per wall second; '-': not in the log; neighbour msgs 'none': not one sent or "
    "received (a vehicle without in-neighbours, such as the leader, receives none)")


def _table(groups: tuple[tuple[str, tuple[str, ...]], ...], rows: list[list[list[str]]]) -> list[str]:
    """Two header lines (group titles over column titles) and the rows, right-aligned; a group
    is at least as wide as its title (its columns share the rest)."""
    widths = []
    for g, (title, subs) in enumerate(groups):
        w = [max([len(sub)] + [len(r[g][k]) for r in rows]) for k, sub in enumerate(subs)]
        short = len(title) - (sum(w) + len(w) - 1)
        for k in range(max(short, 0)):       # spread what the title needs over the columns
            w[len(w) - 1 - k % len(w)] += 1
        widths.append(w)
    head1 = "  ".join(title.rjust(sum(w) + len(w) - 1) if len(subs) == 1 else title.center(sum(w) + len(w) - 1)
                      for (title, subs), w in zip(groups, widths))
    head2 = "  ".join(" ".join(sub.rjust(x) for sub, x in zip(subs, w)) for (_, subs), w in zip(groups, widths))
    body = ["  ".join(" ".join(c.rjust(x) for c, x in zip(cells, w)) for cells, w in zip(r, widths)) for r in rows]
    return [head1.rstrip(), head2.rstrip()] + body


def _row(r: dict[str, Any]) -> list[list[str]]:
    tr = r.get("tracking") or r["tracking_telemetry"]
    env = r.get("envelope")
    mm = env["min_margin"] if env else r["envelope_telemetry"]["min_margin"]
    vi = env["violation_samples"] if env else r["envelope_telemetry"]["violations"]
    rate = r["events"]["rate"]
    nb = r["neighbours"]
    tx = "none" if nb["tx"] == 0 else _fmt(nb["tx_per_tick"], ".3f")
    rx = "none" if nb["rx"] == 0 else _fmt(nb["rx_per_tick"], ".3f")
    return [[str(r["sysid"])], [str(r["records"])], [_fmt(r["sim_span_s"], ".1f")],
            [_fmt(r["real_time_factor"], ".2f")],
            [_fmt(v) for v in tr["rms_m"]], [_fmt(v, ".3f") for v in mm],
            [_fmt(v if v is None else int(v)) for v in vi], [_fmt(rate[c], ".3f") for c in "RPY"],
            [tx, rx]]


def format_report(reports: list[dict[str, Any]]) -> str:
    """The table of ``hexa-gcs report``: per vehicle one row (``REPORT_COLUMNS``) and its notes
    (battery, estimator, telemetry consistency, failsafe texts) under it; a legend at the end."""
    table = _table(REPORT_COLUMNS, [_row(r) for r in reports])
    lines = table[:2]
    for r, row in zip(reports, table[2:]):
        lines.append(row)
        if r["note"]:
            lines.append(f"    note: {r['note']}")
        b = r.get("battery")
        if b is not None:
            lines.append(f"    battery: {b['consumed_mah']:.0f} mAh ({b['energy_j'] / 3600:.1f} Wh), "
                         f"{b['remaining_start_pct']} % -> {b['remaining_end_pct']} %, min {b['min_voltage_v']:.2f} V, "
                         f"max {b['max_current_a']:.1f} A")
        es = r.get("estimator")
        if es is not None:
            gps = (f"; GPS fix vs estimate horizontally RMS {es['gps_vs_estimate_horiz_rms_m']:.3f} m "
                   f"(max {es['gps_vs_estimate_horiz_max_m']:.3f}, {es['gps_fixes']} fixes)" if es["gps_fixes"]
                   else "; no GPS fix to compare with the estimate")
            flags = ("yes" if es["required_flags_always"]
                     else f"no ({es['samples_without_required_flags']} of {es['samples']} without)")
            lines.append(f"    estimator: horizontal accuracy median {es['horiz_accuracy_median_m']:.3f} m "
                         f"(max {es['horiz_accuracy_max_m']:.3f}), vertical {es['vert_accuracy_median_m']:.3f} m "
                         f"(max {es['vert_accuracy_max_m']:.3f}), largest test ratios velocity "
                         f"{es['max_vel_ratio']:.2f} / position {es['max_pos_horiz_ratio']:.2f} / height {es['max_pos_vert_ratio']:.2f} / "
                         f"magnetometer {es['max_mag_ratio']:.2f} (> 1: rejected), flags always {es['flags_required']}"
                         f" after alignment: {flags}{gps}")
        tc = r.get("telemetry_consistency")
        if tc is not None and not tc["ok"]:
            bad = [k for k, v in tc.items() if isinstance(v, dict) and v.get("ok") is False]
            bad += [f"{k}.{a}" for k in ("global_position", "gps_raw") if k in tc
                    for a, v in tc[k].items() if not v["ok"]]
            lines.append(f"    telemetry consistency FAILED: {', '.join(bad) or 'no HOME_POSITION'}")
        for x in r.get("failsafe", {}).get("texts", []):
            lines.append(f"    t_sim {x['t_s']:8.3f} s  {x['text']}")
    return "\n".join(lines + list(REPORT_LEGEND))
