"""LockstepClient's bounds on a real loopback socket: a simulator that announces itself and
then goes silent ends recv with one line after recv_timeout_s (the kernel's SO_RCVTIMEO on a
blocking socket), not a hang; a simulator that closes gives LinkClosed."""
from __future__ import annotations

import socket
import threading
import time

import pytest

from autopilot.lockstep_client import LinkClosed, LockstepClient, LockstepClientError
from contracts.lockstep_codec import announcement_frames


def _silent_simulator(close_after_announce: bool, announcement: bytes | None = None):
    lis = socket.socket()
    lis.bind(("127.0.0.1", 0))
    lis.listen(1)
    held = []

    def serve():
        conn, _ = lis.accept()
        conn.recv(1024)  # the client's HEARTBEAT (unread data would turn the close into a reset)
        conn.sendall(announcement or announcement_frames(1, "channel", 1000, 3000, 1))
        if close_after_announce:
            conn.close()
        else:
            held.append(conn)  # open and silent

    t = threading.Thread(target=serve, daemon=True)
    t.start()
    return lis, held, t


def _teardown(client, lis, held, t) -> None:
    client.close()
    t.join(5)
    for c in held:
        c.close()
    lis.close()


@pytest.mark.parametrize("bound_s", [0.3, 1.25])
def test_silent_simulator_ends_recv_after_the_bound(bound_s):
    lis, held, t = _silent_simulator(close_after_announce=False)
    client = LockstepClient(0, base_port=lis.getsockname()[1], connect_timeout_s=5.0, recv_timeout_s=bound_s)
    try:
        ann = client.connect()
        assert (ann.actuator_mode, ann.dt_us, ann.exchange_us, ann.exchange_steps, ann.n_vehicles, ann.sensor_feed) == \
            ("channel", 1000, 3000, 3, 1, "state")
        t0 = time.monotonic()
        with pytest.raises(LockstepClientError, match=f"no data from the simulator for {bound_s} s"):
            client.recv_vehicle()
        took = time.monotonic() - t0
        assert bound_s * 0.9 <= took < bound_s + 1.0, took
    finally:
        _teardown(client, lis, held, t)


def test_simulator_closing_the_link_is_link_closed():
    lis, held, t = _silent_simulator(close_after_announce=True)
    client = LockstepClient(0, base_port=lis.getsockname()[1], connect_timeout_s=5.0, recv_timeout_s=5.0)
    try:
        client.connect()
        with pytest.raises(LinkClosed):
            client.recv_vehicle()
    finally:
        client.close()
        t.join(5)
        lis.close()


def _named(seq: int, name: str, value: int) -> bytes:
    from contracts.lockstep_codec import SIM_COMPID, named_value_int_frame
    return named_value_int_frame(seq, 1, SIM_COMPID, name, value)


@pytest.mark.parametrize("values, message", [
    ((("LS_VER", 1),), "lockstep protocol 1, this autopilot 4"),
    ((("LS_VER", 3),), "lockstep protocol 3, this autopilot 4: run matching versions"),
    ((("LS_VER", 4), ("ACT_MODE", 1), ("PHYS_DT_US", 1000), ("XCHG_DT_US", 2500), ("N_VEH", 1), ("BAT_PER_US", 0),
      ("SENS_FEED", 0)),
     "2500 us is not a whole multiple of the physics step 1000 us"),
    ((("LS_VER", 4), ("ACT_MODE", 0), ("PHYS_DT_US", 1000), ("XCHG_DT_US", 1000), ("N_VEH", 1), ("BAT_PER_US", 50_000),
      ("SENS_FEED", 0)),
     "announced BAT_PER_US 50000 is neither 0 \\(no battery\\) nor 100000"),
    ((("LS_VER", 4), ("ACT_MODE", 0), ("PHYS_DT_US", 1000), ("XCHG_DT_US", 1000), ("N_VEH", 1), ("BAT_PER_US", 0),
      ("SENS_FEED", 2)),
     "announced SENS_FEED 2 is neither 0 \\(state\\) nor 1 \\(raw\\)"),
])
def test_a_bad_announcement_is_refused_in_one_line(values, message):
    data = b"".join(_named(k + 1, n, v) for k, (n, v) in enumerate(values))
    lis, held, t = _silent_simulator(close_after_announce=False, announcement=data)
    client = LockstepClient(0, base_port=lis.getsockname()[1], connect_timeout_s=5.0, recv_timeout_s=2.0)
    try:
        with pytest.raises(LockstepClientError, match=message):
            client.connect()
    finally:
        _teardown(client, lis, held, t)
