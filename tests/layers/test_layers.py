"""The house in layers: imports run one way.

    fleet  ->  simulator, autopilot, gcs  ->  contracts  ->  stdlib, numpy, pymavlink, yaml

Checked two ways: by reading the import statements of every module (ast: top-level and nested
imports, relative imports resolved, ``importlib.import_module`` / ``__import__`` with a constant
name), and by importing the processes' modules in a fresh interpreter and looking at what
``sys.modules`` then holds.
"""
from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PROJECT = ("contracts", "simulator", "autopilot", "gcs", "fleet")
#: which project packages each package may import (itself included)
MAY_IMPORT = {"contracts": {"contracts"}, "simulator": {"simulator", "contracts"},
              "autopilot": {"autopilot", "contracts"}, "gcs": {"gcs", "contracts"}, "fleet": set(PROJECT)}
#: third-party packages the bottom package may import: the wire (pymavlink), arrays (numpy) and
#: the YAML files its schemas read (scenario, airframe, mission). Not scipy, numba, zenoh, matplotlib.
CONTRACTS_THIRD_PARTY = {"numpy", "pymavlink", "yaml"}


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_names(root: Path, path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in ``path`` (a module under ``root``)."""
    mod = _module_name(root, path)
    package = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - (node.level - 1)]
                name = ".".join(base + ([node.module] if node.module else []))
            else:
                name = node.module or ""
            out.append((node.lineno, name))
            if node.module is None or node.level:  # "from . import x": x may be a module
                out += [(node.lineno, f"{name}.{a.name}") for a in node.names]
        elif (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)
              and isinstance(node.args[0].value, str)
              and ((isinstance(node.func, ast.Attribute) and node.func.attr == "import_module")
                   or (isinstance(node.func, ast.Name) and node.func.id in ("__import__", "import_module")))):
            out.append((node.lineno, node.args[0].value))
    return sorted(out)


def wrong_way_imports(root: Path) -> list[str]:
    """Every import in the packages under ``root`` that breaks the layer rules, as text."""
    stdlib = set(sys.stdlib_module_names)
    bad = []
    for top in PROJECT:
        for path in sorted((root / top).rglob("*.py")):
            for line, name in imported_names(root, path):
                head = name.split(".")[0]
                where = f"{path.relative_to(root)}:{line}"
                if head in PROJECT and head not in MAY_IMPORT[top]:
                    bad.append(f"{where}: {top} imports {name}")
                elif top == "contracts" and head not in PROJECT and head not in stdlib \
                        and head not in CONTRACTS_THIRD_PARTY and head != "__future__":
                    bad.append(f"{where}: contracts imports third-party {name}")
    return bad


def test_no_module_imports_the_wrong_way():
    assert (REPO / "contracts").is_dir() and (REPO / "fleet").is_dir()
    bad = wrong_way_imports(REPO)
    assert not bad, "wrong-way imports:\n" + "\n".join(bad)


def test_the_checker_sees_every_kind_of_wrong_import(tmp_path):
    """A tree of deliberate mistakes: each is reported, the allowed ones are not."""
    files = {
        "contracts/__init__.py": "",
        "contracts/wire.py": "import numpy\nimport scipy.linalg\nfrom simulator import plant\n",
        "simulator/__init__.py": "",
        "simulator/plant.py": "from contracts.wire import x\n\ndef f():\n    from autopilot.core import y\n",
        "simulator/sub/__init__.py": "from .. import plant\nfrom . import helper\n",
        "autopilot/__init__.py": "",
        "autopilot/cli.py": "import importlib\nm = importlib.import_module('fleet.cli')\nimport gcs.link\n",
        "gcs/__init__.py": "",
        "gcs/cli.py": "from contracts.ground import dialect\nx = __import__('simulator.cli')\n",
        "fleet/__init__.py": "",
        "fleet/cli.py": "import simulator, autopilot, gcs, contracts\n",
    }
    for rel, text in files.items():
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / rel).write_text(text)
    bad = wrong_way_imports(tmp_path)
    assert bad == [
        "contracts/wire.py:2: contracts imports third-party scipy.linalg",
        "contracts/wire.py:3: contracts imports simulator",
        "simulator/plant.py:4: simulator imports autopilot.core",
        "autopilot/cli.py:2: autopilot imports fleet.cli",
        "autopilot/cli.py:3: autopilot imports gcs.link",
        "gcs/cli.py:2: gcs imports simulator.cli",
    ]


def _loaded_after(imports: str) -> set[str]:
    """Top-level project packages in sys.modules after ``imports`` in a fresh interpreter."""
    code = (f"import sys\n{imports}\n"
            f"print(' '.join(sorted({{m.split('.')[0] for m in sys.modules}})))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd=REPO)
    assert r.returncode == 0, r.stderr
    return set(r.stdout.split())


def _every_module(package: str) -> str:
    names = sorted(_module_name(REPO, p) for p in (REPO / package).rglob("*.py"))
    return "\n".join(f"import {n}" for n in names)


def test_autopilot_and_gcs_load_no_simulator_or_fleet_module():
    loaded = _loaded_after("import autopilot.cli, gcs.cli")
    assert {"autopilot", "gcs", "contracts"} <= loaded
    assert not loaded & {"simulator", "fleet"}, loaded
    loaded = _loaded_after(_every_module("autopilot") + "\n" + _every_module("gcs"))
    assert not loaded & {"simulator", "fleet"}, loaded


def test_the_simulator_loads_no_autopilot_gcs_or_fleet_module():
    loaded = _loaded_after(_every_module("simulator"))
    assert "simulator" in loaded and not loaded & {"autopilot", "gcs", "fleet"}, loaded


def test_contracts_load_only_the_standard_library_numpy_pymavlink_and_yaml():
    loaded = _loaded_after(_every_module("contracts"))
    assert "contracts" in loaded
    assert not loaded & {"simulator", "autopilot", "gcs", "fleet", "scipy", "numba", "zenoh", "matplotlib"}, loaded
