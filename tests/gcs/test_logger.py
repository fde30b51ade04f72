"""``hexa-gcs log`` (gcs/logger.py) over real UDP: the .tlog files hold exactly the frames
pymavlink's robust parser decodes from the same datagrams, byte for byte (SETUP_SIGNING's key
zeroed), stamped with the sim time full decoding gives, one wall stamp per record; hostile
datagrams between telemetry are logged and counted; only the frames it acts on are
decoded; a SIGTERM mid-batch leaves no record without its wall stamp."""
from __future__ import annotations

import os
import socket
import time
from collections import defaultdict

import numpy as np

os.environ["MAVLINK20"] = "1"
from contracts.ground.dialect import mavlink2 as M  # noqa: E402
from fuzz_datagrams import datagrams  # noqa: E402
from gcs import logger as logger_mod  # noqa: E402
from gcs.logger import FleetLogger  # noqa: E402
from gcs.tlog import encode_record, read_records, read_wall_us  # noqa: E402
from gcs.tlog_stamps import Stamper  # noqa: E402
from gcs_harness import free_port  # noqa: E402
from test_selective_decode import one_vehicle_second  # noqa: E402


def reference(chunks: list[bytes]) -> tuple[dict[int, list[tuple[int, bytes]]], int]:
    """{sysid: [(stamp, logged frame)]} and the bad-frame count of the logger before the framing
    reader: pymavlink's robust parser, every decoded message logged, stamped from its fields."""
    mav = M.MAVLink(None)
    mav.robust_parsing = True
    stampers: dict[int, Stamper] = defaultdict(Stamper)
    out: dict[int, list] = defaultdict(list)
    bad = 0
    for c in chunks:
        for m in mav.parse_buffer(c) or []:
            kind = m.get_type()
            if kind == "BAD_DATA" or kind.startswith("UNKNOWN"):
                bad += 1
                continue
            s = m.get_srcSystem()
            out[s].append((stampers[s].stamp(m), encode_record(0, bytes(m.get_msgbuf()))[8:]))
    return out, bad


def test_tlogs_hold_what_full_decoding_logged_byte_for_byte_among_hostile_datagrams(tmp_path, monkeypatch):
    rng = np.random.default_rng(11)
    hostile = datagrams(rng, 1, wrong_key=bytes(range(1, 33)))
    chunks = []
    for s in range(3):
        for k, d in enumerate(d for v in (1, 2) for d in one_vehicle_second(v, float(s), s == 2)):
            chunks.append(d)
            if k % 4 == 0:
                chunks.append(next(hostile).data)
    decoded = []
    real_decode = logger_mod.FrameParser.decode
    monkeypatch.setattr(logger_mod.FrameParser, "decode",
                        lambda self, f: decoded.append(f.get_type()) or real_decode(self, f))
    port = free_port()
    log = FleetLogger(tmp_path / "logs", "127.0.0.1", port, heartbeat=False)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        tx.bind(("127.0.0.1", 0))
        for k, c in enumerate(chunks):
            tx.sendto(c, ("127.0.0.1", port))
            if k % 8 == 7:
                log.step(0.0)
        log.step(0.2)
        log.step(0.0)
    finally:
        tx.close()
        log.close()
    want, bad = reference(chunks)
    assert set(log.vehicles) == set(want) and {1, 2} <= set(want)
    for s, recs in want.items():
        path = tmp_path / "logs" / f"vehicle-{s}.tlog"
        assert read_records(path) == recs, s
        assert len(read_wall_us(path)) == len(recs)
    assert log.bad_frames == bad > 0
    n = sum(len(r) for r in want.values())
    assert set(decoded) <= {M.mavlink_map[i].msgname for i in logger_mod.ACTS_ON}
    assert 0 < len(decoded) < 0.05 * n, (len(decoded), n)


def test_a_stop_signal_mid_batch_waits_for_the_batch(tmp_path, monkeypatch):
    """SIGTERM arriving while a batch is handled is delivered after it (the logger holds the stop
    signals for the batch and writes its records before letting them through): every record of
    the batch is written, each with its wall stamp."""
    import signal
    import threading

    port = free_port()
    log = FleetLogger(tmp_path / "logs", "127.0.0.1", port, heartbeat=False)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    got = []
    old = signal.signal(signal.SIGTERM, lambda *a: got.append(log.vehicles[1].writer.records))
    seen = []
    real = FleetLogger._on_frame

    def on_frame(self, v, parser, frame, now_s):
        real(self, v, parser, frame, now_s)
        seen.append(frame)
        if len(seen) == 10:
            signal.pthread_kill(threading.main_thread().ident, signal.SIGTERM)   # to this thread

    monkeypatch.setattr(FleetLogger, "_on_frame", on_frame)
    try:
        tx.bind(("127.0.0.1", 0))
        for f in one_vehicle_second(1, 0.0, False)[:40]:
            tx.sendto(f, ("127.0.0.1", port))
        steps = []               # (frames seen, records written) after each step: one batch each
        deadline = time.monotonic() + 5.0
        while len(seen) < 40 and time.monotonic() < deadline:
            log.step(0.5)
            steps.append((len(seen), log.vehicles[1].writer.records if 1 in log.vehicles else 0))
    finally:
        signal.signal(signal.SIGTERM, old)
        tx.close()
        log.close()
    assert len(seen) == 40, f"{len(seen)} of 40 datagrams handled within 5 s"
    # the signal raised at the 10th frame ran once that frame's whole batch was written
    batch_end = next(r for n, r in steps if n >= 10)
    assert got == [batch_end] and batch_end >= 10, (got, steps)
    path = tmp_path / "logs" / "vehicle-1.tlog"
    assert len(read_records(path)) == len(read_wall_us(path)) == 40


def test_run_steps_at_most_once_per_batch_period(tmp_path, monkeypatch):
    """``run`` receives in batches: steps are BATCH_S apart however soon datagrams arrive."""
    log = FleetLogger(tmp_path / "logs", "127.0.0.1", free_port(), heartbeat=False)
    calls = []
    monkeypatch.setattr(log, "step", lambda timeout_s: calls.append(timeout_s))   # returns at once
    try:
        log.run(0.5)
    finally:
        log.close()
    assert 5 <= len(calls) <= 0.5 / logger_mod.BATCH_S + 2, len(calls)      # a loaded machine sleeps longer
