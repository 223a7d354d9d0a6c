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
