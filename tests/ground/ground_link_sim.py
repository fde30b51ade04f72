"""Test helper: two sans-I/O machines wired through an in-memory MAVLink link.

``LossyLink`` frames every message with real MAVLink 2 (pack/parse), then drops, duplicates
and delays (hence reorders) it, all drawn from a seeded numpy Generator.
"""
from __future__ import annotations

import heapq
import math

import numpy as np

from contracts.ground.dialect import mavlink2


def item_fields(it) -> tuple:
    """Every wire field of a MISSION_ITEM_INT except the target, NaN made comparable."""
    vals = (it.seq, it.frame, it.command, it.current, it.autocontinue, it.param1, it.param2, it.param3,
            it.param4, it.x, it.y, it.z, it.mission_type)
    return tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in vals)


class LossyLink:
    """One direction of a link; ``p_drop``, ``p_dup`` per message, delay uniform in [0, max_delay_s]."""

    def __init__(self, src: tuple[int, int], rng: np.random.Generator | None = None, p_drop: float = 0.0,
                 p_dup: float = 0.0, max_delay_s: float = 0.0) -> None:
        self.tx = mavlink2.MAVLink(None, srcSystem=src[0], srcComponent=src[1])
        self.rx = mavlink2.MAVLink(None)
        self.rng, self.p_drop, self.p_dup, self.max_delay_s = rng, p_drop, p_dup, max_delay_s
        self.queue: list[tuple[float, int, bytes]] = []
        self.sent = 0
        self.dropped = 0

    def send(self, msgs, now_s: float) -> None:
        for m in msgs:
            frame = bytes(m.pack(self.tx))
            copies = 1
            if self.rng is not None:
                if self.rng.random() < self.p_drop:
                    self.dropped += 1
                    copies = 0
                elif self.rng.random() < self.p_dup:
                    copies = 2
            for _ in range(copies):
                delay = self.rng.uniform(0.0, self.max_delay_s) if self.rng is not None else 0.0
                heapq.heappush(self.queue, (now_s + delay, self.sent, frame))
                self.sent += 1

    def due(self, now_s: float):
        out = []
        while self.queue and self.queue[0][0] <= now_s:
            _, _, frame = heapq.heappop(self.queue)
            out.extend(self.rx.parse_buffer(frame) or [])
        return out


def run(vehicle, client, first_step, up: LossyLink, down: LossyLink, dt_s: float = 0.005,
        t_end_s: float = 30.0, t0_s: float = 0.0) -> float:
    """Drive both machines until the client has a result and the link is empty; returns end time."""
    t = t0_s
    up.send(first_step.messages, t)
    while t < t_end_s:
        t = round(t + dt_s, 9)
        for m in up.due(t):
            down.send(vehicle.handle(m, t).messages, t)
        for m in down.due(t):
            up.send(client.handle(m, t).messages, t)
        down.send(vehicle.tick(t).messages, t)
        up.send(client.tick(t).messages, t)
        if client.result is not None and not up.queue and not down.queue and vehicle.state.value == "idle":
            return t
    return t
