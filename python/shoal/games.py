"""shoal.games: evolutionary games of robotic fish (thesis chapters 5 and 6).

Chapter 5 (cooperation in robot water polo) is at the top level of this
module: snowdrift game, stage matrices, Nash / correlated equilibria,
replicator rest points with ESS classification, Table 5.1, Fermi sweep
(see :mod:`shoal.games_ch5`).

- :mod:`shoal.games.obstacle` -- personalities and leadership in obstacle removal (ch. 6).
"""

from . import games_obstacle as obstacle
from .games_ch5 import *  # noqa: F401,F403  (chapter 5)
