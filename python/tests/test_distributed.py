"""shoal.distributed against a real Dask cluster: a `dask scheduler` and two
`dask worker` processes on 127.0.0.1 (issue 17's acceptance test).

Every distributed result is compared bit for bit with the in-process run;
a second run against the same store computes nothing; a worker killed in
the middle of a sweep changes nothing; a sweep interrupted with Ctrl-C
resumes where it stopped.
"""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Dict, Iterator, List

import numpy as np
import pytest

distributed = pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

import shoal.distributed as sd  # noqa: E402
from shoal import formation, sim  # noqa: E402
from shoal.errors import ParameterError  # noqa: E402
from shoal.games import ch5, obstacle  # noqa: E402

BIN = Path(sys.executable).parent
DASK = str(BIN / "dask")

# A reduced thesis sweep: 12 points, uneven unit blocks (30 runs in units of 7).
GRID: Dict[str, Any] = dict(ns=(2, 5, 10), lambdas=(0.3, 0.9), threshold_fracs=(0.2, 0.6))
SWEEP: Dict[str, Any] = dict(tasks=2000, runs=30, seed=7)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_worker(address: str, name: str, tmp: Path) -> "subprocess.Popen[bytes]":
    return subprocess.Popen(
        [DASK, "worker", address, "--name", name, "--nthreads", "1", "--no-nanny",
         "--host", "127.0.0.1", "--no-dashboard", "--local-directory", str(tmp / name)],
        stdout=subprocess.DEVNULL,
        stderr=open(tmp / f"{name}.log", "wb"),
    )


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("dask")
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen(
        [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        stdout=subprocess.DEVNULL,
        stderr=open(tmp / "scheduler.log", "wb"),
    )]
    procs += [_start_worker(address, f"w{i}", tmp) for i in (1, 2)]
    client = distributed.Client(address, timeout=60)
    try:
        client.wait_for_workers(2, timeout=120)
        yield {"client": client, "address": address, "tmp": tmp, "procs": procs}
    finally:
        client.close()
        for p in procs:
            p.kill()
            p.wait()


def _same(a: Any, b: Any, path: str = "") -> None:
    """Bit-for-bit equality of nested results (arrays by their bytes)."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape, path
        assert a.tobytes() == b.tobytes(), path
    elif isinstance(a, float):
        assert isinstance(b, float) and np.float64(a).tobytes() == np.float64(b).tobytes(), path
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    else:
        assert a == b, path


def _no_timing(r: Dict[str, Any]) -> Dict[str, Any]:
    return {k: v for k, v in r.items() if k not in ("wall_seconds", "threads")}


@pytest.fixture(scope="module")
def in_process_sweep() -> Dict[str, Any]:
    return dict(obstacle.sweep(**GRID, **SWEEP))


def test_obstacle_sweep_on_the_cluster_is_bit_identical_and_resumes(
    cluster: Dict[str, Any], in_process_sweep: Dict[str, Any], tmp_path: Path
) -> None:
    reports: List[sd.RunReport] = []
    got = sd.obstacle_sweep(**GRID, **SWEEP, beta=obstacle.BETA, client=cluster["client"], store=tmp_path,
                            unit_runs=7, progress=False, on_report=reports.append)
    _same(_no_timing(dict(got)), _no_timing(in_process_sweep))
    assert reports[-1].computed == 12 * 5 and reports[-1].skipped == 0
    assert reports[-1].workers == 2
    # The same sweep again: everything comes from the store.
    again = sd.obstacle_sweep(**GRID, **SWEEP, beta=obstacle.BETA, client=cluster["client"], store=tmp_path,
                              unit_runs=7, progress=False, on_report=reports.append)
    assert reports[-1].computed == 0 and reports[-1].skipped == 60
    _same(_no_timing(dict(again)), _no_timing(in_process_sweep))
    # A store missing some units (an interrupted sweep) computes only those.
    units = sorted((Path(tmp_path) / f"obstacle-sweep-{reports[-1].key}" / "units").glob("*.parquet"))
    assert len(units) == 60
    for u in units[::4]:
        u.unlink()
    resumed = obstacle.sweep(**GRID, **SWEEP, client=cluster["client"], store=str(tmp_path), unit_runs=7,
                             progress=False)
    _same(_no_timing(dict(resumed)), _no_timing(in_process_sweep))


def test_a_different_parameter_is_a_different_sweep(cluster: Dict[str, Any], tmp_path: Path) -> None:
    reports: List[sd.RunReport] = []
    kw = dict(ns=(3,), lambdas=(0.5,), threshold_fracs=(0.5,), tasks=500, runs=4, beta=obstacle.BETA,
              client=cluster["client"], store=tmp_path, progress=False, on_report=reports.append)
    sd.obstacle_sweep(seed=1, **kw)
    sd.obstacle_sweep(seed=2, **kw)
    assert [r.computed for r in reports] == [1, 1]
    assert reports[0].key != reports[1].key


def test_fermi_sweep_on_the_cluster_is_bit_identical(cluster: Dict[str, Any], tmp_path: Path) -> None:
    kw: Dict[str, Any] = dict(etas=[0.4, 1.0, 1.6], runs=40, seed=3, population=8)
    want = ch5.fermi_sweep(**kw)
    reports: List[sd.RunReport] = []
    got = sd.fermi_sweep(**kw, client=cluster["client"], store=tmp_path, unit_runs=9, progress=False,
                         on_report=reports.append)
    _same(vars(got), vars(want))
    assert reports[-1].computed == 3 * 5
    again = ch5.fermi_sweep(**kw, client=cluster["client"], store=str(tmp_path), unit_runs=9, progress=False)
    _same(vars(again), vars(want))


def test_formation_monte_carlo_on_the_cluster_is_bit_identical(cluster: Dict[str, Any], tmp_path: Path) -> None:
    g = formation.diamond([2, 3, 2])
    kw: Dict[str, Any] = dict(runs=10, seed=5, t_end=20.0, dt=0.05, tol=1e-3)
    want = formation.monte_carlo(g, **kw)
    got = formation.monte_carlo(g, **kw, client=cluster["client"], store=str(tmp_path), unit_runs=3,
                                progress=False)
    _same(dict(got), dict(want))
    assert 0 < want["converged"] <= 10


SIM_SCENARIO = """
kind = "obstacle"
seed = 1
dt = 0.002
log_period = 0.2

[obstacle]
number = 1
fish = 3
tasks = 2
time_limit = 30.0
lambda = 0.9
initial_personality = 0.5
"""


def test_sim_batch_on_the_cluster_is_bit_identical(cluster: Dict[str, Any], tmp_path: Path) -> None:
    seeds = [1, 2, 3]
    got = sim.batch([SIM_SCENARIO], seeds, client=cluster["client"], store=str(tmp_path), progress=False)
    want = [[sim.run(SIM_SCENARIO, seed=k).summary for k in seeds]]
    assert got == want
    assert len({json.dumps(s, sort_keys=True) for s in got[0]}) > 1, "the seeds made no difference"
    with pytest.raises(ParameterError):
        sim.batch([SIM_SCENARIO], [1, 1], store=str(tmp_path), progress=False)


def test_a_worker_killed_mid_sweep_changes_nothing(
    cluster: Dict[str, Any], in_process_sweep: Dict[str, Any], tmp_path: Path
) -> None:
    client = cluster["client"]
    victim = _start_worker(cluster["address"], "w3", cluster["tmp"])
    cluster["procs"].append(victim)
    client.wait_for_workers(3, timeout=120)
    addr = next(a for a, w in client.scheduler_info()["workers"].items() if w.get("name") == "w3")
    store = tmp_path
    killed: Dict[str, Any] = {}

    def kill_when_started() -> None:
        # Kill w3 once the sweep is under way (6 units stored) and the
        # scheduler has given w3 a unit: between two of its units w3 can
        # hold none for a moment, and a kill then would lose nothing.
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if len(list(store.rglob("*.parquet"))) >= 6:
                processing = len(client.processing().get(addr, ()))
                if processing >= 1:
                    killed["processing"] = processing
                    victim.send_signal(signal.SIGKILL)
                    killed["at"] = len(list(store.rglob("*.parquet")))
                    return
            time.sleep(0.01)

    t = threading.Thread(target=kill_when_started)
    t.start()
    reports: List[sd.RunReport] = []
    got = sd.obstacle_sweep(**GRID, **SWEEP, beta=obstacle.BETA, client=client, store=store, unit_runs=2,
                            progress=False, on_report=reports.append)
    t.join()
    victim.wait()
    assert "at" in killed, "the worker was not killed while holding a unit during the sweep"
    assert killed["at"] < 12 * 15, "the sweep had already finished"
    assert reports[-1].computed == 12 * 15
    _same(_no_timing(dict(got)), _no_timing(in_process_sweep))


def test_local_store_without_a_client(tmp_path: Path, in_process_sweep: Dict[str, Any]) -> None:
    reports: List[sd.RunReport] = []
    got = sd.obstacle_sweep(**GRID, **SWEEP, beta=obstacle.BETA, store=tmp_path, threads=2, progress=False,
                            on_report=reports.append)
    _same(_no_timing(dict(got)), _no_timing(in_process_sweep))
    assert reports[-1].workers == 0 and reports[-1].threads == 2


def test_packed_units_span_points_and_split_them(
    monkeypatch: pytest.MonkeyPatch, cluster: Dict[str, Any], in_process_sweep: Dict[str, Any]
) -> None:
    # A run costs 2000 x (N + 8) work units here: 20 000 to 36 000.
    monkeypatch.setattr(sd.sweeps, "OBSTACLE_UNIT_WORK", 150_000)
    packed = sd.sweeps._pack([n for n in GRID["ns"] for _ in GRID["lambdas"] for _ in GRID["threshold_fracs"]],
                             SWEEP["tasks"], SWEEP["runs"], None)
    assert any(len({p for p, _, _ in u}) > 1 for u in packed), "no unit spans two points"
    assert len(packed) > 12, "no point is split"
    flat = [(p, r) for u in packed for p, s, e in u for r in range(s, e)]
    assert flat == [(p, r) for p in range(12) for r in range(30)]
    reports: List[sd.RunReport] = []
    got = sd.obstacle_sweep(**GRID, **SWEEP, beta=obstacle.BETA, client=cluster["client"], progress=False,
                            on_report=reports.append)
    assert reports[-1].units == len(packed)
    _same(_no_timing(dict(got)), _no_timing(in_process_sweep))


def test_ctrl_c_on_the_command_line_then_resume(cluster: Dict[str, Any], tmp_path: Path) -> None:
    out1, out2 = tmp_path / "a.json", tmp_path / "b.json"
    store = tmp_path / "store"
    cmd = [sys.executable, "-m", "shoal.distributed", "sweep", "--preset", "reduced",
           "--scheduler", cluster["address"], "--store", str(store), "--unit-runs", "1", "--quiet"]
    p = subprocess.Popen(cmd + ["--output", str(out1)], stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(store.rglob("*.parquet"))) < 5:
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode != 0, "the sweep finished before Ctrl-C"
    assert not out1.exists()
    assert b"interrupted" in err, err
    stored = len(list(store.rglob("*.parquet")))
    assert stored >= 5
    r = subprocess.run(cmd + ["--output", str(out2)], capture_output=True, timeout=300)
    assert r.returncode == 0, r.stderr
    report = json.loads(out2.read_text())["report"]
    assert report["skipped"] == stored and report["computed"] == report["units"] - stored
    want = subprocess.run([sys.executable, "-m", "shoal.distributed", "sweep", "--preset", "reduced",
                           "--in-process", "--output", str(tmp_path / "c.json"), "--quiet"], capture_output=True)
    assert want.returncode == 0, want.stderr
    a = json.loads(out2.read_text())["result"]
    b = json.loads((tmp_path / "c.json").read_text())["result"]
    assert {k: v for k, v in a.items() if k not in ("wall_seconds", "threads")} == {
        k: v for k, v in b.items() if k not in ("wall_seconds", "threads")}


def test_bad_settings_fail_before_any_unit(tmp_path: Path) -> None:
    with pytest.raises(ParameterError):
        sd.obstacle_sweep(ns=(2,), lambdas=(0.5,), threshold_fracs=(0.5,), tasks=10, runs=2, beta=obstacle.BETA,
                          store=tmp_path, unit_runs=0, progress=False)
    with pytest.raises(ValueError):
        sd.obstacle_sweep(ns=(5000,), lambdas=(0.5,), threshold_fracs=(0.5,), tasks=10, runs=2,
                          beta=obstacle.BETA, store=tmp_path, progress=False)
    with pytest.raises(ValueError):
        formation.monte_carlo(formation.diamond([2, 3, 2]), runs=3, dt=float("nan"), store=str(tmp_path))
    with pytest.raises(ParameterError):
        obstacle.sweep(ns=(2,), lambdas=(0.5,), threshold_fracs=(0.5,), tasks=10, runs=2, unit_runs=3)
    assert not list(tmp_path.rglob("*.parquet"))


TUNE: Dict[str, Any] = dict(freqs=[1.0, 1.5], particles=3, iterations=2, duration=2.0, seed=4)


def test_tune_on_the_cluster_is_bit_identical_and_replays_the_store(
    cluster: Dict[str, Any], tmp_path: Path
) -> None:
    want = sim.tune(**TUNE)
    reports: List[sd.RunReport] = []
    got = sd.tune(**TUNE, client=cluster["client"], store=tmp_path, progress=False, on_report=reports.append)
    assert got == want
    # One batch per iteration (0..=2), 2 frequencies x 3 particles each.
    assert [(r.units, r.computed) for r in reports] == [(6, 6)] * 3
    reports.clear()
    again = sim.tune(**TUNE, client=cluster["client"], store=str(tmp_path), progress=False)
    assert again == want
    sd.tune(**TUNE, client=cluster["client"], store=tmp_path, progress=False, on_report=reports.append)
    assert [r.computed for r in reports] == [0, 0, 0]
    # Another seed is another search, not a replay of this one.
    other = sd.tune(**{**TUNE, "seed": 5}, store=tmp_path, threads=2, progress=False)
    assert other != want


def test_the_command_line_runs_every_sweep(cluster: Dict[str, Any], tmp_path: Path) -> None:
    def run(*args: str) -> Dict[str, Any]:
        out = tmp_path / f"{args[0]}.json"
        r = subprocess.run([sys.executable, "-m", "shoal.distributed", *args, "--quiet", "-o", str(out)],
                           capture_output=True, timeout=300)
        assert r.returncode == 0, r.stderr
        return dict(json.loads(out.read_text()))

    addr = ["--scheduler", cluster["address"], "--store", str(tmp_path / "s")]
    f = run("fermi", "--etas", "0.5,1.5", "--runs", "30", "--population", "8", "--unit-runs", "7", *addr)
    want = ch5.fermi_sweep(etas=[0.5, 1.5], runs=30, population=8)
    assert f["result"]["mean_k"] == want.mean_k.tolist() and f["report"]["units"] == 10
    m = run("monte-carlo", "--diamond", "2,3,2", "--runs", "4", "--t-end", "10", "--dt", "0.05", "--threads", "2",
            "--store", str(tmp_path / "s"))
    mc = formation.monte_carlo(formation.diamond([2, 3, 2]), 4, t_end=10.0, dt=0.05)
    assert m["result"]["final_errors"] == mc["final_errors"].tolist()
    scenario = tmp_path / "obstacle.toml"
    scenario.write_text(SIM_SCENARIO)
    b = run("sim", str(scenario), "--seeds", "1-2", *addr)
    assert b["result"] == [[sim.run(SIM_SCENARIO, seed=k).summary for k in (1, 2)]]
    t = run("tune", "--freqs", "1.0,1.5", "--particles", "3", "--iterations", "2", "--duration", "2", "--seed", "4",
            *addr)
    assert t["result"] == sim.tune(**TUNE)


@pytest.mark.parametrize(
    "args, message",
    [
        (["sweep", "--in-process", "--store", "x"], b"--store"),
        (["sweep", "--scheduler", "tcp://127.0.0.1:1", "--local", "2"], b"not allowed with"),
        (["sweep", "--unit-runs", "0"], b"--unit-runs"),
        (["fermi", "--etas", "1,nan"], b"--etas"),
        (["monte-carlo", "--runs", "3"], b"--diamond"),
        (["sim", "--seeds", "1"], b"SCENARIO"),
        (["sweep", "--output", "/nonexistent/dir/x.json"], b"/nonexistent/dir"),
        (["sweep", "--connect-timeout", "5"], b"--scheduler only"),
        (["sweep", "--scheduler", "tcp://127.0.0.1:1", "--connect-timeout", "inf"], b"--connect-timeout"),
    ],
)
def test_usage_errors_exit_2_with_one_line(args: List[str], message: bytes) -> None:
    r = subprocess.run([sys.executable, "-m", "shoal.distributed", *args], capture_output=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr
    assert b"Traceback" not in r.stderr


def test_a_lost_scheduler_is_a_one_line_error(tmp_path: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "shoal.distributed", "sweep", "--preset", "reduced",
                        "--scheduler", f"tcp://127.0.0.1:{_free_port()}", "--connect-timeout", "2",
                        "--store", str(tmp_path)],
                       capture_output=True, timeout=300)
    assert r.returncode == 1, r.stderr
    assert r.stderr.startswith(b"shoal.distributed: error:") and b"Traceback" not in r.stderr


def test_progress_bar_counts_units_from_the_store(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    kw: Dict[str, Any] = dict(ns=(3,), lambdas=(0.5,), threshold_fracs=(0.5,), tasks=200, runs=6, beta=obstacle.BETA,
                              store=tmp_path, unit_runs=2)
    sd.obstacle_sweep(**kw, progress=True)
    err = capsys.readouterr().err
    assert "obstacle-sweep" in err and "3/3" in err, err
    sd.obstacle_sweep(**kw, progress=True)
    err = capsys.readouterr().err
    assert "3/3" in err and "0/3" not in err, err  # starts at the 3 stored units
    sd.obstacle_sweep(**kw, progress=False)
    assert capsys.readouterr().err == ""


def _cli(tmp_path: Path, name: str, *args: str) -> Dict[str, Any]:
    out = tmp_path / f"{name}.json"
    r = subprocess.run([sys.executable, "-m", "shoal.distributed", *args, "--quiet", "-o", str(out)],
                       capture_output=True, timeout=300)
    assert r.returncode == 0, r.stderr
    return dict(json.loads(out.read_text()))


def test_every_cli_option_changes_the_result(tmp_path: Path) -> None:
    small = ["--ns", "2,3", "--lambdas", "0.5", "--threshold-fracs", "0.5", "--tasks", "300", "--runs", "6"]
    base = _cli(tmp_path, "base", "sweep", "--preset", "reduced", *small, "--in-process")["result"]
    local = _cli(tmp_path, "local", "sweep", "--preset", "reduced", *small, "--local", "2", "--unit-runs", "2")
    assert local["report"]["workers"] == 2 and local["report"]["units"] == 6
    assert {k: v for k, v in local["result"].items() if k not in ("wall_seconds", "threads")} == {
        k: v for k, v in base.items() if k not in ("wall_seconds", "threads")}
    seeded = _cli(tmp_path, "seeded", "sweep", "--preset", "reduced", *small, "--seed", "1", "--in-process")["result"]
    assert seeded["n_c"] != base["n_c"]
    mc = ["monte-carlo", "--diamond", "2,3,2", "--runs", "3", "--t-end", "10", "--dt", "0.05", "--in-process"]
    loose = _cli(tmp_path, "loose", *mc, "--tol", "1")["result"]
    tight = _cli(tmp_path, "tight", *mc, "--tol", "1e-12")["result"]
    assert loose["converged"] == 3 and tight["converged"] == 0
    other = _cli(tmp_path, "other", *mc, "--tol", "1", "--seed", "9")["result"]
    assert other["final_errors"] != loose["final_errors"]


def test_distributed_only_options_need_a_client_or_a_store() -> None:
    g = formation.diamond([2, 3, 2])
    with pytest.raises(ParameterError, match="client or a store"):
        formation.monte_carlo(g, 2, t_end=1.0, threads=2)
    with pytest.raises(ParameterError, match="client or a store"):
        formation.monte_carlo(g, 2, t_end=1.0, unit_runs=1)
    with pytest.raises(ParameterError, match="client or a store"):
        ch5.fermi_sweep(etas=[0.5], runs=4, unit_runs=2)
    with pytest.raises(ParameterError, match="client or a store"):
        ch5.fermi_sweep(etas=[0.5], runs=4, threads=2)
    with pytest.raises(ParameterError, match="client or a store"):
        sim.tune(**TUNE, threads=2)
