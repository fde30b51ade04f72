"""The autopilot fork server (zygote): imports the autopilot stack once per fleet launch and forks
each vehicle's ``hexa-autopilot`` process from that warm image.

    python -m autopilot.fork_server [title-room=...]   (started by the fleet launcher; requests on stdin)

Why: every autopilot process imports the same modules and loads the same compiled (numba)
code; done N times over on a shared machine that is N times the start-up CPU and N private
copies of the same pages. Here it is done once: the server imports every module of the
``autopilot`` package (``zenoh`` included: importing it starts no thread; its runtime starts
when a session opens, which each vehicle does itself after the fork), calls every warm-up
entry point (below), runs ``gc.collect(); gc.freeze()`` (the inherited heap is left out of the
children's collections, so their pages stay shared), and then forks one vehicle per request
before that vehicle has opened any socket or Zenoh session.

Warm-up entry points, called once in the server before any fork:
  * ``warm_up()`` of any module of the ``autopilot`` package that defines one (a module with
    compiled code compiles or loads it there, e.g. by calling its kernels once on small
    arguments), and every name in ``WARM_UP`` ("module:function");
  * every numba dispatcher found in those modules gets the signatures already in its on-disk
    cache loaded (``Dispatcher.compile(sig)`` of each cached signature), so a warm cache is read
    once, not once per vehicle.

Protocol (one JSON object per line): the server writes ``{"ready": ...}`` on its stdout when it
is warm; each request on its stdin ``{"argv": [...], "title": [...], "log": PATH, "parent": PID}``
is answered with ``{"pid": P}`` or ``{"error": "..."}``; end of input ends the server (exit 0).
Its stderr is its log. Each vehicle is forked twice over (server -> short-lived intermediate ->
vehicle): the intermediate exits at once, so the vehicle is re-parented to the requesting
launcher ``parent``, which must be a child subreaper (Linux ``PR_SET_CHILD_SUBREAPER``). The
vehicle is then the launcher's own child: it waits for it, signals it and reads its exit status
like any child it started itself. In the vehicle: stdin from /dev/null, stdout and stderr to
``log``, default signal dispositions and an empty signal mask, ``PR_SET_PDEATHSIG = SIGTERM``
towards the launcher, ``/proc/PID/cmdline`` rewritten to ``title`` (the command line it would
have had), ``sys.argv`` as under ``python -m autopilot.cli``, and then exactly
``autopilot.cli.main(argv)`` — the code path of ``hexa-autopilot``; its return is the exit status.
"""
from __future__ import annotations

import ctypes
import gc
import importlib
import json
import os
import pkgutil
import select
import signal
import sys
import time

#: extra warm-up entry points, "module:function", each called once with no arguments
WARM_UP: tuple[str, ...] = ()

_PR_SET_PDEATHSIG = 1
_REPARENT_TIMEOUT_S = 10.0


def _libc():
    return ctypes.CDLL(None, use_errno=True)


def _note(text: str) -> None:
    print(f"hexa-autopilot fork server: {text}", file=sys.stderr, flush=True)


def import_stack() -> list[str]:
    """Import every module of the ``autopilot`` package; returns the names imported. A module
    that fails to import is named in the log and left to the vehicles (which import what they
    use, and fail there as they would without the server)."""
    import autopilot
    names = []
    for info in pkgutil.walk_packages(autopilot.__path__, "autopilot.", onerror=lambda name: None):
        if info.name in ("autopilot.fork_server", "autopilot.__main__"):
            continue
        try:
            importlib.import_module(info.name)
        except Exception as err:  # noqa: BLE001 - not preloaded; the vehicle meets it itself
            _note(f"not preloaded: {info.name}: {type(err).__name__}: {err}")
            continue
        names.append(info.name)
    return names


def _cached_signatures(dispatcher) -> list:
    """Signatures in a numba dispatcher's on-disk cache index (empty when none or unreadable)."""
    cache = getattr(dispatcher, "_cache", None)
    cache_file = getattr(cache, "_cache_file", None)
    if cache_file is None:
        return []
    try:
        index = cache_file._load_index()
    except Exception:  # noqa: BLE001 - best effort: a missing or foreign index warms nothing
        return []
    return [key[0] for key in index]


def warm_up(modules: list[str]) -> list[str]:
    """Call every warm-up entry point and load every cached compiled signature; returns what ran."""
    done = []
    entry = [f"{m}:warm_up" for m in modules if callable(getattr(sys.modules[m], "warm_up", None))]
    for spec in (*entry, *WARM_UP):
        mod, _, fn = spec.partition(":")
        try:
            getattr(importlib.import_module(mod), fn)()
        except Exception as err:  # noqa: BLE001 - not warmed; the vehicle compiles on first use
            _note(f"warm-up {spec} failed: {type(err).__name__}: {err}")
            continue
        done.append(spec)
    numba = sys.modules.get("numba")
    if numba is not None:
        from numba.core.registry import CPUDispatcher
        seen = set()
        for m in modules:
            for name, obj in vars(sys.modules[m]).items():
                if isinstance(obj, CPUDispatcher) and id(obj) not in seen:
                    seen.add(id(obj))
                    for sig in _cached_signatures(obj):
                        try:
                            obj.compile(sig)
                        except Exception:  # noqa: BLE001 - a stale entry: the vehicle compiles on use
                            continue
                        done.append(f"{m}:{name}{sig}")
    return done


def set_cmdline(argv: list[str]) -> None:
    """Rewrite this process's /proc/PID/cmdline to ``argv`` within the original argument area
    (Linux: its bounds are fields 48-49 of /proc/self/stat; CPython keeps its own copy of argv).
    Truncated to fit; the rest of the area is zeroed (the kernel then shows the whole area)."""
    try:
        text = open("/proc/self/stat").read()
        fields = text[text.rindex(")") + 2:].split()
        start, end = int(fields[45]), int(fields[46])
    except (OSError, ValueError, IndexError):
        return
    room = end - start
    if room <= 1:
        return
    data = b"\0".join(a.encode(errors="replace") for a in argv)[:room - 1]
    ctypes.memmove(start, data.ljust(room, b"\0"), room)


def _reply(out_fd: int, obj: dict) -> None:
    os.write(out_fd, (json.dumps(obj) + "\n").encode())


def _lines(in_fd: int):
    buf = b""
    while True:
        while b"\n" not in buf:
            chunk = os.read(in_fd, 65536)
            if not chunk:
                return
            buf += chunk
        line, buf = buf.split(b"\n", 1)
        if line.strip():
            yield json.loads(line)


def serve(in_fd: int, out_fd: int) -> dict | None:
    """Answer spawn requests until end of input (returns None in the server); returns the
    request in the forked vehicle, which carries on as that vehicle."""
    for req in _lines(in_fd):
        try:
            log_fd = os.open(req["log"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        except OSError as err:
            _reply(out_fd, {"error": f"{req['log']}: {err.strerror or err}"})
            continue
        r, w = os.pipe()
        sys.stdout.flush()
        sys.stderr.flush()
        first = os.fork()
        if first == 0:  # the intermediate: fork the vehicle, say its pid, exit (it is re-parented)
            try:
                os.close(r)
                vehicle = os.fork()
                if vehicle == 0:
                    os.close(w)
                    req["_log_fd"] = log_fd
                    req["_io"] = (in_fd, out_fd)
                    return req
                os.write(w, str(vehicle).encode())
            except BaseException:  # noqa: BLE001 - never run the server's code in a fork
                os._exit(1)
            os._exit(0)
        os.close(w)
        os.close(log_fd)
        os.waitpid(first, 0)  # once reaped, the vehicle has been re-parented
        pid = b""
        while chunk := os.read(r, 64):
            pid += chunk
        os.close(r)
        _reply(out_fd, {"pid": int(pid)} if pid else {"error": "the intermediate fork failed"})
        if pid:
            _note(f"forked pid {int(pid)}: {' '.join(req['argv'][:2])}")
    return None


def become_vehicle(req: dict) -> int:
    """In the forked vehicle: its own stdio, signals, parent-death signal and title, then the
    hexa-autopilot code path; returns its exit status."""
    for fd in req["_io"]:
        os.close(fd)
    log_fd = req["_log_fd"]
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.dup2(log_fd, 1)
    os.dup2(log_fd, 2)
    os.close(null)
    os.close(log_fd)
    for sig in (signal.SIGTERM, signal.SIGCHLD, signal.SIGHUP, signal.SIGQUIT, signal.SIGUSR1, signal.SIGUSR2):
        signal.signal(sig, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.pthread_sigmask(signal.SIG_SETMASK, set())
    parent = int(req["parent"])
    deadline = time.monotonic() + _REPARENT_TIMEOUT_S
    while os.getppid() != parent:  # the intermediate is exiting
        if time.monotonic() > deadline:
            print(f"hexa-autopilot: fork server: not re-parented to the launcher (pid {parent}); is it a "
                  f"child subreaper?", file=sys.stderr, flush=True)
            return 1
        time.sleep(0.001)
    _libc().prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    if os.getppid() != parent:  # the launcher died before the death signal was armed
        return 1
    set_cmdline(req.get("title") or [])
    import autopilot.cli as cli
    sys.argv = [cli.__file__, *req["argv"]]
    return cli.main(req["argv"])


#: length of the placeholder argument the launcher passes so that the argument area (the room
#: for each vehicle's command line, see set_cmdline) holds a long autopilot command line
TITLE_ROOM = 4096


def main() -> int:
    set_cmdline([a for a in sys.orig_argv if not a.startswith("title-room=")])  # drop the placeholder
    # stdout is the reply pipe: keep it for replies only, and send anything printed to the log
    out_fd = os.dup(1)
    in_fd = os.dup(0)
    os.dup2(2, 1)
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    try:
        t0 = time.monotonic()
        modules = import_stack()
        t1 = time.monotonic()
        warmed = warm_up(modules)
        gc.collect()
        gc.freeze()
        t2 = time.monotonic()
        _note(f"pid {os.getpid()}: {len(modules)} modules imported in {t1 - t0:.2f} s, {len(warmed)} warm-up entries in "
              f"{t2 - t1:.2f} s")
        _reply(out_fd, {"ready": True, "pid": os.getpid(), "modules": len(modules), "warmed": warmed})
        req = serve(in_fd, out_fd)
    except KeyboardInterrupt:
        return 130
    if req is None:
        return 0
    return become_vehicle(req)


def wait_line(fd: int, buf: bytearray, timeout_s: float) -> dict | None:
    """Read one JSON line from ``fd`` within ``timeout_s`` (the launcher's side of the
    protocol; ``buf`` keeps what follows it). None on timeout or end of file."""
    deadline = time.monotonic() + timeout_s
    while b"\n" not in buf:
        left = deadline - time.monotonic()
        if left <= 0 or not select.select([fd], [], [], left)[0]:
            return None
        chunk = os.read(fd, 65536)
        if not chunk:
            return None
        buf += chunk
    i = buf.index(b"\n")
    line = bytes(buf[:i])
    del buf[:i + 1]
    return json.loads(line)


if __name__ == "__main__":
    sys.exit(main())
