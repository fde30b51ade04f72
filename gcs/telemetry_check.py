"""The report's telemetry-consistency section: does every position-bearing message agree with
every other, at rest and in flight, to its documented precision? (pure numpy on VehicleLog)

The table it checks against is autopilot/GROUND_LINK.md "Telemetry". Each check pairs a message
with LOCAL_POSITION_NED (20 Hz) interpolated at the message's own sim-time stamp, or with the
message of the other kind carrying the same stamp, and reports n, the largest deviation and its
tolerance (wire quantisation + interpolation at the vehicle's speed):
  * global_position / gps_raw: lat, lon, alt of GLOBAL_POSITION_INT and GPS_RAW_INT against
    LOCAL_POSITION_NED through HOME_POSITION (which gives the same point in both frames): north
    and east [m], altitude [m]; GLOBAL_POSITION_INT.relative_alt = alt - home alt;
  * gps_raw on the raw feed (the log holds ESTIMATOR_STATUS): GPS_RAW_INT is the GPS sensor, stamped
    with its delivery, and LOCAL_POSITION_NED the estimate, so they agree only within the fix's
    accuracy: each fix against LOCAL_POSITION_NED interpolated at its stamp, per sample within
    5 x its eph (north and east) or epv (altitude) [cm -> m, 1-sigma] + the distance flown in the
    GPS delay (the largest LOCAL_POSITION_NED speed from GPS_DELAY_S before the stamp to the
    next sample, times GPS_DELAY_S) + the interpolation's error (|dv| x gap / 4 between the two
    samples: twice a constant acceleration's chord error) + the wire's quantisation;
  * altitude: ALTITUDE amsl / local / relative against the same;
  * vfr_hud: alt and groundspeed (VFR_HUD has no stamp: paired with the stamp before it);
  * home: HOME_POSITION's lat/lon/alt and x/y/z describe one point (the W origin they imply is
    the same in every frame); home moves only when the vehicle arms, and then to where it is
    (armings: HEARTBEAT transitions to armed; the vehicle sends one at once on every change);
  * attitude: ATTITUDE_QUATERNION as Euler angles = ATTITUDE at the same stamp;
  * battery: SYS_STATUS battery fields = BATTERY_STATUS (the nearest in log order).
Rates: messages per wall second over the log (the ``.wall`` side file), against the default.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from contracts.ground.telemetry_rates import default_rates_hz
from contracts.sensor_models import GpsReceiverModel
from gcs.tlog_load import RAW_TYPES, VehicleLog

EARTH_RADIUS_M = 6378137.0
LATLON_STEP_M = EARTH_RADIUS_M * math.radians(1e-7)   # one unit of lat * 1e7 [m] (~1.1 cm)
#: the GPS delay the raw feed's check allows for [s]: the receiver model's default (the fix does not say)
GPS_DELAY_S = GpsReceiverModel().delay_s
#: the raw feed's gps_raw tolerance in 1-sigma accuracies of the fix
GPS_SIGMAS = 5.0


def _local(log: VehicleLog) -> dict[float, Any]:
    """LOCAL_POSITION_NED by its stamp [s]."""
    return {t: m for t, m in log.raw.get("LOCAL_POSITION_NED", [])}


def _result(dev: list[float], tol: float, min_n: int = 5) -> dict[str, Any]:
    worst = float(max(dev)) if dev else None
    return {"n": len(dev), "max_dev": worst, "tolerance": tol, "ok": bool(len(dev) >= min_n and worst <= tol)}


def _home_frame(log: VehicleLog):
    """(origin lat, origin lon, origin alt [deg, deg, m]) implied by each HOME_POSITION, and the
    homes as (t, lat, lon, alt_m, x, y, z)."""
    homes = [(t, m.latitude * 1e-7, m.longitude * 1e-7, m.altitude / 1000.0, m.x, m.y, m.z)
             for t, m in log.raw.get("HOME_POSITION", [])]
    origins = []
    for _, lat, lon, alt, x, y, z in homes:
        lat0 = lat - math.degrees(x / EARTH_RADIUS_M)
        lon0 = lon - math.degrees(y / (EARTH_RADIUS_M * math.cos(math.radians(lat0))))
        origins.append((lat0, lon0, alt + z))
    return origins, homes


def _geo_vs_local(log: VehicleLog, kind: str, origin, local: dict) -> dict[str, Any]:
    """lat/lon/alt of ``kind`` against LOCAL_POSITION_NED of the same stamp (the same snapshot)."""
    lat0, lon0, alt0 = origin
    dn, dalt = [], []
    for t, m in log.raw.get(kind, []):
        p = local.get(t)
        if p is None:
            continue
        north = EARTH_RADIUS_M * math.radians(m.lat * 1e-7 - lat0)
        east = EARTH_RADIUS_M * math.cos(math.radians(lat0)) * math.radians(m.lon * 1e-7 - lon0)
        dn.append(max(abs(north - p.x), abs(east - p.y)))
        dalt.append(abs(m.alt / 1000.0 - (alt0 - p.z)))
    return {"horizontal_m": _result(dn, 2.0 * LATLON_STEP_M), "altitude_m": _result(dalt, 0.0025)}


def _within(dev: list[float], tol: list[float], min_n: int = 5) -> dict[str, Any]:
    """Per-sample tolerances: the sample nearest its own (largest dev / tol) is reported."""
    if not dev:
        return {"n": 0, "max_dev": None, "tolerance": None, "max_ratio": None, "ok": False}
    k = max(range(len(dev)), key=lambda i: dev[i] / tol[i])
    return {"n": len(dev), "max_dev": float(dev[k]), "tolerance": float(tol[k]), "max_ratio": float(dev[k] / tol[k]),
            "ok": bool(len(dev) >= min_n and all(d <= t for d, t in zip(dev, tol)))}


def gps_fixes_vs_estimate(log: VehicleLog, origin) -> list[tuple[float, ...]]:
    """Each GPS_RAW_INT fix with an accuracy, inside the LOCAL_POSITION_NED span, against
    LOCAL_POSITION_NED interpolated at its stamp: rows (t_s, north_m, east_m, up_m) of fix minus
    estimate, and the raw feed's tolerances (horizontal per axis, altitude) [m] (module docstring);
    ``origin``: the W origin (lat, lon [deg], alt [m]) of ``w_origin``."""
    lat0, lon0, alt0 = origin
    lpn = log.raw.get("LOCAL_POSITION_NED", [])
    rows: list[tuple[float, ...]] = []
    if len(lpn) < 2:
        return rows
    lt = np.array([t for t, _ in lpn])
    order = np.argsort(lt, kind="stable")
    lt = lt[order]
    a = np.array([(m.x, m.y, m.z, m.vx, m.vy, m.vz) for _, m in lpn])[order]
    for t, m in log.raw.get("GPS_RAW_INT", []):
        if not lt[0] <= t <= lt[-1] or m.eph == 65535 or m.epv == 65535:
            continue
        k = min(max(int(np.searchsorted(lt, t, side="right")), 1), len(lt) - 1)
        gap = float(lt[k] - lt[k - 1])
        w = (t - lt[k - 1]) / gap if gap > 0 else 0.0
        p = a[k - 1] + w * (a[k] - a[k - 1])
        span = a[(lt >= t - GPS_DELAY_S) & (lt <= lt[k])]
        v_h = float(np.max(np.hypot(span[:, 3], span[:, 4]), initial=0.0))
        v_z = float(np.max(np.abs(span[:, 5]), initial=0.0))
        north = EARTH_RADIUS_M * math.radians(m.lat * 1e-7 - lat0)
        east = EARTH_RADIUS_M * math.cos(math.radians(lat0)) * math.radians(m.lon * 1e-7 - lon0)
        tol_h = (GPS_SIGMAS * m.eph / 100.0 + v_h * GPS_DELAY_S
                 + gap * float(np.hypot(*(a[k, 3:5] - a[k - 1, 3:5]))) / 4.0 + 2.0 * LATLON_STEP_M)
        tol_v = (GPS_SIGMAS * m.epv / 100.0 + v_z * GPS_DELAY_S + gap * abs(float(a[k, 5] - a[k - 1, 5])) / 4.0
                 + 0.001)
        rows.append((t, north - p[0], east - p[1], m.alt / 1000.0 - (alt0 - p[2]), tol_h, tol_v))
    return rows


def _gps_sensor_vs_estimate(log: VehicleLog, origin) -> dict[str, Any]:
    """The raw feed's gps_raw check (module docstring)."""
    rows = gps_fixes_vs_estimate(log, origin)
    dh = [max(abs(r[1]), abs(r[2])) for r in rows]
    dv = [abs(r[3]) for r in rows]
    return {"horizontal_m": _within(dh, [r[4] for r in rows]), "altitude_m": _within(dv, [r[5] for r in rows])}


def w_origin(log: VehicleLog) -> tuple[float, float, float] | None:
    """The W origin (lat, lon [deg], alt [m]) the log's HOME_POSITIONs imply (their median); None
    without one."""
    origins, _ = _home_frame(log)
    return tuple(float(x) for x in np.median(np.array(origins), axis=0)) if origins else None


def telemetry_consistency(log: VehicleLog) -> dict[str, Any]:
    """The section (module docstring); ``ok`` when every check with samples passed."""
    out: dict[str, Any] = {}
    raw_feed = bool(log.raw.get("ESTIMATOR_STATUS"))   # only the raw feed has an estimator to report
    local = _local(log)
    lt = np.array(sorted(local))
    lv = np.array([(local[t].vx, local[t].vy, local[t].vz) for t in lt]).reshape(-1, 3)
    origins, homes = _home_frame(log)
    if origins:
        o = np.array(origins)
        spread_m = float(max(np.ptp(o[:, 0]) * EARTH_RADIUS_M * math.pi / 180.0,
                             np.ptp(o[:, 1]) * EARTH_RADIUS_M * math.pi / 180.0 * math.cos(math.radians(o[0, 0])),
                             np.ptp(o[:, 2])))
        out["home_one_point"] = {"n": len(origins), "max_dev": spread_m, "tolerance": 2.0 * LATLON_STEP_M,
                                 "ok": spread_m <= 2.0 * LATLON_STEP_M}
        origin = w_origin(log)
        distinct = sorted({(h[4], h[5], h[6]) for h in homes})
        arms = sum(1 for a, b in zip(log.modes, log.modes[1:]) if b[2] and not a[2])
        out["home_changes"] = {"homes": len(distinct), "armings": arms, "ok": len(distinct) <= arms + 1}
        out["global_position"] = _geo_vs_local(log, "GLOBAL_POSITION_INT", origin, local)
        out["gps_raw"] = (_gps_sensor_vs_estimate(log, origin) if raw_feed
                          else _geo_vs_local(log, "GPS_RAW_INT", origin, local))
        rel = []
        for t, m in log.raw.get("GLOBAL_POSITION_INT", []):
            h = [hh for hh in homes if hh[0] <= t]   # the home in force: the last one logged by then
            if not h:
                continue
            rel.append(abs(m.relative_alt - (m.alt - round(h[-1][3] * 1000))) / 1000.0)
        out["relative_alt"] = _result(rel, 0.002)
        alt = []
        for t, m in log.raw.get("ALTITUDE", []):
            p = local.get(t)
            if p is None:
                continue
            h = [hh for hh in homes if hh[0] <= t]
            if not h:
                continue
            alt.append(max(abs(m.altitude_amsl - (origin[2] - p.z)), abs(m.altitude_local + p.z),
                           abs(m.altitude_relative - (-p.z + h[-1][6]))))
        out["altitude"] = _result(alt, 0.0025)
    att = {t: m for t, m in log.raw.get("ATTITUDE", [])}
    dq = []
    for t, q in log.raw.get("ATTITUDE_QUATERNION", []):
        a = att.get(t)
        if a is None:
            continue
        w, x, y, z = q.q1, q.q2, q.q3, q.q4
        roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        dq.append(max(abs(math.remainder(roll - a.roll, 2 * math.pi)), abs(pitch - a.pitch),
                      abs(math.remainder(yaw - a.yaw, 2 * math.pi))))
    out["attitude"] = _result(dq, 1e-5)
    # VFR_HUD has no stamp: paired with the stamp before it in the log; its own instant lies
    # between that stamp and the next GLOBAL_POSITION_INT (at least 0.25 s of sim time later, more
    # when the sim runs many times faster than the wall clock the telemetry is paced by):
    # tolerances what the climb over that span / 1.5 m/s^2 acceleration can change (the climb the
    # fastest of the HUD's own and LOCAL_POSITION_NED's over the span: a span of seconds, at many
    # times real time, holds the start or the end of a climb)
    hud_alt, hud_gs = [], []
    gpos = log.raw.get("GLOBAL_POSITION_INT", [])
    gt = np.array([t for t, _ in gpos])
    ga = np.array([m.alt / 1000.0 for _, m in gpos])
    for t, m in log.raw.get("VFR_HUD", []):
        if len(gt) < 2 or not gt[0] <= t <= gt[-1] or len(lt) < 2 or not lt[0] <= t <= lt[-1]:
            continue
        k = int(np.searchsorted(gt, t, side="right"))
        if k == len(gt):
            continue   # after the last stamp: its instant is not bounded
        span = max(0.25, float(gt[k] - t))
        a, b = np.searchsorted(lt, t, side="left"), np.searchsorted(lt, gt[k], side="right")
        climb = max([abs(m.climb)] + [abs(float(v)) for v in lv[max(0, a - 1):b + 1, 2]])
        hud_alt.append(max(0.0, abs(m.alt - float(np.interp(t, gt, ga))) - span * climb))
        v = (float(np.interp(t, lt, lv[:, 0])), float(np.interp(t, lt, lv[:, 1])))
        hud_gs.append(abs(m.groundspeed - math.hypot(*v)))
    out["vfr_hud_alt"] = _result(hud_alt, 0.05)
    out["vfr_hud_groundspeed"] = _result(hud_gs, 0.4)
    bat = log.raw.get("BATTERY_STATUS", [])
    if bat:
        sys_rows = log.raw.get("SYS_STATUS", [])
        db = []
        for t, b in bat:
            near = min(sys_rows, key=lambda r: abs(r[0] - t), default=None)
            if near is None:
                continue
            s = near[1]
            db.append(max(abs(s.voltage_battery - b.voltages[0]) / 1000.0, abs(s.battery_remaining - b.battery_remaining)
                          / 100.0))
        out["battery"] = _result(db, 0.05)
    span = float(log.wall_s[-1] - log.wall_s[0]) if len(log.wall_s) > 1 else 0.0
    if span > 0:
        out["rates_hz"] = {k: {"measured": len(log.raw.get(k, [])) / span, "default": r}
                           for k, r in default_rates_hz().items()
                           if k in RAW_TYPES and (raw_feed or k != "ESTIMATOR_STATUS")}
    checks = [v for k, v in out.items() if isinstance(v, dict) and "ok" in v]
    checks += [v for k in ("global_position", "gps_raw") if k in out for v in out[k].values()]
    out["ok"] = all(c["ok"] for c in checks if c.get("n", 1)) and "home_one_point" in out
    return out
