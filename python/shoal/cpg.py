"""Central pattern generators of one robotic fish (thesis ch. 3).

* :class:`LinearCpg` -- the partially linearized CPG of eqs. (3.5)-(3.8)
  (stable coupling sign of eq. 3.3, exact discretization by default, RK4 on
  request), structural parameters alpha = beta = 11.68 nu, mu = 5.84 nu
  unless overridden.
* :class:`IjspeertCpg` -- Ijspeert's CPG, eqs. (3.16)-(3.19), RK4.
* :func:`simulate` -- run either model from the zero state under one command
  or a schedule and get ``(t, theta)`` numpy arrays (the same numbers as
  ``shoal cpg``).
* :class:`TransitionLayer` -- section 3.1.4: (nu, X) -> CPG inputs.
* :func:`apso` -- adaptive PSO of section 3.2 with any Python callable as
  fitness (its exceptions propagate).
* :func:`servo_pulses` -- joint angles to R/C pulse widths with saturation.

Phase biases are given relative to joint 1: ``biases = [varphi_12, ...,
varphi_1N]``, the desired ``phi_j - phi_1``.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Callable, List, Optional, Sequence, Tuple, Union, cast

import numpy as np
import numpy.typing as npt

from . import _shoal
from .errors import ParameterError

if TYPE_CHECKING:
    from ._shoal import ApsoResult, ClampedValues, CpgCommand, CpgState, ScheduleEntry, TimedCommand

FloatArray = npt.NDArray[np.float64]
PathLike = Union[str, "os.PathLike[str]"]
Floats = Union[Sequence[float], FloatArray]

__all__ = [
    "LinearCpg",
    "IjspeertCpg",
    "TransitionLayer",
    "simulate",
    "load_schedule",
    "fig35_commands",
    "fig35_schedule",
    "apso",
    "servo_pulses",
]


class _Cpg:
    """Common wrapper of the native ``CpgModel`` (both models)."""

    def __init__(self, native: _shoal.CpgModel) -> None:
        self._native = native

    @property
    def model(self) -> str:
        """``"linear"`` or ``"ijspeert"``."""
        return self._native.model

    @property
    def method(self) -> str:
        """The integration method, ``"exact"`` or ``"rk4"``."""
        return self._native.method

    @property
    def joints(self) -> int:
        """Joint count N."""
        return self._native.joints

    @property
    def time(self) -> float:
        """Time since construction (s)."""
        return self._native.time

    def set_command(
        self,
        freq: float,
        amplitudes: Sequence[float],
        biases: Sequence[float],
        offsets: Optional[Sequence[float]] = None,
    ) -> None:
        """Step change of the inputs (nu in Hz, R_i, varphi_1j, X_i in rad)."""
        self._native.set_command(
            freq, list(amplitudes), list(biases), None if offsets is None else list(offsets)
        )

    def command(self) -> CpgCommand:
        """The current inputs (freq, amplitudes, biases, offsets)."""
        return self._native.command()

    def step(
        self, dt: float, steps: int = 1, correction: Optional[Sequence[float]] = None
    ) -> None:
        """Advance ``steps`` steps of ``dt`` seconds. ``correction`` (rad/s per
        joint) is added to the desired phase velocity 2 pi nu during the steps
        (zero-order hold), e.g. the inter-fish coupling of eq. (4.9)."""
        c = None if correction is None else np.ascontiguousarray(correction, dtype=np.float64)
        self._native.step(dt, steps, c)

    def run(self, duration: float, dt: float) -> Tuple[FloatArray, FloatArray]:
        """Step for ``duration`` s, returning ``(t, theta)`` sampled after each step
        (t relative to the current time; the start sample included)."""
        n = int(np.floor(duration / dt * (1 + 1e-9)))
        t0 = self.time
        ts = np.empty(n + 1)
        th = np.empty((n + 1, self.joints))
        ts[0], th[0] = t0, self.theta
        for k in range(n):
            self._native.step(dt, 1, None)
            ts[k + 1] = t0 + (k + 1) * dt
            th[k + 1] = self._native.theta
        return ts, th

    @property
    def theta(self) -> FloatArray:
        """Outputs theta_i = x_i + r_i cos phi_i (rad)."""
        return self._native.theta

    @property
    def theta_dot(self) -> FloatArray:
        """Output rates theta_i' (rad/s)."""
        return self._native.theta_dot

    @property
    def phases(self) -> FloatArray:
        """Phases phi_i (rad, unwrapped)."""
        return self._native.phases

    @property
    def phase_velocities(self) -> FloatArray:
        """Phase velocities phi_i' (rad/s)."""
        return self._native.phase_velocities

    @property
    def amplitudes(self) -> FloatArray:
        """Amplitudes r_i (rad)."""
        return self._native.amplitudes

    @property
    def offsets(self) -> FloatArray:
        """Offsets x_i (rad)."""
        return self._native.offsets

    def get_state(self) -> CpgState:
        """The state: arrays r, dr, x, dx, phi, dphi."""
        return self._native.get_state()

    def set_state(
        self,
        r: Floats,
        dr: Floats,
        x: Floats,
        dx: Floats,
        phi: Floats,
        dphi: Floats,
    ) -> None:
        """Replace the state (each a sequence of N finite values)."""
        f = [list(map(float, v)) for v in (r, dr, x, dx, phi, dphi)]
        self._native.set_state(*f)


class LinearCpg(_Cpg):
    """The linear CPG of eqs. (3.5)-(3.8), starting from the zero state.

    ``method`` is ``"exact"`` (closed-form discretization, default) or
    ``"rk4"``; ``alpha``, ``beta``, ``mu`` (1/s) override eqs. (3.11)-(3.13).
    """

    def __init__(
        self,
        freq: float,
        amplitudes: Sequence[float],
        biases: Sequence[float],
        offsets: Optional[Sequence[float]] = None,
        *,
        method: str = "exact",
        alpha: Optional[float] = None,
        beta: Optional[float] = None,
        mu: Optional[float] = None,
    ) -> None:
        super().__init__(
            _shoal.CpgModel(
                "linear",
                freq,
                list(amplitudes),
                list(biases),
                None if offsets is None else list(offsets),
                method=method,
                alpha=alpha,
                beta=beta,
                mu=mu,
            )
        )


class IjspeertCpg(_Cpg):
    """Ijspeert's CPG (eqs. 3.16-3.19) with omega_i = 2 pi freq, RK4, from the
    zero state; defaults a_r = a_x = 20 rad/s, w_ij = coupling = 5/s.
    ``method`` may only be ``"rk4"`` (the model has no exact step: ``"exact"``
    raises :class:`shoal.errors.ParameterError`, as ``shoal cpg`` does)."""

    def __init__(
        self,
        freq: float,
        amplitudes: Sequence[float],
        biases: Sequence[float],
        offsets: Optional[Sequence[float]] = None,
        *,
        method: Optional[str] = None,
        a_r: Optional[float] = None,
        a_x: Optional[float] = None,
        coupling: Optional[float] = None,
    ) -> None:
        super().__init__(
            _shoal.CpgModel(
                "ijspeert",
                freq,
                list(amplitudes),
                list(biases),
                None if offsets is None else list(offsets),
                method=method,
                a_r=a_r,
                a_x=a_x,
                coupling=coupling,
            )
        )




def simulate(
    model: str = "linear",
    freq: Optional[float] = None,
    amplitudes: Optional[Sequence[float]] = None,
    biases: Optional[Sequence[float]] = None,
    offsets: Optional[Sequence[float]] = None,
    duration: Optional[float] = None,
    dt: Optional[float] = None,
    *,
    direction: Optional[float] = None,
    clamp: bool = False,
    schedule: Union[None, PathLike, Sequence[ScheduleEntry]] = None,
    method: Optional[str] = None,
    speed_table: Optional[PathLike] = None,
    alpha: Optional[float] = None,
    beta: Optional[float] = None,
    mu: Optional[float] = None,
    a_r: Optional[float] = None,
    a_x: Optional[float] = None,
    coupling: Optional[float] = None,
) -> Tuple[FloatArray, FloatArray]:
    """Run ``model`` ("linear" or "ijspeert", or ``"model:method"``) from the zero state.

    ``model`` and ``method`` are parsed by shoal-cpg's ``ModelSpec`` (as
    ``shoal cpg``): the linear CPG steps ``"exact"`` (default) or ``"rk4"``,
    Ijspeert's only ``"rk4"`` (``method="exact"`` raises ParameterError).

    Returns ``(t, theta)``: ``t`` of shape (steps + 1,) with t_k = k dt and
    ``theta`` of shape (steps + 1, N); identical to ``shoal cpg`` with the same
    arguments. Without ``schedule`` one command holds; for 3 joints missing
    amplitudes/biases come from the speed table and missing offsets from
    ``direction`` X (X_1 = X_2 = X, X_3 = 0). ``schedule`` is a TOML file (see
    docs/cpg.md) or a list of dicts with keys t, freq and optionally
    amplitudes, biases, offsets, direction, clamp; it excludes the
    single-command arguments (``freq``, default 1.0 Hz, ``amplitudes``,
    ``biases``, ``offsets``, ``direction``, ``clamp``). ``duration`` and
    ``dt`` left at None keep the native defaults (10 s, 1 ms, as ``shoal
    cpg``).
    """
    if schedule is not None:
        given = [
            name
            for name, value in (
                ("freq", freq),
                ("amplitudes", amplitudes),
                ("biases", biases),
                ("offsets", offsets),
                ("direction", direction),
            )
            if value is not None
        ] + (["clamp"] if clamp else [])
        if given:
            raise ParameterError(
                f"{', '.join(given)} cannot be combined with schedule (the schedule's entries set the commands)"
            )
    items: List[Union[ScheduleEntry, TimedCommand]]
    if schedule is None:
        entry: ScheduleEntry = {"t": 0.0, "freq": 1.0 if freq is None else freq, "clamp": clamp}
        if amplitudes is not None:
            entry["amplitudes"] = list(amplitudes)
        if biases is not None:
            entry["biases"] = list(biases)
        if offsets is not None:
            entry["offsets"] = list(offsets)
        if direction is not None:
            entry["direction"] = direction
        items = [entry]
    elif isinstance(schedule, (str, os.PathLike)):
        items = list(load_schedule(schedule, speed_table=speed_table))
    else:
        items = [cast("ScheduleEntry", dict(e)) for e in schedule]
    return _shoal.cpg_simulate(
        model,
        items,
        duration,
        dt,
        method=method,
        alpha=alpha,
        beta=beta,
        mu=mu,
        a_r=a_r,
        a_x=a_x,
        coupling=coupling,
        speed_table=None if speed_table is None else os.fspath(speed_table),
    )


def load_schedule(path: PathLike, speed_table: Optional[PathLike] = None) -> List[TimedCommand]:
    """Load a TOML schedule file (resolved through the transition layer) as a
    list of dicts t, freq, amplitudes, biases, offsets."""
    return _shoal.cpg_load_schedule(
        os.fspath(path), None if speed_table is None else os.fspath(speed_table)
    )


def fig35_commands() -> List[Tuple[float, float, float, str]]:
    """The (t, nu, X, behaviour) commands of the Fig. 3.5 sequence."""
    return _shoal.cpg_fig35_commands()


def fig35_schedule(layer: Optional["TransitionLayer"] = None) -> List[TimedCommand]:
    """The Fig. 3.5 sequence as a schedule (through ``layer``, default table)."""
    layer = layer or TransitionLayer()
    out: List[TimedCommand] = []
    for t, nu, x, _ in fig35_commands():
        c = layer.command(nu, x)
        out.append({"t": t, **c})
    return out


class TransitionLayer:
    """The transition layer of section 3.1.4 for the 3-joint fish.

    ``speed_table`` is a TOML or JSON file (default: the shipped table);
    direction commands are bounded by ``|X| <= max_direction`` (default 1 rad).
    """

    def __init__(
        self, speed_table: Optional[PathLike] = None, max_direction: Optional[float] = None
    ) -> None:
        self._native = _shoal.CpgTransitionLayer(
            None if speed_table is None else os.fspath(speed_table), max_direction
        )

    @classmethod
    def from_toml(cls, text: str) -> "TransitionLayer":
        """A layer over a speed table given as TOML text."""
        obj = cls.__new__(cls)
        obj._native = _shoal.CpgTransitionLayer.from_toml(text)
        return obj

    def command(self, freq: float, direction: float = 0.0) -> CpgCommand:
        """CPG inputs (freq, amplitudes, biases, offsets) for speed command
        ``freq`` (Hz) and direction ``X`` (rad, > 0 turns right); out-of-range
        values raise :class:`shoal.errors.ParameterError`."""
        return self._native.command(freq, direction)

    def command_clamped(
        self, freq: float, direction: float = 0.0
    ) -> Tuple[CpgCommand, ClampedValues]:
        """Like :meth:`command` but clamps into range; the second dict holds the
        requested values that were clamped (empty if none)."""
        return self._native.command_clamped(freq, direction)

    def lookup(self, freq: float) -> Tuple[List[float], List[float]]:
        """f_speed(nu): interpolated (amplitudes, biases)."""
        return self._native.lookup(freq)

    def rows(self) -> List[Tuple[float, List[float], List[float], str]]:
        """The table rows (freq, amplitudes, biases, provenance)."""
        return self._native.rows()

    @property
    def freq_range(self) -> Tuple[float, float]:
        """The table's frequency range (Hz)."""
        return self._native.freq_range

    @property
    def max_direction(self) -> float:
        """The bound on |X| (rad)."""
        return self._native.max_direction

    def to_toml(self) -> str:
        """The speed table as TOML text."""
        return self._native.to_toml()


def apso(
    fitness: Callable[[FloatArray], float],
    bounds: Sequence[Tuple[float, float]],
    *,
    particles: Optional[int] = None,
    iterations: Optional[int] = None,
    c1: Optional[float] = None,
    c2: Optional[float] = None,
    w0: Optional[float] = None,
    repeats: Optional[int] = None,
    velocity_limit: Optional[float] = None,
    maximize: Optional[bool] = None,
    seed: Optional[int] = None,
) -> ApsoResult:
    """Adaptive PSO (section 3.2, eqs. 3.14-3.15) with the thesis's defaults.

    Settings left at None keep shoal-cpg's (``Apso::new``): 10 particles,
    12 iterations, c1 = 1.8, c2 = 2.0, w0 = 0.9, 5 repeats, velocity limit
    1.0, maximizing, seed 0.

    ``fitness(position)`` is called ``repeats`` times per particle and
    iteration and averaged; exceptions it raises propagate. Returns a dict
    with best_position, best_fitness, best_iteration, evaluations and history
    (arrays iteration, inertia, best, mean per iteration 0..M, as Fig. 3.2a).
    """
    return _shoal.apso_optimize(
        fitness,
        [(float(lo), float(hi)) for lo, hi in bounds],
        particles=particles,
        iterations=iterations,
        c1=c1,
        c2=c2,
        w0=w0,
        repeats=repeats,
        velocity_limit=velocity_limit,
        maximize=maximize,
        seed=seed,
    )


def servo_pulses(
    theta: Sequence[float],
    center_us: Optional[float] = None,
    us_per_rad: Optional[float] = None,
    min_us: Optional[float] = None,
    max_us: Optional[float] = None,
) -> Tuple[List[float], List[bool]]:
    """R/C pulse widths (us) for joint angles ``theta`` (rad), saturated to
    [min_us, max_us]; returns (widths, saturated flags). Settings left at
    None keep shoal-cpg's ``ServoMap::default()``: 1500 us centre,
    1800/pi us/rad (900 us per pi/2), 600-2400 us."""
    return _shoal.cpg_servo_pulses(
        list(theta), center_us=center_us, us_per_rad=us_per_rad, min_us=min_us, max_us=max_us
    )
