"""APSO gait tuning on the simulator (section 3.2) with the particle
evaluations on a cluster: each APSO iteration of every frequency is a swarm
of gaits whose simulated speeds are independent, so one iteration of all
frequencies is one batch of units (one unit per particle: a few seconds of
simulation each); the searches themselves (cheap) stay in this process.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any, Callable, List, Optional, Sequence, Union

from .. import _shoal
from ..errors import ParameterError
from . import units as U
from .engine import RunReport, Unit, run_units

if TYPE_CHECKING:
    from .._shoal import TunedRow

__all__ = ["tune"]


def tune(
    freqs: Optional[Sequence[float]] = None,
    particles: Optional[int] = None,
    iterations: Optional[int] = None,
    duration: Optional[float] = None,
    seed: Optional[int] = None,
    servo_tracking: Optional[float] = None,
    servo_limit_freq: Optional[float] = None,
    *,
    client: Optional[Any] = None,
    store: Optional[Union[str, "os.PathLike[str]"]] = None,
    threads: Optional[int] = None,
    progress: bool = True,
    on_report: Optional[Callable[[RunReport], None]] = None,
) -> List["TunedRow"]:
    """:func:`shoal.sim.tune` with every particle evaluation a unit.

    Each iteration of every frequency's search is submitted at once; the
    result is :func:`shoal.sim.tune`'s, bit for bit. With ``store``, every
    evaluation is kept (keyed by frequency, iteration and particle, with
    the gait it measured) and a re-run replays the stored ones. Settings
    left at None keep ``shoal tune``'s defaults. ``on_report`` gets one
    :class:`RunReport` per iteration."""
    freq_list = None if freqs is None else [float(f) for f in freqs]
    search = _shoal.SimTune(
        freqs=freq_list,
        particles=particles,
        iterations=iterations,
        duration=duration,
        seed=seed,
        servo_tracking=servo_tracking,
        servo_limit_freq=servo_limit_freq,
    )
    dur, settle, dt = search.evaluation()
    evaluation = {"duration": dur, "settle": settle, "dt": dt}
    description = {
        "version": str(_shoal.__version__),
        "freqs": freq_list,
        "particles": particles,
        "iterations": iterations,
        "duration": duration,
        "seed": seed,
        "servo_tracking": servo_tracking,
        "servo_limit_freq": servo_limit_freq,
    }
    while True:
        pending = search.pending()
        if not pending:
            break
        units: List[Unit] = []
        for k, n, freq, positions in pending:
            for i, x in enumerate(positions):
                units.append(Unit(f"f{k:03d}-i{n:04d}-p{i:05d}", U.tune_unit, (evaluation, freq, [x])))
        tables = run_units(
            "sim-tune",
            description,
            units,
            client=client,
            store=store,
            threads=threads,
            progress=progress,
            on_report=on_report,
        )
        for k, n, _freq, positions in pending:
            speeds = []
            for i, x in enumerate(positions):
                t = tables[f"f{k:03d}-i{n:04d}-p{i:05d}"]
                if t.column("position")[0].as_py() != list(x):
                    raise ParameterError(
                        f"the store's evaluation f{k}-i{n}-p{i} measured another gait: "
                        "the store does not belong to this search"
                    )
                speeds.append(t.column("speed")[0].as_py())
            search.tell(k, speeds)
    return search.rows()
