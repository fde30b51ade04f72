"""Free-port helpers for tests and benches (thin shell; binds and releases sockets)."""
from __future__ import annotations

import os
import socket

from contracts.config_error import ConfigError


def ports_free(host: str, base_port: int, n: int) -> bool:
    """True when TCP ports base_port .. base_port + n - 1 can all be bound on ``host`` now."""
    socks = []
    try:
        for port in range(base_port, base_port + n):
            s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            socks.append(s)
            s.bind((host, port))
        return True
    except OSError:
        return False
    finally:
        for s in socks:
            s.close()


def free_base_port(n: int, host: str = "127.0.0.1", start: int = 20000, stop: int = 60000) -> int:
    """A base port with n consecutive free TCP ports (searched from a pid-dependent offset so
    parallel test processes rarely collide; the ports are free *now*, not reserved)."""
    span = stop - start - n
    offset = (os.getpid() * 97) % span
    for k in range(0, span, max(n, 1)):
        base = start + (offset + k) % span
        if ports_free(host, base, n):
            return base
    raise ConfigError(f"no {n} consecutive free TCP ports on {host} in {start}..{stop}")
