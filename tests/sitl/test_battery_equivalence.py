"""SITL and in-process give the same battery state (contracts/LOCKSTEP.md "Battery").

The in-process runner flies missions/scenarios/flight_helix.yaml (rigid hexa_2kg, 2 ms exchanges, wind and
noise; vehicle 2 given a small, partly charged pack) and records, per exchange, each vehicle's
latest BatteryState. A real hexa-sim process then runs the same scenario and seed with four
lockstep clients that answer every tick with the actuators the in-process controllers sent at
that exchange: its plant and packs integrate the same commands, and what the clients decode off
the socket (``tick.battery``, the autopilot's fast path) must equal the in-process states
exactly — integer fields on the wire, so "to encoding precision" is equality.
"""
from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import yaml

from autopilot.lockstep_client import LinkClosed, LockstepClient
from contracts.mission_file import load_mission
from contracts.scenario import load_scenario
from fleet.in_process import run_strategy
from sitl_harness import PY, Proc, free_port_block, wait_for

REPO = Path(__file__).resolve().parents[2]
DURATION_S = 0.6


def _scenario(tmp_path: Path) -> Path:
    d = yaml.safe_load((REPO / "missions" / "scenarios" / "flight_helix.yaml").read_text())
    d["mission"] = str(REPO / "missions" / "scenarios" / d["mission"])
    d["vehicles"][1]["battery"] = {"capacity_mah": 300, "initial_soc": 0.6}
    path = tmp_path / "flight_helix_battery.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


class _Replay(threading.Thread):
    """A lockstep client answering tick k with the in-process actuators of exchange k."""

    def __init__(self, i: int, base: int, acts: np.ndarray) -> None:
        super().__init__(daemon=True)
        self.client = LockstepClient(i, base_port=base, connect_timeout_s=20.0, recv_timeout_s=20.0)
        self.i, self.acts = i, acts
        self.battery: list = []
        self.error: str | None = None

    def run(self) -> None:
        try:
            self.client.connect()
            while True:
                tick = self.client.recv_vehicle()
                k = len(self.battery)
                self.battery.append(tick.battery)
                self.client.send_actuators(tick.time_us, tuple(float(x) for x in self.acts[k, self.i]))
        except LinkClosed:
            pass
        except Exception as err:  # noqa: BLE001 - reported by the test
            self.error = repr(err)
        finally:
            self.client.close()


def test_sitl_battery_states_equal_in_process(tmp_path):
    path = _scenario(tmp_path)
    sc = load_scenario(path)
    K = sc.fleet.exchange_steps
    report, h = run_strategy(sc, load_mission(sc.mission_path), "relative", DURATION_S)
    assert report["diverged_at_s"] is None and K == 2
    n_x = round(DURATION_S / (K * sc.fleet.dt_s))
    assert len(h.battery) == n_x and h.n_ticks == n_x * K
    acts = h.actuators[::K]                                   # the answers, one per exchange (float32 values)

    base = free_port_block(sc.fleet.n_vehicles)
    sim = Proc([PY, "-m", "simulator.cli", "--scenario", str(path), "--duration", repr(DURATION_S),
                "--base-port", str(base)], tmp_path / "sim.log")
    try:
        wait_for(lambda: "ready" in sim.text or sim.proc.poll() is not None, 30, "hexa-sim ready line")
        clients = [_Replay(i, base, acts) for i in range(sc.fleet.n_vehicles)]
        for c in clients:
            c.start()
        assert sim.wait(60) == 0, sim.text
        for c in clients:
            c.join(10)
    finally:
        sim.close()
    assert "anomalies: none" in sim.text, sim.text
    for c in clients:
        assert c.error is None, c.error
        assert len(c.battery) == n_x
        for k in range(n_x):
            assert c.battery[k] == h.battery[k][c.i], (c.i, k, c.battery[k], h.battery[k][c.i])
    # not vacuous: the packs were drawn, the small partly charged one shows it, the frames moved on
    last = h.battery[-1]
    assert {b.time_us for b in last} == {500_000} and len({s[0] for s in h.battery}) == 6
    assert all(b.current_a > 10.0 and b.consumed_mah >= 2 for b in last)
    assert last[0].remaining_frac == 1.0 and last[1].remaining_frac == 0.59 and last[1].voltage_v < last[0].voltage_v
