"""Running the units of a sweep: on a Dask cluster, or in this process.

A sweep is a list of :class:`Unit` (a name made of the unit's coordinates,
an importable function and its arguments) whose results are
``pyarrow.Table`` objects. :func:`run_units` skips the units already in the
store, runs the others on the Dask client's workers (``client.submit``, one
task per unit) or, without a client, on a thread pool of this process (the
native calls release the GIL), stores each result as it arrives and returns
all the tables by unit name. The caller reduces them in coordinate order,
so the result does not depend on where or in which order units ran.

If a worker dies, the scheduler runs its units again elsewhere; a unit's
result depends only on its coordinates, so the re-run gives the same bits.
Ctrl-C (or a lost scheduler) stops the loop; the units stored so far stay,
and the next run of the same sweep starts from them.
"""

from __future__ import annotations

import concurrent.futures
import os
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

from ..errors import ParameterError
from .store import Store, sweep_hash

#: Largest local thread pool (the native engines' limit, shoal_games::limits::MAX_THREADS).
MAX_THREADS = 1024

__all__ = ["Unit", "RunReport", "run_units"]


@dataclass(frozen=True)
class Unit:
    """One unit of work: ``fn(*args, **kwargs)`` returns a ``pyarrow.Table``."""

    name: str
    """The unit's coordinates as a file name, e.g. ``p000012-r000000-000100``."""
    fn: Callable[..., Any]
    args: Tuple[Any, ...] = ()
    kwargs: Dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class RunReport:
    """What :func:`run_units` did."""

    kind: str
    key: str
    """The sweep's hash (the store directory's suffix)."""
    units: int
    computed: int
    """Units computed in this call."""
    skipped: int
    """Units found in the store."""
    wall_seconds: float
    workers: int
    """Dask workers (0: run in this process)."""
    threads: int
    """Threads over all workers (or of the local pool)."""


def _cluster_threads(client: Any) -> Tuple[int, int]:
    info = client.scheduler_info()
    workers = info.get("workers", {})
    return len(workers), sum(int(w.get("nthreads", 1)) for w in workers.values())


def run_units(
    kind: str,
    description: Dict[str, Any],
    units: Sequence[Unit],
    *,
    client: Optional[Any] = None,
    store: Optional["os.PathLike[str] | str"] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    on_report: Optional[Callable[[RunReport], None]] = None,
) -> Dict[str, Any]:
    """Runs the units not yet stored and returns every unit's table.

    ``client``: a ``dask.distributed.Client`` (None: a thread pool of
    ``threads`` threads here, all cores unless given). ``store``: the
    directory of the result store (None: results are kept in memory only).
    ``progress`` shows a tqdm bar on stderr; ``on_report`` receives the
    :class:`RunReport` at the end.
    """
    if threads is not None and (
        isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= MAX_THREADS
    ):
        raise ParameterError(f"threads must be an integer in 1..={MAX_THREADS}, not {threads!r}")
    for u in units:
        if not isinstance(u, Unit):
            raise ParameterError(f"units must be shoal.distributed.Unit, not {type(u).__name__}")
    names = [u.name for u in units]
    if len(set(names)) != len(names):
        raise ParameterError(f"{kind}: two units have the same name")
    st = Store(store, kind, description) if store is not None else None
    key = st.key if st is not None else sweep_hash({"kind": kind, **description})
    done = st.done() & set(names) if st is not None else set()
    todo = [u for u in units if u.name not in done]
    tables: Dict[str, Any] = {}
    t0 = time.perf_counter()
    bar = _bar(kind, len(units), len(done), progress)
    try:
        if client is not None:
            workers, nthreads = _cluster_threads(client)
            _run_dask(client, kind, key, todo, st, tables, bar)
        else:
            workers, nthreads = 0, threads or os.cpu_count() or 1
            _run_local(nthreads, todo, st, tables, bar)
    finally:
        if bar is not None:
            bar.close()
    if st is not None:
        tables.update(st.get_all(done))
    report = RunReport(
        kind=kind,
        key=key,
        units=len(units),
        computed=len(todo),
        skipped=len(done),
        wall_seconds=time.perf_counter() - t0,
        workers=workers,
        threads=nthreads,
    )
    if on_report is not None:
        on_report(report)
    return tables


def _bar(kind: str, total: int, initial: int, progress: bool) -> Any:
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, desc=kind, unit="unit", dynamic_ncols=True)


def _finish(name: str, table: Any, st: Optional[Store], tables: Dict[str, Any], bar: Any) -> None:
    if st is not None:
        st.put(name, table)
    tables[name] = table
    if bar is not None:
        bar.update(1)


def _run_dask(
    client: Any,
    kind: str,
    key: str,
    todo: List[Unit],
    st: Optional[Store],
    tables: Dict[str, Any],
    bar: Any,
) -> None:
    from dask.distributed import as_completed

    # Keys name the sweep and the unit, so the dashboard shows which unit
    # runs where; a call token keeps two calls in one session apart.
    token = os.urandom(4).hex()
    futures = {
        client.submit(u.fn, *u.args, key=f"shoal-{kind}-{key}-{u.name}-{token}", pure=False, **u.kwargs): u.name
        for u in todo
    }
    try:
        for fut in as_completed(list(futures)):
            name = futures[fut]
            _finish(name, fut.result(), st, tables, bar)
            fut.release()
    except BaseException:
        client.cancel(list(futures))
        raise


def _run_local(
    nthreads: int,
    todo: List[Unit],
    st: Optional[Store],
    tables: Dict[str, Any],
    bar: Any,
) -> None:
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=nthreads, thread_name_prefix="shoal-unit")
    try:
        futures = {pool.submit(u.fn, *u.args, **u.kwargs): u.name for u in todo}
        for fut in concurrent.futures.as_completed(futures):
            _finish(futures[fut], fut.result(), st, tables, bar)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
