"""The ``hexa-gcs status`` fleet view: latest telemetry per vehicle, folded from messages (pure),
and the in-place table writer.

Sources (autopilot/GROUND_LINK.md "Telemetry", "Failsafes"):
  HEARTBEAT            mode (PX4-layout custom_mode -> contracts/ground/modes.py), armed (base_mode
                       bit 128), system_status (CRITICAL while a failsafe acts or a breach is current)
  GPS_RAW_INT          fix_type, satellites_visible
  SYS_STATUS           battery_remaining [%] (-1 unknown); BATTERY_STATUS battery_remaining wins
                       when the vehicle sends one with a known value
  LOCAL_POSITION_NED   x, y, z (NED) -> shown as sent, north/east/down [m]; GLOBAL_POSITION_INT (lat, lon,
                       relative_alt) only while no LOCAL_POSITION_NED was heard
  MISSION_CURRENT      seq (0-based), total, mission_state
  NAMED_VALUE_FLOAT    MRG_X/Y/Z: the margin column is their minimum and its axis
  NAMED_VALUE_INT      ENV_BRK (envelope-breach episodes), SIG_DROP (frames refused by signing)
  FENCE_STATUS         breach_status
  STATUSTEXT           the last complete text (chunks reassembled); "failsafe: <why>: <action>"
                       texts and "ground station link regained: <action> stays ..." feed the
                       failsafe column
  time_boot_ms         of any message: the vehicle's sim time

The failsafe column (``failsafe_cell``), most urgent first, joined by "; ":
  "SILENT 4s"          nothing heard from the vehicle for more than STALE_S (wall clock)
  "SIM STALLED 5s"     heard, but its sim time has not moved for more than STALE_S
  "LINK LOST: land"    the failsafe in force: cause (LINK LOST, FENCE, ENVELOPE, or the text's own
                       first words) and action, from the last "failsafe:" STATUSTEXT; "FAILSAFE:
                       land" when only the link-regained notice told us (status started late)
  "FENCE BREACH"       FENCE_STATUS breach_status 1 (and the fence is not already the cause)
  "ENVELOPE BREACH"    heartbeat CRITICAL and the envelope is breached (min margin <= 0 or an
                       "envelope breach" warning in this episode)
  "CRITICAL"           heartbeat CRITICAL and none of the above explains it
  "was LINK LOST: land"  the failsafe is over (a non-CRITICAL heartbeat after it); kept until
                       the vehicle arms again, so a vehicle that landed by failsafe says why
  "-"                  nothing of the above; "?" before the first heartbeat
A failsafe text is confirmed by the next CRITICAL heartbeat; a heartbeat sent before the
vehicle's snapshot caught up may still say ACTIVE, so an unconfirmed text survives one
non-CRITICAL heartbeat and ends at the second.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TextIO

from contracts.ground.dialect import Message, mavlink2
from contracts.ground.modes import mode_from_custom
from gcs.command_client import statustext_of
from gcs.frames import Frame

#: a vehicle (or its sim time) silent this long [s, wall clock] is flagged in the failsafe column
STALE_S = 3.0
#: STATUSTEXT chunk length (common.xml): a shorter chunk ends a text
STATUSTEXT_CHARS = 50
NAN3 = (math.nan, math.nan, math.nan)


def value_name(msg: Message | Frame) -> str:
    """NAMED_VALUE_* name as str, NUL padding removed (of a decoded message or a ``Frame``)."""
    raw = msg.chars("name") if isinstance(msg, Frame) else msg.name
    text = raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]


@dataclass(frozen=True)
class VehicleRow:
    """What the table shows for one vehicle; NaN / -1 / None / "?" = not heard yet."""

    sysid: int
    heard: bool = False
    seen: frozenset = frozenset()           # message types heard (NAMED_VALUE_*: "MRG_X" etc. too)
    heard_s: float = math.nan               # shell clock of the latest message [s]
    sim_time_s: float = math.nan
    sim_moved_s: float = math.nan           # shell clock when sim time last moved [s]
    mode: str = "?"
    armed: bool | None = None
    state: str = "?"                        # MAV_STATE without the prefix
    fix_type: int = -1
    satellites: int = -1
    battery_sys: int = -1                   # SYS_STATUS battery_remaining [%]
    battery_pack: int = -1                  # BATTERY_STATUS battery_remaining [%]
    ned_m: tuple[float, float, float] = NAN3
    lat_lon_deg: tuple[float, float] = (math.nan, math.nan)
    rel_alt_m: float = math.nan
    mission_seq: int = -1
    mission_total: int = -1
    mission_state: int = -1
    margin: tuple[float, float, float] = NAN3
    env_breaches: int = -1
    sig_drops: int = -1
    fence_breach: int = -1                  # FENCE_STATUS breach_status; -1: no FENCE_STATUS (no fence)
    failsafe: str = ""                      # "LINK LOST: land"; "" none since the last arming
    failsafe_phase: str = ""                # "pending" (text, not yet confirmed), "active", "ended"
    failsafe_quiet_beats: int = 0           # non-CRITICAL heartbeats since an unconfirmed text
    envelope_warned: bool = False           # an "envelope breach" text in this CRITICAL episode
    last_text: str = ""
    text_buf: str = ""                      # STATUSTEXT chunks of a text not yet complete
    text_next_chunk: int = -1

    @property
    def battery_pct(self) -> int:
        return self.battery_pack if self.battery_pack >= 0 else self.battery_sys

    @property
    def min_margin(self) -> tuple[float, int]:
        """(min of MRG_X/Y/Z, its axis 0..2); NaN, -1 until all three are known."""
        if any(math.isnan(m) for m in self.margin):
            return math.nan, -1
        k = min(range(3), key=lambda i: self.margin[i])
        return self.margin[k], k

    @property
    def complete(self) -> bool:
        """Every column a vehicle always sends has been heard (battery and fence are optional)."""
        return REQUIRED <= self.seen and ("LOCAL_POSITION_NED" in self.seen or "GLOBAL_POSITION_INT" in self.seen)


REQUIRED = frozenset({"HEARTBEAT", "GPS_RAW_INT", "SYS_STATUS", "MISSION_CURRENT", "MRG_X", "MRG_Y", "MRG_Z"})


# ----------------------------------------------------------------------------- failsafe texts

def parse_failsafe(text: str) -> str | None:
    """``"failsafe: <why>: <action>"`` -> ``"<CAUSE>: <action>"``; the link-regained notice
    ``"ground station link regained: <action> stays ..."`` -> ``"FAILSAFE: <action>"``; else None."""
    if text.startswith("failsafe:"):
        body = text[len("failsafe:"):].strip()
        why, sep, action = body.rpartition(": ")
        if not sep:
            why, action = body, ""
        return f"{failsafe_cause(why)}: {action}".rstrip(": ") if action else failsafe_cause(why)
    head = "ground station link regained: "
    if text.startswith(head) and " stays" in text:
        return f"FAILSAFE: {text[len(head):].split(' stays', 1)[0]}"
    return None


def failsafe_cause(why: str) -> str:
    """Short upper-case cause of a failsafe's reason text."""
    w = why.lower()
    if w.startswith("ground station link lost"):
        return "LINK LOST"
    if w.startswith("geofence"):
        return "FENCE"
    if w.startswith("envelope breach"):
        return "ENVELOPE"
    words = w.replace("(", ":").replace(";", ":").split(":", 1)[0].split()
    return " ".join(words[:2]).upper() or "FAILSAFE"


def _text_done(ch: dict, row: VehicleRow, text: str) -> None:
    ch["last_text"] = text
    fs = parse_failsafe(text)
    if fs is not None and (not fs.startswith("FAILSAFE:") or row.failsafe_phase not in ("pending", "active")):
        ch.update(failsafe=fs, failsafe_phase="pending", failsafe_quiet_beats=0)
    if text.lower().startswith("envelope breach"):
        ch["envelope_warned"] = True


def _statustext(ch: dict, row: VehicleRow, msg: Message) -> None:
    """Reassemble chunks (common.xml: same non-zero id, chunk_seq 0, 1, ...; a chunk shorter than
    50 chars ends the text). A text of exactly 50 * n chars ends when the next text starts."""
    chunk = statustext_of(msg)
    tid, seq = getattr(msg, "id", 0), getattr(msg, "chunk_seq", 0)
    if tid == 0 or seq == 0:
        if row.text_buf:
            _text_done(ch, row, row.text_buf)
        buf = chunk
    elif row.text_buf and seq == row.text_next_chunk:
        buf = row.text_buf + chunk
    else:                                   # a chunk of a text whose start was lost: drop it
        ch.update(text_buf="", text_next_chunk=-1)
        return
    if tid == 0 or len(chunk) < STATUSTEXT_CHARS:
        _text_done(ch, row, buf)
        ch.update(text_buf="", text_next_chunk=-1)
    else:
        ch.update(text_buf=buf, text_next_chunk=seq + 1)


# ----------------------------------------------------------------------------- the fold

def _heartbeat(ch: dict, row: VehicleRow, msg: Message) -> None:
    mode = mode_from_custom(msg.custom_mode)
    st = mavlink2.enums["MAV_STATE"].get(msg.system_status)
    armed = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
    critical = msg.system_status == mavlink2.MAV_STATE_CRITICAL
    ch.update(mode=mode.name if mode else f"{msg.custom_mode:#x}", armed=armed,
              state=st.name.replace("MAV_STATE_", "") if st else str(msg.system_status))
    phase = row.failsafe_phase
    if critical:
        if phase == "pending":
            ch["failsafe_phase"] = "active"
    else:
        ch["envelope_warned"] = False
        if phase == "active":
            ch["failsafe_phase"] = "ended"
        elif phase == "pending":
            quiet = row.failsafe_quiet_beats + 1
            ch.update(failsafe_quiet_beats=quiet, failsafe_phase="ended" if quiet >= 2 else "pending")
    if armed and row.armed is False and ch.get("failsafe_phase", phase) == "ended":
        ch.update(failsafe="", failsafe_phase="")     # a new flight: the last one's failsafe is history


_AXIS = {"X": 0, "Y": 1, "Z": 2}


#: the message kinds whose fields ``fold`` reads (NAMED_VALUE_*: only some names, ``wants``)
READS = frozenset({"HEARTBEAT", "GPS_RAW_INT", "SYS_STATUS", "BATTERY_STATUS", "LOCAL_POSITION_NED",
                   "GLOBAL_POSITION_INT", "MISSION_CURRENT", "FENCE_STATUS", "STATUSTEXT"})
_READ_IDS = frozenset(mid for mid, cls in mavlink2.mavlink_map.items() if cls.msgname in READS)
_NAMED_VALUES = frozenset({mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT, mavlink2.MAVLINK_MSG_ID_NAMED_VALUE_INT})


def wants(frame: Frame) -> bool:
    """Whether ``fold`` reads this frame's fields: the kinds of READS, and NAMED_VALUE_* named MRG_*,
    ENV_BRK or SIG_DROP. Of any other frame it reads only the type and ``time_boot_ms``, so those
    may be folded undecoded (gcs/frames.py ``Frame``)."""
    if frame.msgid in _NAMED_VALUES:
        name = frame.chars("name")
        return name.startswith(b"MRG_") or name in (b"ENV_BRK", b"SIG_DROP")
    return frame.msgid in _READ_IDS


def fold(row: VehicleRow, msg: Message, now_s: float = math.nan) -> VehicleRow:
    """``row`` updated with one message from its vehicle (decoded if ``wants`` it, else it may be
    a ``Frame``); ``now_s``: the shell's clock [s] (for SILENT / SIM STALLED; NaN: not tracked)."""
    kind = msg.get_type()
    ch: dict = {"heard": True, "heard_s": now_s}
    key = kind
    ms = getattr(msg, "time_boot_ms", None)
    if isinstance(ms, int) and kind != "SYSTEM_TIME":
        t = ms / 1000.0
        if t != row.sim_time_s:
            ch.update(sim_time_s=t, sim_moved_s=now_s)
    if kind == "HEARTBEAT":
        _heartbeat(ch, row, msg)
    elif kind == "GPS_RAW_INT":
        ch.update(fix_type=msg.fix_type, satellites=msg.satellites_visible)
    elif kind == "SYS_STATUS":
        ch["battery_sys"] = msg.battery_remaining
    elif kind == "BATTERY_STATUS":
        ch["battery_pack"] = msg.battery_remaining
    elif kind == "LOCAL_POSITION_NED":
        ch["ned_m"] = (float(msg.x), float(msg.y), float(msg.z))
    elif kind == "GLOBAL_POSITION_INT":
        ch.update(lat_lon_deg=(msg.lat / 1e7, msg.lon / 1e7), rel_alt_m=msg.relative_alt / 1000.0)
    elif kind == "MISSION_CURRENT":
        ch.update(mission_seq=msg.seq, mission_total=getattr(msg, "total", -1),
                  mission_state=getattr(msg, "mission_state", 0))
    elif kind == "FENCE_STATUS":
        ch["fence_breach"] = msg.breach_status
    elif kind == "STATUSTEXT":
        _statustext(ch, row, msg)
    elif kind in ("NAMED_VALUE_FLOAT", "NAMED_VALUE_INT"):
        name = value_name(msg)
        head, _, tail = name.partition("_")
        if kind == "NAMED_VALUE_FLOAT" and head == "MRG" and tail in _AXIS:
            k = _AXIS[tail]
            ch["margin"] = row.margin[:k] + (float(msg.value),) + row.margin[k + 1:]
            key = name
        elif name == "ENV_BRK":
            ch["env_breaches"], key = int(msg.value), name
        elif name == "SIG_DROP":
            ch["sig_drops"], key = int(msg.value), name
    if key not in row.seen:
        ch["seen"] = row.seen | {key}
    return replace(row, **ch)


# ----------------------------------------------------------------------------- cells

_FIX = {0: "noGPS", 1: "nofix", 2: "2D", 3: "3D", 4: "DGPS", 5: "RTKflt", 6: "RTK", 7: "static", 8: "PPP"}
_MSTATE = {0: "?", 1: "no mission", 2: "not started", 3: "active", 4: "paused", 5: "complete"}


def gps_cell(r: VehicleRow) -> str:
    if r.fix_type < 0:
        return "-"
    name = _FIX.get(r.fix_type, f"fix{r.fix_type}")
    return f"{name} {r.satellites}" if 0 <= r.satellites < 255 else name


def battery_cell(r: VehicleRow) -> str:
    p = r.battery_pct
    return f"{p}%" if p >= 0 else "-"


#: the position column's header: LOCAL_POSITION_NED as sent, north/east/down about the fleet's
#: shared local origin (the W origin, GROUND_LINK.md; not each vehicle's home)
POSITION = "N/E/D m from origin"


def position_cell(r: VehicleRow) -> str:
    """north/east/down [m] from the local origin, LOCAL_POSITION_NED as sent (down: negative in the air);
    else GLOBAL_POSITION_INT lat,lon [deg] and altitude above home [m]."""
    x, y, z = r.ned_m
    if not math.isnan(x):
        return "/".join(f"{round(v, 1) + 0.0:.1f}" for v in (x, y, z))     # + 0.0: no "-0.0"
    lat, lon = r.lat_lon_deg
    if not math.isnan(lat):
        return f"{lat:.6f},{lon:.6f} {r.rel_alt_m:+.1f}"
    return "-"


def mission_cell(r: VehicleRow) -> str:
    if r.mission_total < 0:
        return "-"
    state = _MSTATE.get(r.mission_state, str(r.mission_state))
    if r.mission_total == 0:
        return "no mission"
    return f"{r.mission_seq}/{r.mission_total} {state}"


def margin_cell(r: VehicleRow) -> str:
    m, k = r.min_margin
    return "-" if k < 0 else f"{m:.3f} {'xyz'[k]}"


def _count(v: int) -> str:
    return "-" if v < 0 else str(v)


def failsafe_cell(r: VehicleRow, now_s: float = math.nan) -> str:
    """The failsafe column (module rules)."""
    parts = []
    age = now_s - r.heard_s
    if age > STALE_S:
        parts.append(f"SILENT {age:.0f}s")
    elif now_s - r.sim_moved_s > STALE_S:
        parts.append(f"SIM STALLED {now_s - r.sim_moved_s:.0f}s")
    if "HEARTBEAT" not in r.seen:
        return "; ".join(parts) or "?"
    critical = r.state == "CRITICAL"
    explained = False
    active = r.failsafe and r.failsafe_phase in ("pending", "active")
    if active:
        parts.append(r.failsafe)
        explained = True
    if r.fence_breach == 1 and not (active and r.failsafe.startswith("FENCE")):
        parts.append("FENCE BREACH")
        explained = True
    m, _ = r.min_margin
    if critical and (r.envelope_warned or m <= 0.0) and not (active and r.failsafe.startswith("ENVELOPE")):
        parts.append("ENVELOPE BREACH")
        explained = True
    if critical and not explained:
        parts.append("CRITICAL")
    if not explained and not critical and r.failsafe and r.failsafe_phase == "ended":
        parts.append(f"was {r.failsafe}")
    return "; ".join(parts) or "-"


# ----------------------------------------------------------------------------- the table

#: (header, width, cell) in display order; the last column (text) is not padded
COLUMNS: tuple[tuple[str, int, Callable[[VehicleRow, float], str]], ...] = (
    ("sys", 3, lambda r, t: str(r.sysid)),
    ("mode", 7, lambda r, t: r.mode),
    ("arm", 3, lambda r, t: "?" if r.armed is None else "yes" if r.armed else "no"),
    ("failsafe", 29, failsafe_cell),
    ("gps", 9, lambda r, t: gps_cell(r)),
    ("bat", 4, lambda r, t: battery_cell(r)),
    (POSITION, 23, lambda r, t: position_cell(r)),
    ("mission", 17, lambda r, t: mission_cell(r)),
    ("margin", 8, lambda r, t: margin_cell(r)),
    ("brk", 3, lambda r, t: _count(r.env_breaches)),
    ("sigdrp", 6, lambda r, t: _count(r.sig_drops)),
)
_RIGHT = {"sys", "bat", "brk", "sigdrp", "margin"}


def _pad(text: str, name: str, width: int) -> str:
    if len(text) > width:
        text = text[:width - 1] + "~"
    return text.rjust(width) if name in _RIGHT else text.ljust(width)


HEADER = " ".join(_pad(n, n, w) for n, w, _ in COLUMNS) + "  last text"


def format_row(r: VehicleRow, now_s: float = math.nan) -> str:
    if not r.heard:
        return f"{r.sysid:>3} no data"
    return (" ".join(_pad(cell(r, now_s), n, w) for n, w, cell in COLUMNS) + "  " + r.last_text).rstrip()


def table_lines(rows: list[VehicleRow], now_s: float = math.nan) -> list[str]:
    """The header and one line per row."""
    return [HEADER] + [format_row(r, now_s) for r in rows]


def format_table(rows: list[VehicleRow], now_s: float = math.nan) -> str:
    return "\n".join(table_lines(rows, now_s))


class TableWriter:
    """Shows successive tables on ``stream``.

    A terminal (``tty``; default ``stream.isatty()``): the first table is printed, each later one
    moves the cursor up over the previous table's lines (CSI n A) and rewrites every line
    after clearing it (CSI 2K); leftover lines of a longer previous table are cleared. Lines are
    cut to ``width()`` - 1 columns so that none wraps (a wrapped line would break the count).
    Not a terminal: no escape codes at all; every table is printed in full after a line
    ``stamp`` (when given), one per refresh, so a log or a pipe holds the whole time series.
    """

    def __init__(self, stream: TextIO, tty: bool | None = None, width: Callable[[], int] | None = None) -> None:
        self.stream = stream
        self.tty = stream.isatty() if tty is None else tty
        self.width = width
        self._drawn = 0

    def show(self, lines: list[str], stamp: str = "") -> None:
        if not self.tty:
            out = ([stamp] if stamp else []) + lines
            self.stream.write("\n".join(out) + "\n")
            self.stream.flush()
            return
        cols = self.width() - 1 if self.width is not None else None
        parts = [f"\r\x1b[{self._drawn}A"] if self._drawn else []
        for line in lines:
            parts.append("\x1b[2K" + (line[:cols] if cols else line) + "\n")
        extra = self._drawn - len(lines)
        if extra > 0:
            parts.append("\x1b[2K\n" * extra + f"\x1b[{extra}A")
        self._drawn = len(lines)
        self.stream.write("".join(parts))
        self.stream.flush()
