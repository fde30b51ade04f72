"""The output of one sans-I/O protocol step: messages to send and events for the shell (pure).

Every ground-link machine takes ``(message, now_s)`` (``now_s``: wall time of the link [s],
passed in, never read) and returns a ``Step``. Messages carry their own target_system /
target_component; the shell only writes them to the link. Events tell the shell what to do
(replace a plan, arm, start the mission ...); the machine itself never acts.
"""
from __future__ import annotations

from dataclasses import dataclass

from contracts.ground.dialect import Message, mavlink2

#: STATUSTEXT carries 50 characters per chunk (MAVLink common.xml STATUSTEXT.text).
STATUSTEXT_CHARS = 50


@dataclass(frozen=True)
class Step:
    """Messages to send (in order) and events for the shell (in order)."""

    messages: tuple[Message, ...] = ()
    events: tuple[object, ...] = ()

    def __add__(self, other: "Step") -> "Step":
        return Step(self.messages + other.messages, self.events + other.events)


EMPTY = Step()


def statustext(text: str, severity: int = mavlink2.MAV_SEVERITY_ERROR, text_id: int = 0) -> tuple[Message, ...]:
    """STATUSTEXT message(s) for ``text``; longer than 50 chars -> chunks sharing ``text_id``.

    common.xml: a text longer than one chunk is split with the same non-zero ``id`` and
    increasing ``chunk_seq``; a chunk shorter than 50 chars (or a NUL) ends it. ``text_id`` 0
    with a long text is replaced by 1 so that receivers can reassemble.
    """
    raw = text.encode("ascii", "replace")
    if len(raw) <= STATUSTEXT_CHARS:
        return (mavlink2.MAVLink_statustext_message(severity, raw, text_id, 0),)
    tid = text_id or 1
    chunks = [raw[k:k + STATUSTEXT_CHARS] for k in range(0, len(raw), STATUSTEXT_CHARS)]
    return tuple(mavlink2.MAVLink_statustext_message(severity, c, tid, n) for n, c in enumerate(chunks))
