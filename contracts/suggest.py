"""The nearest valid names to a name the user typed, for one-line errors (difflib)."""
from __future__ import annotations

import difflib
from collections.abc import Iterable


def close_names(name: str, choices: Iterable[str], n: int = 3) -> list[str]:
    """Up to ``n`` of ``choices`` nearest to ``name``, nearest first; a name that differs only in
    case is the one answer."""
    choices = list(dict.fromkeys(str(c) for c in choices))
    same = [c for c in choices if c.lower() == str(name).lower() and c != name]
    if same:
        return same[:1]
    # difflib.get_close_matches' rule (cutoff 0.6), ties kept in the order of ``choices``
    m = difflib.SequenceMatcher()
    m.set_seq2(str(name).lower())
    scored = []
    for k, c in enumerate(choices):
        m.set_seq1(c.lower())
        if m.real_quick_ratio() >= 0.6 and m.quick_ratio() >= 0.6 and m.ratio() >= 0.6:
            scored.append((-m.ratio(), k, c))
    scored.sort()
    return [c for r, _, c in scored[:n] if r <= scored[0][0] + 0.05]    # only those about as near as the nearest


def did_you_mean(name: str, choices: Iterable[str], n: int = 3) -> str:
    """`` (did you mean A?)`` or `` (did you mean A, B or C?)``; ``""`` when nothing is close."""
    near = close_names(name, choices, n)
    if not near:
        return ""
    text = near[0] if len(near) == 1 else ", ".join(near[:-1]) + " or " + near[-1]
    return f" (did you mean {text}?)"
