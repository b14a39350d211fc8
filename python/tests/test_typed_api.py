"""Issue 14, item 3: the native functions take real keyword arguments and
return typed records, constants and presets come from Rust, the games
package imports as documented, the CPG model parses through shoal-cpg's
ModelSpec, and the package ships the `shoal` command line."""

from __future__ import annotations

import io
import math
import os
import pydoc
import re
import subprocess
import sys
from pathlib import Path
from typing import Callable, List, Optional, Sequence, Tuple

import numpy as np
import pytest

import shoal
from shoal import _shoal, cpg, link, sim
from shoal.errors import ParameterError, ParseError

ROOT = Path(__file__).resolve().parents[2]
STUB = ROOT / "python" / "shoal" / "_shoal.pyi"


# ---- typed stubs, keyword arguments ----


def test_stub_has_no_option_bags_or_untyped_records() -> None:
    text = STUB.read_text(encoding="utf-8")
    assert text.count("Dict[str, Any]") == 0
    assert "options:" not in text
    assert re.search(r"->\s*Any\b", text) is None


def test_option_dicts_are_gone_and_keywords_are_checked() -> None:
    # The old calling convention (a trailing dict) is a TypeError now ...
    with pytest.raises(TypeError):
        _shoal.CpgModel("linear", 1.0, [0.5, 0.5], [0.1], None, {"method": "rk4"})  # type: ignore[misc]
    with pytest.raises(TypeError):
        _shoal.apso_optimize(lambda x: 0.0, [(0.0, 1.0)], {"seed": 1})  # type: ignore[misc]
    with pytest.raises(TypeError):
        _shoal.obstacle_sweep([2], [0.5], [0.5], 10, 1, {"seed": 1})  # type: ignore[misc]
    # ... and a misspelt keyword names itself.
    with pytest.raises(TypeError, match="particle"):
        _shoal.apso_optimize(lambda x: 0.0, [(0.0, 1.0)], particle=3)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match="lit"):
        _shoal.obstacle_evolve(3, 0.5, [(1, 1.0)], 5, lit=True)  # type: ignore[call-arg]
    # Keywords are keyword-only.
    with pytest.raises(TypeError):
        _shoal.obstacle_evolve(3, 0.5, [(1, 1.0)], 5, 1)  # type: ignore[misc]


def test_keywords_reach_the_engine() -> None:
    a = _shoal.obstacle_evolve(4, 0.5, [(1, 1.6)], 50, seed=3, run=1)
    b = _shoal.obstacle_evolve(4, 0.5, [(1, 1.6)], 50, seed=3, run=1)
    c = _shoal.obstacle_evolve(4, 0.5, [(1, 1.6)], 50, seed=4, run=1)
    assert np.array_equal(a["personalities"], b["personalities"])
    assert not np.array_equal(a["personalities"], c["personalities"])
    lit = _shoal.obstacle_evolve(4, 0.5, [(1, 1.6)], 50, seed=3, run=1, literal=True)
    assert not np.array_equal(a["initiator"], lit["initiator"])
    # beta changes the success law; initial the starting personalities.
    r1 = _shoal.obstacle_run(4, 0.5, [(1, 1.6)], 50, 4, seed=1, beta=2.0, threads=1)
    r2 = _shoal.obstacle_run(4, 0.5, [(1, 1.6)], 50, 4, seed=1, threads=1)
    assert r1["beta"] == 2.0 and r2["beta"] == shoal.games.obstacle.BETA
    assert r1["success_rate"] != r2["success_rate"]
    # APSO: the settings are applied (evaluations = particles * repeats * (iterations + 1)).
    res = _shoal.apso_optimize(lambda x: -float(x[0] ** 2), [(-1.0, 1.0)], particles=3, iterations=2, repeats=1)
    assert res["evaluations"] == 3 * 1 * 3
    assert list(res["history"]["iteration"]) == [0, 1, 2]
    default = cpg.apso(lambda x: -float(x[0] ** 2), [(-1.0, 1.0)])
    assert default["evaluations"] == 10 * 5 * 13  # Apso::new: 10 particles, 5 repeats, 12 iterations


def test_records_have_the_documented_keys() -> None:
    layer = cpg.TransitionLayer()
    c = layer.command(1.0, 0.2)
    assert set(c) == {"freq", "amplitudes", "biases", "offsets"}
    _, clamped = layer.command_clamped(99.0, 0.0)
    assert set(clamped) == {"freq"}
    s = cpg.LinearCpg(1.0, [0.5, 0.5, 0.5], [-0.7, -1.6]).get_state()
    assert set(s) == {"r", "dr", "x", "dx", "phi", "dphi"}
    assert set(link.budget(9600, 3)) >= {"bytes_per_s", "max_phase_hz"}
    specs = link.message_specs()
    assert [s["name"].lower() for s in specs] == list(link.MESSAGE_TYPES)


# ---- the CPG model through shoal-cpg's ModelSpec ----


def test_ijspeert_has_no_exact_method_as_in_the_cli() -> None:
    with pytest.raises(ParameterError, match="no exact method"):
        cpg.IjspeertCpg(1.0, [0.5, 0.5], [0.2], method="exact")
    with pytest.raises(ParameterError, match="no exact method"):
        cpg.simulate("ijspeert", 1.0, [0.5, 0.5], [0.2], [0.0, 0.0], duration=0.1, method="exact")
    with pytest.raises(ParameterError, match="no exact method"):
        _shoal.CpgModel("ijspeert:exact", 1.0, [0.5, 0.5], [0.2])
    with pytest.raises(ValueError, match="unknown integration method"):
        cpg.LinearCpg(1.0, [0.5, 0.5], [0.2], method="euler")
    with pytest.raises(ParameterError, match="not both"):
        _shoal.CpgModel("linear:rk4", 1.0, [0.5, 0.5], [0.2], method="rk4")


def test_model_spec_text_forms() -> None:
    m = _shoal.CpgModel("Linear:RK4", 1.0, [0.5, 0.5], [0.2])
    assert (m.model, m.method) == ("linear", "rk4")
    assert _shoal.CpgModel("linear", 1.0, [0.5, 0.5], [0.2]).method == "exact"
    assert _shoal.CpgModel("ijspeert", 1.0, [0.5, 0.5], [0.2]).method == "rk4"
    ij = cpg.IjspeertCpg(1.0, [0.5, 0.5], [0.2], [0.0, 0.0])
    assert (ij.model, ij.method) == ("ijspeert", "rk4")
    assert cpg.LinearCpg(1.0, [0.5, 0.5], [0.2], [0.0, 0.0], method="rk4").method == "rk4"
    # "model:method" and method= give the same numbers.
    args = (1.0, [0.5, 0.5], [0.2], [0.0, 0.0])
    a = cpg.simulate("linear:rk4", *args, duration=0.5)
    b = cpg.simulate("linear", *args, duration=0.5, method="rk4")
    e = cpg.simulate("linear", *args, duration=0.5)
    assert np.array_equal(a[1], b[1]) and not np.array_equal(a[1], e[1])
    ij = cpg.simulate("ijspeert", *args, duration=0.5)
    assert np.array_equal(ij[1], cpg.simulate("ijspeert", *args, duration=0.5, method="rk4")[1])


# ---- constants, presets and schedules from Rust ----


def test_obstacle_presets_are_the_engines() -> None:
    from shoal.games import obstacle

    assert obstacle.TABLE_6_3 == (
        (2, 1, 1.93, 0.4158, 0.41),
        (3, 1, 2.75, 0.9109, 0.86),
        (4, 1, 2.88, 1.6949, 0.87),
        (5, 1, 3.37, 2.2673, 0.91),
        (3, 2, 2.75, 0.5545, 0.56),
        (4, 2, 3.10, 0.7723, 0.66),
        (5, 2, 3.96, 0.9109, 0.76),
        (5, 3, 4.79, 0.6931, 0.69),
    )
    assert obstacle.TABLE_6_2[2][0] == 4.818
    assert obstacle.BETA == 10.0
    assert obstacle.SWEEP_N == (2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 20, 30)
    assert obstacle.SWEEP_LAMBDAS == tuple(k / 10 for k in range(1, 10))
    assert obstacle.SWEEP_THRESHOLD_FRACS == tuple(k / 10 for k in range(1, 11))
    assert (obstacle.SIM_TASKS, obstacle.SWEEP_RUNS, obstacle.EXPERIMENT_TASKS) == (10_000, 100, 100)
    assert obstacle.changed_schedule(10) == [(1, 0.1 * 10), (2001, 0.9 * 10), (4001, 0.1 * 10)]
    assert obstacle.changed_schedule(7) == [(1, 0.1 * 7), (2001, 0.9 * 7), (4001, 0.1 * 7)]
    figs = iter(["6.13", "6.14", "6.15", "6.16", "6.17", "6.18"])
    assert obstacle.fixed_tasks() == [
        {"figure": next(figs), "n": 10, "lam": lam, "threshold": tf * 10, "tasks": 10_000}
        for tf in (0.1, 0.4, 0.9)
        for lam in (0.4, 0.9)
    ]
    assert obstacle.changed_tasks() == [
        {"figure": f, "n": 10, "lam": lam, "segments": obstacle.changed_schedule(10), "tasks": 10_000}
        for f, lam in (("6.35", 0.1), ("6.36", 0.4), ("6.37", 0.9))
    ]


def test_link_names_and_direct_conversion() -> None:
    assert link.MESSAGE_TYPES == tuple(_shoal.LINK_MESSAGE_TYPES)
    assert link.MESSAGE_TYPES[3] == "set_gait"
    wire = _shoal.link_encode({"seq": 7, "dst": 3, "message": {"type": "set_cpg", "nu": 1.5,
                                                                 "r": (0.1, 0.2, 0.3), "bias": [0.5, 1.0],
                                                                 "x": np.array([0.0, 0.1, 0.0]).tolist()}})
    p = _shoal.link_decode(wire)
    assert (p["seq"], p["src"], p["dst"], p["epoch"]) == (7, 0, 3, 0)
    assert all(type(p[k]) is int for k in ("seq", "src", "dst", "flags", "epoch"))
    assert p["message"]["type"] == "set_cpg" and isinstance(p["message"]["r"], list)
    with pytest.raises(ParameterError):
        _shoal.link_encode({"message": {"type": "set_gait", "nu": object()}})  # type: ignore[dict-item]


# The f-string builders sim.py had before the scenarios came from Rust: the
# builders must give the same scenarios (same seed, same run).


def _old_commands(cmds: List[Tuple[float, float, float]]) -> str:
    return "".join(
        f"\n[[command]]\nt = {float(t)!r}\nfreq = {float(f)!r}\noffset = {float(x)!r}\n" for t, f, x in cmds
    )


def _old_swim(kind: str, freq: float, offset: float, duration: float, seed: int = 1, dt: float = 0.001) -> str:
    return (f'kind = "{kind}"\nseed = {int(seed)}\ndt = {float(dt)!r}\n'
            f"duration = {float(duration)!r}\n" + _old_commands([(0.0, freq, offset)]))


def _old_obstacle(fish: int = 5, number: int = 1, tasks: int = 100, seed: int = 1,
                  fixed_pushers: Optional[int] = None, dt: float = 0.002) -> str:
    extra = f"fixed_pushers = {int(fixed_pushers)}\n" if fixed_pushers is not None else ""
    return (f'kind = "obstacle"\nseed = {int(seed)}\ndt = {float(dt)!r}\nlog_period = 0.2\n'
            "[tank]\nlength = 3.0\nwidth = 2.0\n"
            f"[obstacle]\nnumber = {int(number)}\nfish = {int(fish)}\ntasks = {int(tasks)}\n" + extra)


def _old_formation(diamond: Sequence[int] = (2, 3, 2), gamma: float = 1.5, duration: float = 20.0,
                   freq: float = 1.0, bits: int = 16, delay: float = 0.02, rate: float = 5.0,
                   coupling: bool = True, coupling_start: float = 2.0, loss: float = 0.0,
                   estimator: str = "sample", initial_phases: Optional[Sequence[float]] = None,
                   tank_length: float = 10.0, seed: int = 1, dt: float = 0.001,
                   log_period: float = 0.04) -> str:
    extra = ""
    if initial_phases is not None:
        extra = "initial_phases = [" + ", ".join(repr(float(p)) for p in initial_phases) + "]\n"
    return (f'kind = "formation"\nseed = {int(seed)}\ndt = {float(dt)!r}\n'
            f"duration = {float(duration)!r}\nlog_period = {float(log_period)!r}\n"
            f"[tank]\nlength = {float(tank_length)!r}\nwidth = 2.0\n"
            "[formation]\n"
            f"diamond = [{', '.join(str(int(c)) for c in diamond)}]\n"
            f"gamma = {float(gamma)!r}\nfreq = {float(freq)!r}\nbits = {int(bits)}\n"
            f"delay = {float(delay)!r}\nrate = {float(rate)!r}\n"
            f"coupling = {'true' if coupling else 'false'}\n"
            f"coupling_start = {float(coupling_start)!r}\nloss = {float(loss)!r}\n"
            f'estimator = "{estimator}"\n' + extra)


def test_scenario_builders_come_from_rust_and_match_the_old_files() -> None:
    n = sim.normalize
    assert n(sim.swim()) == n(_old_swim("swim", 2.5, 0.0, 20.0))
    assert n(sim.swim(1.5, -0.2, 3.0, seed=4, dt=0.002)) == n(_old_swim("swim", 1.5, -0.2, 3.0, 4, 0.002))
    assert n(sim.turn()) == n(_old_swim("turn", 1.0, 1.0, 30.0))
    # Scenario::obstacle (as `shoal sim obstacle`) writes duration = 0, the
    # old text left the default 20 s: an obstacle run ends with its tasks and
    # never reads it.
    def ob(text: str) -> str:
        return re.sub(r"(?m)^duration = .*$", "duration = -", n(text))

    assert ob(sim.obstacle()) == ob(_old_obstacle())
    assert ob(sim.obstacle(fish=3, number=2, tasks=7, seed=9, fixed_pushers=2)) == ob(
        _old_obstacle(3, 2, 7, 9, 2)
    )
    assert ob(sim.obstacle()) != ob(_old_obstacle(fish=4))
    assert n(sim.formation()) == n(_old_formation())
    kw = dict(diamond=[1, 2, 1], gamma=0.7, duration=4.0, freq=1.5, bits=12, delay=0.01, rate=4.0,
              coupling=False, coupling_start=1.0, loss=0.1, estimator="hold",
              initial_phases=[0.1, 0.2, 0.3, 0.4], tank_length=3.0, seed=5, dt=0.002, log_period=0.08)
    assert n(sim.formation(**kw)) == n(_old_formation(**kw))  # type: ignore[arg-type]
    # Defaults differ from the values given: the comparison can fail.
    assert n(sim.formation()) != n(sim.formation(gamma=0.7))
    with pytest.raises(ParameterError, match="estimator"):
        sim.formation(estimator="guess")
    with pytest.raises(ParseError):
        sim.run(sim.swim(freq=9.0))


def test_sim_summary_is_a_dict_without_json_text() -> None:
    d = _shoal.sim_run(sim.swim(duration=0.3))
    assert "summary_json" not in d
    assert isinstance(d["summary"], dict) and d["summary"]["kind"] == "swim"


# ---- shoal.games is a package ----


def test_games_obstacle_imports_and_help_lists_the_functions() -> None:
    out = subprocess.run(
        [sys.executable, "-c", "import shoal.games.obstacle as o; print(o.BETA, o.evolve.__module__)"],
        capture_output=True, text=True, check=True,
    )
    assert out.stdout.split() == ["10.0", "shoal.games.obstacle"]
    import shoal.games

    text = pydoc.render_doc(shoal.games, renderer=pydoc.plaintext)
    for name in ("nash_equilibria", "rest_points", "fermi_sweep", "snowdrift", "table_5_1"):
        assert re.search(rf"^\s+{name}\(", text, re.M), name
    assert "obstacle" in text and "ch5" in text


# ---- the command line in the package ----


def test_cli_runs_the_command_line() -> None:
    code = (
        "import sys\nfrom shoal import _shoal\n"
        "rc = _shoal.cli(sys.argv[1:])\nsys.stdout.flush()\nsys.exit(rc)\n"
    )
    ok = subprocess.run([sys.executable, "-c", code, "--help"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    assert "Usage: shoal" in ok.stdout
    bad = subprocess.run([sys.executable, "-c", code, "no-such-command"], capture_output=True, text=True)
    assert bad.returncode == 2
    assert "no-such-command" in bad.stderr
    via_module = subprocess.run([sys.executable, "-m", "shoal._cli", "--version"], capture_output=True, text=True)
    assert via_module.returncode == 0 and shoal.__version__ in via_module.stdout


def test_pyproject_declares_the_console_script_and_the_wheel_profile() -> None:
    text = (ROOT / "pyproject.toml").read_text(encoding="utf-8")
    assert re.search(r'^shoal = "shoal\._cli:main"$', text, re.M)
    assert re.search(r'^profile = "wheel"$', text, re.M)
    cargo = (ROOT / "Cargo.toml").read_text(encoding="utf-8")
    wheel = cargo.split("[profile.wheel]", 1)[1].split("\n[", 1)[0]
    assert 'inherits = "release"' in wheel and "debug = 0" in wheel and "strip = true" in wheel


# ---- defaults belong to the native functions ----


def test_wrappers_leave_the_defaults_to_rust() -> None:
    """The .py wrappers spell no default value of their own: a setting not
    given is None and the native function (python/src/*.rs) fills in the
    crate's default."""
    import inspect

    from shoal import formation
    from shoal.games import ch5

    checked: List[Callable[..., object]] = [
        link.encode, link.budget, link.simulate,
        ch5.snowdrift, ch5.stage_matrix, ch5.mutual_cooperation, ch5.equilibria, ch5.table_5_1,
        ch5.fermi_sweep, ch5.replicator, ch5.flow_grid, ch5.is_correlated_equilibrium,
        sim.swim, sim.turn, sim.obstacle, sim.measure, sim.formation,
        formation.simulate, formation.jacobian, formation.monte_carlo,
        formation.channel, formation.coupled_cpgs, cpg.servo_pulses, cpg.simulate,
    ]
    for f in checked:
        for p in inspect.signature(f).parameters.values():
            d = p.default
            numeric = isinstance(d, (int, float, tuple)) and not isinstance(d, bool)
            assert not numeric, f"{f.__module__}.{f.__qualname__}({p.name}={d!r})"


def test_native_defaults_are_the_documented_values() -> None:
    from shoal import formation

    theta = [0.0, math.pi / 4, 3.0, -3.0]
    assert cpg.servo_pulses(theta) == cpg.servo_pulses(
        theta, center_us=1500.0, us_per_rad=1800.0 / math.pi, min_us=600.0, max_us=2400.0
    )
    pair = formation.graph_from_neighbor_lists([[2], [1]])
    a = formation.channel(pair, [2.79, 2.88], 2.0)
    b = formation.channel(pair, [2.79, 2.88], 2.0, dt=0.01, omega=4.69, gamma=1.5,
                          sample_period=0.01, delay=0.0, receiver="from-sample",
                          steady_fraction=0.2)
    np.testing.assert_array_equal(a["errors"], b["errors"])
    assert a["steady_max"] == b["steady_max"]
    c = formation.coupled_cpgs(pair, [2.79, 2.88], 3.0)
    d = formation.coupled_cpgs(pair, [2.79, 2.88], 3.0, dt=1e-3, sample=0.01, omega=4.69,
                               amplitudes=(0.26, 0.44, 0.52), biases=(-1.33, -1.85),
                               alpha=8.72, mu=4.36, gamma=1.5, t_on=2.0)
    for x, y in zip(c, d):
        np.testing.assert_array_equal(x, y)
    assert len(formation.coupled_cpgs(pair, [2.79, 2.88])[0]) == 3001  # 30 s every 10 ms
    g = formation.diamond([2, 3, 2]).graph()
    s1 = formation.simulate(g, t_end=5.0)
    s2 = formation.simulate(g, formation.random_phases(len(g), 1), t_end=5.0, dt=0.01,
                            omega=0.0, gamma=1.0, sample_interval=0.1)
    np.testing.assert_array_equal(s1.phases, s2.phases)
    np.testing.assert_array_equal(s1.times, s2.times)
    assert formation.simulate(g, sample_interval=50.0).times[-1] == pytest.approx(200.0)
    j = formation.jacobian(g, g.antiphase_point())
    np.testing.assert_array_equal(j, formation.jacobian(g, g.antiphase_point(), omega=0.0, gamma=1.0))
    m1 = formation.monte_carlo(g, 3, t_end=5.0)
    m2 = formation.monte_carlo(g, 3, seed=1, t_end=5.0, dt=0.02, tol=1e-6, omega=0.0, gamma=1.0)
    np.testing.assert_array_equal(m1["final_errors"], m2["final_errors"])
    assert sim.normalize(sim.obstacle()) == sim.normalize(sim.obstacle(dt=0.002))
    assert link.budget(9600, 5) == link.budget(9600, 5, 1.0, 1.0)
    assert link.encode("stop") == link.encode("stop", seq=0, src=0, dst=255, flags=0, epoch=0)
    from shoal.games import ch5

    np.testing.assert_array_equal(ch5.stage_matrix(), ch5.stage_matrix(ch5.THESIS_STRATEGIES, 1.5, 1.0, 5, 0.5))
    np.testing.assert_array_equal(ch5.snowdrift()[0], ch5.snowdrift(1.5, 1.0, 0.5)[0])
    assert [(r.kind, r.cls) for r in ch5.equilibria()] == [
        (r.kind, r.cls) for r in ch5.equilibria(k=0.45)
    ]
