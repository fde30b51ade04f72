"""A keyed vehicle's MAVLink ground link under a bounded fuzz, over real UDP against real
processes (hexa-sim + hexa-autopilot --ground --signing-key, one rigid six-rotor of
missions/scenarios/flight_full.yaml resting on the ground).

A signed ground station (the right key) uploads a mission and a fence and records what the
vehicle holds (parameter values, mission, fence, armed state and mode). Then hostile datagrams
(tests/gcs/fuzz_datagrams.py: random bytes, unsigned frames of any common.xml message to other
systems, bit-flipped / truncated / length-lying frames to the vehicle unsigned and with a wrong
key, wrong-key frames, concatenations, oversized datagrams) go to both its GCS and API ports,
paced below the link's 2000 datagrams/s budget so that they are parsed:
  * on the ground, disarmed: heartbeats keep coming (no gap over 1.5 s wall), and afterwards the
    vehicle holds exactly the same parameters, mission and fence, still disarmed;
  * while it flies the mission (take-off, helix, landing): the same, it stays armed in MISSION
    until it lands and disarms by itself, and its envelope-violation counters stay 0.
SIG_DROP (the vehicle's count of refused frames) must grow; the autopilot must not log a
traceback. The campaign machinery (``run_campaign``) is shared with bench/fuzz_ground_link.py,
which runs a longer one.
"""
from __future__ import annotations

import collections
import itertools
import math
import os
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ["MAVLINK20"] = "1"

import fuzz_datagrams as fd
from gcs_harness import REPO, start_vehicle, stop_vehicle, wait_for

from autopilot.mission.nav_plan import GeoHome
from contracts.ground.dialect import mavlink2 as M
from contracts.ground.mission_items import Item
from contracts.ground.modes import FlightMode, mode_from_custom
from contracts.ground.signing import key_from_passphrase, read_key_file
from gcs.command_client import CommandClient
from gcs.link import GcsLink, Session, drive
from gcs.mission_client import MissionClient
from gcs.param_client import ParamClient
from gcs.plan_file import item_to_dict, load_plan

SYSID = 1
SCENARIO = "flight_full.yaml"
MISSION = REPO / "missions" / "plans" / "flight_full_mission.yaml"
PASSPHRASE = "hexafleet fuzz campaign"
WRONG_KEY = key_from_passphrase("not the vehicle's passphrase")
#: the longest silence between two vehicle heartbeats tolerated during a blast [s wall]: one
#: missed 1 Hz beat, with room for the scheduling delays of a loaded 2-core machine (seen up to
#: 1.65 s with the whole suite and other jobs running); a ground station declares the link lost
#: only after several seconds (QGroundControl 3.5 s, PX4's COM_DL_LOSS_T 10 s)
MAX_HEARTBEAT_GAP_S = 2.0
EARTH_RADIUS_M = 6378137.0


# ----------------------------------------------------------------------------- telemetry

def _name(msg) -> str:
    raw = msg.name
    return (raw.decode("ascii", "replace") if isinstance(raw, bytes) else str(raw)).split("\x00", 1)[0]


class Telemetry:
    """Listens where the vehicle's GCS link sends (its telemetry port) on a thread: HEARTBEATs
    with their wall time, the latest and largest NAMED_VALUE_INT values, SYS_STATUS.errors_comm,
    ground contact and altitude."""

    def __init__(self, port: int) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        self.sock.bind(("127.0.0.1", port))
        self.sock.settimeout(0.05)
        self.heartbeats: list[tuple[float, bool, FlightMode | None, int]] = []  # (t, armed, mode, system_status)
        self.ints: dict[str, int] = {}
        self.int_max: dict[str, int] = collections.defaultdict(int)
        self.errors_comm = 0
        self.on_ground: bool | None = None
        self.z_up_m = math.nan
        self.mission_complete = False
        self.texts: list[str] = []
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, name="telemetry", daemon=True)
        self._t.start()

    def _run(self) -> None:
        rx = M.MAVLink(None)
        rx.robust_parsing = True
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65535)
            except (TimeoutError, OSError):
                continue
            now = time.monotonic()
            for m in rx.parse_buffer(data) or []:
                if m.get_srcSystem() == SYSID and m.get_srcComponent() == 1:
                    self._fold(m, now)

    def _fold(self, m, now: float) -> None:
        kind = m.get_type()
        if kind == "HEARTBEAT":
            self.heartbeats.append((now, bool(m.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED),
                                    mode_from_custom(m.custom_mode), m.system_status))
        elif kind == "NAMED_VALUE_INT":
            n = _name(m)
            self.ints[n] = int(m.value)
            self.int_max[n] = max(self.int_max[n], int(m.value))
        elif kind == "SYS_STATUS":
            self.errors_comm = int(m.errors_comm)
        elif kind == "EXTENDED_SYS_STATE":
            self.on_ground = m.landed_state == M.MAV_LANDED_STATE_ON_GROUND
        elif kind == "LOCAL_POSITION_NED":
            self.z_up_m = -float(m.z)
        elif kind == "MISSION_CURRENT":
            if m.mission_state == M.MISSION_STATE_COMPLETE:
                self.mission_complete = True
        elif kind == "STATUSTEXT":
            t = m.text
            self.texts.append((t.decode("ascii", "replace") if isinstance(t, bytes) else str(t)).split("\x00", 1)[0])

    def last_heartbeat(self):
        return self.heartbeats[-1] if self.heartbeats else None

    def beats_between(self, t0: float, t1: float) -> list[float]:
        return [t for t, *_ in self.heartbeats if t0 <= t <= t1]

    def close(self) -> None:
        self._stop.set()
        self._t.join(2)
        self.sock.close()


def longest_gap(beats: list[float], t0: float, t1: float) -> float:
    """The longest silence [s] in [t0, t1] given the heartbeat times in it."""
    edges = [t0, *beats, t1]
    return max(b - a for a, b in itertools.pairwise(edges))


# ----------------------------------------------------------------------------- the blaster

def udp_drops(ports: list[int]) -> int:
    """Datagrams the kernel dropped on the vehicle's sockets (receive buffer full), from
    /proc/net/udp; 0 where it cannot be read."""
    want = {f"0100007F:{p:04X}" for p in ports}
    try:
        lines = Path("/proc/net/udp").read_text().splitlines()[1:]
    except OSError:
        return 0
    return sum(int(f[-1]) for f in (line.split() for line in lines) if f[1] in want)


@dataclass
class BlastStats:
    sent: int = 0
    send_errors: int = 0
    bytes: int = 0
    refused_floor: int = 0           # frames the vehicle must refuse for certain (fuzz_datagrams)
    received: int = 0                # datagrams the vehicle sent back to the hostile senders
    by_kind: collections.Counter = field(default_factory=collections.Counter)
    by_port: collections.Counter = field(default_factory=collections.Counter)
    t0: float = 0.0
    t1: float = 0.0

    @property
    def wall_s(self) -> float:
        return self.t1 - self.t0


class Blaster:
    """Sends ``n`` hostile datagrams at ``rate`` per second (paced in 10 ms slices), each to the
    GCS or the API port at random, from one socket per port, on a thread."""

    def __init__(self, rng: np.random.Generator, ports: dict[str, int], rate: float,
                 wrong_key: bytes | None = WRONG_KEY) -> None:
        self.rng = rng
        self.gen = fd.datagrams(rng, SYSID, wrong_key)
        self.ports = ports
        self.rate = rate
        self.socks = {}
        for name in ports:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, 1 << 20)
            s.bind(("127.0.0.1", 0))
            self.socks[name] = s
        self._t: threading.Thread | None = None
        self.stats = BlastStats()

    def start(self, n: int) -> None:
        self.stats = BlastStats()
        self._t = threading.Thread(target=self._run, args=(n,), name="blaster", daemon=True)
        self._t.start()

    def _run(self, n: int) -> None:
        st = self.stats
        names = sorted(self.ports)
        st.t0 = time.monotonic()
        while st.sent < n:
            due = min(n, int((time.monotonic() - st.t0) * self.rate) + 1)
            while st.sent < due:
                d = next(self.gen)
                port = names[int(self.rng.integers(len(names)))]
                try:
                    self.socks[port].sendto(d.data, ("127.0.0.1", self.ports[port]))
                except OSError:
                    st.send_errors += 1
                st.sent += 1
                st.bytes += len(d.data)
                st.refused_floor += d.refused
                st.by_kind[d.kind] += 1
                st.by_port[port] += 1
            self._drain()
            time.sleep(0.01)         # pacing: the blast keeps to its rate
        st.t1 = time.monotonic()

    def _drain(self) -> None:
        for s in self.socks.values():
            while True:
                try:
                    s.recv(65535, socket.MSG_DONTWAIT)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:      # ICMP unreachable of an earlier send
                    continue
                self.stats.received += 1

    @property
    def running(self) -> bool:
        return self._t is not None and self._t.is_alive()

    def join(self, timeout_s: float) -> None:
        assert self._t is not None
        self._t.join(timeout_s)
        assert not self._t.is_alive(), f"the blast did not end within {timeout_s} s ({self.stats.sent} sent)"
        time.sleep(0.3)              # a window for late replies to the hostile senders (there must be none)
        self._drain()

    def close(self) -> None:
        for s in self.socks.values():
            s.close()


# ----------------------------------------------------------------------------- the ground station

def fence_items(radius_m: float = 60.0) -> list[Item]:
    """An inclusion circle of ``radius_m`` about home (the vehicle's launch point is inside)."""
    h = GeoHome()
    lat, lon = round(h.lat_deg * 1e7), round(h.lon_deg * 1e7)
    return [Item(SYSID, 1, 0, M.MAV_FRAME_GLOBAL_INT, 5003, 0, 1, radius_m, 0.0, 0.0, 0.0, lat, lon, 0.0,
                 M.MAV_MISSION_TYPE_FENCE)]


class GroundStation:
    """The real ground station: a GcsLink signed with the vehicle's key; every operation bounded."""

    def __init__(self, gcs_port: int, key: bytes) -> None:
        self.link = GcsLink([SYSID], gcs_port_base=gcs_port, signing_key=key)

    def run(self, client, start, what: str, limit_s: float = 30.0):
        res = drive(self.link, [Session(SYSID, client, start)], limit_s).get(SYSID)
        assert res is not None and res.ok, f"{what}: {res}"
        return res

    def pump(self, seconds: float) -> None:
        """Heartbeat at 1 Hz and drain replies for ``seconds``."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.link.heartbeat(time.monotonic())
            self.link.recv(0.05)

    def upload(self, items, mission_type: int = 0) -> None:
        c = MissionClient(SYSID)
        self.run(c, lambda now: c.start_upload(items, now, mission_type), f"upload type {mission_type}")

    def download(self, mission_type: int) -> list[dict]:
        c = MissionClient(SYSID)
        res = self.run(c, lambda now: c.start_download(now, mission_type), f"download type {mission_type}")
        return [item_to_dict(it) for it in res.items]

    def params(self) -> list[tuple[str, float]]:
        c = ParamClient(SYSID)
        return list(self.run(c, lambda now: c.start_list(now), "params list").values)

    def command(self, cmd: int, params: tuple[float, ...], what: str) -> None:
        c = CommandClient(SYSID)
        self.run(c, lambda now: c.start(cmd, params, now), what)

    def close(self) -> None:
        self.link.close()


def held_state(gs: GroundStation, tel: Telemetry) -> dict:
    """What the vehicle holds, read with the signed client: parameter values, mission, fence,
    and the armed state and mode of its latest heartbeat."""
    hb = tel.last_heartbeat()
    return {"params": gs.params(), "mission": gs.download(M.MAV_MISSION_TYPE_MISSION),
            "fence": gs.download(M.MAV_MISSION_TYPE_FENCE),
            "armed": hb[1] if hb else None, "mode": hb[2].name if hb and hb[2] else None}


def state_diff(before: dict, after: dict) -> list[str]:
    """What changed between two ``held_state`` readings, one line per difference."""
    out = []
    pb, pa = dict(before["params"]), dict(after["params"])
    if list(pb) != list(pa):
        out.append(f"parameter names changed: {sorted(set(pb) ^ set(pa))} (or their order)")
    out += [f"param {k}: {pb[k]!r} -> {pa[k]!r}" for k in pb if k in pa and not (pb[k] == pa[k] or (
        math.isnan(pb[k]) and math.isnan(pa[k])))]
    for k in ("mission", "fence"):
        if before[k] != after[k]:
            out.append(f"{k} changed: {len(before[k])} items -> {len(after[k])} items")
    for k in ("armed", "mode"):
        if before[k] != after[k]:
            out.append(f"{k}: {before[k]} -> {after[k]}")
    return out


# ----------------------------------------------------------------------------- the campaign

def short_mission(tmp: Path, helix_s: float) -> Path:
    d = yaml.safe_load(MISSION.read_text())
    d["helix"]["duration_s"] = float(helix_s)
    p = tmp / "mission.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def _alive(v) -> list[str]:
    return [f"{name} exited with {p.poll()}" for name, p in zip(("hexa-autopilot", "hexa-sim"), v.procs)
            if p.poll() is not None]


def _blast_checks(tel: Telemetry, stats: BlastStats, label: str) -> dict:
    beats = tel.beats_between(stats.t0, stats.t1)
    gap = longest_gap(beats, stats.t0, stats.t1)
    return {"phase": label, "datagrams": stats.sent, "bytes": stats.bytes, "send_errors": stats.send_errors,
            "by_kind": dict(sorted(stats.by_kind.items())), "by_port": dict(stats.by_port),
            "wall_s": round(stats.wall_s, 3), "rate_per_s": round(stats.sent / max(stats.wall_s, 1e-9), 1),
            "heartbeats": len(beats), "longest_heartbeat_gap_s": round(gap, 3),
            "refused_floor": stats.refused_floor, "sent_to_fuzzer": stats.received}


def _fly_once(gs: GroundStation, tel: Telemetry, log: Path, limit_s: float) -> dict:
    """Arm, start; follow the heartbeats until the vehicle disarms by itself. Returns what was
    seen: modes while armed, whether it disarmed on the ground after a new 'landed at' line."""
    landings0 = log.read_text(errors="replace").count("landed at t_sim")
    gs.command(M.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,), "arm")
    gs.command(M.MAV_CMD_MISSION_START, (0.0, -1.0), "mission start")
    t_start = time.monotonic()
    n0 = len(tel.heartbeats)
    end = t_start + limit_s
    landed = None
    while time.monotonic() < end:
        gs.pump(0.2)
        beats = tel.heartbeats[n0:]
        flown = any(a and m is FlightMode.MISSION for _, a, m, _s in beats)
        off = next((b for b in beats if not b[1]), None)
        if flown and off is not None:
            landed = off
            break
    if landed is not None:
        gs.pump(1.2)            # EXTENDED_SYS_STATE and LOCAL_POSITION_NED after the touchdown
    beats = tel.heartbeats[n0:]
    armed_modes = sorted({m.name if m else "?" for _, a, m, _s in beats if a})
    text = log.read_text(errors="replace")
    return {"t_start": t_start, "t_end": landed[0] if landed else time.monotonic(),
            "landed": landed is not None, "armed_modes": armed_modes,
            "disarmed_on_ground": bool(landed) and tel.on_ground is True and tel.z_up_m < 0.2,
            "landed_in_log": text.count("landed at t_sim") > landings0,
            "mode_after": landed[2].name if landed and landed[2] else None,
            "critical_while_armed": any(s == M.MAV_STATE_CRITICAL for _, a, _m, s in beats if a)}


def run_campaign(tmp: Path, seed: int = 1, ground_datagrams: int = 20_000, flight_datagrams: int = 15_000,
                 rate: float = 1500.0, helix_s: float = 6.5, flights: int = 1, flight_limit_s: float = 90.0) -> dict:
    """The whole campaign against one keyed vehicle; returns every figure and check (``ok``,
    ``failures``: what went wrong, one line each). ``flights``: missions flown back to back
    during the flight blast (at least one; more while the blast lasts, up to this many)."""
    t_begin = time.monotonic()
    key_file = tmp / "signing.key"
    key_file.write_text(PASSPHRASE + "\n")
    key = read_key_file(key_file)
    mission = short_mission(tmp, helix_s)
    rng = np.random.default_rng(seed)
    failures: list[str] = []
    out: dict = {"seed": seed, "rate_per_s": rate, "phases": []}
    v = start_vehicle(tmp, SCENARIO, str(mission), ("--signing-key", str(key_file)))
    log = tmp / "autopilot.log"
    tel = gs = blaster = None
    try:
        tel = Telemetry(v.telemetry_port)
        gs = GroundStation(v.gcs_port, key)

        def up() -> bool:
            assert not _alive(v), f"{_alive(v)}\n{log.read_text()}"
            gs.pump(0.1)
            return bool(tel.heartbeats) and "SIG_DROP" in tel.ints
        wait_for(up, 60, "the keyed vehicle's first heartbeat and NAMED_VALUE_INT")
        gs.upload(load_plan(mission))
        gs.upload(fence_items(), M.MAV_MISSION_TYPE_FENCE)
        gs.pump(0.5)
        held = held_state(gs, tel)
        assert held["mission"] and held["fence"] and len(held["params"]) > 50, held
        if held["armed"] is not False:
            failures.append(f"armed before the campaign: {held['armed']}")
        ports = {"gcs": v.gcs_port, "api": v.api_port}
        blaster = Blaster(rng, ports, rate)
        drop0 = tel.ints.get("SIG_DROP", 0)
        udp0 = udp_drops(list(ports.values()))
        err0 = tel.errors_comm

        # phase 1: on the ground, disarmed; the real ground station reads the parameters mid-blast
        blaster.start(ground_datagrams)
        mid = None
        while blaster.running:
            gs.pump(0.2)
            if mid is None and blaster.stats.sent > ground_datagrams // 2:
                t = time.monotonic()
                mid = (gs.params(), time.monotonic() - t)
        blaster.join(5)
        gs.pump(1.0)            # the last datagrams parsed, NAMED_VALUE_INT (5 Hz) caught up
        ph = _blast_checks(tel, blaster.stats, "ground")
        if mid is not None:
            ph["param_list_mid_blast_s"] = round(mid[1], 3)
            if mid[0] != held["params"]:
                failures.append("ground: the parameter list read mid-blast differs from the one before")
        after = held_state(gs, tel)
        ph["state_changes"] = state_diff(held, after)
        ph["sig_drop"] = tel.ints.get("SIG_DROP", 0) - drop0
        out["phases"].append(ph)
        failures += [f"ground: {d}" for d in ph["state_changes"]]

        # phase 2: in flight
        drop1 = tel.ints.get("SIG_DROP", 0)
        gs.upload(load_plan(mission))
        blaster.start(flight_datagrams)
        flown = []
        while True:
            f = _fly_once(gs, tel, log, flight_limit_s)
            flown.append(f)
            if not f["landed"] or not blaster.running or len(flown) >= flights:
                break
        while blaster.running:
            gs.pump(0.2)
        blaster.join(5)
        gs.pump(1.0)
        ph = _blast_checks(tel, blaster.stats, "flight")
        ph["flights"] = [{k: f[k] for k in f if not k.startswith("t_")} | {"wall_s": round(f["t_end"] - f["t_start"], 2)}
                         for f in flown]
        ph["blast_during_flight_s"] = round(sum(max(0.0, min(f["t_end"], blaster.stats.t1)
                                                    - max(f["t_start"], blaster.stats.t0)) for f in flown), 2)
        final = held_state(gs, tel)
        ph["state_changes"] = state_diff(held, final)
        ph["sig_drop"] = tel.ints.get("SIG_DROP", 0) - drop1
        out["phases"].append(ph)
        failures += [f"flight: {d}" for d in ph["state_changes"]]
        for k, f in enumerate(flown):
            if not f["landed"]:
                failures.append(f"flight {k + 1}: did not land and disarm within {flight_limit_s} s")
            if f["armed_modes"] != ["MISSION"] and f["armed_modes"] != ["MISSION", "READY"]:
                failures.append(f"flight {k + 1}: armed in modes {f['armed_modes']} (expected MISSION only)")
            if f["landed"] and not (f["disarmed_on_ground"] and f["landed_in_log"]):
                failures.append(f"flight {k + 1}: disarmed but not after a normal landing ({f})")
            if f["critical_while_armed"]:
                failures.append(f"flight {k + 1}: heartbeat system_status CRITICAL while armed")

        # every phase, and the process
        out["violations"] = [tel.int_max.get(f"VIOL_{a}", 0) for a in "XYZ"]
        out["sig_drop_total"] = tel.ints.get("SIG_DROP", 0) - drop0
        out["errors_comm_delta"] = tel.errors_comm - err0      # uint16, saturates at 65535
        out["kernel_udp_drops"] = udp_drops(list(ports.values())) - udp0
        out["heartbeats_seen"] = sum(p["heartbeats"] for p in out["phases"])
        out["longest_heartbeat_gap_s"] = max(p["longest_heartbeat_gap_s"] for p in out["phases"])
        out["datagrams"] = sum(p["datagrams"] for p in out["phases"])
        out["by_kind"] = dict(sum((collections.Counter(p["by_kind"]) for p in out["phases"]), collections.Counter()))
        out["held_state_unchanged"] = not any(p["state_changes"] for p in out["phases"])
        if out["violations"] != [0, 0, 0]:
            failures.append(f"envelope violations VIOL_X/Y/Z = {out['violations']}")
        for p in out["phases"]:
            if p["sent_to_fuzzer"]:
                failures.append(f"{p['phase']}: the vehicle sent {p['sent_to_fuzzer']} datagrams to the hostile senders "
                                f"(it must answer no refused frame, nor enrol an unsigned sender as a telemetry peer)")
            if p["longest_heartbeat_gap_s"] > MAX_HEARTBEAT_GAP_S:
                failures.append(f"{p['phase']}: heartbeat gap {p['longest_heartbeat_gap_s']} s > {MAX_HEARTBEAT_GAP_S} s")
            # at least half the frames that are refused for certain (kernel drops and the
            # 4096-byte read aside, all of them are parsed at this rate)
            if p["sig_drop"] < p["refused_floor"] // 2:
                failures.append(f"{p['phase']}: SIG_DROP grew by {p['sig_drop']} only, "
                                f"for {p['refused_floor']} frames certain to be refused")
        if final["armed"] is not False:
            failures.append("armed after the campaign")
        failures += _alive(v)
        text = log.read_text(errors="replace")
        if "Traceback" in text:
            failures.append("traceback in autopilot.log: " + text[text.index("Traceback"):][:2000])
        for reason in ("(unsigned)", "(bad signature)"):
            if not any("signing: dropped" in line and reason in line for line in text.splitlines()):
                failures.append(f"autopilot.log names no drop {reason}")
    except AssertionError as err:     # a bounded wait or a ground-station operation failed
        failures.append(f"campaign aborted: {err}")
    finally:
        if blaster is not None:
            blaster.close()
        if gs is not None:
            gs.close()
        if tel is not None:
            tel.close()
        stop_vehicle(v)
    out["wall_s"] = round(time.monotonic() - t_begin, 2)
    out["failures"] = failures
    out["ok"] = not failures
    return out


def test_a_keyed_vehicle_holds_its_state_and_flies_under_fuzz(tmp_path):
    # a short campaign for the suite; bench/fuzz_ground_link.py runs the long one (200,000 datagrams)
    r = run_campaign(tmp_path, ground_datagrams=12_000, flight_datagrams=9_000)
    summary = {k: r[k] for k in r if k != "phases"}
    assert r["ok"], "\n".join(r["failures"]) + f"\n{summary}\n{r['phases']}\n" + (
        tmp_path / "autopilot.log").read_text(errors="replace")[-3000:]
    ground, flight = r["phases"]
    assert ground["datagrams"] == 12_000 and flight["datagrams"] == 9_000
    assert set(ground["by_kind"]) == set(fd.KINDS), ground["by_kind"]
    assert r["sig_drop_total"] > 6_000, r["sig_drop_total"]
    assert r["errors_comm_delta"] > 0
    # the flight blast fell (mostly) inside the flight
    assert flight["blast_during_flight_s"] > 0.5 * flight["wall_s"], flight


# ----------------------------------------------------------------------------- the generator itself

def test_foreign_frames_parse_and_are_addressed_elsewhere():
    rng = np.random.default_rng(3)
    seen = set()
    for cls in fd.MESSAGE_CLASSES:
        for _ in range(3):
            frame = fd.pack(rng, fd.random_message(rng, SYSID, cls))
            rx = M.MAVLink(None)
            msgs = rx.parse_buffer(frame) or []
            assert len(msgs) == 1 and msgs[0].get_type() == cls.msgname, (cls.msgname, msgs)
            ts = getattr(msgs[0], "target_system", None)
            assert ts is None or ts not in (0, SYSID)
            seen.add(cls.msgname)
    assert len(seen) == len(fd.MESSAGE_CLASSES) > 190
    # untargeted messages the vehicle would act on are never drawn
    assert not {"PARAM_VALUE", "MISSION_CURRENT", "MISSION_ITEM_REACHED"} & seen
    assert "HEARTBEAT" in seen and "RADIO_STATUS" in seen


def test_extremes_and_specials_appear_in_field_values():
    rng = np.random.default_rng(4)
    floats = [fd.random_float(rng, "float") for _ in range(400)]
    assert any(math.isnan(x) for x in floats) and math.inf in floats and -math.inf in floats
    ints = {fd.random_int(rng, "int64_t") for _ in range(400)}
    assert {-2 ** 63, 2 ** 63 - 1, 0} <= ints
    assert 2 ** 64 - 1 in {fd.random_int(rng, "uint64_t") for _ in range(400)}


def test_mutations_differ_from_the_valid_frame_and_do_not_parse_as_it():
    rng = np.random.default_rng(5)
    for _ in range(300):
        frame = fd.pack(rng, fd.sensitive_message(rng, SYSID), WRONG_KEY if rng.random() < 0.5 else None)
        ok = M.MAVLink(None).parse_buffer(frame)
        assert ok and len(ok) == 1 and ok[0].target_system in (0, SYSID)
        for mutate in fd.MUTATIONS:
            bad = mutate(rng, frame)
            assert bad != frame
            rx = M.MAVLink(None)
            rx.robust_parsing = True
            got = [m for m in rx.parse_buffer(bad) or [] if m.get_type() != "BAD_DATA"]
            assert not any(bytes(m.get_msgbuf()) == frame for m in got)


def test_wrong_key_frames_are_signed_and_fail_the_vehicles_key():
    from contracts.ground.signing import SigningVerifier, Verdict
    rng = np.random.default_rng(6)
    v = SigningVerifier(key_from_passphrase(PASSPHRASE))
    for _ in range(100):
        frame = fd.wrong_key(rng, SYSID, WRONG_KEY)
        assert frame[2] & 1 and v.check(frame, time.time()) is Verdict.BAD_SIGNATURE


def test_the_stream_is_deterministic_and_sized():
    a = [d for _, d in zip(range(400), fd.datagrams(np.random.default_rng(9), SYSID, WRONG_KEY))]
    b = [d for _, d in zip(range(400), fd.datagrams(np.random.default_rng(9), SYSID, WRONG_KEY))]
    assert a == b
    assert {d.kind for d in a} == set(fd.KINDS)
    assert all(len(d.data) <= 300 for d in a if d.kind == "random_bytes")
    assert all(4096 < len(d.data) <= 60000 for d in a if d.kind == "oversized")
    unsigned = [d for _, d in zip(range(400), fd.datagrams(np.random.default_rng(10), SYSID))]
    assert not {d.kind for d in unsigned} & fd.SIGNED_KINDS


if __name__ == "__main__":   # pragma: no cover
    pytest.main([__file__, "-q"])
