"""Tests of shoal.cpg (thesis ch. 3): acceptance, models, transition layer,
APSO with a Python callable, and the figure scripts."""

from __future__ import annotations

import glob
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any, Dict

import numpy as np
import pytest

from shoal import cpg
from shoal.errors import ParameterError, ParseError, ShoalError

ROOT = Path(__file__).resolve().parents[2]
ACCEPT: Dict[str, Any] = dict(
    model="linear",
    freq=1.0,
    amplitudes=[0.5] * 3,
    biases=[-0.7, -1.6],
    offsets=[0.0] * 3,
    duration=5.0,
    dt=0.001,
)


def shoal_binary() -> str:
    """The `shoal` binary: $SHOAL_BIN, else the newest built one, else build it."""
    if os.environ.get("SHOAL_BIN"):
        return os.environ["SHOAL_BIN"]
    dirs = [os.environ.get("CARGO_TARGET_DIR", ""), str(ROOT / "target")]
    found = [
        p
        for d in dirs
        if d
        for p in glob.glob(os.path.join(d, "*", "shoal"))
        if os.path.isfile(p) and os.access(p, os.X_OK)
    ]
    if found:
        return max(found, key=os.path.getmtime)
    subprocess.run(["cargo", "build", "-q", "--bin", "shoal"], cwd=ROOT, check=True, timeout=1500)
    target = os.environ.get("CARGO_TARGET_DIR") or str(ROOT / "target")
    return os.path.join(target, "debug", "shoal")


def test_acceptance_shapes_and_zero_start() -> None:
    t, theta = cpg.simulate(**ACCEPT)
    assert t.shape == (5001,)
    assert theta.shape == (5001, 3)
    assert theta.dtype == np.float64
    assert np.all(theta[0] == 0.0)
    assert t[-1] == pytest.approx(5.0)
    # a travelling wave: amplitude ~0.5 in the last second
    assert np.max(theta[4000:, 0]) == pytest.approx(0.5, abs=0.02)


@pytest.mark.parametrize("model", ["linear", "ijspeert"])
def test_identical_to_cli(model: str) -> None:
    args: Dict[str, Any] = dict(ACCEPT, model=model)
    t, theta = cpg.simulate(**args)
    out = subprocess.run(
        [
            shoal_binary(),
            "cpg",
            model,
            "--freq",
            "1.0",
            "--amplitudes",
            "0.5,0.5,0.5",
            "--biases=-0.7,-1.6",
            "--offsets",
            "0,0,0",
            "--duration",
            "5",
            "--dt",
            "0.001",
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    lines = out.stdout.strip().splitlines()
    assert lines[0] == "t,theta1,theta2,theta3"
    data = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    assert data.shape == (5001, 4)
    # bit-identical, not merely close
    assert np.array_equal(data[:, 0], t)
    assert np.array_equal(data[:, 1:], theta)


def test_nan_and_bad_input_raise_value_error() -> None:
    with pytest.raises(ValueError, match="frequency must be finite"):
        cpg.simulate(**dict(ACCEPT, freq=float("nan")))
    with pytest.raises(ParameterError):
        cpg.simulate(**dict(ACCEPT, dt=0.0))
    with pytest.raises(ParameterError, match="non-negative"):
        cpg.simulate(**dict(ACCEPT, amplitudes=[0.5, -0.1, 0.5]))
    with pytest.raises(ParameterError, match="expected 2 values"):
        cpg.simulate(**dict(ACCEPT, biases=[0.1]))
    with pytest.raises(ParameterError, match="at least 2 joints"):
        cpg.simulate(**dict(ACCEPT, amplitudes=[0.5], biases=[], offsets=[0.0]))
    with pytest.raises(ParameterError, match="unknown CPG model"):
        cpg.simulate(**dict(ACCEPT, model="hopf"))
    with pytest.raises(ParameterError, match="outside"):
        cpg.simulate(freq=3.5, duration=0.1)
    with pytest.raises(ParseError):
        cpg.simulate(schedule=[dict(t=0.0, freq=1.0, colour=3)], duration=0.1)
    # A schedule sets the commands; single-command arguments beside it used
    # to be ignored.
    with pytest.raises(ParameterError, match="freq, direction cannot be combined with schedule"):
        cpg.simulate(freq=2.0, direction=0.3, schedule=[dict(t=0.0, freq=1.0)], duration=0.1)
    with pytest.raises(ShoalError):
        cpg.LinearCpg(1.0, [0.5] * 3, [-0.7, -1.6]).step(float("inf"))


def test_object_api_matches_simulate_and_converges() -> None:
    c = cpg.LinearCpg(1.0, [0.5] * 3, [-0.7, -1.6], [0.0] * 3)
    assert c.joints == 3
    ts, th = c.run(5.0, 0.001)
    t, theta = cpg.simulate(**ACCEPT)
    assert np.array_equal(th, theta)
    c.step(0.001, steps=10_000)
    p = c.phases
    assert p[1] - p[0] == pytest.approx(-0.7, abs=1e-9)
    assert p[2] - p[0] == pytest.approx(-1.6, abs=1e-9)
    assert np.allclose(c.phase_velocities, 2 * math.pi, atol=1e-9)
    assert np.allclose(c.amplitudes, 0.5)
    assert np.allclose(c.offsets, 0.0)
    assert c.theta_dot.shape == (3,)
    s = c.get_state()
    assert set(s) == {"r", "dr", "x", "dx", "phi", "dphi"}
    c.set_state(**{k: v * 0 for k, v in s.items()})
    assert np.all(c.theta == 0)
    with pytest.raises(ParameterError):
        c.set_state(r=[0.0] * 2, dr=[0.0] * 3, x=[0.0] * 3, dx=[0.0] * 3, phi=[0.0] * 3, dphi=[0.0] * 3)


def test_correction_shifts_the_phase_velocity() -> None:
    c = cpg.LinearCpg(1.0, [0.5] * 3, [-0.7, -1.6])
    c.step(0.001, steps=20_000, correction=[-0.9, 0.0, 0.0])
    assert np.allclose(c.phase_velocities, 2 * math.pi - 0.3, atol=1e-9)
    with pytest.raises(ParameterError):
        c.step(0.001, correction=[0.0, 0.0])


def test_rk4_and_ijspeert_objects() -> None:
    a = cpg.LinearCpg(1.0, [0.5] * 3, [-0.7, -1.6], method="rk4")
    b = cpg.LinearCpg(1.0, [0.5] * 3, [-0.7, -1.6])
    a.step(1e-4, steps=5000)
    b.step(1e-4, steps=5000)
    assert np.max(np.abs(a.theta - b.theta)) < 1e-9
    ij = cpg.IjspeertCpg(1.0, [0.5] * 3, [-0.7, -1.6], coupling=5.0)
    ij.step(0.001, steps=10_000)
    p = ij.phases
    assert p[1] - p[0] == pytest.approx(-0.7, abs=1e-6)
    with pytest.raises(ParameterError):
        cpg.IjspeertCpg(1.0, [0.5] * 3, [-0.7, -1.6], a_r=-1.0)
    c = cpg.LinearCpg(1.0, [0.5] * 3, [-0.7, -1.6], alpha=8.72, beta=8.72, mu=4.36)
    c.set_command(2.0, [0.3] * 3, [-0.5, -1.0], [0.1, 0.1, 0.0])
    assert c.command()["freq"] == 2.0


def test_transition_layer() -> None:
    tl = cpg.TransitionLayer()
    assert tl.freq_range == (0.5, 3.0)
    c = tl.command(2.5, 0.3)
    assert c["amplitudes"] == [0.42, 0.31, 0.40]
    assert c["biases"] == pytest.approx([-0.70, -1.41])
    assert c["offsets"] == [0.3, 0.3, 0.0]
    with pytest.raises(ParameterError):
        tl.command(3.2, 0.0)
    cmd, clamped = tl.command_clamped(3.2, -2.0)
    assert cmd["freq"] == 3.0 and clamped == {"freq": 3.2, "direction": -2.0}
    rows = tl.rows()
    assert len(rows) == 11
    assert [r[0] for r in rows if r[3] == "thesis"] == [0.75, 2.5]
    again = cpg.TransitionLayer.from_toml(tl.to_toml())
    assert again.rows() == rows
    with pytest.raises(ParseError):
        cpg.TransitionLayer.from_toml("[[row]]\nfreq = 1.0\n")


def test_schedule_file_and_fig35(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text("[[command]]\nt = 0.0\nfreq = 2.5\n[[command]]\nt = 1.0\nfreq = 1.0\ndirection = 0.5\n")
    items = cpg.load_schedule(p)
    assert items[1]["offsets"] == [0.5, 0.5, 0.0]
    t1, th1 = cpg.simulate(schedule=p, duration=2.0, dt=0.001)
    t2, th2 = cpg.simulate(schedule=items, duration=2.0, dt=0.001)
    assert np.array_equal(th1, th2)
    sched = cpg.fig35_schedule()
    assert [e["t"] for e in sched] == [0.0, 4.0, 8.0, 12.0]


class RobotFellOver(Exception):
    pass


def test_apso_with_python_callable() -> None:
    calls = []

    def speed(x: np.ndarray) -> float:
        calls.append(x.copy())
        return 38.2 - float(np.sum((x - np.array([0.42, -0.7])) ** 2))

    r = cpg.apso(speed, [(0.0, 1.0), (-2.0, 0.0)], iterations=40, seed=1)
    assert len(calls) == r["evaluations"] == 10 * 41 * 5
    assert np.allclose(r["best_position"], [0.42, -0.7], atol=1e-2)
    h = r["history"]
    assert len(h["best"]) == 41 and np.all(np.diff(h["best"]) >= 0)
    assert h["inertia"][1] == pytest.approx(0.9 - 0.9 / 40)
    # Thesis settings on a minimisation problem
    r = cpg.apso(lambda x: float(np.sum(x**2)), [(-5, 5)] * 2, maximize=False, iterations=60, seed=2)
    assert r["best_fitness"] < 1e-4
    # Same seed, same result
    a = cpg.apso(speed, [(0.0, 1.0)] * 2, seed=9)
    b = cpg.apso(speed, [(0.0, 1.0)] * 2, seed=9)
    assert np.array_equal(a["best_position"], b["best_position"])


def test_apso_errors_propagate() -> None:
    n = [0]

    def flaky(x: np.ndarray) -> float:
        n[0] += 1
        if n[0] == 23:
            raise RobotFellOver("battery")
        return 1.0

    with pytest.raises(RobotFellOver, match="battery"):
        cpg.apso(flaky, [(0.0, 1.0)])
    with pytest.raises(TypeError):
        cpg.apso(lambda x: "fast", [(0.0, 1.0)])  # type: ignore[arg-type,return-value]
    with pytest.raises(ParameterError, match="non-finite"):
        cpg.apso(lambda x: float("nan"), [(0.0, 1.0)])
    with pytest.raises(ParameterError):
        cpg.apso(lambda x: 0.0, [(1.0, 0.0)])


def test_servo_pulses() -> None:
    w, s = cpg.servo_pulses([0.0, math.pi / 4, 3.0, -3.0])
    assert w[0] == 1500.0 and w[1] == pytest.approx(1950.0)
    assert w[2:] == [2400.0, 600.0] and s == [False, False, True, True]
    with pytest.raises(ParameterError):
        cpg.servo_pulses([float("nan")])


@pytest.mark.parametrize(
    "script",
    ["fig3_3_ijspeert_comparison.py", "fig3_4_frequency_change.py", "fig3_5_behaviour_sequence.py"],
)
def test_figure_scripts(script: str, tmp_path: Path) -> None:
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run(
        [sys.executable, str(ROOT / "python" / "examples" / script), str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    png = Path(out.stdout.strip().splitlines()[-1])
    assert png.exists() and png.stat().st_size > 20_000
    import matplotlib.image as mpimg

    img = mpimg.imread(str(png))
    assert img.std() > 0.05, "figure is blank"
