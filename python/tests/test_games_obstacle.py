"""Tests of shoal.games.obstacle (thesis chapter 6)."""

from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from shoal import ParameterError, ParseError
from shoal.games import obstacle

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
EXAMPLES = os.path.join(ROOT, "python", "examples")


def _numpy_reference():
    path = os.path.join(ROOT, "benches", "games_obstacle_numpy.py")
    spec = importlib.util.spec_from_file_location("games_obstacle_numpy", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_table_6_2_reproduced():
    fits = obstacle.fit_table()
    for k, (f, (t, sse, r2, rmse)) in enumerate(zip(fits, obstacle.TABLE_6_2)):
        assert abs(f["T"] - t) < 5e-4
        assert abs(f["rmse"] / rmse - 1) < 5e-3
        assert abs(f["r2"] - r2) < 1e-6
        # obstacle 1's printed SSE 4.974e-9 is a digit swap of 4.794e-9 (= 5 RMSE^2)
        ref = 4.794e-9 if k == 0 else sse
        assert abs(f["sse"] / ref - 1) < 5e-3
    b = obstacle.min_acceptable_beta()
    assert b is not None and 8.0 < b <= 9.0


def test_fit_any_table_and_parse():
    rows = obstacle.parse_table("label,1,2,3,4\nbox,0%,10%,90%,100%\n")
    assert rows[0][2] == [0.0, 0.1, 0.9, 1.0]
    f = obstacle.fit(rows[0][1], rows[0][2], beta=5.0)
    assert 2.0 < f["T"] < 3.0 and f["sse"] < 0.05
    g = obstacle.goodness_vs_beta([5.0, 10.0, 20.0])
    assert g["rmse"].shape == (3, 3)
    assert np.all(np.diff(g["rmse"], axis=0) < 0)
    with pytest.raises(ParseError):
        obstacle.parse_table("label,1,2\nbox,0.5\n")
    with pytest.raises(ParseError):
        obstacle.fit([1, 2], [0.5, 1.5])


def test_success_probability_eq_6_2():
    f = obstacle.success_probability([0, 2.5, 5], 2.5, 10.0)
    assert f[1] == 0.5 and f[0] < 1e-10 and f[2] > 1 - 1e-10
    assert np.allclose(obstacle.success_probability(3.0, 2.5, 2.0), 1 / (1 + np.exp(-1.0)))


def test_evolve_records_are_consistent():
    ev = obstacle.evolve(7, 0.6, 3.5, tasks=2000, seed=3)
    s, roles = ev["personalities"], ev["roles"]
    assert s.shape == (2000, 7) and roles.shape == (2000, 7)
    assert np.all((s > 0) & (s <= 1))
    assert np.all((roles == 0).sum(axis=1) == 1)
    assert np.all((roles < 2).sum(axis=1) == ev["n_c"])
    assert np.all((s > 0.7).sum(axis=1) == ev["n_b"])
    assert np.all(roles[np.arange(2000), ev["initiator"]] == 0)
    assert np.allclose(ev["role_percent"].sum(axis=1), 100.0)
    # run r of run() is evolve(run=r): a single run's means match the trace.
    r = obstacle.run(7, 0.6, 3.5, tasks=2000, runs=1, seed=3)
    assert r["n_c"] == pytest.approx(ev["n_c"].mean(), abs=1e-12)
    assert r["success_rate"] == pytest.approx(ev["success"].mean(), abs=1e-12)
    assert r["mean_s"] == pytest.approx(s.mean(), abs=1e-9)


def test_changed_schedule_is_followed():
    ev = obstacle.evolve(10, 0.4, segments=obstacle.changed_schedule(10), tasks=5000, seed=1)
    t = ev["threshold"]
    assert t[0] == 1.0 and t[1999] == 1.0 and t[2000] == 9.0 and t[3999] == 9.0 and t[4000] == 1.0
    assert ev["n_c"][3000:4000].mean() > 7.0
    assert ev["n_c"][:2000].mean() < 3.5


def test_rust_agrees_with_numpy_reference():
    ref = _numpy_reference().simulate(6, 0.5, 3.0, 300, 400, seed=5)
    r = obstacle.run(6, 0.5, 3.0, tasks=300, runs=400, seed=5)
    for key in ("n_c", "n_b", "success_rate", "mean_s"):
        # 5 x the Rust CI half-width (the numpy estimate has a similar spread)
        assert abs(ref[key] - r[key]) < 5 * r["ci95"][key] + 1e-9, key


def test_sweep_shapes_and_thread_independence():
    a = obstacle.sweep([2, 5], [0.2, 0.8], [0.5, 1.0], tasks=300, runs=3, seed=9, threads=1)
    b = obstacle.sweep([2, 5], [0.2, 0.8], [0.5, 1.0], tasks=300, runs=3, seed=9, threads=2)
    assert a["success_rate"].shape == (2, 2, 2)
    for k in ("n_c", "n_b", "mean_s", "success_rate", "n_c_ci95"):
        assert np.array_equal(a[k], b[k])
    assert a["total_tasks"] == 8 * 3 * 300
    # success rises with lambda (T = 0.5N)
    assert np.all(a["success_rate"][:, 1, 0] > a["success_rate"][:, 0, 0])


def test_errors_are_typed():
    with pytest.raises(ParameterError):
        obstacle.run(1, 0.5, 0.5, tasks=10, runs=1)
    with pytest.raises(ParameterError):
        obstacle.run(5, 1.0, 2.0, tasks=10, runs=1)
    with pytest.raises(ParameterError):
        obstacle.run(5, 0.5, 0.0, tasks=10, runs=1)
    with pytest.raises(ParameterError):
        obstacle.run(5, 0.5, 6.0, tasks=10, runs=1)
    with pytest.raises(ParameterError):
        obstacle.evolve(5, 0.5, 2.0, tasks=10, initial=[0.5, 0.5, 0.5, 0.5, 1.5])
    with pytest.raises(ParameterError):
        obstacle.evolve(5, float("nan"), 2.0, tasks=10)
    with pytest.raises(ParseError):
        obstacle.evolve(5, 0.5, segments=[(2, 1.0)], tasks=10)
    with pytest.raises(ParameterError):
        obstacle.schedule(5, threshold=1.0, threshold_frac=0.5)
    from shoal import _shoal

    # Real keyword arguments: a misspelt one is Python's own TypeError.
    with pytest.raises(TypeError, match="sed"):
        _shoal.obstacle_run(5, 0.5, [(1, 2.0)], 10, 1, sed=1)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        _shoal.obstacle_run(5, 0.5, [(1, 2.0)], 10, 1, {"seed": 1})  # type: ignore[misc]


def test_ctrl_c_interrupts_a_long_sweep():
    code = (
        "import signal, sys, time\n"
        # A background job of a non-interactive shell (as in CI) starts with
        # SIGINT ignored, and Python then installs no KeyboardInterrupt
        # handler: install it, as an interactive session has it.
        "signal.signal(signal.SIGINT, signal.default_int_handler)\n"
        "from shoal.games import obstacle\n"
        "print('start', flush=True)\n"
        "t = time.time()\n"
        "try:\n"
        "    obstacle.sweep(runs=100)\n"
        "    print('finished')\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', round(time.time() - t, 1))\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    assert p.stdout is not None
    assert p.stdout.readline().strip() == "start"
    time.sleep(1.0)
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    assert out.startswith("interrupted"), out


def _png_ok(path: str) -> None:
    import matplotlib.image as mpimg

    assert os.path.getsize(path) > 10_000, path
    img = mpimg.imread(path)
    assert img.std() > 0.01, path


@pytest.mark.parametrize(
    "script,args",
    [
        ("fig6_03_success_probability.py", []),
        ("fig6_04_fit.py", []),
        ("fig6_13_18_fixed_tasks.py", ["--tasks", "800", "--figures", "6.13,6.16"]),
        ("fig6_19_34_sweep.py", ["--ns", "6", "--runs", "2", "--tasks", "300", "--by-n"]),
        ("fig6_35_37_changed_tasks.py", ["--tasks", "5000"]),
    ],
)
def test_figure_scripts(tmp_path, script, args):
    env = dict(os.environ, MPLBACKEND="Agg")
    out = subprocess.run(
        [sys.executable, os.path.join(EXAMPLES, script), str(tmp_path), *args],
        capture_output=True, text=True, env=env, timeout=300,
    )
    assert out.returncode == 0, out.stderr
    pngs = [line for line in out.stdout.splitlines() if line.endswith(".png")]
    assert pngs
    for p in pngs:
        _png_ok(p)
