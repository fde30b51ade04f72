"""The ``hexa-gcs status`` table: latest telemetry per vehicle, folded from messages (pure).

Sources (GROUND_LINK.md "Telemetry"): HEARTBEAT (mode from PX4-layout custom_mode, armed from
base_mode bit 128, system_status), ``time_boot_ms`` of any message (sim time), NAMED_VALUE_FLOAT
T_MIS / ERR_* / MRG_*, NAMED_VALUE_INT EV_* / VIOL_* / TICKS, MISSION_CURRENT, STATUSTEXT.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from contracts.ground.dialect import Message, mavlink2
from contracts.ground.modes import mode_from_custom
from gcs.command_client import statustext_of


def value_name(msg: Message) -> str:
    """NAMED_VALUE_* name as str, NUL padding removed."""
    raw = msg.name
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]


@dataclass(frozen=True)
class VehicleRow:
    """What the table shows for one vehicle; NaN / -1 = not heard yet."""

    sysid: int
    mode: str = "?"
    armed: bool = False
    state: str = "?"
    sim_time_s: float = math.nan
    mission_time_s: float = math.nan
    err_m: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    margin: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    events: tuple[int, int, int] = (-1, -1, -1)
    violations: tuple[int, int, int] = (-1, -1, -1)
    ticks: int = -1
    mission_seq: int = -1
    mission_total: int = -1
    last_text: str = ""
    heard: bool = False


_AXIS = {"X": 0, "Y": 1, "Z": 2, "R": 0, "P": 1}


def _set(t: tuple, k: int, v: float) -> tuple:
    return t[:k] + (v,) + t[k + 1:]


def fold(row: VehicleRow, msg: Message) -> VehicleRow:
    """``row`` updated with one message from its vehicle."""
    kind = msg.get_type()
    row = replace(row, heard=True)
    ms = getattr(msg, "time_boot_ms", None)
    if isinstance(ms, int) and kind != "SYSTEM_TIME":
        row = replace(row, sim_time_s=ms / 1000.0)
    if kind == "HEARTBEAT":
        mode = mode_from_custom(msg.custom_mode)
        st = mavlink2.enums["MAV_STATE"].get(msg.system_status)
        return replace(row, mode=mode.name if mode else f"custom {msg.custom_mode:#x}",
                       armed=bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED),
                       state=st.name.replace("MAV_STATE_", "") if st else str(msg.system_status))
    if kind == "MISSION_CURRENT":
        return replace(row, mission_seq=msg.seq, mission_total=getattr(msg, "total", -1))
    if kind == "STATUSTEXT":
        return replace(row, last_text=statustext_of(msg))
    if kind not in ("NAMED_VALUE_FLOAT", "NAMED_VALUE_INT"):
        return row
    name, v = value_name(msg), msg.value
    if name == "T_MIS":
        return replace(row, mission_time_s=float(v))
    if name == "TICKS":
        return replace(row, ticks=int(v))
    head, _, tail = name.partition("_")
    if tail == "Y" and head == "EV":
        k = 2                                   # EV_Y is the yaw channel
    else:
        k = _AXIS.get(tail, -1)
    if k < 0:
        return row
    if head == "ERR":
        return replace(row, err_m=_set(row.err_m, k, float(v)))
    if head == "MRG":
        return replace(row, margin=_set(row.margin, k, float(v)))
    if head == "EV":
        return replace(row, events=_set(row.events, k, int(v)))
    if head == "VIOL":
        return replace(row, violations=_set(row.violations, k, int(v)))
    return row


def _f(v: float, fmt: str) -> str:
    return "-" if math.isnan(v) else format(v, fmt)


def _n(vals: tuple[int, int, int]) -> str:
    return "-" if min(vals) < 0 else "/".join(str(v) for v in vals)


HEADER = (f"{'sys':>3} {'mode':<8} {'arm':<3} {'state':<8} {'sim_t':>8} {'mis_t':>7} {'|err|_m':>8} "
          f"{'min_mrg':>7} {'events r/p/y':>14} {'viol x/y/z':>11} {'plan':>6}  last text")


def format_row(r: VehicleRow) -> str:
    if not r.heard:
        return f"{r.sysid:>3} (no answer)"
    err = math.sqrt(sum(e * e for e in r.err_m)) if not any(math.isnan(e) for e in r.err_m) else math.nan
    mrg = min(r.margin) if not any(math.isnan(m) for m in r.margin) else math.nan
    plan = f"{r.mission_seq}/{r.mission_total}" if r.mission_total >= 0 else "-"
    return (f"{r.sysid:>3} {r.mode:<8} {'yes' if r.armed else 'no':<3} {r.state:<8} {_f(r.sim_time_s, '8.2f')} "
            f"{_f(r.mission_time_s, '7.2f')} {_f(err, '8.4f')} {_f(mrg, '7.3f')} {_n(r.events):>14} "
            f"{_n(r.violations):>11} {plan:>6}  {r.last_text[:40]}")


def format_table(rows: list[VehicleRow]) -> str:
    return "\n".join([HEADER] + [format_row(r) for r in rows])
