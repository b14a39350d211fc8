"""Hostile-value harness: every public function of ``shoal`` (and its
submodules, recursively through their ``__all__``) is called with each
numeric parameter set in turn to NaN, +-inf, -1, 0, 1e308 and 2**64 - 1,
and each sequence parameter to [] and [nan]. A call must return finite
floats/arrays or raise ValueError / TypeError / OverflowError / a shoal
exception with a one-line message; never crash the interpreter, never
raise PanicException / SystemError, never run longer than CALL_TIMEOUT.

The walk of one function runs in a subprocess, so an abort or a hang is
reported naming the function and the value.
"""

import inspect
import json
import os
import subprocess
import sys
import textwrap

import pytest

import shoal

# Seconds one call may take (hostile values must be rejected by a limit).
CALL_TIMEOUT = 5.0

NUMERIC = ["nan", "inf", "-inf", "-1", "0", "1e308", "2**64-1"]
SEQUENCES = ["[]", "[float('nan')]"]

# Base arguments (Python expressions, evaluated in the worker with `shoal`
# and its submodules imported) for required parameters that are not
# numeric, and small values for calls that run long with their defaults.
BASE = {
    "shoal.control.run": {
        "scenario": "control.Scenario.from_toml('[[fish]]\\naddress = 1\\n[arena]\\nlength = 3.0\\nwidth = 2.0\\n"
        "[controller.goto]\\ntimeout = 60.0\\n[controller.goto.law]\\nnu = 1.5\\n[[controller.goto.target]]\\n"
        "fish = 1\\nx = 2.2\\ny = 1.4\\n')",
        "poses": "'udp://127.0.0.1:0'",
        "duration": "0.2",
    },
    "shoal.cpg.apso": {
        "fitness": "lambda x: float(-(x ** 2).sum())",
        "bounds": "[(-1.0, 1.0), (-1.0, 1.0)]",
        "iterations": "3",
        "particles": "4",
        "repeats": "1",
    },
    "shoal.cpg.load_schedule": {"path": "'/nonexistent-schedule.txt'"},
    "shoal.cpg.servo_pulses": {"theta": "[0.1, 0.2, 0.3]"},
    "shoal.cpg.simulate": {"duration": "0.1"},
    "shoal.formation.coupled_cpgs": {
        "target": "formation.diamond([2, 3])",
        "first_phases": "[0.0, 1.0, 2.0, 3.0, 4.0]",
        "t_end": "0.1",
    },
    "shoal.formation.channel": {
        "target": "formation.diamond([2, 3])",
        "theta0": "formation.random_phases(5, 1)",
        "t_end": "0.1",
    },
    "shoal.formation.diamond": {"lengths": "[2, 3]"},
    "shoal.formation.from_positions": {"positions": "[(0, 0), (1, 1)]"},
    "shoal.formation.graph_from_adjacency": {"a": "[[0.0, 1.0], [1.0, 0.0]]"},
    "shoal.formation.graph_from_edges": {"n": "2", "edges": "[(0, 1), (1, 0)]"},
    "shoal.formation.graph_from_neighbor_lists": {"lists": "[[2], [1]]"},
    "shoal.formation.graph_from_networkx": {"g": "__import__('networkx').path_graph(3)"},
    "shoal.formation.jacobian": {"target": "formation.diamond([2, 3])", "theta": "formation.random_phases(5, 1)"},
    "shoal.formation.laplacian_spectrum": {"target": "formation.diamond([2, 3])"},
    "shoal.formation.lyapunov": {"formation": "formation.diamond([2, 3])", "theta": "formation.random_phases(5, 1)"},
    "shoal.formation.monte_carlo": {"target": "formation.diamond([2, 3])", "runs": "2", "t_end": "1.0"},
    "shoal.formation.order_parameters": {"target": "formation.diamond([2, 3])", "theta": "formation.random_phases(5, 1)"},
    "shoal.formation.random_phases": {"n": "5", "seed": "1"},
    "shoal.formation.simulate": {"target": "formation.diamond([2, 3])", "t_end": "1.0"},
    "shoal.formation.slowest_rate": {"target": "formation.diamond([2, 3])"},
    "shoal.formation.to_networkx": {"target": "formation.diamond([2, 3])"},
    "shoal.games.ch5.correlated_equilibrium": {"a": "[[3.0, 0.0], [5.0, 1.0]]"},
    "shoal.games.ch5.fermi_sweep": {"etas": "[0.5]", "runs": "4", "max_games": "1000"},
    "shoal.games.ch5.flow_grid": {"matrix": "ch5.stage_matrix()", "resolution": "5"},
    "shoal.games.ch5.is_correlated_equilibrium": {
        "a": "[[3.0, 0.0], [5.0, 1.0]]",
        "b": "None",
        "p": "[[0.25, 0.25], [0.25, 0.25]]",
    },
    "shoal.games.ch5.nash_equilibria": {"a": "[[3.0, 0.0], [5.0, 1.0]]"},
    "shoal.games.ch5.replicator": {"matrix": "ch5.stage_matrix()", "x0": "[0.3, 0.3, 0.4]", "t_end": "1.0"},
    "shoal.games.ch5.rest_points": {"matrix": "ch5.stage_matrix()"},
    "shoal.games.ch5.ternary": {"x": "[[0.3, 0.3, 0.4]]"},
    "shoal.games.obstacle.fit": {"n_c": "[1.0, 2.0, 3.0]", "rates": "[0.1, 0.5, 0.9]"},
    "shoal.games.obstacle.goodness_vs_beta": {"betas": "[5.0, 10.0]"},
    "shoal.games.obstacle.parse_table": {"text": "''"},
    "shoal.games.obstacle.success_probability": {"n_c": "[1.0, 2.0]", "threshold": "1.5"},
    "shoal.games.obstacle.sweep": {
        "ns": "[3]",
        "lambdas": "[0.5]",
        "threshold_fracs": "[0.5]",
        "tasks": "100",
        "runs": "2",
    },
    "shoal.games.obstacle.run": {"n": "3", "tasks": "100"},
    "shoal.games.obstacle.evolve": {"n": "3", "tasks": "100"},
    "shoal.link.budget": {"baud": "9600", "fish": "3"},
    "shoal.link.decode": {"data": "b'\\x00'"},
    "shoal.link.encode": {"message": "'heartbeat'"},
    "shoal.link.simulate": {"fish": "1", "duration": "0.5"},
    "shoal.sim.run": {"scenario": "sim.swim(duration=0.1)"},
    "shoal.sim.batch": {"scenarios": "[sim.swim(duration=0.1)]", "seeds": "[1]", "progress": "False"},
    "shoal.sim.tune": {"freqs": "[1.0, 1.5]", "particles": "2", "iterations": "1", "duration": "0.5"},
    "shoal.distributed.sweeps.obstacle_sweep": {
        "ns": "[3]",
        "lambdas": "[0.5]",
        "threshold_fracs": "[0.5]",
        "tasks": "100",
        "runs": "2",
        "beta": "10.0",
        "progress": "False",
    },
    "shoal.distributed.sweeps.fermi_sweep": {"etas": "[0.5]", "runs": "4", "max_games": "1000", "progress": "False"},
    "shoal.distributed.sweeps.monte_carlo": {
        "graph": "formation.diamond([2, 3]).graph()",
        "runs": "2",
        "t_end": "1.0",
        "progress": "False",
    },
    "shoal.distributed.sweeps.sim_batch": {"scenarios": "[sim.swim(duration=0.1)]", "seeds": "[1]", "progress": "False"},
    "shoal.distributed.tune.tune": {
        "freqs": "[1.0, 1.5]",
        "particles": "2",
        "iterations": "1",
        "duration": "0.5",
        "progress": "False",
    },
    "shoal.distributed.engine.run_units": {"kind": "'x'", "description": "{}", "units": "[]", "progress": "False"},
    "shoal.distributed.store.sweep_hash": {"description": "{}"},
    "shoal.sim.load": {"path": "'scenarios/default.toml'"},
    "shoal.sim.normalize": {"scenario": "sim.swim(duration=0.1)"},
    "shoal.sim.measure": {"freq": "1.0", "duration": "0.2", "settle": "0.1"},
    "shoal.sim.swim": {"duration": "0.1"},
    "shoal.sim.turn": {"duration": "0.1"},
    "shoal.sim.obstacle": {"duration": "0.1"},
    "shoal.sim.formation": {"duration": "0.1"},
    # The experiments of issues 18 and 19 (test_experiments.py's reduced sizes).
    "shoal.sim.experiment_scenario": {"name": "'phase_matching'"},
    "shoal.sim.phase_matching": {"distances": "[1.3, 1.5]", "phases": "4", "periods": "1",
                                 "speed": "0.39", "duration": "1.5"},
    "shoal.sim.formation_energy": {"groups": "['pair']", "controllers": "[{'kind': 'antiphase'}]",
                                   "seeds": "2", "speed": "0.39", "settle": "1.0",
                                   "coupling_start": "0.5", "duration": "2.0"},
    "shoal.agents.states": {"n": "12", "delta_ro": "[0.0, 2.0, 12.0]", "settle": "60", "measure": "30"},
    "shoal.agents.hysteresis": {"n": "12", "delta_ro": "[0.0, 2.0, 12.0]", "settle": "60", "measure": "30"},
    "shoal.agents.informed": {"sizes": "[10, 20]", "fractions": "[0.0, 0.2]", "steps": "90", "runs": "2"},
    "shoal.agents.leadership": {"fish": "6", "robots": "[0, 1]", "duration": "1.0", "runs": "1"},
}

# Defects found by the harness that are not fixed yet, as (function,
# parameter, value) -> reason. Empty: every defect it found is fixed.
XFAIL: dict = {}


def _functions():
    """(qualified name, module name, attribute) of every public function."""
    seen, out = set(), []

    def walk(mod):
        if mod.__name__ in seen:
            return
        seen.add(mod.__name__)
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if inspect.ismodule(obj):
                if obj.__name__.startswith("shoal"):
                    walk(obj)
            elif inspect.isfunction(obj) or inspect.isbuiltin(obj):
                q = "%s.%s" % (obj.__module__, obj.__name__)
                if q not in {o[0] for o in out}:
                    out.append((q, mod.__name__, name))

    walk(shoal)
    return sorted(out)


WORKER = textwrap.dedent(
    r'''
    import inspect, json, math, sys, typing
    import numpy as np
    import shoal
    from shoal import control, cpg, fish, formation, games, link, sim
    from shoal.games import obstacle, ch5
    qual, modname, attr, base, numeric, seqs = json.loads(sys.argv[1])
    mod = sys.modules[modname]
    f = getattr(mod, attr)
    env = dict(globals())
    base = {k: eval(v, env) for k, v in base.items()}
    try:
        sig = inspect.signature(f)
        hints = typing.get_type_hints(f)
    except Exception:
        sig, hints = inspect.signature(f), {}

    def kind(p):
        t = hints.get(p.name, p.annotation)
        s = str(t)
        d = p.default
        if t in (int, float) or s in ("int", "float", "typing.Optional[float]", "typing.Optional[int]", "Optional[float]", "Optional[int]") or (isinstance(d, (int, float)) and not isinstance(d, bool)):
            return "num"
        if "Sequence" in s or "List[" in s or "list[" in s or "Iterable" in s:
            return "seq"
        return None

    def finite(r, depth=0):
        if depth > 6:
            return True
        if isinstance(r, bool) or r is None or isinstance(r, (str, bytes)):
            return True
        if isinstance(r, (int,)):
            return True
        if isinstance(r, float):
            return math.isfinite(r)
        if isinstance(r, np.ndarray):
            return r.dtype.kind not in "fc" or bool(np.all(np.isfinite(r)))
        if isinstance(r, dict):
            return all(finite(v, depth + 1) for v in r.values())
        if isinstance(r, (list, tuple)):
            return all(finite(v, depth + 1) for v in r[:10000])
        return True

    def call(kwargs):
        args, kw = [], {}
        for p in sig.parameters.values():
            if p.name not in kwargs:
                continue
            if p.kind == p.POSITIONAL_ONLY:
                args.append(kwargs[p.name])
            else:
                kw[p.name] = kwargs[p.name]
        return f(*args, **kw)

    params = [p for p in sig.parameters.values() if p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]
    missing = [p.name for p in params if p.default is p.empty and p.name not in base and kind(p) != "num"]
    if missing:
        print(json.dumps({"status": "nobase", "missing": missing}), flush=True)
        sys.exit(0)
    cases = [("<base>", None)]
    for p in params:
        k = kind(p)
        vals = numeric if k == "num" else seqs if k == "seq" else []
        for v in vals:
            cases.append((p.name, v))
    for name, v in cases:
        kwargs = dict(base)
        for p in params:
            if p.default is p.empty and p.name not in kwargs:
                kwargs[p.name] = 1
        if v is not None:
            kwargs[name] = eval(v, {"nan": float("nan"), "inf": float("inf")})
        print(json.dumps({"status": "call", "param": name, "value": v}), flush=True)
        try:
            r = call(kwargs)
        except (ValueError, TypeError, OverflowError, shoal.ShoalError) as e:
            msg = str(e)
            ok = "\n" not in msg.strip()
            print(json.dumps({"status": "ok" if ok else "bad", "why": "raised " + type(e).__name__ + ": " + msg[:200]}), flush=True)
            continue
        except BaseException as e:
            print(json.dumps({"status": "bad", "why": "raised %s.%s: %s" % (type(e).__module__, type(e).__name__, str(e)[:200])}), flush=True)
            continue
        if v is None or finite(r):
            print(json.dumps({"status": "ok", "why": "returned"}), flush=True)
        else:
            print(json.dumps({"status": "bad", "why": "returned non-finite values"}), flush=True)
    print(json.dumps({"status": "done"}), flush=True)
    '''
)


def _walk(qual, modname, attr):
    """Runs the worker; returns (problems, nobase)."""
    import selectors

    arg = json.dumps([qual, modname, attr, BASE.get(qual, {}), NUMERIC, SEQUENCES])
    p = subprocess.Popen(
        [sys.executable, "-c", WORKER, arg],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )
    sel = selectors.DefaultSelector()
    sel.register(p.stdout, selectors.EVENT_READ)
    problems, xfailed, current, nobase, done = [], [], None, None, False
    timeout = 60.0  # import and base values
    while True:
        if not sel.select(timeout):
            p.kill()
            problems.append("%s(%s=%s): ran longer than %s s" % (qual, current and current[0], current and current[1], CALL_TIMEOUT))
            break
        line = p.stdout.readline()
        if not line:
            break
        msg = json.loads(line)
        if msg["status"] == "call":
            current = (msg["param"], msg["value"])
            timeout = CALL_TIMEOUT
        elif msg["status"] == "bad":
            key = (qual, current[0], current[1])
            if key in XFAIL:
                xfailed.append("%s(%s=%s): %s" % (qual, current[0], current[1], XFAIL[key]))
            else:
                problems.append("%s(%s=%s): %s" % (qual, current[0], current[1], msg["why"]))
        elif msg["status"] == "nobase":
            nobase = msg["missing"]
        elif msg["status"] == "done":
            done = True
    err = p.stderr.read()
    p.wait()
    if not done and nobase is None and not problems:
        problems.append("%s(%s=%s): the interpreter died (rc %s): %s" % (qual, current and current[0], current and current[1], p.returncode, err[-500:]))
    return problems, xfailed, nobase


FUNCTIONS = _functions()


@pytest.mark.parametrize("qual,modname,attr", FUNCTIONS, ids=[f[0] for f in FUNCTIONS])
def test_hostile_values(qual, modname, attr):
    problems, xfailed, nobase = _walk(qual, modname, attr)
    assert nobase is None, "%s has required parameters %s with no base value in BASE" % (qual, nobase)
    assert not problems, "\n".join(problems)
    if xfailed:
        pytest.xfail("; ".join(xfailed))
