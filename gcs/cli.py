"""hexa-gcs: the command-line ground station (thin shell over gcs/*.py).

    hexa-gcs [--vehicles 1,2 | --all N] [--host H] [--gcs-port-base P] COMMAND ...
      upload PLAN.yaml|PLAN.json      mission + envelope + per-vehicle offsets, to every vehicle at once
      download [--out FILE.yaml|FILE.json]   (several vehicles: FILE-<sysid>.ext)
      clear | arm | disarm | start | land
      status [--once] [--wait S]      fleet view, one row per vehicle, 2 Hz (--once: one table)
      params list | get NAME | set NAME VALUE
      log --out DIR [--listen-port 14550] [--listen-host H] [--duration S]
      report LOG.tlog... [--json OUT] [--plots DIR]

Vehicle sysid s is reached at HOST:GCS_PORT_BASE + s - 1 (default 127.0.0.1:18570 + s - 1).
Exit codes (contracts/cli_main.py, docs/cli.md): 0 success; 1 a vehicle timed out or rejected
(one line per vehicle naming it, the MAV_MISSION_RESULT / MAV_RESULT name and the vehicle's
STATUSTEXT reason), or sent nothing at all within NO_ANSWER_S (one line saying where nothing
answered); 2 a user error (bad file, key, value or argument, with the nearest valid name);
130 interrupted.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from contracts.cli_main import ArgumentParser, run_main
from contracts.config_error import ConfigError

PROG = "hexa-gcs"

EPILOG = """examples (a fleet up: .venv/bin/hexa-fleet up missions/scenarios/fleet_flight.yaml):
  .venv/bin/hexa-gcs --all 4 upload missions/plans/paper_helix_fleet.yaml
  .venv/bin/hexa-gcs --all 4 arm
  .venv/bin/hexa-gcs --all 4 start
  .venv/bin/hexa-gcs --all 4 wait
  .venv/bin/hexa-gcs --vehicles 2 params get TRIG_LAMBDA
  .venv/bin/hexa-gcs report runs/main-*/tlog/*.tlog --plots plots/

exit codes: 0 ok, 1 a vehicle timed out or rejected, 2 a user error, 130 interrupted (docs/cli.md)"""


def _vehicles(a: argparse.Namespace) -> list[int]:
    if a.all is not None:
        if a.all < 1:
            raise ConfigError(f"--all: expected a vehicle count >= 1, got {a.all}")
        return list(range(1, a.all + 1))
    try:
        ids = [int(s) for s in a.vehicles.split(",") if s.strip()]
    except ValueError:
        raise ConfigError(f"--vehicles: expected comma-separated system ids, got {a.vehicles!r}") from None
    if not ids or any(not 1 <= s <= 255 for s in ids) or len(set(ids)) != len(ids):
        raise ConfigError(f"--vehicles: expected distinct system ids in 1..255, got {a.vehicles!r}")
    return ids


def parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog=PROG, description="Command-line ground station for a hexafleet fleet.", epilog=EPILOG,
                       formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--vehicles", default="1", help="comma-separated system ids (default 1)")
    p.add_argument("--all", type=int, metavar="N", help="vehicles 1..N (instead of --vehicles)")
    p.add_argument("--host", default="127.0.0.1", help="vehicles' address (default 127.0.0.1)")
    p.add_argument("--gcs-port-base", type=int, default=18570,
                   help="vehicle s listens on BASE + s - 1 (default 18570)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="sign every frame (MAVLink 2 signing): FILE holds the passphrase; key = its SHA-256, "
                        "as MAVProxy's signing module, so both share a key by sharing the passphrase")
    p.add_argument("--timeout", type=float, default=60.0, help="backstop for one operation [s] (default 60)")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=ArgumentParser)
    up = sub.add_parser("upload", help="upload a mission YAML or items JSON (FENCE / RALLY plans: JSON, "
                                       "mission_type 1 / 2)")
    up.add_argument("plan", help="mission YAML (missions/plans/*.yaml) or items JSON")
    dn = sub.add_parser("download", help="download the plan")
    dn.add_argument("--out", help="FILE.yaml (mission) or FILE.json (items); default: JSON on stdout")
    dn.add_argument("--type", choices=("mission", "fence", "rally"), default="mission",
                    help="which plan (default mission)")
    for name, what in (("clear", "clear the vehicles' mission plan"),
                       ("arm", "arm the vehicles"),
                       ("disarm", "disarm the vehicles"),
                       ("start", "start the uploaded mission (take-off, helix, landing)"),
                       ("land", "land where the vehicles are")):
        sub.add_parser(name, help=what, description=what[0].upper() + what[1:] + ".")
    st = sub.add_parser("status", help="live table per vehicle")
    st.add_argument("--once", action="store_true", help="print one table and exit")
    st.add_argument("--wait", type=float, default=2.5, help="--once: listen this long at most [s] (default 2.5)")
    wt = sub.add_parser("wait", help="show progress until every vehicle's mission is complete")
    wt.add_argument("--max", type=float, default=600.0, help="give up after this many wall seconds (default 600)")
    pa = sub.add_parser("params", help="list, read or change the vehicles' parameters")
    pas = pa.add_subparsers(dest="action", required=True, metavar="ACTION", parser_class=ArgumentParser)
    pas.add_parser("list", help="print every parameter (sysid, name, value)")
    pg = pas.add_parser("get", help="print one parameter")
    pg.add_argument("name", metavar="NAME", help="parameter name, e.g. TRIG_LAMBDA (autopilot/params/params.yaml)")
    ps = pas.add_parser("set", help="change one parameter (the vehicle checks its bounds)")
    ps.add_argument("name", metavar="NAME", help="parameter name, e.g. TRIG_LAMBDA (autopilot/params/params.yaml)")
    ps.add_argument("value", metavar="VALUE", help="new value (a number)")
    lg = sub.add_parser("log", help="write one .tlog per vehicle")
    lg.add_argument("--out", required=True, help="directory for vehicle-<sysid>.tlog")
    lg.add_argument("--listen-port", type=int, default=14550,
                    help="UDP port the vehicles' GCS-link telemetry goes to (default 14550)")
    lg.add_argument("--listen-host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    lg.add_argument("--duration", type=float, help="stop after this many seconds (default: Ctrl-C/SIGTERM)")
    lg.add_argument("--no-heartbeat", action="store_true",
                    help="send no GCS heartbeat: the logger then does not keep the vehicles' ground-station "
                         "link alive (their link-loss failsafe sees only the real ground stations)")
    rp = sub.add_parser("report", help="tables and plots from .tlog files")
    rp.add_argument("logs", nargs="+", metavar="LOG.tlog", help=".tlog files written by `hexa-gcs log`")
    rp.add_argument("--json", help="write the report as JSON here")
    rp.add_argument("--plots", help="write PNG figures into this directory")
    return p


# ----------------------------------------------------------------------------- vehicle operations

#: a vehicle that sent nothing at all this long after the first request is not there [s]: three
#: retry windows of the command and parameter protocols (0.5 s each); more retries would not help
NO_ANSWER_S = 1.5
#: what to try when no vehicle answers
FLEET_HINT = "is a fleet up? `.venv/bin/hexa-fleet up missions/scenarios/fleet_flight.yaml`"


def fleet_hint(signed: bool) -> str:
    """What to try when nothing answers; without a key, a signed fleet is the other reason."""
    return FLEET_HINT + ("" if signed else "; a signed fleet answers only with --signing-key FILE")


def _ports(a: argparse.Namespace, sysids: list[int]) -> list[int]:
    return [a.gcs_port_base + s - 1 for s in sysids]


def _endpoints(host: str, ports: list[int]) -> str:
    """``udp:HOST:PORT``, ``udp:HOST:FIRST-LAST`` (consecutive ports) or ``udp:HOST:P1,P2``."""
    if len(ports) == 1:
        return f"udp:{host}:{ports[0]}"
    if ports == list(range(ports[0], ports[0] + len(ports))):
        return f"udp:{host}:{ports[0]}-{ports[-1]}"
    return f"udp:{host}:{','.join(map(str, ports))}"


def silence_lines(host: str, port_of: dict[int, int], silent: list[int], sysids: list[int],
                  after_s: float, signed: bool = True) -> list[str]:
    """The lines for vehicles that sent nothing at all: one with the fleet hint when none of
    ``sysids`` answered, else one per silent vehicle; ``signed``: this ground station signs (else
    a signed fleet, which answers nothing unsigned, is the other reason)."""
    if not silent:
        return []
    if len(silent) == len(sysids):
        where = _endpoints(host, [port_of[s] for s in silent])
        return [f"{PROG}: no vehicle answered on {where} within {after_s:g} s ({fleet_hint(signed)})"]
    return [f"{PROG}: vehicle {s}: no answer on {_endpoints(host, [port_of[s]])} within {after_s:g} s "
            f"(the others answer: is vehicle {s} in this fleet?)" for s in silent]


def _fail_lines(results: dict[int, object], sysids: list[int], what: str, link=None) -> list[str]:
    lines = []
    silent = [s for s in sysids if s not in results and link is not None and s not in link.heard]
    for s in sysids:
        r = results.get(s)
        if s in silent:
            continue
        if r is None:
            lines.append(f"{PROG}: vehicle {s}: {what} timed out (no answer within the time limit)")
        elif not r.ok:
            reason = f": {r.reason}" if r.reason else ""
            verb = "timed out" if r.result_name == "TIMEOUT" else f"rejected {r.result_name}"
            lines.append(f"{PROG}: vehicle {s}: {what} {verb}{reason}")
    if silent:
        host = link.addr[silent[0]][0]
        lines += silence_lines(host, {s: link.addr[s][1] for s in sysids}, silent, sysids, NO_ANSWER_S,
                               link.signed)
    return lines


def _report(results: dict[int, object], sysids: list[int], what: str, link=None) -> int:
    lines = _fail_lines(results, sysids, what, link)
    if lines and link is not None:
        for s in sysids:
            r = results.get(s)
            if (r is None or not r.ok) and link.unsigned_from.get(s):
                lines.append(f"{PROG}: vehicle {s} sends unsigned frames ({link.unsigned_from[s]} refused): it has "
                             f"no signing key; run without --signing-key")
    for line in lines:
        print(line, file=sys.stderr)
    return 1 if lines else 0


def _key(a: argparse.Namespace) -> bytes | None:
    if not a.signing_key:
        return None
    from contracts.ground.signing import read_key_file
    return read_key_file(a.signing_key)


def _link(a: argparse.Namespace, sysids: list[int]):
    from gcs.link import GcsLink
    try:
        return GcsLink(sysids, a.host, a.gcs_port_base, signing_key=_key(a))
    except OSError as err:
        raise ConfigError(f"--host {a.host}: cannot open a UDP socket ({err.strerror})") from None


def _missions(a: argparse.Namespace, sysids: list[int], op: str) -> int:
    from gcs.link import Session, drive
    from gcs.mission_client import MissionClient
    items = []
    mtype = {"mission": 0, "fence": 1, "rally": 2}[getattr(a, "type", "mission")]
    if op == "upload":
        from gcs.plan_file import load_plan
        items = load_plan(a.plan)
        mtype = items[0].mission_type if items else 0
    out = getattr(a, "out", None)
    if out:
        suffix = Path(out).suffix.lower()
        if suffix not in (".yaml", ".yml", ".json"):
            raise ConfigError(f"--out {out}: expected a .yaml, .yml or .json file")
    sessions = []
    for s in sysids:
        c = MissionClient(s)
        start = {"upload": lambda now, c=c: c.start_upload(items, now, mtype),
                 "download": lambda now, c=c: c.start_download(now, mtype),
                 "clear": lambda now, c=c: c.start_clear(now)}[op]
        sessions.append(Session(s, c, start))
    with _link(a, sysids) as link:
        results = dict(drive(link, sessions, a.timeout, no_answer_s=NO_ANSWER_S))
    if op == "download":
        _write_downloads(results, sysids, out)
    code = _report(results, sysids, op, link)
    if code == 0 and op != "download":
        print(f"{PROG}: {op} accepted by vehicle(s) {','.join(map(str, sysids))}"
              + (f" ({len(items)} items)" if op == "upload" else ""))
    return code


def _write_downloads(results: dict[int, object], sysids: list[int], out: str | None) -> None:
    from gcs.plan_file import items_to_json, save_plan
    for s in sysids:
        r = results.get(s)
        if r is None or not r.ok:
            continue
        if out is None:
            sys.stdout.write(items_to_json(r.items) if len(sysids) == 1 else f"vehicle {s}: {len(r.items)} items\n")
            continue
        p = Path(out)
        if len(sysids) > 1:
            p = p.with_name(f"{p.stem}-{s}{p.suffix}")
        save_plan(p, r.items)
        print(f"{PROG}: vehicle {s}: {len(r.items)} items -> {p}")


_COMMANDS = {"arm": (400, (1.0,)), "disarm": (400, (0.0,)), "start": (300, (0.0, -1.0)), "land": (21, ())}


def _command(a: argparse.Namespace, sysids: list[int]) -> int:
    from gcs.command_client import CommandClient
    from gcs.link import Session, drive
    cmd, params = _COMMANDS[a.command]
    sessions = []
    for s in sysids:
        c = CommandClient(s)
        sessions.append(Session(s, c, lambda now, c=c: c.start(cmd, params, now)))
    with _link(a, sysids) as link:
        results = dict(drive(link, sessions, a.timeout, no_answer_s=NO_ANSWER_S))
    code = _report(results, sysids, a.command, link)
    if code == 0:
        print(f"{PROG}: {a.command} accepted by vehicle(s) {','.join(map(str, sysids))}")
    return code


def _params(a: argparse.Namespace, sysids: list[int]) -> int:
    from gcs.link import Session, drive
    from gcs.param_client import ParamClient
    name = getattr(a, "name", "")
    value = 0.0
    if a.action == "set":
        try:
            value = float(a.value)
        except ValueError:
            raise ConfigError(f"params set {name} {a.value}: {a.value!r} is not a number") from None
    if name and len(name.encode("ascii", "replace")) > 16:
        raise ConfigError(f"params {a.action} {name}: name longer than 16 characters (the wire's limit)")
    sessions = []
    for s in sysids:
        c = ParamClient(s)
        start = {"list": lambda now, c=c: c.start_list(now),
                 "get": lambda now, c=c: c.start_get(name, now),
                 "set": lambda now, c=c: c.start_set(name, value, now)}[a.action]
        sessions.append(Session(s, c, start))
    with _link(a, sysids) as link:
        results = dict(drive(link, sessions, a.timeout, no_answer_s=NO_ANSWER_S))
        for s in sysids:
            r = results.get(s)
            if r is not None and r.values:
                for n, v in r.values:
                    print(f"{s}\t{n}\t{v:.9g}")
        unknown = [s for s in sysids if _unknown_name(results.get(s))]
        if unknown:
            return _unknown_param(link, a, unknown, name, [s for s in sysids if s not in unknown], results)
        return _report(results, sysids, f"params {a.action}", link)


def _unknown_name(r) -> bool:
    return r is not None and not r.ok and ("no parameter" in r.reason or "unknown parameter" in r.reason)


def _unknown_param(link, a: argparse.Namespace, unknown: list[int], name: str, others: list[int],
                   results: dict[int, object]) -> int:
    """One line for a name the vehicles do not know, with the nearest names of the first such
    vehicle's table (fetched now); the other vehicles' failures as usual. Exit 1."""
    from contracts.suggest import did_you_mean
    from gcs.link import Session, drive
    from gcs.param_client import ParamClient
    c = ParamClient(unknown[0])
    listed = drive(link, [Session(unknown[0], c, c.start_list)], min(a.timeout, 10.0)).get(unknown[0])
    names = [n for n, _ in listed.values] if listed is not None and listed.ok else []
    who = f"vehicle {unknown[0]}" if len(unknown) == 1 else f"vehicles {','.join(map(str, unknown))}"
    hint = did_you_mean(name, names) or (" (`hexa-gcs params list` shows them)" if not names else "")
    print(f"{PROG}: params {a.action} {name}: {who}: no parameter {name}{hint}", file=sys.stderr)
    if others:
        _report(results, others, f"params {a.action}", link)
    return 1


#: shortest time between two receives of the long-running views [s]: the datagrams of a fleet are
#: handled in batches, not one wake-up each (they wait in the socket buffer meanwhile)
BATCH_S = 0.02


def _pace(since_s: float) -> None:
    rest = BATCH_S - (time.monotonic() - since_s)
    if rest > 0:
        time.sleep(rest)


def _status(a: argparse.Namespace, sysids: list[int]) -> int:
    """The fleet view (gcs/status_table.py folds, this loop receives and prints): a terminal gets
    one table redrawn in place at 2 Hz; a pipe or file one stamped table per refresh; --once one
    table as soon as every vehicle sent every column (or --wait passed), exit 1 if one sent nothing."""
    from shutil import get_terminal_size

    from gcs.status_table import TableWriter, VehicleRow, fold, format_table, table_lines, wants
    rows = {s: VehicleRow(s) for s in sysids}
    out = TableWriter(sys.stdout, width=lambda: get_terminal_size().columns)
    with _link(a, sysids) as link:
        start = time.monotonic()
        next_print = start + 0.5
        hinted = False
        try:
            now = -math.inf
            while True:
                _pace(now)
                now = time.monotonic()
                link.heartbeat(now)
                for msg in link.recv(0.05, wants):
                    s = msg.get_srcSystem()
                    if s in rows and msg.get_srcComponent() == 1:
                        rows[s] = fold(rows[s], msg, time.monotonic())
                now = time.monotonic()
                if a.once:
                    if all(r.complete for r in rows.values()) or now - start >= a.wait:
                        print(format_table([rows[s] for s in sysids], now))
                        silent = [s for s in sysids if not rows[s].heard]
                        for s in silent:
                            print(f"{PROG}: vehicle {s}: no data (no telemetry within {a.wait:g} s)", file=sys.stderr)
                        if len(silent) == len(sysids):
                            print(f"{PROG}: nothing answered on {_endpoints(a.host, _ports(a, sysids))} "
                                  f"({fleet_hint(link.signed)})", file=sys.stderr)
                        return 1 if silent else 0
                elif not hinted and now - start >= NO_ANSWER_S and not any(r.heard for r in rows.values()):
                    hinted = True       # the live view goes on (a fleet may come up): say it once
                    for line in silence_lines(a.host, dict(zip(sysids, _ports(a, sysids))), sysids, sysids,
                                              NO_ANSWER_S, link.signed):
                        print(line, file=sys.stderr, flush=True)
                if not a.once and now >= next_print:
                    next_print = now + 0.5
                    out.show(table_lines([rows[s] for s in sysids], now), time.strftime("-- %Y-%m-%dT%H:%M:%S"))
        except KeyboardInterrupt:       # Ctrl-C / SIGTERM is how the live view ends: not an error
            if a.once:
                raise
            return 0


def _wait(a: argparse.Namespace, sysids: list[int]) -> int:
    from gcs.progress import FleetProgress, wants
    prog = FleetProgress(sysids)
    with _link(a, sysids) as link:
        start = time.monotonic()
        next_print = start + 1.0
        sim0 = None
        now = -math.inf
        while True:
            _pace(now)
            now = time.monotonic()
            link.heartbeat(now)
            for msg in link.recv(0.05, wants):
                prog.fold(msg, time.monotonic())
            now = time.monotonic()
            if not prog.last_heard and now - start >= NO_ANSWER_S:
                for line in silence_lines(a.host, dict(zip(sysids, _ports(a, sysids))), sysids, sysids,
                                          NO_ANSWER_S, link.signed):
                    print(line, file=sys.stderr)
                return 1
            gone = prog.silent(now, 3.0, start)
            if gone:
                print(f"{PROG}: vehicle(s) {', '.join(map(str, gone))}: no telemetry for 3 s (vehicle lost)",
                      file=sys.stderr)
                return 1
            if sim0 is None:
                known = [v for v in prog.sim_s.values() if not math.isnan(v)]
                sim0 = min(known) if len(known) == len(sysids) else None
                start_sim_wall = now
            if prog.all_complete:
                print(prog.line(now - start_sim_wall, sim0), flush=True)
                print(f"{PROG}: mission complete on vehicles {', '.join(map(str, sysids))}", flush=True)
                return 0
            if now >= next_print:
                next_print = now + 1.0
                print(prog.line(now - start_sim_wall, sim0), flush=True)
            if now - start > a.max:
                late = [s for s, c in prog.complete.items() if not c]
                print(f"{PROG}: vehicles {', '.join(map(str, late))}: mission not complete after {a.max:g} s",
                      file=sys.stderr)
                return 1


def _log(a: argparse.Namespace) -> int:
    from gcs.logger import FleetLogger
    try:
        logger = FleetLogger(a.out, a.listen_host, a.listen_port, signing_key=_key(a),
                             heartbeat=not a.no_heartbeat)
    except OSError as err:
        raise ConfigError(f"--listen-port {a.listen_port}: cannot listen on {a.listen_host} ({err.strerror})") from None
    print(f"{PROG}: logging UDP {a.listen_host}:{a.listen_port} -> {a.out}", file=sys.stderr, flush=True)
    try:
        logger.run(a.duration)
    except KeyboardInterrupt:
        pass
    finally:
        counts = ", ".join(f"vehicle {s}: {v.writer.records} records" for s, v in sorted(logger.vehicles.items()))
        logger.close()
        print(f"{PROG}: log closed ({counts or 'no vehicle heard'}; {logger.bad_frames} bad frames)",
              file=sys.stderr, flush=True)
    return 0


def _report_cmd(a: argparse.Namespace) -> int:
    from gcs.report import format_report, vehicle_report
    from gcs.tlog_load import load_vehicle_log
    logs = []
    for p in a.logs:
        if not Path(p).is_file():
            raise ConfigError(f"{p}: no such log file")
        logs.append(load_vehicle_log(p))
    reports = [vehicle_report(log) for log in logs]
    print(format_report(reports))
    if a.json:
        Path(a.json).write_text(json.dumps(reports, indent=1, default=float) + "\n")
    if a.plots:
        try:
            from gcs.report_plots import write_plots
        except ImportError as err:
            raise ConfigError(f"--plots needs matplotlib (pip install 'hexafleet[plot]'): {err}") from None
        for p in write_plots(logs, a.plots):
            print(f"{PROG}: wrote {p}")
    return 0


def run(argv: list[str] | None) -> int:
    a = parser().parse_args(argv)
    if a.command == "log":
        return _log(a)
    if a.command == "report":
        return _report_cmd(a)
    sysids = _vehicles(a)
    if a.command in ("upload", "download", "clear"):
        return _missions(a, sysids, a.command)
    if a.command in _COMMANDS:
        return _command(a, sysids)
    if a.command == "params":
        return _params(a, sysids)
    if a.command == "wait":
        return _wait(a, sysids)
    return _status(a, sysids)


def main(argv: list[str] | None = None) -> int:
    """Exit codes: contracts/cli_main.py (module docstring: what 1 and 2 mean here)."""
    return run_main(PROG, run, argv)


if __name__ == "__main__":
    sys.exit(main())
