"""shoal.games: evolutionary games of robotic fish (thesis chapters 5 and 6).

Chapter 5 (cooperation in robot water polo) is at the top level of this
package: snowdrift game, stage matrices, Nash / correlated equilibria,
replicator rest points with ESS classification, Table 5.1, Fermi sweep
(defined in :mod:`shoal.games.ch5`).

- :mod:`shoal.games.obstacle` -- personalities and leadership in obstacle
  removal (ch. 6): ``import shoal.games.obstacle`` or
  ``from shoal.games import obstacle``.
"""

from . import ch5, obstacle
from .ch5 import *  # noqa: F401,F403  (chapter 5)
from .ch5 import __all__ as _ch5_all

__all__ = [*_ch5_all, "ch5", "obstacle"]
