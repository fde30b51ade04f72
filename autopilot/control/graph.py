"""The fleet's directed communication graph; docs/controller.md §11 (paper Section 2 / Fig. 3).

a_{i,m} > 0 iff follower i receives from follower m (row i: from whom i receives);
b_i > 0 iff follower i hears the leader (its own reference, docs/controller.md §11).
    d̄_i = Σ_m a_{i,m},   D = diag(d̄),   L = D − A,   B = diag(b)
The consensus design needs a spanning tree rooted at the leader, which makes L + B
nonsingular (docs/controller.md §11). Indices are 0-based here; messages name vehicles by 1-based sysid.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import AbstractSet, Iterable, Sequence

import numpy as np

from contracts.config_error import ConfigError

Edge = tuple[int, int]  # (receiver i, sender m), 0-based: "i hears m"


def _number(where: str, v: object) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v)) or v < 0:
        raise ConfigError(f"{where}: expected a finite number >= 0, got {v!r}")
    return float(v)


def _sysids(indices: Iterable[int]) -> str:
    return ", ".join(str(i + 1) for i in sorted(indices))


@dataclass(frozen=True, slots=True)
class CommunicationGraph:
    """adjacency: A as rows (row i: weights a_{i,m}); leader_gains: b; in_degree: d̄."""

    adjacency: tuple[tuple[float, ...], ...]
    leader_gains: tuple[float, ...]
    in_degree: tuple[float, ...]

    @classmethod
    def from_config(cls, adjacency: Sequence[Sequence[float]], leader_gains: Sequence[float],
                    where: str = "graph") -> "CommunicationGraph":
        """Validate and build; ``where`` prefixes error messages (e.g. "paper.yaml: graph").

        Raises ConfigError unless A is square, finite, non-negative with a zero diagonal,
        b has one finite non-negative gain per vehicle, and every vehicle is reachable from
        the leader (spanning tree rooted at the leader).
        """
        n = len(adjacency)
        if n == 0:
            raise ConfigError(f"{where}.adjacency: empty (expected one row per vehicle)")
        rows = []
        for i, row in enumerate(adjacency):
            if len(row) != n:
                raise ConfigError(f"{where}.adjacency: not square: row {i + 1} has {len(row)} entries, expected {n}")
            vals = []
            for m, a in enumerate(row):
                a = _number(f"{where}.adjacency[{i}][{m}]", a)
                if m == i and a != 0.0:
                    raise ConfigError(f"{where}.adjacency[{i}][{i}]: diagonal must be 0 "
                                      f"(vehicle {i + 1} cannot receive from itself), got {a}")
                vals.append(a)
            rows.append(tuple(vals))
        if len(leader_gains) != n:
            raise ConfigError(f"{where}.leader_gains: expected {n} gains (one per vehicle), got {len(leader_gains)}")
        gains = []
        for i, b in enumerate(leader_gains):
            gains.append(_number(f"{where}.leader_gains[{i}]", b))
        graph = cls(tuple(rows), tuple(gains), tuple(sum(r) for r in rows))
        unreached = set(range(n)) - graph.reachable_from_leader()
        if unreached:
            noun = "vehicle" if len(unreached) == 1 else "vehicles"
            raise ConfigError(f"{where}: {noun} {_sysids(unreached)} cannot be reached from the leader "
                              f"(the graph needs a spanning tree rooted at the leader, docs/controller.md §11)")
        return graph

    @property
    def n_vehicles(self) -> int:
        return len(self.leader_gains)

    def in_neighbours(self, i: int) -> tuple[int, ...]:
        """0-based indices m with a_{i,m} > 0 (the vehicles i receives from)."""
        return tuple(m for m, a in enumerate(self.adjacency[i]) if a > 0.0)

    def gain_sum(self, i: int) -> float:
        """d̄_i + b_i, the normaliser of α_{i,q1} (eq. 10) [-]."""
        return self.in_degree[i] + self.leader_gains[i]

    def reachable_from_leader(self, removed: AbstractSet[Edge] = frozenset(),
                              removed_vehicles: AbstractSet[int] = frozenset()) -> frozenset[int]:
        """0-based vehicles with a path from the leader.

        Paths start at vehicles with b_i > 0 and follow edges m → i where a_{i,m} > 0.
        removed:          edges (i, m) treated as lost ("i no longer hears m")
        removed_vehicles: vehicles treated as gone (neither reached nor relaying)
        """
        n = self.n_vehicles
        reached = {i for i in range(n) if self.leader_gains[i] > 0.0 and i not in removed_vehicles}
        frontier = list(reached)
        while frontier:
            m = frontier.pop()
            for i in range(n):
                if (i not in reached and i not in removed_vehicles and self.adjacency[i][m] > 0.0
                        and (i, m) not in removed):
                    reached.add(i)
                    frontier.append(i)
        return frozenset(reached)

    def without(self, removed: AbstractSet[Edge] = frozenset(),
                removed_vehicles: AbstractSet[int] = frozenset()) -> "CommunicationGraph":
        """The degraded graph with those edges (and every edge to/from those vehicles) set to 0.

        Not re-validated: check ``reachable_from_leader`` on the result to decide what to do.
        """
        rows = tuple(tuple(0.0 if ((i, m) in removed or i in removed_vehicles or m in removed_vehicles) else a
                           for m, a in enumerate(row)) for i, row in enumerate(self.adjacency))
        gains = tuple(0.0 if i in removed_vehicles else b for i, b in enumerate(self.leader_gains))
        return CommunicationGraph(rows, gains, tuple(sum(r) for r in rows))

    def adjacency_matrix(self) -> np.ndarray:
        """A, (N, N)."""
        return np.array(self.adjacency, dtype=float)

    def laplacian(self) -> np.ndarray:
        """L = D − A, (N, N) (docs/controller.md §11)."""
        a = self.adjacency_matrix()
        return np.diag(a.sum(axis=1)) - a

    def laplacian_plus_leader(self) -> np.ndarray:
        """L + B, (N, N); nonsingular when the leader spans the graph (docs/controller.md §11)."""
        return self.laplacian() + np.diag(np.array(self.leader_gains, dtype=float))
