"""Compare two ``hexa-fleet run --json`` reports field by field, ignoring wall-clock fields.

    .venv/bin/python bench/compare_reports.py BEFORE.json AFTER.json

Exit 0 and prints {"identical": true} if every field except ``wall_s`` (at any depth) is equal
(floats compared exactly); otherwise lists the differing paths and exits 1.
"""
from __future__ import annotations

import json
import sys

IGNORED = {"wall_s"}


def diff(a, b, path: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if k in IGNORED:
                continue
            if k not in a or k not in b:
                out.append(f"{path}/{k}: missing on one side")
            else:
                out += diff(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{path}: lengths {len(a)} != {len(b)}"]
        return [d for i, (x, y) in enumerate(zip(a, b)) for d in diff(x, y, f"{path}[{i}]")]
    return [] if a == b else [f"{path}: {a!r} != {b!r}"]


def main() -> int:
    a, b = (json.load(open(p)) for p in sys.argv[1:3])
    d = diff(a, b)
    print(json.dumps({"identical": not d, "differences": d[:50]}, indent=1))
    return 0 if not d else 1


if __name__ == "__main__":
    sys.exit(main())
