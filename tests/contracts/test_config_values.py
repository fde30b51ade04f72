"""contracts/config_values.py: the rules every loader follows, each refusal one ConfigError line
naming the file or key; YAML syntax errors with the line and column where the document is
broken (known here by construction)."""
from __future__ import annotations

import math

import pytest

from contracts.config_error import ConfigError
from contracts.config_values import check_keys, load_yaml_mapping, number, read_yaml, vec3


def _refused(fn, *args, **kw) -> str:
    with pytest.raises(ConfigError) as info:
        fn(*args, **kw)
    text = str(info.value)
    assert "\n" not in text, text
    return text


def test_keys():
    d = {"a": 1, "b": 2}
    assert check_keys("f.yaml: x", d, {"a", "b", "c"}) is d
    assert _refused(check_keys, "f.yaml: x", {"a": 1, "zz": 2, "yy": 3}, {"a", "b"}) == \
        "f.yaml: x: unknown key 'yy' (allowed: a, b)"
    assert _refused(check_keys, "f.yaml: x", [1, 2], {"a"}) == "f.yaml: x: expected a mapping, got list"


@pytest.mark.parametrize("v, kw, want", [(3, {}, 3.0), (-2.5, {}, -2.5), (0, {"nonneg": True}, 0.0),
                                         (1e-9, {"positive": True}, 1e-9)])
def test_numbers_accepted(v, kw, want):
    got = number("k", v, **kw)
    assert got == want and type(got) is float


@pytest.mark.parametrize("v, kw, message", [
    (True, {}, "k: expected a finite number, got True"),
    ("1.0", {}, "k: expected a finite number, got '1.0'"),
    (math.nan, {}, "k: expected a finite number, got nan"),
    (math.inf, {}, "k: expected a finite number, got inf"),
    (None, {}, "k: expected a finite number, got None"),
    (0, {"positive": True}, "k: must be > 0, got 0.0"),
    (-0.1, {"nonneg": True}, "k: must be >= 0, got -0.1"),
])
def test_numbers_refused(v, kw, message):
    assert _refused(number, "k", v, **kw) == message


def test_vectors():
    assert vec3("p", [1, 2.5, -3]) == (1.0, 2.5, -3.0)
    assert vec3("p", (0, 0, 0), nonneg=True) == (0.0, 0.0, 0.0)
    assert _refused(vec3, "p", [1, 2]) == "p: expected a list of 3 numbers, got [1, 2]"
    assert _refused(vec3, "p", "1 2 3") == "p: expected a list of 3 numbers, got '1 2 3'"
    assert _refused(vec3, "p", [1, math.nan, 3]) == "p[1]: expected a finite number, got nan"
    assert _refused(vec3, "p", [1, 2, -3], nonneg=True) == "p[2]: must be >= 0, got -3.0"


def test_yaml_files(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("a: 1\nb: [1, 2]\nc: {d: x}\n")
    assert read_yaml(good) == {"a": 1, "b": [1, 2], "c": {"d": "x"}}
    assert load_yaml_mapping(good)["c"] == {"d": "x"}
    broken = tmp_path / "broken.yaml"
    broken.write_text("a: 1\nb: [1, 2\nc: 3\n")            # the flow sequence of line 2 never closes
    text = _refused(read_yaml, broken)
    assert text.startswith(f"{broken}: invalid YAML at line 3, column 2"), text
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n- 2\n")
    assert read_yaml(listed) == [1, 2]
    assert _refused(load_yaml_mapping, listed) == f"{listed}: expected a mapping at the top level"
    missing = tmp_path / "nope.yaml"
    assert _refused(read_yaml, missing) == f"{missing}: cannot read (No such file or directory)"
