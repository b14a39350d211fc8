"""The installed wheel's `shoal` console script (issue: "`pip install .` in a
fresh venv gives a wheel under 15 MB whose `shoal --help` works"; the size
is checked by scripts/test-all, which builds and installs the wheel)."""

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import List

import pytest


def _console_script() -> Path:
    """The `shoal` script pip installed next to this interpreter."""
    bindir = Path(sys.executable).parent
    for name in ("shoal", "shoal.exe"):
        p = bindir / name
        if p.is_file():
            return p
    found = shutil.which("shoal", path=str(bindir))
    if found is None:
        pytest.fail(
            f"no `shoal` console script in {bindir}: install the wheel "
            "(scripts/test-all: maturin build, then pip install the wheel)"
        )
    return Path(found)


def _run(args: List[str]) -> "subprocess.CompletedProcess[str]":
    env = dict(os.environ, NO_COLOR="1")
    return subprocess.run(
        [str(_console_script()), *args],
        capture_output=True,
        text=True,
        timeout=120,
        env=env,
    )


def test_console_script_help() -> None:
    r = _run(["--help"])
    assert r.returncode == 0, r.stderr
    assert "Usage: shoal" in r.stdout, r.stdout
    for command in ("sim", "cpg", "formation"):
        assert command in r.stdout, r.stdout


def test_console_script_sim_help() -> None:
    r = _run(["sim", "--help"])
    assert r.returncode == 0, r.stderr
    assert "Usage: shoal sim" in r.stdout, r.stdout
    for command in ("swim", "turn", "obstacle", "formation"):
        assert command in r.stdout, r.stdout


def test_console_script_usage_error_exits_2() -> None:
    r = _run(["no-such-command"])
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert "no-such-command" in r.stderr and "--help" in r.stderr, r.stderr

