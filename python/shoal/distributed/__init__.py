"""shoal's sweeps on a Dask cluster: units seeded by their coordinates,
results stored per unit (Parquet) and resumable, bit-identical to the
in-process run whatever the number of workers.

- :func:`obstacle_sweep` -- the chapter 6 sweep (section 6.4.2);
- :func:`fermi_sweep` -- the Fermi process over eta (Fig. 5.3);
- :func:`monte_carlo` -- the formation Monte Carlo (Theorem 4.2.5);
- :func:`sim_batch` -- simulations, scenarios x seeds (e.g. Table 6.3);
- :func:`tune` -- APSO gait tuning on the simulator (section 3.2), the
  particles of each iteration evaluated in parallel.

Each takes ``client=`` (a ``dask.distributed.Client``: a LocalCluster, a
``dask scheduler`` with ``dask worker`` processes, or a dask-jobqueue
cluster) and ``store=`` (a directory). Without a client, the units run on a
thread pool of this process. ``python -m shoal.distributed --help`` is the
command line. Needs the extras ``dask[distributed]``, ``pyarrow`` and
``tqdm`` (docs/distributed.md).
"""

from __future__ import annotations

from .engine import RunReport, Unit, run_units
from .store import Store, sweep_hash
from .sweeps import (
    MONTE_CARLO_UNIT_RUNS,
    OBSTACLE_UNIT_WORK,
    fermi_sweep,
    monte_carlo,
    obstacle_sweep,
    sim_batch,
)
from .tune import tune

__all__ = [
    "MONTE_CARLO_UNIT_RUNS",
    "OBSTACLE_UNIT_WORK",
    "RunReport",
    "Store",
    "Unit",
    "fermi_sweep",
    "monte_carlo",
    "obstacle_sweep",
    "run_units",
    "sim_batch",
    "sweep_hash",
    "tune",
]
