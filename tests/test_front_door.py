"""The front door: every public name is listed once, loads on first use, and is typed."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import imuchar

SOURCE = Path(imuchar.__file__).read_text()


def test_every_public_name_is_listed_loaded_and_declared_for_type_checkers() -> None:
    public = dict(imuchar._PUBLIC)
    assert sorted(imuchar.__all__) == sorted(["__version__", *public])
    tree = ast.parse(SOURCE)
    declared = {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING"
        for stmt in node.body
        if isinstance(stmt, ast.ImportFrom)
        for alias in stmt.names
    }
    assert declared == set(public)
    for name in public:
        assert getattr(imuchar, name) is not None, name


def test_imuchar_simulate_is_callable_even_once_its_package_is_imported() -> None:
    import imuchar.simulate as package

    log = imuchar.simulate(100.0, 10.0, gyro=package.NoiseModel(random_walk=1e-4), seed=1)
    same = package.simulate(100.0, 10.0, gyro=package.NoiseModel(random_walk=1e-4), seed=1)
    assert log.gyro is not None and same.gyro is not None
    assert log.gyro.data.tobytes() == same.gyro.data.tobytes()


def test_importing_the_front_door_loads_no_numpy() -> None:
    code = "import imuchar, sys; print('numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
