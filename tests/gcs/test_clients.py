"""Command and parameter clients against the vehicle's own sans-I/O servers, through real
MAVLink 2 framing; retries, timeouts and rejections checked against hand-computed times."""
from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ground"))
from ground_wire import wire  # noqa: E402

from autopilot.ground.command_protocol import CommandServer, VehicleStatus  # noqa: E402
from autopilot.ground.param_protocol import ParamEntry, ParamServer  # noqa: E402
from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from contracts.ground.modes import FlightMode  # noqa: E402
from gcs.command_client import COMMAND_TIMEOUT_S, MAX_RETRIES, CommandClient  # noqa: E402
from gcs.mission_client import GCS_COMPID, GCS_SYSID  # noqa: E402
from gcs.param_client import ParamClient  # noqa: E402

STATUS = VehicleStatus(armed=False, landed=True, mode=FlightMode.READY, mission_items=0)


def _to_vehicle(msgs):
    return [wire(m, GCS_SYSID, GCS_COMPID) for m in msgs]


def _to_gcs(msgs, sysid=2):
    return [wire(m, sysid, 1) for m in msgs]


def test_arm_denied_carries_the_statustext_reason():
    server = CommandServer(2, 1, arm_check=lambda: "no mission loaded")
    client = CommandClient(2)
    out = client.start(M.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,), 0.0).messages
    assert out[0].param1 == 1.0 and math.isnan(out[0].param2) and out[0].confirmation == 0
    for m in _to_vehicle(out):
        for r in _to_gcs(server.handle(m, 0.0, STATUS).messages):
            client.handle(r, 0.01)
    assert client.result is not None and not client.result.ok
    assert client.result.result_name == "MAV_RESULT_DENIED"
    assert client.result.reason == "Arming denied: no mission loaded"


def test_lost_acks_retry_with_confirmation_and_the_vehicle_runs_it_once():
    events = []
    server = CommandServer(2, 1, arm_check=lambda: None)
    client = CommandClient(2)
    sent = list(client.start(M.MAV_CMD_COMPONENT_ARM_DISARM, (1.0,), 0.0).messages)
    t, n = 0.0, 0
    acks_to_drop = 2
    while client.result is None:
        for m in _to_vehicle(sent):
            step = server.handle(m, t, STATUS)
            events += step.events
            replies = _to_gcs(step.messages)
            if acks_to_drop:
                acks_to_drop -= 1          # the link loses this answer
                continue
            for r in replies:
                client.handle(r, t)
        n += 1
        t = n * 0.05
        sent = list(client.tick(t).messages)
    assert client.result.ok and client.result.result_name == "MAV_RESULT_ACCEPTED"
    assert len(events) == 1                   # executed once despite three sends
    # two re-sends, each after COMMAND_TIMEOUT_S: the answer arrived at about 2 * 0.5 s
    assert 2 * COMMAND_TIMEOUT_S <= t < 2 * COMMAND_TIMEOUT_S + 0.11


def test_silent_vehicle_times_out_after_max_retries():
    client = CommandClient(3)
    client.start(M.MAV_CMD_NAV_LAND, (), 0.0)
    confirmations, t = [], 0.0
    while client.result is None:
        t = round(t + 0.01, 2)
        for m in client.tick(t).messages:
            confirmations.append(m.confirmation)
    assert confirmations == list(range(1, MAX_RETRIES + 1))
    assert client.result.result_name == "TIMEOUT"
    assert abs(t - (MAX_RETRIES + 1) * COMMAND_TIMEOUT_S) < 0.011


def test_in_progress_is_not_the_end():
    client = CommandClient(2)
    client.start(M.MAV_CMD_NAV_TAKEOFF, (), 0.0)
    client.handle(wire(M.MAVLink_command_ack_message(22, M.MAV_RESULT_IN_PROGRESS, 0, 0, GCS_SYSID, GCS_COMPID), 2, 1), 0.4)
    assert client.result is None and not client.tick(0.8).messages       # deadline moved to 0.9
    client.handle(wire(M.MAVLink_command_ack_message(22, M.MAV_RESULT_ACCEPTED, 0, 0, GCS_SYSID, GCS_COMPID), 2, 1), 0.85)
    assert client.result.ok
    # an ACK for another command or another GCS is ignored
    client.start(M.MAV_CMD_NAV_LAND, (), 1.0)
    client.handle(wire(M.MAVLink_command_ack_message(22, M.MAV_RESULT_DENIED, 0, 0, GCS_SYSID, GCS_COMPID), 2, 1), 1.1)
    client.handle(wire(M.MAVLink_command_ack_message(21, M.MAV_RESULT_DENIED, 0, 0, GCS_SYSID, 99), 2, 1), 1.1)
    assert client.result is None


def _table():
    vals = {"KP_X": 1.5, "KP_Y": 2.0, "EPS": 0.2}
    bounds = {"KP_X": (0.0, 10.0), "KP_Y": (0.0, 10.0), "EPS": (0.01, 1.0)}

    def entries():
        return [ParamEntry(n, vals[n], *bounds[n]) for n in vals]

    def setter(name, value):
        vals[name] = value
        return None

    return ParamServer(2, entries, setter), vals


def _exchange(server, client, first, t0=0.0, drop=None, t_end=10.0):
    """Run until the client has a result; ``drop(k)`` True loses the k-th vehicle reply."""
    pending, t, k, n = list(first.messages), t0, 0, 0
    while client.result is None and t < t_end:
        for m in _to_vehicle(pending):
            for r in _to_gcs(server.handle(m, t).messages):
                k += 1
                if drop is None or not drop(k):
                    client.handle(r, t)
        n += 1
        t = t0 + n * 0.05
        pending = list(client.tick(t).messages)
    return client.result


def test_param_set_get_and_rejected_set_keeps_the_old_value():
    server, vals = _table()
    c = ParamClient(2)
    r = _exchange(server, c, c.start_set("KP_X", 3.25, 0.0))
    assert r.ok and r.values == (("KP_X", 3.25),) and vals["KP_X"] == 3.25
    r = _exchange(server, c, c.start_get("KP_Y", 0.0))
    assert r.ok and r.values == (("KP_Y", 2.0),)
    r = _exchange(server, c, c.start_set("EPS", 5.0, 0.0))
    assert not r.ok and r.result_name == "REJECTED" and vals["EPS"] == 0.2
    assert r.values == (("EPS", float(np.float32(0.2))),)
    assert "outside [0.01, 1]" in r.reason
    r = _exchange(server, c, c.start_set("NOPE", 1.0, 0.0))
    assert not r.ok and r.result_name == "REJECTED" and "unknown parameter 'NOPE'" in r.reason


def test_param_list_recovers_lost_values_by_index():
    server, _ = _table()
    c = ParamClient(2)
    rng = np.random.default_rng(7)
    r = _exchange(server, c, c.start_list(0.0), drop=lambda k: rng.random() < 0.5)
    assert r.ok
    assert [n for n, _ in r.values] == ["KP_X", "KP_Y", "EPS"]
    assert r.values[0][1] == 1.5 and r.values[2][1] == float(np.float32(0.2))


def test_param_get_silent_vehicle_times_out():
    c = ParamClient(4)
    c.start_get("KP_X", 0.0)
    t, n = 0.0, 0
    while c.result is None:
        n += 1
        t = n * 0.05
        c.tick(t)
    assert c.result.result_name == "TIMEOUT" and "'KP_X'" in c.result.reason
    assert 3.0 - 1e-9 <= t <= 3.1                    # 6 waits of 0.5 s on a 0.05 s tick grid
