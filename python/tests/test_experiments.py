"""Bindings of the experiments of issues 18 and 19: the phase-matching
sweep and the formation energy comparison (``shoal.sim``), the fish-agent
sweeps (``shoal.agents``). Reduced sizes; every result is compared with the
CLI's ``--json`` output of the same build (the wheel's ``shoal`` command,
run as ``python -m shoal._cli``) number for number, bit for bit (JSON
carries every f64 exactly; NaN is its null)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any, Dict, List

import numpy as np
import pytest

from shoal import agents, sim
from shoal.errors import ParameterError, ParseError, ShoalError

# Two distances x 4 lags, one measured period (0.4 s) of a 1.5 s run at a
# given tow speed (no free-swimming measurement): 9 runs of 1.5 s.
PM = """kind = "phase_matching"
dt = 0.001
duration = 1.5
[phase_matching]
freq = 2.5
distances = [1.3, 1.5]
phases = 4
periods = 1
speed = 0.39
[wake]
"""

# Solo and pair, antiphase and the model, 2 seeds of 2 s (settle 1 s).
FE = """kind = "formation_energy"
duration = 2.0
[wake]
[formation_energy]
groups = ["solo", "pair"]
seeds = 2
speed = 0.39
settle = 1.0
coupling_start = 0.5
[[formation_energy.controllers]]
kind = "antiphase"
[[formation_energy.controllers]]
kind = "model"
intercept_rad = -10.7
slope_rad_per_m = 37.78
pattern = "ahead"
"""

STATES: Dict[str, Any] = dict(n=12, delta_ro=[0.0, 2.0, 12.0], settle=60, measure=30, runs=2, seed=3)
INFORMED: Dict[str, Any] = dict(sizes=[10, 20], fractions=[0.0, 0.2], steps=90, runs=2, seed=5)
LEADERSHIP: Dict[str, Any] = dict(fish=6, robots=[0, 1], duration=1.0, runs=1, seed=2)


def cli_json(*args: str) -> Any:
    """The wheel's ``shoal`` command line with ``--json``, parsed (without
    the ``schema_version`` the CLI adds to every JSON document)."""
    r = subprocess.run([sys.executable, "-m", "shoal._cli", *args, "--json"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out.pop("schema_version") == 1
    return out


def same(a: Any, b: Any, path: str = "") -> None:
    """``a`` (from the bindings) equals ``b`` (parsed JSON) exactly; NaN in
    ``a`` is JSON's null in ``b``."""
    if isinstance(b, dict):
        assert isinstance(a, dict) and set(a) == set(b), (path, sorted(a), sorted(b))
        for k in b:
            same(a[k], b[k], f"{path}.{k}")
    elif isinstance(b, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif b is None or (isinstance(b, float) and math.isnan(b)):
        assert a is None or (isinstance(a, float) and math.isnan(a)), (path, a)
    elif isinstance(b, float) or isinstance(a, float):
        assert float(a) == float(b), (path, a, b)
    else:
        assert a == b, (path, a, b)


def bits(x: np.ndarray) -> bytes:
    return np.ascontiguousarray(x, dtype=np.float64).tobytes()


# ---- phase matching ----


@pytest.fixture(scope="module")
def pm_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("pm") / "pm.toml"
    p.write_text(PM)
    return p


@pytest.fixture(scope="module")
def pm(pm_file: Path) -> sim.PhaseMatchingResult:
    return sim.phase_matching(str(pm_file), threads=1)


def test_phase_matching_equals_the_cli(pm: sim.PhaseMatchingResult, pm_file: Path) -> None:
    cli = cli_json("sim", "run", str(pm_file))
    same(pm.summary, cli)
    rows = cli["phase_matching"]["rows"]
    assert pm.power_w.shape == (2, 4) and pm.lags_rad.shape == (4,)
    assert bits(pm.power_w) == bits(np.array([r["power_w"] for r in rows]))
    assert bits(pm.optimal_lag_rad) == bits(np.array([r["optimal_phase_rad"] for r in rows]))
    assert pm.slope_rad_per_m == cli["phase_matching"]["slope_rad_per_m"]
    assert pm.intercept_rad == cli["phase_matching"]["intercept_rad"]


def test_sim_run_gives_the_same_summary(pm: sim.PhaseMatchingResult) -> None:
    # sim.run runs the kind too (a summary, no frames): the same numbers.
    r = sim.run(PM)
    same(pm.summary, r.summary)
    assert r.t.shape == (0,) and r.pose.shape == (0, 0, 3)


def test_progress_bar(capsys: pytest.CaptureFixture[str]) -> None:
    r = agents.states(**STATES, progress=True)
    assert r.p.shape == (3,)
    assert "states" in capsys.readouterr().err


def test_phase_matching_arrays_are_consistent(pm: sim.PhaseMatchingResult) -> None:
    np.testing.assert_array_equal(pm.distances_bl, [1.3, 1.5])
    np.testing.assert_allclose(pm.distances_m, pm.distances_bl * pm.body_length_m, rtol=1e-15)
    np.testing.assert_allclose(pm.lags_rad, 2 * np.pi * np.arange(4) / 4, atol=2 * np.pi * 2.5e-3)
    # The minimised power is the net power; the grid optimum its argmin.
    assert pm.power == "net"
    np.testing.assert_array_equal(pm.power_w, pm.net_power_w)
    np.testing.assert_array_equal(pm.min_power_w, pm.power_w.min(axis=1))
    np.testing.assert_array_equal(pm.grid_optimal_lag_rad, pm.lags_rad[pm.power_w.argmin(axis=1)])
    np.testing.assert_allclose(pm.relative_min_power, pm.min_power_w / pm.solo_power_w, rtol=1e-14)
    # Two points: the line through them (numpy's fit as a cross-check).
    b, a = np.polyfit(pm.distances_m, pm.optimal_lag_unwrapped_rad, 1)
    assert pm.slope_rad_per_m == pytest.approx(b, rel=1e-9, abs=1e-9)
    assert pm.intercept_rad == pytest.approx(a, rel=1e-9, abs=1e-9)
    assert pm.r_squared == pytest.approx(1.0, abs=1e-12)
    assert pm.predicted_slope_rad_per_m == pytest.approx(2 * np.pi * 2.5 / pm.wake_speed_m_s, rel=1e-14)
    assert pm.tow_speed_m_s == 0.39 and not pm.tow_speed_measured


def test_phase_matching_overrides_threads_and_progress(pm: sim.PhaseMatchingResult) -> None:
    seen: List[float] = []
    r = sim.phase_matching(PM.replace("phases = 4", "phases = 8"), phases=4, threads=2,
                           progress=seen.append)
    for k in ("power_w", "positive_power_w", "optimal_lag_unwrapped_rad"):
        assert bits(getattr(r, k)) == bits(getattr(pm, k)), k
    assert r.slope_rad_per_m == pm.slope_rad_per_m
    assert seen and seen[-1] == 1.0 and seen == sorted(seen)


def test_phase_matching_lateral_offset(pm: sim.PhaseMatchingResult) -> None:
    # In line by default; the follower aside changes its power, and the
    # shipped offset scenario is the shipped sweep at G = 0.31 BL.
    assert pm.lateral_bl == 0.0
    r = sim.phase_matching(PM, lateral=0.31)
    assert r.lateral_bl == 0.31 and r.summary["phase_matching"]["lateral_bl"] == 0.31
    assert r.power_w.shape == pm.power_w.shape
    assert not np.array_equal(r.power_w, pm.power_w)
    off = sim.experiment_scenario("phase_matching_offset")
    inline = sim.experiment_scenario("phase_matching")
    assert "[phase_matching]\n" in inline and "lateral = 0.31" in off
    moved = inline.replace("[phase_matching]\n", "[phase_matching]\nlateral = 0.31\n")
    assert sim.normalize(off) == sim.normalize(moved)
    assert sim.normalize(off) != sim.normalize(inline)


@pytest.mark.parametrize("kw, needle", [
    (dict(freq=float("nan")), "phase_matching.freq"),
    (dict(freq=5.0), "phase_matching.freq"),
    (dict(distances=[1.5, 1.3]), "must increase"),
    (dict(distances=[0.5, 1.3]), "phase_matching.distances"),
    (dict(distances=[1.3, float("nan")]), "phase_matching.distances"),
    (dict(phases=2), "phase_matching.phases"),
    (dict(periods=0), "phase_matching.periods"),
    (dict(speed=-0.1), "phase_matching.speed"),
    (dict(speed=float("inf")), "phase_matching.speed"),
    (dict(power="gross"), "unknown variant"),
    (dict(lateral=-0.1), "phase_matching.lateral"),
    (dict(lateral=float("nan")), "phase_matching.lateral"),
    (dict(lateral=2.5), "phase_matching.lateral"),
    (dict(duration=0.5), "duration"),
    (dict(dt=float("nan")), "dt"),
    (dict(wake={"decay_time": -1.0}), "decay_time"),
    (dict(wake={"bogus": 1.0}), "bogus"),
    (dict(seed=-1), "seed"),
    (dict(threads=0), "threads"),
    (dict(progress="yes"), "progress"),
])
def test_phase_matching_bad_input(kw: Any, needle: str) -> None:
    with pytest.raises(ParameterError, match=needle):
        sim.phase_matching(PM, **kw)


def test_experiment_scenarios_and_kinds() -> None:
    with pytest.raises(ParseError):
        sim.phase_matching("kind = \"phase_matching\"\nbogus = 1\n")
    with pytest.raises(ParameterError, match="expected PhaseMatching"):
        sim.phase_matching(sim.swim(duration=1.0))
    with pytest.raises(ParameterError, match="expected FormationEnergy"):
        sim.formation_energy(PM)
    with pytest.raises(ParameterError, match="expected"):
        sim.experiment_scenario("nope")
    for name, kind in [("phase_matching", "phase_matching"),
                       ("phase_matching_offset", "phase_matching"),
                       ("formation_energy", "formation_energy"), ("mixed_shoal", "shoal")]:
        text = sim.experiment_scenario(name)
        assert f'kind = "{kind}"' in text
        sim.normalize(text)


# ---- formation energy ----


def test_formation_energy_equals_the_cli(tmp_path: Path) -> None:
    f = tmp_path / "fe.toml"
    f.write_text(FE)
    r = sim.formation_energy(str(f), threads=2)
    cli = cli_json("sim", "run", str(f))
    same(r.summary, cli)
    assert [(g.group, g.controller) for g in r.results] == [
        ("solo", "antiphase"), ("solo", "model"), ("pair", "antiphase"), ("pair", "model")]
    res = cli["formation_energy"]["results"]
    for g, c in zip(r.results, res):
        assert bits(g.cot_j_m) == bits(np.array([x["cot_j_m"]["mean"] for x in c["fish"]]))
        assert bits(g.cot_ci95_j_m) == bits(np.array([x["cot_j_m"]["ci95"] for x in c["fish"]]))
        assert g.cot_per_seed.shape == (len(c["fish"]), 2)
        # Mean and Student-t 95 % half-width (t_975(1) = 12.706) of the seeds.
        np.testing.assert_allclose(g.cot_j_m, g.cot_per_seed.mean(axis=1), rtol=1e-13)
        np.testing.assert_allclose(g.cot_ci95_j_m, 12.706 * g.cot_per_seed.std(axis=1, ddof=1) / np.sqrt(2),
                                   rtol=1e-4)
        assert g.group_mean_j_m == c["group_mean_j_m"]["mean"]
    pair = r.get("pair", "model")
    assert np.isnan(pair.lag_rad[0]) and np.isfinite(pair.lag_rad[1])
    assert math.isnan(r.get("solo", "antiphase").follower_mean_j_m)
    assert np.isfinite(pair.follower_mean_j_m)
    recs = r.records()
    assert len(recs) == 1 + 1 + 2 + 2 and recs[-1]["fish"] == 1
    with pytest.raises(KeyError):
        r.get("diamond", "model")
    # One seed changes every replicate's initial phases: another result.
    r2 = sim.formation_energy(FE, seed=2, groups=["pair"], threads=1)
    assert bits(r2.results[0].cot_j_m) != bits(r.get("pair", "antiphase").cot_j_m)
    # The same scenario written as text (no overrides, so no serde round
    # trip of the table) on another number of threads: the same bits.
    text = FE.replace('groups = ["solo", "pair"]', 'groups = ["pair"]').replace(
        'kind = "formation_energy"', 'kind = "formation_energy"\nseed = 2')
    r3 = sim.formation_energy(text, threads=2)
    same(r3.summary, r2.summary)


@pytest.mark.parametrize("kw, needle", [
    (dict(groups=["trio"]), "unknown variant"),
    (dict(seeds=1), "seeds"),
    (dict(freq=float("nan")), "freq"),
    (dict(gamma=-1.0), "gamma"),
    (dict(settle=5.0), "settle"),
    (dict(controllers=[{"kind": "model", "pattern": "sideways"}]), "sideways"),
    (dict(controllers=[{"kind": "antiphase", "gain": 1.0}]), "gain"),
    (dict(bogus=1), "bogus"),
    (dict(loss=1.5), "loss"),
])
def test_formation_energy_bad_input(kw: Any, needle: str) -> None:
    with pytest.raises(ParameterError, match=needle):
        sim.formation_energy(FE, **kw)


# ---- fish agents ----


def test_states_equal_the_cli() -> None:
    r = agents.states(**STATES)
    cli = cli_json("sim", "states", "--n", "12", "--delta-ro", "0,2,12", "--settle", "60",
                   "--measure", "30", "--runs", "2", "--seed", "3")
    assert bits(r.p) == bits(np.array([p["p"] for p in cli["points"]]))
    assert bits(r.m) == bits(np.array([p["m"] for p in cli["points"]]))
    assert bits(r.p_sd) == bits(np.array([p["p_sd"] for p in cli["points"]]))
    assert list(r.state) == [p["state"] for p in cli["points"]]
    same(r.settings, cli["settings"])
    assert np.all((r.p >= 0) & (r.p <= 1)) and np.all((r.m >= 0) & (r.m <= 1))
    # Any thread count: the same bits; another seed: other numbers.
    r2 = agents.states(**STATES, threads=2)
    assert bits(r2.p) == bits(r.p) and bits(r2.m) == bits(r.m)
    r3 = agents.states(**{**STATES, "seed": 4})
    assert bits(r3.p) != bits(r.p)


def test_hysteresis_equals_the_cli() -> None:
    kw: Dict[str, Any] = dict(STATES, space="2d", runs=1)
    h = agents.hysteresis(**kw, threads=2)
    cli = cli_json("sim", "states", "--space", "2d", "--n", "12", "--delta-ro", "0,2,12",
                   "--settle", "60", "--measure", "30", "--runs", "1", "--seed", "3",
                   "--hysteresis")
    ch = cli["hysteresis"]
    assert bits(h.increasing.m) == bits(np.array([p["m"] for p in ch["increasing"]]))
    assert bits(h.decreasing.p) == bits(np.array([p["p"] for p in ch["decreasing"]]))
    assert h.m_area == ch["m_area"] and h.p_area == ch["p_area"]
    # The areas are the trapezoids of |increasing - decreasing|.
    x = h.increasing.delta_ro
    y = np.abs(h.increasing.m - h.decreasing.m)
    assert h.m_area == pytest.approx(float(np.sum(np.diff(x) * (y[1:] + y[:-1]) / 2)), rel=1e-12)


def test_informed_equals_the_cli() -> None:
    r = agents.informed(**INFORMED, threads=2)
    cli = cli_json("sim", "informed", "--sizes", "10,20", "--fractions", "0,0.2", "--steps", "90",
                   "--runs", "2", "--seed", "5")
    same(r.settings, cli["settings"])
    pts = cli["points"]
    assert list(r.n) == [p["n"] for p in pts] and list(r.informed) == [p["informed"] for p in pts]
    assert bits(r.accuracy_all) == bits(np.array([p["accuracy_all"] for p in pts]))
    assert bits(r.accuracy) == bits(np.array([np.nan if p["accuracy"] is None else p["accuracy"]
                                             for p in pts]))
    assert bits(r.fragmented) == bits(np.array([p["fragmented"] for p in pts]))
    assert r.grid().shape == (2, 2)
    assert list(r.informed) == [0, 2, 0, 4]


def test_leadership_equals_the_cli() -> None:
    r = agents.leadership(**LEADERSHIP, threads=2)
    cli = cli_json("sim", "leadership", "--fish", "6", "--robots", "0,1", "--duration", "1",
                   "--runs", "1", "--seed", "2")
    assert (r.fish, r.duration_s, r.runs, r.seed) == (6, 1.0, 1, 2)
    pts = cli["points"]
    assert list(r.robots) == [0, 1]
    assert bits(r.accuracy) == bits(np.array([p["accuracy"] for p in pts]))
    assert bits(r.arrived) == bits(np.array([p["arrived"] for p in pts]))
    np.testing.assert_array_equal(r.robot_fraction, [0.0, 1 / 7])
    r1 = agents.leadership(**LEADERSHIP, threads=1)
    assert bits(r1.accuracy) == bits(r.accuracy)


@pytest.mark.parametrize("fn, kw, needle", [
    (agents.states, dict(n=1), "n"),
    (agents.states, dict(n=10, delta_ro=[2.0, 1.0]), "delta_ro"),
    (agents.states, dict(n=10, delta_ro=[float("nan")]), "delta_ro"),
    (agents.states, dict(n=10, delta_ra=float("nan")), "delta_ra"),
    (agents.states, dict(n=10, delta_ra=-1.0), "delta_ra"),
    (agents.states, dict(n=10, measure=0), "steps"),
    (agents.states, dict(n=10, runs=0), "runs"),
    (agents.states, dict(space="4d"), "space"),
    (agents.states, dict(n=-3), "n"),
    (agents.hysteresis, dict(n=10, threads=0), "threads"),
    (agents.informed, dict(fractions=[1.5]), "fraction"),
    (agents.informed, dict(omega=float("nan")), "omega"),
    (agents.informed, dict(sizes=[]), "sizes"),
    (agents.leadership, dict(duration=float("nan")), "duration"),
    (agents.leadership, dict(duration=-1.0), "duration"),
    (agents.leadership, dict(robots=[15]), "robots"),
    (agents.leadership, dict(acceptance=2.0), "acceptance"),
    (agents.leadership, dict(fish=6, runs=0, duration=1.0), "runs"),
])
def test_agents_bad_input(fn: Any, kw: Any, needle: str) -> None:
    with pytest.raises(ParameterError, match=needle):
        fn(**kw)


def test_progress_errors_cancel_the_sweep() -> None:
    def boom(f: float) -> None:
        raise RuntimeError("stop here")

    with pytest.raises(RuntimeError, match="stop here"):
        kw: Dict[str, Any] = dict(STATES, runs=50, threads=1, progress=boom)
        agents.states(**kw)


def test_mixed_shoal_runs_through_sim_run() -> None:
    text = sim.experiment_scenario("mixed_shoal")
    text = text.replace("duration = 40.0", "duration = 1.0").replace("fish = 40", "fish = 5")
    r = sim.run(text)
    sh: Any = r.summary["shoal"]
    assert sh["fish"] == 5
    assert r.agents.shape == (r.t.size, 5, 3)
    assert np.all(np.isfinite(r.agents))
    # Inside the 3 m x 2 m tank.
    assert np.all((r.agents[..., 0] > 0) & (r.agents[..., 0] < 3))
    assert np.all((r.agents[..., 1] > 0) & (r.agents[..., 1] < 2))
    assert sim.run(sim.swim(duration=0.5)).agents.shape[1:] == (0, 3)


# ---- Ctrl-C ----

LONG = {
    "agents.states": "from shoal import agents\nagents.states(n=40, runs=500, settle=200, measure=100, threads=2)",
    "agents.hysteresis": ("from shoal import agents\n"
                          "agents.hysteresis(n=40, runs=200, settle=200, measure=100, threads=2)"),
    "agents.informed": "from shoal import agents\nagents.informed(runs=500, threads=2)",
    "agents.leadership": "from shoal import agents\nagents.leadership(runs=200, duration=5.0, threads=2)",
    "sim.phase_matching": (
        "from shoal import sim\n"
        "sim.phase_matching(speed=0.39, duration=1.5, periods=1, phases=360, threads=2)"),
}


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
@pytest.mark.parametrize("name", sorted(LONG))
def test_sigint_interrupts(name: str) -> None:
    p = subprocess.Popen([sys.executable, "-c", "print('READY', flush=True)\n" + LONG[name]
                          + "\nprint('FINISHED', flush=True)\n"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout is not None and p.stdout.readline().strip() == "READY"
        time.sleep(1.5)
        assert p.poll() is None, "the call ended before the signal"
        sent = time.monotonic()
        os.kill(p.pid, signal.SIGINT)
        out, err = p.communicate(timeout=5.0)
        elapsed = time.monotonic() - sent
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        pytest.fail(f"{name} did not stop within 5 s of SIGINT")
    assert "FINISHED" not in out
    assert "PanicException" not in err, err
    assert "KeyboardInterrupt" in err, err
    assert elapsed < 5.0
