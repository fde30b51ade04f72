"""Communication graph (docs/controller.md §11): matrices, validation, reachability."""
import numpy as np
import pytest

from autopilot.control.graph import CommunicationGraph
from contracts.config_error import ConfigError

SPEC_A = [[0, 0, 0, 0], [1, 0, 0, 0], [0, 1, 0, 0], [1, 0, 1, 0]]
SPEC_B = [1, 0, 0, 0]


def test_spec_section6_matrices():
    g = CommunicationGraph.from_config(SPEC_A, SPEC_B)
    assert g.in_degree == (0.0, 1.0, 1.0, 2.0)
    expected = np.array([[1, 0, 0, 0], [-1, 1, 0, 0], [0, -1, 1, 0], [-1, 0, -1, 2]], dtype=float)
    np.testing.assert_array_equal(g.laplacian_plus_leader(), expected)
    np.testing.assert_array_equal(g.laplacian().sum(axis=1), np.zeros(4))    # L 1 = 0
    assert np.linalg.det(g.laplacian_plus_leader()) == pytest.approx(2.0)     # triangular: 1·1·1·2
    assert g.in_neighbours(3) == (0, 2) and g.in_neighbours(0) == ()
    assert [g.gain_sum(i) for i in range(4)] == [1.0, 1.0, 1.0, 2.0]


@pytest.mark.parametrize("adj, gains, message", [
    ([[0, 0], [1, 0, 0]], [1, 0], "not square: row 2 has 3 entries, expected 2"),
    ([[0, 0], [-1, 0]], [1, 0], r"adjacency\[1\]\[0\]: expected a finite number >= 0"),
    ([[0, 0], [float("nan"), 0]], [1, 0], r"adjacency\[1\]\[0\]"),
    ([[1, 0], [1, 0]], [1, 0], r"adjacency\[0\]\[0\]: diagonal must be 0"),
    ([[0, 0], [1, 0]], [1], "leader_gains: expected 2 gains"),
    ([[0, 0], [1, 0]], [1, -2], r"leader_gains\[1\]"),
    ([[0, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1], [0, 0, 1, 0]], SPEC_B,
     "graph: vehicles 3, 4 cannot be reached from the leader"),
    ([[0, 0, 0], [1, 0, 0], [0, 0, 0]], [1, 0, 0], "graph: vehicle 3 cannot be reached from the leader"),
    ([[0, 1], [1, 0]], [0, 0], "vehicles 1, 2 cannot be reached"),
])
def test_validation_messages(adj, gains, message):
    with pytest.raises(ConfigError, match=message):
        CommunicationGraph.from_config(adj, gains)


def test_error_prefix_names_the_file():
    with pytest.raises(ConfigError, match=r"^missions/x.yaml: graph: vehicle 2 cannot"):
        CommunicationGraph.from_config([[0, 0], [0, 0]], [1, 0], where="missions/x.yaml: graph")


def test_reachability_after_losing_links():
    g = CommunicationGraph.from_config(SPEC_A, SPEC_B)
    assert g.reachable_from_leader() == {0, 1, 2, 3}
    assert g.reachable_from_leader(removed={(1, 0)}) == {0, 3}        # 2 stops hearing 1: 2, 3 cut; 4 via 1
    assert g.reachable_from_leader(removed={(1, 0), (3, 0)}) == {0}   # 4 now depends on 3 only
    assert g.reachable_from_leader(removed={(3, 2)}) == {0, 1, 2, 3}  # 4 still hears 1
    assert g.reachable_from_leader(removed_vehicles={1}) == {0, 3}
    assert g.reachable_from_leader(removed_vehicles={0}) == set()
    h = g.without(removed={(3, 0)})
    assert h.in_degree == (0.0, 1.0, 1.0, 1.0) and h.in_neighbours(3) == (2,)
    assert g.without(removed_vehicles={0}).leader_gains == (0.0, 0.0, 0.0, 0.0)


def test_spanning_tree_iff_L_plus_B_nonsingular_on_random_graphs():
    # Independent truth: with non-negative weights, L + B is nonsingular iff every vehicle is
    # reachable from the leader.
    rng = np.random.default_rng(3)
    accepted = rejected = 0
    for _ in range(400):
        n = int(rng.integers(2, 7))
        a = rng.uniform(0.2, 2.0, size=(n, n)) * (rng.uniform(size=(n, n)) < 0.3)
        np.fill_diagonal(a, 0.0)
        b = rng.uniform(0.5, 1.5, size=n) * (rng.uniform(size=n) < 0.3)
        lb = np.diag(a.sum(axis=1)) - a + np.diag(b)
        nonsingular = np.linalg.matrix_rank(lb) == n
        try:
            g = CommunicationGraph.from_config(a.tolist(), b.tolist())
        except ConfigError:
            rejected += 1
            assert not nonsingular
        else:
            accepted += 1
            assert nonsingular
            np.testing.assert_allclose(g.laplacian_plus_leader(), lb, rtol=0, atol=1e-12)
    assert accepted > 20 and rejected > 20
