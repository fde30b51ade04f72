"""Parameter table and presets (docs/controller.md §13): the paper preset equals the
paper's Section 4 numbers written out here; bad inputs are refused with the key in the message."""
import dataclasses
import math

import pytest
import yaml

from autopilot.params.vehicle_params import (PRESETS_DIR, TABLE_PATH, load_params, load_table, param_table,
                                   with_param)
from contracts.config_error import ConfigError

# docs/controller.md §13.3, per UAV (i = 1..4 ↔ instance 0..3)
C1 = [(2, 3, 6), (6, 8, 12), (4, 8, 8), (8, 5, 8)]
C2 = [(2, 2.5, 2.5), (0.4, 1, 0.4), (8, 7.4, 8), (5, 5.8, 5.8)]
LAM = [0.8, 0.7, 0.78, 0.6]
MU = [0.05, 0.1, 0.1, 0.1]


@pytest.mark.parametrize("i", range(4))
def test_paper_preset_equals_spec_5_1(i):
    p = load_params("paper", i, {})
    for q in range(3):
        a = p.attitude[q]
        assert (a.c1, a.c2) == (C1[i][q], C2[i][q])
        assert a.r1 == 0.1 and a.sigma1 == (100, 80, 80)[q]
        assert (a.r2, a.sigma2, a.r_bar, a.sigma_bar) == (0.1, 80, 0.01, 20)
        assert (a.varpi1, a.varpi2) == (0.1, 0.1)           # §13.2 choice
        assert (a.eps0, a.eps1, a.u_n) == (0.2, 0.2, 40)
        assert a.lam == LAM[i]
        assert a.mu_bar == pytest.approx(1.2 * MU[i] / (1 - LAM[i]), rel=1e-15)   # §5.4 choice
        assert not a.ref_rate_feedforward
    # μ̄ of §5.4 written out: (0.30, 0.40, 0.545, 0.30)
    assert p.attitude[0].mu_bar == pytest.approx((0.30, 0.40, 0.5454545, 0.30)[i], abs=1e-6)
    t = p.trigger
    assert (t.strategy, t.lam, t.mu) == ("relative", LAM[i], MU[i])
    assert t.m_fix == pytest.approx(MU[i]) and t.switch_level == 1.0
    assert t.m_sw == pytest.approx(LAM[i] * 1.0 + MU[i])                   # §6.2 defaults
    for n in range(3):
        b = p.position[n]
        assert (b.c1, b.c2) == ((10, 18, 10)[n], (10, 40, 40)[n])
        assert (b.r1, b.sigma1, b.r2, b.sigma2, b.rbar, b.sigmabar) == (0.1, 1.5, 0.1, 1.5, 0.1, 1.5)
        assert (b.varpi1, b.varpi2, b.phi) == (0.02, 0.02, 0.1)
        assert (b.smd.eps0, b.smd.eps1) == (0.2, 0.2)
        assert not b.use_dsc and not b.dsc_classic_s2 and not b.accel_ff and b.dsc.tau_s == 0.05
    assert (p.rbf.n_nodes, p.rbf.centre_max, p.rbf.width, p.rbf.divisor_factor) == (7, 2.0, 2.0, 1.0)
    assert p.vehicle.mass_kg == 2.0 and p.vehicle.inertia_kgm2 == (1.2416, 1.2416, 2.4832)
    assert p.vehicle.gravity_mps2 == 9.81
    lim = p.limits
    assert (lim.floor_frac, lim.tilt_max_rad, lim.thrust_min_n, lim.thrust_max_n) == (0, 0, 0, 0)
    assert (p.rates.inner_divisor, p.rates.outer_divisor) == (1, 1)


def test_table_is_self_consistent_and_mavlink_sized():
    tab = load_table()
    assert len(tab) >= 100
    raw = yaml.safe_load(TABLE_PATH.read_text())
    for name, m in tab.items():
        assert len(name) <= 16 and name.upper() == name
        assert m.min <= m.default <= m.max
        assert m.unit and m.description and m.group
        assert set(raw[name]) >= {"group", "type", "default", "min", "max", "unit", "description"}


def test_every_parameter_reaches_the_dataclasses():
    """Changing any one parameter must change the structured parameters (no dead rows)."""
    base = load_params("paper", 0, {})
    for name, value, meta in param_table(base):
        if meta.is_int:
            new = meta.min if value != meta.min else meta.max
            if name == "RBF_NODES":
                new = 9
            if name == "RATE_OUTER_DIV":
                new = 2
        else:
            new = value * 1.01 + 1e-3 if value * 1.01 + 1e-3 <= meta.max else (value + meta.min) / 2
        if name in ("LIM_THR_MIN_N",):
            new = 1.0
        if name == "RATE_INNER_DIV":
            p = with_param(with_param(base, "RATE_OUTER_DIV", 2.0), name, 2.0)
            assert p.rates.inner_divisor == 2
            continue
        p = with_param(base, name, new)
        assert p.value(name) == new
        structured = [getattr(p, f.name) for f in dataclasses.fields(p) if f.name != "values"]
        before = [getattr(base, f.name) for f in dataclasses.fields(base) if f.name != "values"]
        assert structured != before, name


def test_overrides_apply_last_and_flat_view_round_trips():
    p = load_params("paper", 2, {"POS_C1_X": 3.5, "TRIG_STRATEGY": 0, "POS_DIFF": 1})
    assert p.position[0].c1 == 3.5 and p.trigger.strategy == "fixed" and p.position[2].use_dsc
    rows = param_table(p)
    assert dict((n, v) for n, v, _ in rows)["ATT_C1_R"] == 4.0  # UAV3's instance value
    assert [n for n, _, _ in rows] == list(load_table())        # table order = PARAM index order


@pytest.mark.parametrize("overrides, key, reason", [
    ({"ATT_C1_Q": 1.0}, "ATT_C1_Q", "unknown parameter"),
    ({"TRIG_LAMBDA": 1.5}, "TRIG_LAMBDA", "out of bounds"),
    ({"POS_PHI": 0.0}, "POS_PHI", "out of bounds"),
    ({"ATT_UN_R": float("nan")}, "ATT_UN_R", "finite number"),
    ({"ATT_C2_P": "fast"}, "ATT_C2_P", "finite number"),
    ({"RATE_INNER_DIV": 1.5}, "RATE_INNER_DIV", "integer"),
    ({"RATE_INNER_DIV": 2, "RATE_OUTER_DIV": 3}, "RATE_OUTER_DIV", "not a multiple"),
    ({"RBF_NODES": 8}, "RBF_NODES", "odd"),
    ({"LIM_THR_MIN_N": 30, "LIM_THR_MAX_N": 20}, "LIM_THR_MIN_N", "below"),
])
def test_bad_overrides_rejected_with_file_and_key(overrides, key, reason):
    with pytest.raises(ConfigError) as err:
        load_params("paper", 0, overrides)
    msg = str(err.value)
    assert key in msg and reason in msg and "paper.yaml" in msg and "\n" not in msg


def test_instance_beyond_preset_is_refused():
    with pytest.raises(ConfigError, match=r"lists 4 vehicles, instance 4 has no entry"):
        load_params("paper", 4, {})


def test_bad_preset_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("common: {ATT_C1_R: 2.0, NOT_A_PARAM: 1}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: common.NOT_A_PARAM: unknown parameter"):
        load_params(str(bad), 0, {})
    bad.write_text("common: {}\ninstances:\n  - {TRIG_MU: -1}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: instances\[0\].TRIG_MU: -1 out of bounds"):
        load_params(str(bad), 0, {})
    bad.write_text("comon: {}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: expected a mapping with keys"):
        load_params(str(bad), 0, {})
    bad.write_text("common: [1, 2\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: invalid YAML"):
        load_params(str(bad), 0, {})
    with pytest.raises(ConfigError, match=r"no such preset"):
        load_params("nonexistent", 0, {})


def test_preset_without_instances_applies_to_any_vehicle(tmp_path):
    f = tmp_path / "flat.yaml"
    f.write_text("common: {POS_C1_X: 2.0}\n")
    assert load_params(str(f), 17, {}).position[0].c1 == 2.0


def test_with_param_is_bounds_checked():
    p = load_params("paper", 0, {})
    with pytest.raises(ConfigError, match="ATT_C1_R: -1 out of bounds"):
        with_param(p, "ATT_C1_R", -1.0)
    with pytest.raises(ConfigError, match="FOO: unknown parameter"):
        with_param(p, "FOO", 1.0)
    q = with_param(p, "TRIG_MU", 0.2)
    assert q.trigger.mu == 0.2 and q.attitude[1].mu_bar == pytest.approx(1.2 * 0.2 / 0.2)
    assert p.trigger.mu == 0.05  # frozen: the original is untouched


def test_builtin_presets_all_load():
    for f in PRESETS_DIR.glob("*.yaml"):
        n = len(yaml.safe_load(f.read_text()).get("instances") or [None])
        for i in range(n):
            p = load_params(f.stem, i, {})
            assert math.isfinite(p.attitude[0].mu_bar)


def test_yaw_trigger_threshold_defaults_to_the_common_one_and_sets_its_own_mubar():
    p = load_params("paper", 0, {})
    assert p.trigger_yaw == p.trigger and p.attitude[2].mu_bar == p.attitude[0].mu_bar
    q = load_params("paper", 0, {"TRIG_LAMBDA": 0.7, "TRIG_MU": 3.0, "TRIG_LAMBDA_Y": 0.5, "TRIG_MU_Y": 1.0})
    assert (q.trigger.lam, q.trigger.mu, q.trigger_yaw.lam, q.trigger_yaw.mu) == (0.7, 3.0, 0.5, 1.0)
    k = q.value("TRIG_MUBAR_K")
    assert q.attitude[0].mu_bar == pytest.approx(k * 3.0 / 0.3) and q.attitude[0].lam == 0.7
    assert q.attitude[2].mu_bar == pytest.approx(k * 1.0 / 0.5) and q.attitude[2].lam == 0.5
