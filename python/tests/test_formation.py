"""Tests of shoal.formation (thesis ch. 4)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any, Dict, List, Tuple

import numpy as np
import pytest

from shoal import _shoal, formation
from shoal.errors import ParameterError

FIG43 = [[2], [1], [4], [1, 3, 5], [2, 4], [7], [3, 6, 8], [4, 7, 9], [5, 8], [6, 11], [7, 10, 12], [8, 11], [10, 14], [11, 13]]
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_diamond_neighbors_match_the_cli_acceptance() -> None:
    f = formation.diamond([2, 3, 4, 3, 2])
    assert f.neighbors() == FIG43
    assert len(f) == 14
    assert f.column_lengths() == [2, 3, 4, 3, 2]
    assert f.positions()[:3] == [(0, -1), (0, 1), (1, -2)]
    out = subprocess.run(
        [sys.executable, "-c", "import shoal.formation as f; print(f.diamond([2,3,4,3,2]).neighbors())"],
        check=True,
        capture_output=True,
        text=True,
    )
    assert out.stdout.strip() == str(FIG43)


def test_graph_analyses() -> None:
    g = formation.diamond([2, 3, 4, 3, 2]).graph()
    assert g.has_spanning_tree() and g.root_set() == [1, 2]
    assert not g.is_connected() and g.is_weakly_connected()
    assert g.antiphase_set_nonempty()
    assert not formation.diamond([2, 3, 4, 3, 2]).graph("both-front").antiphase_set_nonempty()
    lap = g.laplacian()
    assert lap.shape == (14, 14)
    assert np.allclose(lap.sum(axis=1), 0.0)
    ev = formation.laplacian_spectrum(g)
    dense = np.sort_complex(np.linalg.eigvals(lap))
    assert np.allclose(np.sort(ev.real), np.sort(dense.real), atol=1e-6)
    assert abs(ev[0]) < 1e-12 and ev[1].real > 0
    assert formation.slowest_rate(g, 2.0) == pytest.approx(2.0 * ev[1].real)


def test_networkx_and_adjacency_round_trip() -> None:
    nx = pytest.importorskip("networkx")
    g = formation.diamond([2, 3, 4, 3, 2]).graph()
    d = formation.to_networkx(g)
    assert d.number_of_edges() == g.edge_count()
    g2 = formation.graph_from_networkx(d, nodes=list(range(1, 15)))
    assert g2.neighbors() == FIG43
    lap = g.laplacian()
    a = -(lap - np.diag(np.diag(lap)))
    assert formation.graph_from_adjacency(a).neighbors() == FIG43
    ring = formation.graph_from_networkx(nx.cycle_graph(6))
    assert ring.antiphase_set_nonempty() and ring.is_connected()
    assert not formation.graph_from_networkx(nx.cycle_graph(5)).antiphase_set_nonempty()


def test_simulation_reaches_antiphase_and_matches_options() -> None:
    f = formation.diamond([2, 3, 4, 3, 2])
    sim = formation.simulate(f, seed=1, t_end=200.0)
    assert sim.phases.shape == (2001, 14)
    assert sim.final_error < 1e-9
    ts = sim.sync_time(1e-3)
    assert ts is not None and 0 < ts < 200
    par = formation.simulate(f, seed=1, t_end=200.0, parallel=True)
    assert np.array_equal(par.phases, sim.phases)
    dp = formation.simulate(f, seed=1, t_end=20.0, adaptive_tol=1e-11, sample_interval=1.0)
    rk = formation.simulate(f, seed=1, t_end=20.0, dt=0.005, sample_interval=1.0)
    assert np.max(np.abs(dp.phases - rk.phases)) < 1e-8
    i, j, d = sim.differences()
    assert len(i) == 28 and d.shape == (2001, 28)
    assert np.max(np.abs(d[-1] - np.pi)) < 1e-9
    assert all(jj + 1 in FIG43[ii] for ii, jj in zip(i, j))
    r, s = formation.order_parameters(f, sim.phases[-1])
    assert r == pytest.approx(1.0) and s == pytest.approx(1.0)


def test_lyapunov_of_the_first_column_decreases() -> None:
    f = formation.diamond([2, 3, 4, 3, 2])
    sim = formation.simulate(f, seed=3, t_end=20.0, sample_interval=0.05)
    v = np.array([formation.lyapunov(f, row) for row in sim.phases])
    assert np.all(np.diff(v[:, 0]) <= 1e-12)
    assert v[-1].max() < 1e-3


def test_jacobian_at_antiphase_is_minus_gamma_laplacian() -> None:
    g = formation.diamond([2, 3, 4, 3, 2]).graph()
    star = g.antiphase_point(0.7)
    j = formation.jacobian(g, star, omega=1.0, gamma=2.5)
    assert np.allclose(j, -2.5 * g.laplacian(), atol=1e-12)


def test_monte_carlo_and_channel() -> None:
    f = formation.diamond([2, 3, 4, 3, 2])
    mc = formation.monte_carlo(f, runs=8, seed=5, t_end=120.0)
    assert mc["fraction"] == 1.0 and mc["converged"] == 8
    pair = formation.graph_from_neighbor_lists([[2], [1]])
    exact = formation.channel(pair, [2.79, 2.88], 20.0)
    assert exact["steady_max"] < 1e-6
    coarse = formation.channel(pair, [2.79, 2.88], 20.0, bits=6, sample_period=0.2)
    assert coarse["steady_max"] > exact["steady_max"]


def test_coupled_cpgs_fig46() -> None:
    pair = formation.graph_from_neighbor_lists([[2], [1]])
    t, phi, y = formation.coupled_cpgs(pair, [2.79, 2.88], 30.0, sample=0.1)
    assert phi.shape == (t.size, 2, 3) and y.shape == phi.shape
    d = np.mod(phi[-1, 0, 0] - phi[-1, 1, 0], 2 * np.pi)
    assert abs(d - np.pi) < 1e-6
    assert np.max(np.abs(y)) <= 0.52 + 1e-9


def test_errors() -> None:
    with pytest.raises(ParameterError):
        formation.diamond([2, 4])
    with pytest.raises(ValueError):
        formation.diamond([])
    with pytest.raises(ParameterError):
        formation.from_positions([(0, 0), (0, 0)])
    g = formation.diamond([2, 3]).graph()
    with pytest.raises(ParameterError):
        formation.simulate(g, np.array([0.0, np.nan, 0, 0, 0]))
    with pytest.raises(ParameterError):
        formation.simulate(g, np.zeros(3))
    with pytest.raises(ParameterError):
        formation.simulate(g, gamma=0.0)
    with pytest.raises(ParameterError):
        formation.graph_from_adjacency(np.zeros((2, 3)))
    with pytest.raises(ParameterError):
        formation.graph_from_neighbor_lists([[1]])
    with pytest.raises(ParameterError):
        f = formation.diamond([2, 3])
        f.neighbors("diagonal")


def cli_simulate_phases(tmp_path: Path, *args: str) -> Tuple[Dict[str, Any], np.ndarray]:
    """``shoal formation simulate ARGS --csv-phases F --json`` through the
    wheel's command line: (the JSON summary, the CSV rows t, theta_1..n).
    The CSV holds Rust's shortest round-trip decimal of each f64, so
    ``float`` recovers the bits."""
    csv = tmp_path / "phases.csv"
    r = subprocess.run([sys.executable, "-m", "shoal._cli", "formation", "simulate", *args,
                        "--csv-phases", str(csv), "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = [[float(x) for x in line.split(",")] for line in csv.read_text().splitlines()[1:]]
    return json.loads(r.stdout), np.array(rows)


@pytest.mark.parametrize("arithmetic", ["f64", "f32"])
def test_fast_arithmetic_matches_the_cli_bit_for_bit(tmp_path: Path, arithmetic: str) -> None:
    f = formation.diamond([2, 3, 4, 3, 2])
    summary, csv = cli_simulate_phases(
        tmp_path, "--diamond", "2,3,4,3,2", "--seed", "7", "--dt", "0.02", "--duration", "10",
        "--sample", "0.1", "--arithmetic", arithmetic, "--resync-steps", "16")
    sim = formation.simulate(f, seed=7, dt=0.02, t_end=10.0, sample_interval=0.1,
                             arithmetic=arithmetic, resync_steps=16)  # type: ignore[arg-type]
    assert csv.shape == (sim.times.size, 15)
    assert np.array_equal(csv[:, 0], sim.times)
    assert np.array_equal(csv[:, 1:], sim.phases)  # bit for bit
    assert summary["max_antiphase_error"] == sim.final_error
    par = formation.simulate(f, seed=7, dt=0.02, t_end=10.0, sample_interval=0.1,
                             arithmetic=arithmetic, resync_steps=16, parallel=True)  # type: ignore[arg-type]
    assert np.array_equal(par.phases, sim.phases)  # any thread count, the same bits
    # A different resync interval is a different run (the option is used).
    other = formation.simulate(f, seed=7, dt=0.02, t_end=10.0, sample_interval=0.1,
                               arithmetic=arithmetic, resync_steps=3)  # type: ignore[arg-type]
    assert not np.array_equal(other.phases, sim.phases)


def test_fast_arithmetic_agrees_with_exact() -> None:
    f = formation.diamond([2, 3, 4, 3, 2])
    exact = formation.simulate(f, seed=2, t_end=5.0, dt=0.01)
    f64 = formation.simulate(f, seed=2, t_end=5.0, dt=0.01, arithmetic="f64")
    f32 = formation.simulate(f, seed=2, t_end=5.0, dt=0.01, arithmetic="f32", resync_steps=64)
    d64 = float(np.max(np.abs(f64.phases - exact.phases)))
    d32 = float(np.max(np.abs(f32.phases - exact.phases)))
    assert d64 < 1e-9, d64
    assert d32 < 1e-3, d32
    assert d64 < d32  # the f32 kernel is the coarser one
    assert np.array_equal(f64.times, exact.times)


def test_default_arithmetic_is_the_old_call() -> None:
    f = formation.diamond([2, 3, 4, 3, 2])
    old = formation.simulate(f, seed=4, t_end=20.0)
    new = formation.simulate(f, seed=4, t_end=20.0, arithmetic="exact")
    raw_t, raw_ph = _shoal.formation_simulate(f.graph(), None, seed=4, t_end=20.0)
    assert np.array_equal(old.phases, new.phases) and np.array_equal(old.times, new.times)
    assert np.array_equal(raw_ph, old.phases) and np.array_equal(raw_t, old.times)


# (settings, message, also checked on the native call: False where the
# Python wrapper rejects the value's type before the call).
ARITHMETIC_ERRORS: List[Tuple[Dict[str, Any], str, bool]] = [
    (dict(arithmetic="f16"), 'unknown arithmetic "f16"', True),
    (dict(arithmetic="EXACT"), 'unknown arithmetic "EXACT"', True),
    (dict(arithmetic=1), "arithmetic must be", False),
    (dict(resync_steps=16), 'resync_steps applies to arithmetic "f64" or "f32" only', True),
    (dict(arithmetic="exact", resync_steps=1), 'resync_steps applies to arithmetic "f64" or "f32" only', True),
    (dict(arithmetic="f64", resync_steps=0), "resync_steps must be >= 1", True),
    (dict(arithmetic="f32", resync_steps=-3), "resync_steps must be >= 1", True),
    (dict(arithmetic="f64", resync_steps=2**32), "resync_steps must be >= 1", True),
    (dict(arithmetic="f64", resync_steps=2**70), "resync_steps must be >= 1", False),
    (dict(arithmetic="f64", resync_steps=1.5), "resync_steps must be an int", False),
    (dict(arithmetic="f64", resync_steps="8"), "resync_steps must be an int", False),
    (dict(arithmetic="f64", resync_steps=True), "resync_steps must be an int", False),
    (dict(arithmetic="f64", adaptive_tol=1e-9), "Dormand-Prince takes Exact", True),
    (dict(arithmetic="f32", resync_steps=8, adaptive_tol=1e-9), "Dormand-Prince takes Exact", True),
]


@pytest.mark.parametrize("kwargs, message, native", ARITHMETIC_ERRORS)
def test_arithmetic_errors(kwargs: Dict[str, Any], message: str, native: bool) -> None:
    g = formation.diamond([2, 3]).graph()
    with pytest.raises(ParameterError, match=re.escape(message)):
        formation.simulate(g, t_end=1.0, **kwargs)
    if native:
        with pytest.raises(ParameterError, match=re.escape(message)):
            _shoal.formation_simulate(g, None, t_end=1.0, **kwargs)


def test_requests_too_large_for_memory_are_errors_not_aborts() -> None:
    # Each of these used to abort the interpreter (allocation failure).
    with pytest.raises(ParameterError, match="exceeds the limit"):
        formation.random_phases(10**12, 1)
    with pytest.raises(ParameterError, match="exceeds the limit"):
        formation.diamond([10**12])
    g = formation.diamond([2, 3]).graph()
    with pytest.raises(ParameterError, match="recording interval"):
        formation.simulate(g, t_end=1e9, sample_interval=0.01)
    with pytest.raises(ParameterError, match="networkx"):
        formation.graph_from_networkx(3.0)
    with pytest.raises(ParameterError, match="FormationLayout"):
        formation.lyapunov(g, np.zeros(5))


@pytest.mark.parametrize(
    "script,png,args",
    [
        ("fig4_4_antiphase.py", "fig4_4_antiphase.png", ["--t-end", "20"]),
        ("fig4_6_coupled_cpgs.py", "fig4_6_coupled_cpgs.png", ["--t-end", "8"]),
        ("fig4_3_formation.py", "fig4_3_formation.png", []),
    ],
)
def test_example_scripts_write_pngs(tmp_path: Path, script: str, png: str, args: list) -> None:
    env = dict(os.environ, MPLBACKEND="Agg")
    subprocess.run([sys.executable, str(EXAMPLES / script), str(tmp_path), *args], check=True, env=env, capture_output=True)
    out = tmp_path / png
    assert out.exists() and out.stat().st_size > 20_000
    import matplotlib.image as mpimg

    img = mpimg.imread(out)
    assert img.std() > 0.05, "blank image"
