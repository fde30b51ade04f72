"""`hexa-fleet up` paces sim time to wall time by default, as PX4 SITL: a person at a
ground station sees real motion and an idle fleet leaves the cores free; `--speed 3` paces three
times faster. Measured from the vehicles' own telemetry stamps (sim time) against the wall clock
over a few seconds, and the fleet's CPU time from /proc. The bounds are one-sided where a loaded
machine can only slow a run down (the pace is a ceiling); the lower bounds are loose."""
from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from fleet_harness import bin_path, descendants, make_fleet, run, up  # noqa: E402

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

TICK_S = os.sysconf("SC_CLK_TCK")


def _cpu_s(pids) -> float:
    total = 0
    for p in pids:
        try:
            fields = Path(f"/proc/{p}/stat").read_text().rsplit(") ", 1)[1].split()
        except (OSError, IndexError):
            continue
        total += int(fields[11]) + int(fields[12])   # utime + stime
    return total / TICK_S


def _pace(f, launcher: int, window_s: float = 4.0) -> tuple[float, float]:
    """(sim seconds per wall second, fleet CPU cores used) over ``window_s`` of wall time."""
    obs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{f['api_remote']}", source_system=202)
    try:
        pids = [launcher, *descendants(launcher)]

        def stamp() -> tuple[float, float]:
            """(wall, sim) of the newest ATTITUDE: what queued in the socket meanwhile is skipped."""
            newest = None
            while (m := obs.recv_match(type="ATTITUDE", blocking=False)) is not None:
                if m.get_srcSystem() == 1:
                    newest = m
            deadline = time.monotonic() + 10
            while newest is None and time.monotonic() < deadline:
                m = obs.recv_match(type="ATTITUDE", blocking=True, timeout=1)
                if m is not None and m.get_srcSystem() == 1:
                    newest = m
            if newest is None:
                pytest.fail("no ATTITUDE from vehicle 1")
            return time.monotonic(), newest.time_boot_ms / 1000.0

        w0, s0 = stamp()
        c0 = _cpu_s(pids)
        time.sleep(window_s)   # the quantity measured is a rate over wall time
        w1, s1 = stamp()
        c1 = _cpu_s(pids)
        return (s1 - s0) / (w1 - w0), (c1 - c0) / (w1 - w0)
    finally:
        obs.close()


@pytest.mark.parametrize("speed, factor", [(None, 1.0), ("3", 3.0)])
def test_up_paces_sim_time_to_wall_time(tmp_path, speed, factor):
    def one(d):   # UAV1 alone: pacing is the simulator's, one vehicle shows it
        d["vehicles"] = d["vehicles"][:1]
        d["graph"] = {"leader_gains": [1], "adjacency": [[0.0]]}
    f = make_fleet(tmp_path, "fleet_flight.yaml", "paper_helix_fleet.yaml", 3.0, n=1, edit=one)
    launcher = up(f, speed=speed)
    try:
        rate, cores = _pace(f, launcher)
        assert rate <= 1.12 * factor, f"sim ran at {rate:.2f}x wall time, paced to {factor}x"
        assert rate >= 0.1 * factor, f"sim ran at only {rate:.2f}x wall time, paced to {factor}x"  # loaded box
        if speed is None:
            assert cores < 0.8, f"an idle vehicle at real time used {cores:.2f} cores"
    finally:
        run(bin_path("hexa-fleet"), "down", str(f["run"]), check=False)
