"""Free-port helpers for tests and benches (thin shell; binds and releases sockets)."""
from __future__ import annotations

import os
import socket

from contracts.config_error import ConfigError


def ports_free(host: str, base_port: int, n: int, kind: int = socket.SOCK_STREAM) -> bool:
    """True when ports base_port .. base_port + n - 1 of ``kind`` (SOCK_STREAM: TCP, SOCK_DGRAM:
    UDP) can all be bound on ``host`` now."""
    socks = []
    try:
        for port in range(base_port, base_port + n):
            s = socket.socket(socket.AF_INET, kind)
            socks.append(s)
            s.bind((host, port))
        return True
    except OSError:
        return False
    finally:
        for s in socks:
            s.close()


def free_base_port(n: int, host: str = "127.0.0.1", start: int = 20000, stop: int = 60000,
                   kind: int = socket.SOCK_STREAM, taken: set[int] | None = None) -> int:
    """A base port with n consecutive free ports of ``kind`` (searched from a pid-dependent offset
    so parallel test processes rarely collide; the ports are free *now*, not reserved). ``taken``:
    ports already handed out by the caller, skipped, and the block found is added to it."""
    span = stop - start - n
    offset = (os.getpid() * 97) % span
    for k in range(0, span, max(n, 1)):
        base = start + (offset + k) % span
        block = range(base, base + n)
        if taken is not None and any(q in taken for q in block):
            continue
        if ports_free(host, base, n, kind):
            if taken is not None:
                taken.update(block)
            return base
    raise ConfigError(f"no {n} consecutive free ports on {host} in {start}..{stop}")
