"""Read one vehicle's ``.tlog`` into arrays for the report (shell: pymavlink's reader).

Messages are read with ``mavutil.mavlink_connection(path)`` (docs/protocols.md §8); times are
the vehicle's sim time [s] from each message's own ``time_boot_ms`` (NAMED_VALUE_*, ATTITUDE,
LOCAL_POSITION_NED). LOCAL_POSITION_NED / ATTITUDE are converted back to the controllers' frame
W (x North, y West, z Up: W = (n, -e, -d); roll, -pitch, -yaw; GROUND_LINK.md "Telemetry").
The plan is the last complete MISSION_COUNT + MISSION_ITEM_INT 0..count-1 set in the log (the
logger's downloads). Wall time per record comes from the ``.wall`` side file (gcs/tlog.py).
"""
from __future__ import annotations

import os
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from contracts.ground.dialect import mavlink2  # noqa: E402
from contracts.ground.mission_items import Item, readdress  # noqa: E402
from gcs.command_client import statustext_of  # noqa: E402
from gcs.status_table import value_name  # noqa: E402
from gcs.tlog import TLOG_EPOCH_US, read_records, read_wall_us  # noqa: E402


@dataclass
class VehicleLog:
    """One vehicle's telemetry; every ``(t_s, values)`` pair has t_s = sim time [s]."""

    path: Path
    sysid: int
    records: int = 0
    named: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    pos_w: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros((0, 3)))
    euler_w: tuple[np.ndarray, np.ndarray] = (np.zeros(0), np.zeros((0, 3)))
    plan: tuple[Item, ...] = ()
    texts: list[tuple[float, str]] = field(default_factory=list)   # STATUSTEXT, chunks joined
    # HEARTBEAT transitions: (t_s, custom_mode, armed, system_status), one row per change
    modes: list[tuple[float, int, bool, int]] = field(default_factory=list)
    # the messages the telemetry-consistency check reads (gcs/telemetry_check.py): type ->
    # [(t_s, message)] in log order; t_s from the message's own stamp, else the previous one's
    raw: dict[str, list] = field(default_factory=dict)
    stamp_sim_s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    wall_s: np.ndarray = field(default_factory=lambda: np.zeros(0))


#: kept whole for gcs/telemetry_check.py
RAW_TYPES = frozenset({"LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "GPS_RAW_INT", "HOME_POSITION", "ALTITUDE",
                       "VFR_HUD", "ATTITUDE", "ATTITUDE_QUATERNION", "SYS_STATUS", "BATTERY_STATUS", "HEARTBEAT",
                       "EXTENDED_SYS_STATE", "MISSION_CURRENT", "FENCE_STATUS", "ESTIMATOR_STATUS"})


def _arrays(rows: list[tuple[float, ...]], width: int) -> tuple[np.ndarray, np.ndarray]:
    if not rows:
        return np.zeros(0), np.zeros((0, width))
    a = np.asarray(rows, dtype=float)
    return a[:, 0], a[:, 1:]


def load_vehicle_log(path: str | Path) -> VehicleLog:
    path = Path(path)
    conn = mavutil.mavlink_connection(str(path))
    named: dict[str, list[tuple[float, float]]] = defaultdict(list)
    pos: list[tuple[float, ...]] = []
    eul: list[tuple[float, ...]] = []
    texts: list[tuple[float, str]] = []
    sysids: dict[int, int] = defaultdict(int)
    plan: tuple[Item, ...] = ()
    chunks: dict[int, tuple[float, str]] = {}
    modes: list[tuple[float, int, bool, int]] = []
    count, items = -1, {}
    t_last = 0.0
    raw: dict[str, list] = defaultdict(list)
    while (m := conn.recv_match()) is not None:
        kind = m.get_type()
        if kind == "BAD_DATA":
            continue
        sysids[m.get_srcSystem()] += 1
        ms = getattr(m, "time_boot_ms", None)
        us = getattr(m, "time_usec", None)
        t = ms / 1000.0 if isinstance(ms, int) else us / 1e6 if isinstance(us, int) and us > 0 else t_last
        t_last = t
        if kind in RAW_TYPES and m.get_srcComponent() == 1:
            raw[kind].append((t, m))
        if kind in ("NAMED_VALUE_FLOAT", "NAMED_VALUE_INT"):
            named[value_name(m)].append((t, float(m.value)))
        elif kind == "LOCAL_POSITION_NED":
            pos.append((t, m.x, -m.y, -m.z))
        elif kind == "ATTITUDE":
            eul.append((t, m.roll, -m.pitch, -m.yaw))
        elif kind == "STATUSTEXT":
            # common.xml: a text of more than 50 chars comes in chunks sharing a non-zero id; a
            # chunk shorter than 50 chars ends it
            part = statustext_of(m)
            if m.id == 0:
                texts.append((t, part))
            else:
                t0, acc = chunks.pop(m.id, (t, ""))
                acc += part
                if len(part) < 50:
                    texts.append((t0, acc))
                else:
                    chunks[m.id] = (t0, acc)
        elif kind == "HEARTBEAT" and m.type != mavlink2.MAV_TYPE_GCS:
            row = (int(m.custom_mode), bool(m.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED), int(m.system_status))
            if not modes or modes[-1][1:] != row:
                modes.append((t, *row))
        elif kind == "MISSION_COUNT" and m.mission_type == 0:
            count, items = m.count, {}
            if count == 0:
                plan = ()
        elif kind == "MISSION_ITEM_INT" and m.mission_type == 0 and 0 <= m.seq < count:
            items[m.seq] = readdress(m, 0, 0)
            if len(items) == count:
                plan = tuple(items[k] for k in range(count))
    recs = read_records(path)
    wall = read_wall_us(path)
    n = min(len(recs), len(wall)) if wall else 0
    log = VehicleLog(path, max(sysids, key=sysids.get) if sysids else 0, len(recs))
    log.named = {k: (np.array([r[0] for r in v]), np.array([r[1] for r in v])) for k, v in named.items()}
    log.pos_w, log.euler_w = _arrays(pos, 3), _arrays(eul, 3)
    log.plan, log.texts, log.modes = plan, texts + [(t0, acc) for t0, acc in chunks.values()], modes
    log.raw = dict(raw)
    log.stamp_sim_s = np.array([(s - TLOG_EPOCH_US) / 1e6 for s, _ in recs[:n]])
    log.wall_s = np.array(wall[:n], dtype=float) / 1e6
    return log
