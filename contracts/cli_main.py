"""The one ``main()`` of every hexafleet command line: hexa-sim, hexa-autopilot, hexa-gcs, hexa-fleet.

Exit codes (the same for every command; ``docs/cli.md``):

    0    ok: the command did what it was asked
    1    the run failed: a vehicle timed out, rejected a request, diverged, was lost or faulted,
         a process died; one line on stderr per failure, naming it
    2    a user error: a bad argument, file, key or value (``ConfigError``; argparse's own code
         for bad arguments); one line on stderr naming what was typed, no traceback
    130  interrupted: Ctrl-C, or SIGTERM where the command turns it into an interrupt

``run_main(prog, run, argv)`` calls ``run(argv)`` and maps what it raises onto these codes;
``ArgumentParser`` is argparse's parser with a one-line error (``prog: message``, exit 2) in
place of the usage dump.
"""
from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import threading
from collections.abc import Callable, Sequence

from contracts.config_error import ConfigError
from contracts.suggest import did_you_mean

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_USER_ERROR = 2
EXIT_INTERRUPTED = 130


class RunFailure(RuntimeError):
    """The run failed (exit 1); the message is one line naming what failed."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with a one-line error in place of the usage dump: ``ConfigError`` with the
    message, the subcommand it belongs to and where the help is (``params get: the following
    arguments are required: name (see hexa-gcs params get --help)``); ``run_main`` puts the
    command's name in front."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sub = " ".join(self.prog.split()[1:])
        raise ConfigError(f"{sub + ': ' if sub else ''}{message}{_nearest_choice(message)} (see {self.prog} --help)")


def _nearest_choice(message: str) -> str:
    """`` (did you mean X?)`` for argparse's "invalid choice: 'Y' (choose from 'X', ...)"."""
    m = re.search(r"invalid choice: '([^']*)' \(choose from (.*)\)", message)
    if m is None:
        return ""
    return did_you_mean(m.group(1), re.findall(r"'([^']*)'", m.group(2)))


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt


def _line(prog: str, err: BaseException) -> str:
    if isinstance(err, OSError) and err.strerror:
        text = err.strerror + (f": {err.filename}" if err.filename else "")
    else:
        text = str(err) or type(err).__name__
    text = " ".join(text.split("\n"))
    return text if text.startswith(f"{prog}:") else f"{prog}: {text}"


def run_main(prog: str, run: Callable[[Sequence[str] | None], int | None], argv: Sequence[str] | None = None, *,
             failures: tuple[type[BaseException], ...] = (RunFailure,),
             user_errors: tuple[type[BaseException], ...] = (),
             sigterm: bool = True) -> int:
    """``run(argv)``'s exit code, or the code of what it raised (module docstring):
    ``ConfigError`` and ``user_errors`` 2, ``RunFailure`` and ``failures`` 1, KeyboardInterrupt
    130, each with one line ``prog: message`` on stderr. ``sigterm``: SIGTERM raises
    KeyboardInterrupt (so ``finally`` blocks close records and sockets) instead of killing."""
    if sigterm and threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    try:
        code = run(argv)
        return EXIT_OK if code is None else int(code)
    except (ConfigError, *user_errors) as err:
        print(_line(prog, err), file=sys.stderr, flush=True)
        return EXIT_USER_ERROR
    except (RunFailure, *failures) as err:
        print(_line(prog, err), file=sys.stderr, flush=True)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout piped into e.g. head: not an error of the run
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_OK
