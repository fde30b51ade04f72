"""Mission YAML: the paper's margins (docs/controller.md §14.1) and one-line errors for bad files."""
import math
from pathlib import Path

import pytest

from contracts.config_error import ConfigError
from contracts.mission_check import check_mission, vehicle_inside_envelope
from contracts.mission_file import load_mission

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_paper_margins_match_the_paper_formulas():
    m = load_mission(MISSIONS / "plans" / "paper_helix.yaml")
    for t in [0.0, 0.3, 1.77, 4.0, 6.09, 17.2, 29.9]:
        s, c = math.sin(t), math.cos(t)
        expected = [
            (0.1 * s + 0.5, 0.1 * c + 0.6 - 0.5 * s),   # k_a1, k_b1
            (0.1 * c + 0.5, 0.1 * s + 0.6 - 0.5 * c),   # k_a2, k_b2
            (0.8, 0.8),                                 # |k_a3|, k_b3
        ]
        d_expected = [(0.1 * c, -0.1 * s - 0.5 * c), (-0.1 * s, 0.1 * c + 0.5 * s), (0.0, 0.0)]
        for n in range(3):
            ka, kb, dka, dkb = m.margins(n, t)
            assert ka == pytest.approx(expected[n][0], abs=1e-12)
            assert kb == pytest.approx(expected[n][1], abs=1e-12)
            assert dka == pytest.approx(d_expected[n][0], abs=1e-12)
            assert dkb == pytest.approx(d_expected[n][1], abs=1e-12)
    ref = m.helix.position(2.0)
    assert ref == pytest.approx((0.5 * math.sin(2.0), 0.5 * math.cos(2.0), 1.0))
    assert m.helix.yaw(2.0) == pytest.approx(math.sin(1.0))


def _write(tmp_path, text):
    p = tmp_path / "m.yaml"
    p.write_text(text)
    return p


GOOD = (MISSIONS / "plans" / "paper_helix.yaml").read_text()


def test_bad_yaml_names_file_and_line(tmp_path):
    p = _write(tmp_path, "helix: [1, 2\n")
    with pytest.raises(ConfigError, match=r"m\.yaml: invalid YAML at line"):
        load_mission(p)


def test_unknown_key_is_named(tmp_path):
    p = _write(tmp_path, GOOD.replace("radius_m: 0.5", "radius_m: 0.5\n  radius_ft: 2"))
    with pytest.raises(ConfigError, match="unknown key 'radius_ft'"):
        load_mission(p)


def test_crossing_bounds_rejected_with_time(tmp_path):
    # z upper bound climbs slower than the lower one: they cross at t = 1.6/0.2 = 8 s.
    p = _write(tmp_path, GOOD.replace("upper: {constant_m: 0.8, rate_mps: 0.5}",
                                      "upper: {constant_m: 0.8, rate_mps: 0.3}"))
    with pytest.raises(ConfigError, match=r"envelope\.z: .*outside|envelope\.z: lower bound"):
        load_mission(p)


def test_reference_outside_at_start_rejected(tmp_path):
    p = _write(tmp_path, GOOD.replace("upper: {constant_m: 0.6, sines: [{amplitude_m: 0.1, angular_rate_rps: 1.0, phase_rad: 0.0}]}",
                                      "upper: {constant_m: 0.45, sines: []}"))
    with pytest.raises(ConfigError, match=r"envelope\.y: reference 0\.5 m outside .* at start"):
        load_mission(p)


def test_non_finite_rejected(tmp_path):
    p = _write(tmp_path, GOOD.replace("radius_m: 0.5", "radius_m: .nan"))
    with pytest.raises(ConfigError, match="radius_m: expected a finite number"):
        load_mission(p)


def test_vehicle_outside_its_envelope_is_reported():
    m = load_mission(MISSIONS / "plans" / "paper_helix.yaml")
    assert check_mission(m) == []
    assert vehicle_inside_envelope(m, 0, (0.1, 0.4, 0.0)) == []
    # y upper bound at t = 0 is 0.6 m: a vehicle at y = 0.65 m starts outside.
    probs = vehicle_inside_envelope(m, 0, (0.1, 0.65, 0.0))
    assert len(probs) == 1 and "vehicle 1 y" in str(probs[0])
