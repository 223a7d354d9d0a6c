"""The import direction server -> sim -> runtime, checked in fresh interpreters: a real robot
platform must be able to run `runtime` without MuJoCo, and `touchline shm` must start fast."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

IMPORT_ALL = """
import importlib, pkgutil, sys
package = importlib.import_module(sys.argv[1])
for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
    importlib.import_module(info.name)
print(" ".join(sorted({m.split(".")[0] for m in sys.modules})))
"""


def _loaded(code: str, *args: str) -> set[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=env,
                         cwd=ROOT, timeout=120)
    assert out.returncode == 0, out.stderr
    return set(out.stdout.strip().splitlines()[-1].split())  # the last line: the modules loaded


@pytest.mark.parametrize("package, forbidden", [("runtime", {"sim", "server", "mujoco"}),
                                                ("sim", {"server", "fastapi", "uvicorn"})])
def test_a_package_imports_nothing_above_it(package, forbidden):
    loaded = _loaded(IMPORT_ALL, package)
    assert package in loaded  # the check ran on the package's modules
    assert not loaded & forbidden, f"importing every module of {package} loads {sorted(loaded & forbidden)}"


def test_touchline_shm_starts_without_mujoco():
    code = ("import sys\nsys.argv = ['touchline', 'shm', 'ls', '--help']\nfrom server.cli import main\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n"
            "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))")
    loaded = _loaded(code)
    assert "runtime" in loaded
    assert not loaded & {"mujoco", "sim", "fastapi", "uvicorn"}, sorted(loaded & {"mujoco", "sim", "fastapi"})


def _modules(package: str):
    import importlib
    import pkgutil

    pkg = importlib.import_module(package)
    for info in pkgutil.walk_packages(pkg.__path__, package + "."):
        if not info.name.startswith("runtime.shm"):  # the blackboard itself
            yield importlib.import_module(info.name)


@pytest.mark.parametrize("package, at_least", [("runtime", 3), ("sim", 1)])
def test_every_module_that_names_a_table_declares_what_it_reads_and_writes(package, at_least):
    import inspect
    import re

    from runtime.shm.tables import TABLES

    checked = 0
    for module in _modules(package):
        named = set(re.findall(r"[\"']([a-z]cm\.[a-z_]+)[\"']", inspect.getsource(module)))
        declared = set(getattr(module, "READS", ())) | set(getattr(module, "WRITES", ()))
        assert named <= declared, f"{module.__name__} uses {sorted(named - declared)} without declaring them in READS/WRITES"
        assert declared <= set(TABLES), f"{module.__name__} declares unknown tables {sorted(declared - set(TABLES))}"
        checked += bool(declared)
    assert checked >= at_least  # motion, walk, player (runtime) / publish (sim) really were looked at


@pytest.mark.parametrize("package", ["runtime", "sim", "server"])
def test_no_import_cycles_inside_a_package(package):
    """Read from the source (type-checking imports included), so a cycle cannot hide behind a lazy import."""
    import ast

    root = ROOT / package
    modules = {p: ".".join(p.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
               for p in root.rglob("*.py")}
    names = set(modules.values())
    graph: dict[str, set[str]] = {}
    for path, name in modules.items():
        deps = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                targets = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            deps |= {t for t in targets if t in names and t != name and not name.startswith(t + ".")}
        graph[name] = deps
    assert len(graph) > 3

    def cycle_from(start):
        stack, seen = [(start, [start])], set()
        while stack:
            node, path = stack.pop()
            for dep in graph[node]:
                if dep == start:
                    return path + [start]
                if dep not in seen:
                    seen.add(dep)
                    stack.append((dep, path + [dep]))
        return None

    cycles = [c for c in map(cycle_from, graph) if c]
    assert not cycles, f"import cycle: {' -> '.join(cycles[0])}"
