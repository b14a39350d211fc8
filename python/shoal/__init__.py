"""shoal: control and coordination of robotic fish.

Submodules:

- :mod:`shoal.agents` -- real-fish agents: Couzin 2002 collective states, Couzin 2005 leadership, robots leading agents (issue 19).
- :mod:`shoal.control` -- the host's controllers over camera frames, scenario files (sections 2.2, 3.3, 4.3, 6.3).
- :mod:`shoal.cpg` -- central pattern generators, the transition layer and APSO (thesis ch. 3).
- :mod:`shoal.distributed` -- the sweeps and tuning on a Dask cluster, stored and resumable (needs dask, pyarrow, tqdm).
- :mod:`shoal.fish` -- the on-board program of one fish: link bytes in, servo angles out.
- :mod:`shoal.formation` -- antiphase synchronization of fish formations (ch. 4).
- :mod:`shoal.games` -- evolutionary games (ch. 5 water polo, ch. 6 obstacle removal).
- :mod:`shoal.link` -- the radio protocol between host and fish (ch. 2), serial links, MCAP logs.
- :mod:`shoal.sim` -- the simulated tank: swim, turn and obstacle scenarios (ch. 2, 3, 6).

The native extension is :mod:`shoal._shoal`; use the submodules above.
"""

from . import _shoal, cpg
from . import agents
from . import control
from . import distributed
from . import fish
from . import formation
from . import games
from . import link
from . import sim
from .errors import DecodeError, LinkError, ParameterError, ParseError, ShoalError

__version__: str = _shoal.__version__

__all__ = [
    "DecodeError",
    "LinkError",
    "ParameterError",
    "ParseError",
    "ShoalError",
    "agents",
    "control",
    "cpg",
    "distributed",
    "fish",
    "formation",
    "games",
    "link",
    "sim",
    "__version__",
]
