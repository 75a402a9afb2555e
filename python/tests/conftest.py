"""Shared fixtures of the Python tests (run by ctest as python_pytest, with
PYTHONPATH at the build tree's package, MAGCAL_PROGRAM the program and
MAGCAL_EXAMPLES_DATA_DIR the bundled sample's folder)."""

import json
import math
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import magcal

REPO = Path(__file__).resolve().parents[2]

# A sensor with a full, non-diagonal W (1-2 deg non-orthogonal, scales
# 0.94-1.11) and a non-round offset, as the C++ tests use.
W = np.array([[1.0731, 0.0213, -0.0147],
              [0.0089, 0.9418, 0.0311],
              [-0.0262, 0.0175, 1.1123]])
OFFSET = np.array([3.719, -1.284, 0.4517])
FIELD = 48.5


@pytest.fixture(scope="session")
def sample_csv():
    d = os.environ.get("MAGCAL_EXAMPLES_DATA_DIR", str(REPO / "examples" / "data"))
    path = Path(d) / "hmc2003_turntable.csv"
    assert path.is_file(), f"the bundled sample is missing: {path}"
    return str(path)


@pytest.fixture(scope="session")
def program():
    """The magcal program of this build (skips where the test runs without it)."""
    p = os.environ.get("MAGCAL_PROGRAM")
    if not p:
        pytest.skip("MAGCAL_PROGRAM is not set (run through ctest)")
    assert os.access(p, os.X_OK), f"MAGCAL_PROGRAM={p} is not an executable"
    return p


def run_program(program, *args, ok=(0,)):
    r = subprocess.run([program, *map(str, args)], capture_output=True, text=True)
    assert r.returncode in ok, f"{args}: exit {r.returncode}\n{r.stderr}"
    return r


def program_json(program, tmp_path, *args, ok=(0,)):
    out = tmp_path / "out.json"
    run_program(program, *args, "--json", out, "--quiet", ok=ok)
    with open(out) as f:
        return json.load(f)


def assert_json_close(a, b, tol=1e-12, path="$"):
    """a and b the same JSON tree: the same keys, strings, booleans and
    nulls, numbers within tol relative to max(1, |b|)."""
    if isinstance(b, dict):
        assert isinstance(a, dict), f"{path}: {type(a).__name__}, expected an object"
        assert sorted(a) == sorted(b), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in b:
            assert_json_close(a[k], b[k], tol, f"{path}.{k}")
    elif isinstance(b, list):
        assert isinstance(a, list) and len(a) == len(b), f"{path}: {a!r} != {b!r}"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_json_close(x, y, tol, f"{path}[{i}]")
    elif isinstance(b, bool) or b is None or isinstance(b, str):
        assert a == b and type(a) is type(b), f"{path}: {a!r} != {b!r}"
    else:
        assert isinstance(a, (int, float)) and not isinstance(a, bool), f"{path}: {a!r}"
        assert math.isfinite(a), f"{path}: {a!r}"
        assert abs(a - b) <= tol * max(1.0, abs(b)), f"{path}: {a!r} != {b!r}"


def turntable_arrays(path):
    """sweep, angle_deg, b of a turntable CSV (header sweep,angle_deg,bx,by,bz)."""
    sweep = np.loadtxt(path, delimiter=",", skiprows=1, usecols=0, dtype=str)
    values = np.loadtxt(path, delimiter=",", skiprows=1, usecols=(1, 2, 3, 4))
    return sweep, values[:, 0].copy(), values[:, 1:].copy()


@pytest.fixture(scope="session")
def sample_arrays(sample_csv):
    return turntable_arrays(sample_csv)


@pytest.fixture(scope="session")
def sample(sample_csv):
    return magcal.Dataset.from_csv(sample_csv)
