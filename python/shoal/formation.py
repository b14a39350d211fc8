"""shoal.formation: antiphase synchronization of fish formations (thesis ch. 4).

Every fish runs ``theta_i' = omega + gamma * sum_{j in N_i} sin(theta_i - theta_j)``
(eqs. 4.2-4.4); the positive sign drives neighbours to a phase difference of pi.

Fish labels (``neighbors()``, ``root_set()``) are 1-based as in section 4.2.2;
array positions (phases, adjacency rows) are 0-based.

>>> from shoal import formation
>>> formation.diamond([2, 3, 4, 3, 2]).neighbors()[3]
[1, 3, 5]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Iterable, List, Literal, Optional, Sequence, Tuple, Union

import numpy as np

from . import _shoal
from .errors import ParameterError

if TYPE_CHECKING:
    from ._shoal import ChannelResult, MonteCarloResult

FormationLayout = _shoal.FormationLayout
PhaseGraph = _shoal.PhaseGraph

Target = Union["_shoal.FormationLayout", "_shoal.PhaseGraph"]

#: The RK4 arithmetic of :func:`simulate`: the exact kernel, or the opt-in
#: angle-addition kernel in f64 or f32 (docs/formation.md).
ArithmeticName = Literal["exact", "f64", "f32"]


def diamond(lengths: Sequence[int]) -> _shoal.FormationLayout:
    """A diamond formation with the given column lengths, front first (Fig. 4.3)."""
    return FormationLayout.diamond([int(x) for x in lengths])


def from_positions(positions: Iterable[Tuple[int, int]]) -> _shoal.FormationLayout:
    """A formation from (column, lateral half-step) lattice positions."""
    return FormationLayout.from_positions([(int(c), int(y)) for c, y in positions])


def graph_from_neighbor_lists(lists: Sequence[Sequence[int]], one_based: bool = True) -> _shoal.PhaseGraph:
    """A graph from neighbour lists N_i (1-based labels by default)."""
    return PhaseGraph.from_neighbor_lists([[int(j) for j in l] for l in lists], one_based)


def graph_from_edges(n: int, edges: Iterable[Tuple[int, int]]) -> _shoal.PhaseGraph:
    """A graph on n fish from directed edges (i, j), 0-based: fish j listens to fish i."""
    return PhaseGraph.from_edges(int(n), [(int(i), int(j)) for i, j in edges])


def graph_from_adjacency(a: Any) -> _shoal.PhaseGraph:
    """A graph from a square 0/1 matrix with ``a[i, j] = 1`` iff j is in N_i."""
    m = np.ascontiguousarray(np.asarray(a, dtype=np.float64))
    if m.ndim != 2:
        raise ParameterError(f"adjacency must be 2-d, got shape {m.shape}")
    return PhaseGraph.from_adjacency(m)


def graph_from_networkx(g: Any, nodes: Optional[Sequence[Any]] = None) -> _shoal.PhaseGraph:
    """A graph from a networkx graph. A directed edge (u, v) means v listens to
    u (u in N_v, the thesis's edge (u, v)); an undirected edge goes both ways.
    Fish are numbered in the order of ``nodes`` (default: ``list(g.nodes)``)."""
    if not (hasattr(g, "nodes") and hasattr(g, "edges")):
        raise ParameterError(f"expected a networkx graph, got {type(g).__name__}")
    order = list(g.nodes) if nodes is None else list(nodes)
    index = {v: k for k, v in enumerate(order)}
    if len(index) != len(order) or set(index) != set(g.nodes):
        raise ParameterError("nodes must list every node of the graph exactly once")
    edges = []
    for u, v in g.edges():
        edges.append((index[u], index[v]))
        if not g.is_directed():
            edges.append((index[v], index[u]))
    return PhaseGraph.from_edges(len(order), edges)


def to_networkx(target: Target) -> Any:
    """The neighbour graph as a networkx DiGraph on 1-based labels (edge (i, j): i in N_j)."""
    import networkx as nx

    g = _graph(target)
    d = nx.DiGraph()
    d.add_nodes_from(range(1, len(g) + 1))
    d.add_edges_from((i + 1, j + 1) for i, j in g.edges())
    return d


def _graph(target: Target) -> _shoal.PhaseGraph:
    if isinstance(target, FormationLayout):
        return target.graph()
    if isinstance(target, PhaseGraph):
        return target
    raise ParameterError(f"expected a FormationLayout or PhaseGraph, got {type(target).__name__}")


def random_phases(n: int, seed: int, run: int = 0) -> np.ndarray:
    """n phases uniform in [0, 2 pi) from the seeded stream (seed, 0, run)."""
    return _shoal.formation_random_phases(int(seed), int(n), int(run))


def laplacian_spectrum(target: Target) -> np.ndarray:
    """Eigenvalues of the Laplacian L (complex, sorted by real part)."""
    return _graph(target).laplacian_spectrum()


def slowest_rate(target: Target, gamma: float = 1.0) -> float:
    """gamma * the smallest non-zero real part of the eigenvalues of L: the
    asymptotic convergence rate of the linearization (Theorem 4.2.4)."""
    if not math.isfinite(gamma):
        raise ParameterError(f"gamma = {gamma} is not finite")
    ev = laplacian_spectrum(target)
    nz = ev[np.abs(ev) > 1e-9]
    if nz.size == 0:
        raise ParameterError("every eigenvalue of L is zero")
    rate = float(gamma * nz.real.min())
    if not math.isfinite(rate):
        raise ParameterError(f"gamma = {gamma} gives a rate that is not finite")
    return rate


@dataclass
class Simulation:
    """A simulated run: ``phases[k, i]`` is theta_i at ``times[k]`` (unwrapped)."""

    graph: _shoal.PhaseGraph
    times: np.ndarray
    phases: np.ndarray

    @property
    def errors(self) -> np.ndarray:
        """max over neighbour pairs of |(theta_i - theta_j) mod 2 pi - pi| per sample."""
        return _shoal.formation_error_series(self.graph, self.phases)

    @property
    def final_error(self) -> float:
        """The antiphase error at the end."""
        return float(self.errors[-1])

    def differences(self) -> Tuple[List[int], List[int], np.ndarray]:
        """(i, j, d[k, e]): 0-based pairs with j in N_i and (theta_i - theta_j) mod 2 pi."""
        return _shoal.formation_pair_differences(self.graph, self.phases)

    def sync_time(self, tol: float = 1e-3) -> Optional[float]:
        """First sample time after which the error stays below tol."""
        return _shoal.formation_sync_time(list(self.times), list(self.errors), float(tol))


def simulate(
    target: Target,
    theta0: Optional[Any] = None,
    *,
    seed: Optional[int] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
    sample_interval: Optional[float] = None,
    adaptive_tol: Optional[float] = None,
    parallel: bool = False,
    arithmetic: ArithmeticName = "exact",
    resync_steps: Optional[int] = None,
) -> Simulation:
    """Simulates eq. (4.4) with RK4 (or adaptive Dormand-Prince when
    ``adaptive_tol`` is given) from ``theta0`` (default: random phases of
    ``seed``, as ``shoal formation --seed``).

    Settings left at None keep the native defaults (shoal-formation's
    ``SimOptions::default()`` and ``shoal formation``'s): seed 1, t_end
    200 s, dt 0.01 s, omega 0, gamma 1, sample_interval 0.1 s.

    ``arithmetic`` chooses the RK4 kernel, as ``shoal formation simulate
    --arithmetic``: ``"exact"`` (default; a full sine/cosine of every stage),
    or the opt-in angle-addition kernel ``"f64"`` / ``"f32"``
    (docs/formation.md, "Opt-in fast RK4: angle addition"), which
    re-synchronises with the full sine/cosine every ``resync_steps`` steps
    (an int >= 1, default 64). ``resync_steps`` with ``"exact"``, an unknown
    ``arithmetic``, and ``"f64"`` / ``"f32"`` with ``adaptive_tol`` (the
    kernel is RK4 only) raise :class:`~shoal.errors.ParameterError`."""
    if not isinstance(arithmetic, str):
        raise ParameterError(
            f'arithmetic must be "exact", "f64" or "f32", got {type(arithmetic).__name__}'
        )
    if resync_steps is not None and (
        isinstance(resync_steps, bool) or not isinstance(resync_steps, (int, np.integer))
    ):
        raise ParameterError(
            f"resync_steps must be an int >= 1, got {type(resync_steps).__name__}"
        )
    if resync_steps is not None and not -(2**63) <= int(resync_steps) < 2**63:
        # Beyond the native i64 argument (the native side checks the rest).
        raise ParameterError(f"resync_steps must be >= 1 (and < 2^32), got {int(resync_steps)}")
    g = _graph(target)
    th0 = None if theta0 is None else np.ascontiguousarray(theta0, dtype=np.float64)
    t, ph = _shoal.formation_simulate(
        g, th0, seed=seed, t_end=t_end, dt=dt, omega=omega, gamma=gamma,
        sample_interval=sample_interval, adaptive_tol=adaptive_tol, parallel=bool(parallel),
        arithmetic=arithmetic, resync_steps=None if resync_steps is None else int(resync_steps),
    )
    return Simulation(g, t, ph)


def lyapunov(formation: _shoal.FormationLayout, theta: Any) -> List[float]:
    """The Lyapunov functions V of section 4.2.2 (eq. 4.6), one per column."""
    if not isinstance(formation, FormationLayout):
        raise ParameterError(f"expected a FormationLayout, got {type(formation).__name__}")
    return _shoal.formation_lyapunov(formation.graph(), formation.column_of(), np.ascontiguousarray(theta, dtype=np.float64))


def order_parameters(target: Target, theta: Any) -> Tuple[float, Optional[float]]:
    """(-mean cos over neighbour pairs, staggered Kuramoto order or None): both 1 on E*."""
    return _shoal.formation_order(_graph(target), np.ascontiguousarray(theta, dtype=np.float64))


def jacobian(
    target: Target, theta: Any, omega: Optional[float] = None, gamma: Optional[float] = None
) -> np.ndarray:
    """Jacobian of eq. (4.4) at theta; equals -gamma L on E* (Theorem 4.2.4).
    ``omega`` and ``gamma`` default to 0 and 1 (the native defaults)."""
    return _shoal.formation_jacobian(
        _graph(target), np.ascontiguousarray(theta, dtype=np.float64), omega=omega, gamma=gamma
    )


def monte_carlo(
    target: Target,
    runs: int,
    seed: Optional[int] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    tol: Optional[float] = None,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
    *,
    client: Optional[Any] = None,
    store: Optional[str] = None,
    unit_runs: Optional[int] = None,
    threads: Optional[int] = None,
    progress: bool = True,
) -> MonteCarloResult:
    """Fraction of random initial phases that reach antiphase (Theorem 4.2.5).
    Settings left at None keep the native defaults: seed 1, t_end 150 s,
    dt 0.02 s, tol 1e-6, omega 0, gamma 1.

    With ``client`` (a ``dask.distributed.Client``) or ``store`` (a
    directory), the runs go in units of ``unit_runs`` to the cluster (or to
    ``threads`` threads here), stored and resumable
    (:func:`shoal.distributed.monte_carlo`, same bits)."""
    if client is not None or store is not None:
        from .distributed import monte_carlo as distributed_monte_carlo

        return distributed_monte_carlo(
            _graph(target),
            runs,
            seed=seed,
            t_end=t_end,
            dt=dt,
            tol=tol,
            omega=omega,
            gamma=gamma,
            client=client,
            store=store,
            unit_runs=unit_runs,
            threads=threads,
            progress=progress,
        )
    if unit_runs is not None or threads is not None:
        raise ParameterError("unit_runs and threads need a client or a store (they size a distributed run)")
    return _shoal.formation_monte_carlo(
        _graph(target), int(runs), seed=seed, t_end=t_end, dt=dt, tol=tol, omega=omega, gamma=gamma
    )


def channel(
    target: Target,
    theta0: Any,
    t_end: float,
    *,
    dt: Optional[float] = None,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
    sample_period: Optional[float] = None,
    delay: Optional[float] = None,
    bits: Optional[int] = None,
    receiver: Optional[str] = None,
    steady_fraction: Optional[float] = None,
) -> ChannelResult:
    """Coupling through a radio channel: broadcast every ``sample_period`` s,
    quantized to ``bits`` bits of a turn, delivered after ``delay`` s; the
    receiver holds ("hold") or extrapolates at omega from the sample time
    ("from-sample") or from the arrival time ("from-arrival").

    Settings left at None keep the native defaults: omega 4.69 rad/s and
    gamma 1.5/s of Fig. 4.6, shoal-formation's ``Channel::default()``
    (sample_period 0.01 s, no delay, exact phases, "from-sample"), dt
    0.01 s, steady_fraction 0.2."""
    return _shoal.formation_channel(
        _graph(target),
        np.ascontiguousarray(theta0, dtype=np.float64),
        float(t_end),
        dt=dt,
        omega=omega,
        gamma=gamma,
        sample_period=sample_period,
        delay=delay,
        bits=bits,
        receiver=receiver,
        steady_fraction=steady_fraction,
    )


def coupled_cpgs(
    target: Target,
    first_phases: Sequence[float],
    t_end: Optional[float] = None,
    *,
    dt: Optional[float] = None,
    sample: Optional[float] = None,
    omega: Optional[float] = None,
    amplitudes: Optional[Tuple[float, float, float]] = None,
    biases: Optional[Tuple[float, float]] = None,
    alpha: Optional[float] = None,
    mu: Optional[float] = None,
    gamma: Optional[float] = None,
    t_on: Optional[float] = None,
) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Coupled 3-joint CPGs of eq. (4.9). Returns (times, phases[k, i, m],
    joint angles[k, i, m]); fish start swimming steadily with first-joint
    phases ``first_phases``; coupling from ``t_on``.

    Settings left at None keep the native defaults, the values of Fig. 4.6
    (shoal-formation's ``CoupledCpgParams::fig46()``: omega 4.69 rad/s,
    amplitudes (0.26, 0.44, 0.52), biases (-1.33, -1.85), alpha 8.72/s,
    mu 4.36/s, gamma 1.5/s, t_on 2 s); t_end 30 s, dt 1 ms, sample 10 ms."""
    return _shoal.formation_coupled_cpgs(
        _graph(target), [float(x) for x in first_phases], t_end, dt=dt, sample=sample,
        omega=omega, amplitudes=amplitudes, biases=biases, alpha=alpha, mu=mu, gamma=gamma, t_on=t_on,
    )


__all__ = [
    "ArithmeticName",
    "coupled_cpgs",
    "FormationLayout",
    "PhaseGraph",
    "Simulation",
    "channel",
    "diamond",
    "from_positions",
    "graph_from_adjacency",
    "graph_from_edges",
    "graph_from_neighbor_lists",
    "graph_from_networkx",
    "jacobian",
    "laplacian_spectrum",
    "lyapunov",
    "monte_carlo",
    "order_parameters",
    "random_phases",
    "simulate",
    "slowest_rate",
    "to_networkx",
]
