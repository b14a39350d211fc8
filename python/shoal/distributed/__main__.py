"""``python -m shoal.distributed``: shoal's sweeps on a Dask cluster from
the command line.

    python -m shoal.distributed sweep --preset thesis --scheduler tcp://HOST:8786 --store DIR
    python -m shoal.distributed fermi --scheduler tcp://HOST:8786 --store DIR
    python -m shoal.distributed monte-carlo --diamond 2,3,2 --runs 1000 --local 2 --store DIR
    python -m shoal.distributed sim scenarios/obstacle.toml --seeds 1-20 --scheduler ...
    python -m shoal.distributed tune --scheduler tcp://HOST:8786 --store DIR

Where the units run: ``--scheduler ADDRESS`` (a running ``dask scheduler``),
``--local N`` (a LocalCluster of N single-threaded worker processes on this
machine) or ``--threads N`` (a thread pool of this process, no Dask);
``--store DIR`` keeps every finished unit, and the same command resumes
after Ctrl-C or a lost scheduler. ``--in-process`` runs the one native
call instead (no units, no store), for comparison. The result goes to
``--output FILE`` as JSON (``{"result": ..., "report": ...}``), written
when the sweep is complete. Usage errors exit 2, failures 1, Ctrl-C 130.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import tempfile
from dataclasses import asdict
from typing import Any, Dict, Iterator, List, Optional, Sequence

import numpy as np

from ..errors import ShoalError
from .engine import RunReport


def _floats(text: str) -> List[float]:
    try:
        out = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not out or not all(math.isfinite(v) for v in out):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    return out


def _ints(text: str) -> List[int]:
    out: List[int] = []
    try:
        for part in text.split(","):
            if "-" in part.strip()[1:]:
                a, b = part.split("-", 1)
                lo, hi = int(a), int(b)
                if hi < lo:
                    raise ValueError
                out.extend(range(lo, hi + 1))
            else:
                out.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected integers or ranges like 1-20, got {text!r}") from None
    if not out or min(out) < 0:
        raise argparse.ArgumentTypeError(f"expected non-negative integers, got {text!r}")
    return out


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {v}")
    return v


def _positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return v


def _where(p: argparse.ArgumentParser, in_process: bool = True) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--scheduler", metavar="ADDRESS", help="a running dask scheduler, e.g. tcp://HOST:8786")
    g.add_argument("--local", metavar="N", type=_positive_int,
                   help="a LocalCluster of N single-threaded worker processes here")
    g.add_argument("--threads", metavar="N", type=_positive_int, help="a thread pool here (no Dask)")
    if in_process:
        g.add_argument("--in-process", action="store_true",
                       help="the one native call (no units, no store), for comparison")
    p.add_argument("--connect-timeout", metavar="SECONDS", type=_positive_float, default=30.0,
                   help="how long to wait for --scheduler (default 30 s)")
    p.add_argument("--store", metavar="DIR", help="keep finished units here; the same command resumes")
    p.add_argument("-o", "--output", metavar="FILE", help="write the result as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m shoal.distributed", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("sweep", help="the chapter 6 obstacle-game sweep (section 6.4.2)")
    s.add_argument("--preset", choices=["thesis", "reduced"], default="thesis",
                   help="thesis: 12 N x 9 lambda x 10 T/N, 100 runs of 10^4 tasks (1.08e9 tasks); "
                        "reduced: 4 x 3 x 3, 20 runs of 10^4 tasks")
    s.add_argument("--ns", type=_ints, help="group sizes (replace the preset's)")
    s.add_argument("--lambdas", type=_floats, help="update rates")
    s.add_argument("--threshold-fracs", type=_floats, help="T / N values")
    s.add_argument("--tasks", type=_positive_int, help="tasks per run")
    s.add_argument("--runs", type=_positive_int, help="runs per point")
    s.add_argument("--seed", type=int, default=0, help="master seed (default 0)")
    s.add_argument("--unit-runs", type=_positive_int, help="runs per unit (default: ~2e7 fish-tasks per unit)")
    _where(s)

    f = sub.add_parser("fermi", help="the Fermi process over eta (Fig. 5.3)")
    f.add_argument("--etas", type=_floats, help="learning coefficients (default: the thesis's 41)")
    f.add_argument("--runs", type=_positive_int, help="runs per eta (default 10 000)")
    f.add_argument("--seed", type=int, help="master seed (default 1)")
    f.add_argument("--population", type=_positive_int, help="population size (default 12)")
    f.add_argument("--unit-runs", type=_positive_int, help="runs per unit")
    _where(f)

    m = sub.add_parser("monte-carlo", help="the formation Monte Carlo (Theorem 4.2.5)")
    m.add_argument("--diamond", type=_ints, required=True, help="column lengths, e.g. 2,3,2")
    m.add_argument("--runs", type=_positive_int, required=True, help="random initial conditions")
    m.add_argument("--seed", type=int, help="master seed (default 1)")
    m.add_argument("--t-end", type=float, help="duration of each run, s (default 150)")
    m.add_argument("--dt", type=float, help="RK4 step, s (default 0.02)")
    m.add_argument("--tol", type=float, help="antiphase tolerance (default 1e-6)")
    m.add_argument("--unit-runs", type=_positive_int, help="runs per unit")
    _where(m)

    b = sub.add_parser("sim", help="simulations: scenarios x seeds (e.g. the simulated Table 6.3)")
    b.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario files (.toml)")
    b.add_argument("--seeds", type=_ints, required=True, help="seeds, e.g. 1-20 or 1,5,9")
    _where(b, in_process=False)

    t = sub.add_parser("tune", help="APSO gait tuning on the simulator (section 3.2)")
    t.add_argument("--freqs", type=_floats, help="frequencies, Hz (default 0.5 to 3.0 in 0.25 steps)")
    t.add_argument("--particles", type=_positive_int, help="swarm size (default 10)")
    t.add_argument("--iterations", type=_positive_int, help="APSO iterations (default 12)")
    t.add_argument("--duration", type=float, help="simulated seconds per evaluation (default 8)")
    t.add_argument("--seed", type=int, help="master seed (default 1)")
    _where(t)
    return ap


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if hasattr(v, "__dataclass_fields__"):
        return _jsonable(asdict(v))
    return v


@contextlib.contextmanager
def _client(a: argparse.Namespace) -> Iterator[Optional[Any]]:
    if a.scheduler:
        from dask.distributed import Client

        with Client(a.scheduler, timeout=a.connect_timeout) as c:  # type: ignore[no-untyped-call]
            yield c
    elif a.local:
        from dask.distributed import Client, LocalCluster

        with LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=a.local, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cl, Client(cl) as c:  # type: ignore[no-untyped-call]
            yield c
    else:
        yield None


def _write(path: str, doc: Dict[str, Any]) -> None:
    d = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp-", suffix=".json")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(doc, f, indent=1, allow_nan=True)
            f.write("\n")
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _run(a: argparse.Namespace, ap: argparse.ArgumentParser) -> Dict[str, Any]:
    from . import sweeps
    from .tune import tune as distributed_tune

    in_process = getattr(a, "in_process", False)
    if not a.scheduler and a.connect_timeout != 30.0:
        ap.error("--connect-timeout applies to --scheduler only")
    if in_process and (a.store or getattr(a, "unit_runs", None)):
        ap.error("--in-process runs one native call: --store and --unit-runs do not apply")
    if a.output is not None:
        # Fails now, not after the sweep, if the file cannot be written.
        d = os.path.dirname(os.path.abspath(a.output))
        if not os.path.isdir(d):
            ap.error(f"--output {a.output}: no directory {d}")
    reports: List[RunReport] = []
    common: Dict[str, Any] = dict(store=a.store, threads=a.threads, progress=not a.quiet,
                                  on_report=reports.append)
    with _client(a) as client:
        if a.command == "sweep":
            from ..games import obstacle

            preset: Dict[str, Any] = {
                "thesis": dict(ns=obstacle.SWEEP_N, lambdas=obstacle.SWEEP_LAMBDAS,
                               threshold_fracs=obstacle.SWEEP_THRESHOLD_FRACS, tasks=obstacle.SIM_TASKS,
                               runs=obstacle.SWEEP_RUNS),
                "reduced": dict(ns=(2, 5, 10, 20), lambdas=(0.3, 0.6, 0.9), threshold_fracs=(0.2, 0.5, 0.8),
                                tasks=10_000, runs=20),
            }[a.preset]
            for k in ("ns", "lambdas", "threshold_fracs", "tasks", "runs"):
                if getattr(a, k) is not None:
                    preset[k] = getattr(a, k)
            if in_process:
                result: Any = obstacle.sweep(**preset, seed=a.seed)
            else:
                result = sweeps.obstacle_sweep(**preset, seed=a.seed, beta=obstacle.BETA, client=client,
                                               unit_runs=a.unit_runs, **common)
        elif a.command == "fermi":
            from ..games import ch5

            kw: Dict[str, Any] = dict(etas=a.etas, runs=a.runs, seed=a.seed, population=a.population)
            if in_process:
                result = ch5.fermi_sweep(**kw)
            else:
                result = sweeps.fermi_sweep(**kw, client=client, unit_runs=a.unit_runs, **common)
        elif a.command == "monte-carlo":
            from .. import formation

            g = formation.diamond(a.diamond).graph()
            kw = dict(seed=a.seed, t_end=a.t_end, dt=a.dt, tol=a.tol)
            if in_process:
                result = formation.monte_carlo(g, a.runs, **kw)
            else:
                result = sweeps.monte_carlo(g, a.runs, **kw, client=client, unit_runs=a.unit_runs, **common)
        elif a.command == "sim":
            result = sweeps.sim_batch(a.scenarios, a.seeds, client=client, **common)
        else:
            kw = dict(freqs=a.freqs, particles=a.particles, iterations=a.iterations, duration=a.duration,
                      seed=a.seed)
            if in_process:
                from .. import sim

                result = sim.tune(**kw)
            else:
                result = distributed_tune(**kw, client=client, **common)
    doc: Dict[str, Any] = {"result": _jsonable(result)}
    if reports:
        doc["report"] = _jsonable(reports[-1])
    return doc


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = _parser()
    a = ap.parse_args(argv)
    try:
        doc = _run(a, ap)
    except KeyboardInterrupt:
        where = f"; the finished units are in {a.store}: the same command resumes" if a.store else ""
        print(f"shoal.distributed: interrupted{where}", file=sys.stderr)
        return 130
    except (ShoalError, ValueError, OSError) as e:
        print(f"shoal.distributed: error: {e}", file=sys.stderr)
        return 1
    if a.output:
        _write(a.output, doc)
    elif "report" in doc:
        r = doc["report"]
        print(f"{a.command}: {r['units']} units ({r['computed']} computed, {r['skipped']} from the store) "
              f"in {r['wall_seconds']:.1f} s on {r['workers']} workers / {r['threads']} threads")
    else:
        print(json.dumps(doc["result"])[:2000])
    return 0


if __name__ == "__main__":
    sys.exit(main())
