"""Hardening of shoal.games (audit): sizes checked against shoal_games::limits
before any allocation (no interpreter abort), thread counts and work bounded,
messages with the real value, and calls that return as soon as their work is
done (no fixed 20 ms sleep between Ctrl-C checks)."""

from __future__ import annotations

import time

import pytest

from shoal import games
from shoal.errors import ParameterError
from shoal.games import obstacle


# ---- Item 1: sizes checked before any allocation ----


def test_evolve_sizes_are_limited_before_allocation():
    with pytest.raises(ParameterError, match=r"tasks = 1000000000000 .*limit of 1000000000"):
        obstacle.evolve(tasks=10**12)
    with pytest.raises(ParameterError, match=r"tasks x fish .*67108864"):
        obstacle.evolve(n=4095, tasks=10**9)
    with pytest.raises(ParameterError, match=r"fish \(N\) = 100000 .*4095"):
        obstacle.evolve(n=100_000, tasks=10)
    # Within the limits it still works.
    r = obstacle.evolve(n=5, tasks=20)
    assert r["personalities"].shape == (20, 5)


def test_run_and_sweep_sizes_are_limited():
    with pytest.raises(ParameterError, match=r"runs = 100000000000 .*16777216"):
        obstacle.run(tasks=10, runs=10**11)
    with pytest.raises(ParameterError, match=r"tasks = 1000000000000 .*1000000000"):
        obstacle.run(tasks=10**12, runs=1)
    with pytest.raises(ParameterError, match=r"sweep points"):
        obstacle.sweep([2] * 2000, [0.5] * 1000, [0.5] * 1000, tasks=10, runs=1)
    with pytest.raises(ParameterError, match=r"total tasks"):
        obstacle.run(tasks=10**9, runs=10_000)


# ---- Item 2 and 4: threads and work bounded ----


def test_threads_are_bounded():
    with pytest.raises(ParameterError, match=r"threads = 1000000 .*1024"):
        obstacle.run(tasks=10, runs=2, threads=10**6)
    with pytest.raises(ParameterError, match=r"threads = 0"):
        obstacle.run(tasks=10, runs=2, threads=0)
    with pytest.raises(ParameterError, match=r"threads = 5000"):
        obstacle.sweep([3], [0.5], [0.5], tasks=10, runs=2, threads=5000)
    assert obstacle.run(tasks=10, runs=2, threads=2)["runs"] == 2


def test_fermi_games_are_bounded():
    with pytest.raises(ParameterError, match=r"fixed_games = 0"):
        games.fermi_sweep([1.0], runs=2, fixed_games=0)
    with pytest.raises(ParameterError, match=r"max_games = 0"):
        games.fermi_sweep([1.0], runs=2, max_games=0)
    with pytest.raises(ParameterError, match=r"fixed_games = 18446744073709551615"):
        games.fermi_sweep([1.0], runs=2, fixed_games=2**64 - 1)
    with pytest.raises(ParameterError, match=r"population = 100000000 .*1048576"):
        games.fermi_sweep([1.0], runs=2, population=10**8)


# ---- Item 3: messages state the real value ----


def test_messages_state_the_real_value():
    with pytest.raises(ParameterError, match=r"beta = -1 is invalid: must be >= 0$"):
        obstacle.run(tasks=10, runs=2, beta=-1.0)
    with pytest.raises(ParameterError, match=r"beta = inf is invalid"):
        obstacle.run(tasks=10, runs=2, beta=float("inf"))
    with pytest.raises(ParameterError, match=r"beta = NaN"):
        obstacle.fit([1, 2, 3], [0.1, 0.5, 0.9], beta=float("nan"))
    with pytest.raises(ParameterError, match=r"b = 1, c = 2\)"):
        games.stage_matrix(k=0.7, b=1.0, c=2.0)


# ---- Item 6: short calls return as soon as their work is done ----


def _mean_seconds(f, calls: int = 8) -> float:
    f()  # warm-up (thread pool start)
    t = time.perf_counter()
    for _ in range(calls):
        f()
    return (time.perf_counter() - t) / calls


def test_short_calls_do_not_sleep_20ms():
    # The old code slept 20 ms before first looking at the worker: every
    # call took >= 20 ms. A 10-task run is microseconds of work.
    run = _mean_seconds(lambda: obstacle.run(n=5, tasks=10, runs=4, threads=1))
    sweep = _mean_seconds(lambda: obstacle.sweep([3], [0.5], [0.5], tasks=10, runs=4, threads=1))
    fermi = _mean_seconds(lambda: games.fermi_sweep([1.0], runs=4, fixed_games=10))
    # A CPU-bound baseline of the same machine (interpreter speed), so a
    # slow machine does not make the test flaky.
    t = time.perf_counter()
    sum(i * i for i in range(20_000))
    baseline = time.perf_counter() - t
    limit = max(0.015, 3 * baseline)
    assert run < limit, (run, baseline)
    assert sweep < limit, (sweep, baseline)
    assert fermi < limit, (fermi, baseline)
