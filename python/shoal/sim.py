"""The simulated tank (crate ``shoal-sim2d``; thesis ch. 2, 3 and 6).

Build a scenario (TOML text, or one of the helpers below), run it, and get
trajectories, camera observations, obstacle tasks and events as numpy arrays.

>>> from shoal import sim
>>> r = sim.run(sim.swim(freq=2.5, duration=10.0))
>>> r.summary["speed_cm_s"]  # doctest: +SKIP
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import (TYPE_CHECKING, Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple,
                    TypedDict, Union)

import numpy as np

from . import _shoal
from .errors import ParameterError

if TYPE_CHECKING:
    from ._shoal import JsonObject, TunedRow

__all__ = [
    "EnergyRecord",
    "FormationEnergyResult",
    "GroupEnergy",
    "PhaseMatchingResult",
    "batch",
    "experiment_scenario",
    "formation_energy",
    "phase_matching",
    "tune",
    "Measurement",
    "SimResult",
    "default_scenario",
    "formation",
    "formation_scenario",
    "load",
    "measure",
    "normalize",
    "obstacle",
    "run",
    "swim",
    "turn",
]


@dataclass
class SimResult:
    """Everything a run produced.

    ``pose`` is (frames, fish, 3) = head x, y (m), heading (rad); ``com``
    (frames, fish, 2); ``joints`` (measured), ``targets`` (the servo targets
    the fish's controller, shoal-fish, output) and ``phases`` (its CPG
    phases) (frames, fish, 3); ``command`` (frames, fish, 2) = the (nu, X)
    in force on the fish, (0, 0) when it is stopped (the host's commands
    reach it as radio frames); ``obstacle`` (n, 4) = t, x, y,
    heading; ``camera`` (n, 6) = t, fish, x, y, heading, speed; ``tasks``
    (n, 6) = index, initiator (-1: none), n_C, n_B, success, time;
    ``events`` a list of (t, kind, fish, text). ``summary["link"]`` counts
    the radio traffic (commands sent, accepted, retried, air time).

    Formation scenario (section 4.3): ``pairs`` (E, 2) the neighbour pairs
    (i < j); ``antiphase_error`` (frames,) the max over pairs of
    ``|(phi_i1 - phi_j1) mod 2 pi - pi|``; ``phase_differences`` (frames, E)
    ``(phi_i1 - phi_j1) mod 2 pi``; the first-joint phases are
    ``phases[:, :, 0]``. Empty for the other kinds.

    Mixed shoal (``kind = "shoal"``, issue 19): ``agents`` (frames, agents,
    3) the fish agents' x, y (m) and heading (rad) at every logged frame;
    ``summary["shoal"]`` its results. Empty for the other kinds.
    """

    summary: "JsonObject"
    t: np.ndarray
    pose: np.ndarray
    com: np.ndarray
    joints: np.ndarray
    targets: np.ndarray
    phases: np.ndarray
    command: np.ndarray
    obstacle: np.ndarray
    camera: np.ndarray
    tasks: np.ndarray
    events: List[Tuple[float, str, int, str]]
    pairs: np.ndarray
    antiphase_error: np.ndarray
    phase_differences: np.ndarray
    agents: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))


def swim(freq: Optional[float] = None, offset: Optional[float] = None,
         duration: Optional[float] = None, seed: Optional[int] = None,
         dt: Optional[float] = None) -> str:
    """A one-fish swimming scenario in open water (Fig. 3.2b), as TOML.

    Built by the simulator (``Scenario::single``); every setting left at
    None keeps the native default: 2.5 Hz, offset 0, 20 s (as ``shoal sim
    swim``), seed 1, dt 1 ms."""
    return _shoal.sim_single_scenario(
        "swim", freq=freq, offset=offset, duration=duration, seed=seed, dt=dt
    )


def turn(freq: Optional[float] = None, offset: Optional[float] = None,
         duration: Optional[float] = None, seed: Optional[int] = None,
         dt: Optional[float] = None) -> str:
    """A one-fish turning scenario in open water (Fig. 3.7), as TOML (see
    :func:`swim`); defaults 1 Hz, offset 1 rad, 30 s, seed 1, dt 1 ms."""
    return _shoal.sim_single_scenario(
        "turn", freq=freq, offset=offset, duration=duration, seed=seed, dt=dt
    )


def obstacle(fish: Optional[int] = None, number: Optional[int] = None,
             tasks: Optional[int] = None, seed: Optional[int] = None,
             fixed_pushers: Optional[int] = None, dt: Optional[float] = None) -> str:
    """The obstacle experiment of section 6.3 (Table 6.3), as TOML.

    Built by the simulator (``Scenario::obstacle``: the 3 m x 2 m tank, 5
    fish, obstacle 1, 100 tasks, seed 1 unless given); ``dt`` defaults to
    2 ms (``shoal_sim2d::scenario::OBSTACLE_DT``), as ``shoal sim obstacle``."""
    return _shoal.sim_obstacle_scenario(
        fish=fish, number=number, tasks=tasks, seed=seed, fixed_pushers=fixed_pushers, dt=dt
    )


def formation(diamond: Optional[Sequence[int]] = None, gamma: Optional[float] = None,
              duration: Optional[float] = None, freq: Optional[float] = None,
              bits: Optional[int] = None, delay: Optional[float] = None,
              rate: Optional[float] = None, coupling: Optional[bool] = None,
              coupling_start: Optional[float] = None, loss: Optional[float] = None,
              estimator: Optional[str] = None,
              initial_phases: Optional[Sequence[float]] = None,
              tank_length: Optional[float] = None, seed: Optional[int] = None,
              dt: Optional[float] = None, log_period: Optional[float] = None) -> str:
    """A diamond formation swimming forward with CPGs coupled by the
    antiphase law through the simulated radio (section 4.3), as TOML. The
    radio (115200 baud) carries the host's commands and the PHASE frames.

    Built by the simulator (``Scenario::formation``); every setting not
    given keeps its default there: diamond 2-3-2, gamma 1.5, 20 s, 1 Hz,
    16-bit phases, 20 ms delay, 5 Hz, coupling from 2 s, no loss, the
    ``"sample"`` estimator, a 10 m x 2 m flume (``tank_length`` 3.0 is the
    thesis tank, where the run ends at the far wall after ~5 s), seed 1,
    dt 1 ms, log period 40 ms.
    """
    return _shoal.sim_formation_scenario_toml(
        diamond=None if diamond is None else [int(c) for c in diamond],
        gamma=gamma, duration=duration, freq=freq, bits=bits, delay=delay, rate=rate,
        coupling=coupling, coupling_start=coupling_start, loss=loss, estimator=estimator,
        initial_phases=None if initial_phases is None else [float(p) for p in initial_phases],
        tank_length=tank_length, seed=seed, dt=dt, log_period=log_period,
    )


def normalize(scenario: str) -> str:
    """Parses and validates scenario TOML and writes it back with every
    default spelled out (equal texts <=> equal scenarios)."""
    return _shoal.sim_normalize_scenario(scenario)


def formation_scenario() -> str:
    """The shipped formation scenario (scenarios/formation.toml)."""
    return _shoal.sim_formation_scenario()


def default_scenario() -> str:
    """The scenario `cargo run --release` runs (scenarios/default.toml)."""
    return _shoal.sim_default_scenario()


def load(path: str) -> str:
    """Reads a scenario file (validated when run)."""
    with open(path, encoding="utf-8") as f:
        return f.read()


def _scenario_text(scenario: str) -> Tuple[str, str]:
    """(TOML text, file name for messages) of TOML text or a ``.toml`` path."""
    if scenario.endswith(".toml") and os.path.exists(scenario):
        return load(scenario), scenario
    return scenario, "<string>"


def run(
    scenario: str, mcap: Optional[str] = None, png: Optional[str] = None, seed: Optional[int] = None
) -> SimResult:
    """Runs a scenario: TOML text, or the path of a ``.toml`` file.

    Unknown keys and bad values raise :class:`shoal.errors.ParseError` naming
    the line. ``mcap``/``png`` write the log and the render; ``seed``
    replaces the scenario's ``seed``.
    """
    scenario, file = _scenario_text(scenario)
    d = _shoal.sim_run(scenario, file, mcap, png, seed)
    return SimResult(
        summary=d["summary"],
        t=d["t"], pose=d["pose"], com=d["com"], joints=d["joints"],
        targets=d["targets"], phases=d["phases"], command=d["command"],
        obstacle=d["obstacle"], camera=d["camera"], tasks=d["tasks"],
        events=list(d["events"]),
        pairs=d["pairs"], antiphase_error=d["antiphase_error"],
        phase_differences=d["phase_differences"], agents=d["agents"],
    )


def batch(
    scenarios: Sequence[str],
    seeds: Sequence[int],
    *,
    client: Optional[Any] = None,
    store: Optional[str] = None,
    threads: Optional[int] = None,
    progress: bool = True,
) -> List[List["JsonObject"]]:
    """Summaries of every scenario run with every seed: ``out[i][j]`` is
    ``run(scenarios[i], seed=seeds[j]).summary`` (e.g. the simulated Table
    6.3 over many seeds). Runs on a Dask ``client``'s workers, or on
    ``threads`` threads here; with ``store``, stored per run and resumable
    (:func:`shoal.distributed.sim_batch`)."""
    from .distributed import sim_batch

    return sim_batch(scenarios, seeds, client=client, store=store, threads=threads, progress=progress)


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
    store: Optional[str] = None,
    threads: Optional[int] = None,
    progress: bool = True,
) -> List["TunedRow"]:
    """APSO gait tuning on the simulator (section 3.2), as ``shoal tune``:
    one row per frequency (``freq``, ``amplitudes`` R1-R3, ``biases``
    phi12, phi13, the best ``speed`` m/s and its ``history`` per
    iteration). Settings left at None keep ``shoal tune``'s: 0.5 to 3.0 Hz
    in 0.25 steps, 10 particles, 12 iterations, 8 s per evaluation (half
    settling), seed 1, servo limit 0.85 at 2.5 Hz.

    With ``client`` (a ``dask.distributed.Client``) or ``store``, every
    particle evaluation is a unit run on the cluster (or on ``threads``
    threads here), stored and resumable (:func:`shoal.distributed.tune`,
    same bits). Without either, one native call (parallel over the
    frequencies)."""
    freq_list = None if freqs is None else [float(f) for f in freqs]
    if client is not None or store is not None:
        from .distributed import tune as distributed_tune

        return distributed_tune(freq_list, particles, iterations, duration, seed, servo_tracking,
                                servo_limit_freq, client=client, store=store, threads=threads, progress=progress)
    if threads is not None:
        raise ParameterError("threads needs a client or a store (it sizes the pool of a distributed tune)")
    return _shoal.sim_tune(freqs=freq_list, particles=particles, iterations=iterations, duration=duration,
                           seed=seed, servo_tracking=servo_tracking, servo_limit_freq=servo_limit_freq)


class Measurement(TypedDict):
    """What :func:`measure` returns."""

    speed_cm_s: float
    #: None when the path has no finite turning radius (a fish swimming
    #: straight, or one that does not move): the circle fit has none.
    radius_cm: Optional[float]
    yaw_rate_rad_s: float
    joint_amplitudes: np.ndarray


def measure(freq: float, offset: Optional[float] = None, duration: Optional[float] = None,
            settle: Optional[float] = None, dt: Optional[float] = None) -> Measurement:
    """Speed (cm/s), turning radius (cm), yaw rate and joint amplitudes of
    one fish under a constant command (section 3.3.3). The fish's controller
    (shoal-fish) is commanded on board, without the radio. Settings left at
    None keep the native defaults: offset 0, 12 s, settle 6 s, dt 1 ms.
    ``radius_cm`` is None where the path has no finite radius (straight)."""
    speed, radius, yaw, amps = _shoal.sim_measure(
        freq, offset, duration=duration, settle=settle, dt=dt
    )
    radius_cm = radius * 100.0 if math.isfinite(radius) else None
    return {"speed_cm_s": speed * 100.0, "radius_cm": radius_cm,
            "yaw_rate_rad_s": yaw, "joint_amplitudes": np.asarray(amps)}


# ---- issue 18: the phase-matching sweep and the formation energy comparison ----

ProgressArg = Union[bool, Callable[[float], Any], None]


def _progress(progress: ProgressArg, what: str) -> Tuple[Optional[Callable[[float], Any]], Callable[[], None]]:
    """(callback for the native call, closer) of a ``progress`` argument:
    False/None none, True a tqdm bar on stderr (percent), or a callable
    receiving the fraction done in [0, 1]."""
    if progress is None or progress is False:
        return None, lambda: None
    if progress is True:
        try:
            from tqdm.auto import tqdm
        except ImportError as e:  # pragma: no cover - tqdm is in the test extras
            raise ParameterError("progress=True needs tqdm (pip install tqdm)") from e
        bar = tqdm(total=100, desc=what, unit="%", leave=False)

        def update(f: float) -> None:
            bar.update(round(100 * f) - bar.n)

        return update, bar.close
    if callable(progress):
        return progress, lambda: None
    raise ParameterError(f"progress = {progress!r}: expected a bool or a callable taking the fraction done")


def _count(name: str, value: Any) -> Optional[int]:
    """``value`` as a non-negative int (None stays None), else ParameterError."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ParameterError(f"{name} = {value!r}: must be a non-negative integer")
    if value < 0:
        raise ParameterError(f"{name} = {value}: must be a non-negative integer")
    return int(value)


def _floats(name: str, values: Optional[Sequence[float]]) -> Optional[List[float]]:
    if values is None:
        return None
    try:
        return [float(v) for v in np.asarray(values, dtype=float).ravel()]
    except (TypeError, ValueError) as e:
        raise ParameterError(f"{name}: expected a sequence of numbers ({e})") from e


def _overrides(**kw: object) -> Dict[str, object]:
    """The keyword arguments that were given (not None)."""
    return {k: v for k, v in kw.items() if v is not None}


def experiment_scenario(name: str) -> str:
    """The shipped scenario of an experiment, as TOML: ``"phase_matching"``
    (scenarios/phase_matching.toml), ``"phase_matching_offset"`` (the same,
    the follower 0.31 BL aside), ``"formation_energy"`` or
    ``"mixed_shoal"`` (a ``kind = "shoal"`` run for :func:`run`)."""
    return _shoal.sim_experiment_scenario(name)


@dataclass
class PhaseMatchingResult:
    """The vortex phase-matching sweep (issue 18; docs/wake.md).

    The grid: ``distances_bl`` / ``distances_m`` (D,) head to head, ``lags_rad``
    (P,) the follower's phase lags over [0, 2 pi). ``power_w`` (D, P) the
    follower's mean servo power that was minimised (``power``: "net" or
    "positive"), ``net_power_w`` and ``positive_power_w`` (D, P) both.
    Per distance (D,): ``optimal_lag_rad`` phi* from the first-harmonic fit,
    ``optimal_lag_unwrapped_rad`` the same unwrapped along d (what is
    fitted), ``grid_optimal_lag_rad`` the grid's best lag, ``min_power_w``,
    ``relative_min_power`` (min over the solo fish's power) and
    ``modulation`` (first harmonic over mean). The fit phi* = a + b d:
    ``intercept_rad`` a, ``slope_rad_per_m`` b (``slope_rad_per_bl`` per
    body length), ``r_squared``; ``predicted_slope_rad_per_m`` = 2 pi f /
    U_wake, ``tow_slope_rad_per_m`` = 2 pi f / U, ``slope_ratio`` = b over the
    prediction; ``lateral_bl`` the follower's left-right offset G (body
    lengths). ``summary`` is the run's whole summary (``shoal sim run
    --json``)."""

    summary: "JsonObject"
    freq_hz: float
    tow_speed_m_s: float
    tow_speed_measured: bool
    lateral_bl: float
    body_length_m: float
    wake_drift_m_s: float
    wake_speed_m_s: float
    solo_power_w: float
    power: str
    distances_bl: np.ndarray
    distances_m: np.ndarray
    lags_rad: np.ndarray
    power_w: np.ndarray
    net_power_w: np.ndarray
    positive_power_w: np.ndarray
    optimal_lag_rad: np.ndarray
    optimal_lag_unwrapped_rad: np.ndarray
    grid_optimal_lag_rad: np.ndarray
    min_power_w: np.ndarray
    relative_min_power: np.ndarray
    modulation: np.ndarray
    slope_rad_per_m: float
    slope_rad_per_bl: float
    intercept_rad: float
    r_squared: float
    predicted_slope_rad_per_m: float
    tow_slope_rad_per_m: float
    slope_ratio: float


def _f(x: Any) -> float:
    """A summary number (JSON null, e.g. an undefined fit, as NaN)."""
    return math.nan if x is None else float(x)


def _phase_matching_result(summary: "JsonObject") -> PhaseMatchingResult:
    pm: Any = summary["phase_matching"]
    rows = pm["rows"]
    lags = np.asarray(pm["phases_rad"], dtype=float)

    def col(key: str) -> np.ndarray:
        return np.array([_f(r[key]) for r in rows], dtype=float)

    def grid(key: str) -> np.ndarray:
        return np.array([r[key] for r in rows], dtype=float).reshape(len(rows), lags.size)

    return PhaseMatchingResult(
        summary=summary,
        freq_hz=_f(pm["freq_hz"]), tow_speed_m_s=_f(pm["tow_speed_m_s"]),
        tow_speed_measured=bool(pm["tow_speed_measured"]), lateral_bl=_f(pm["lateral_bl"]),
        body_length_m=_f(pm["body_length_m"]),
        wake_drift_m_s=_f(pm["wake_drift_m_s"]), wake_speed_m_s=_f(pm["wake_speed_m_s"]),
        solo_power_w=_f(pm["solo_power_w"]), power=str(pm["power"]),
        distances_bl=col("distance_bl"), distances_m=col("distance_m"), lags_rad=lags,
        power_w=grid("power_w"), net_power_w=grid("net_power_w"),
        positive_power_w=grid("positive_power_w"),
        optimal_lag_rad=col("optimal_phase_rad"),
        optimal_lag_unwrapped_rad=col("optimal_phase_unwrapped_rad"),
        grid_optimal_lag_rad=col("grid_optimal_phase_rad"), min_power_w=col("min_power_w"),
        relative_min_power=col("relative_min_power"), modulation=col("modulation"),
        slope_rad_per_m=_f(pm["slope_rad_per_m"]), slope_rad_per_bl=_f(pm["slope_rad_per_bl"]),
        intercept_rad=_f(pm["intercept_rad"]), r_squared=_f(pm["r_squared"]),
        predicted_slope_rad_per_m=_f(pm["predicted_slope_rad_per_m"]),
        tow_slope_rad_per_m=_f(pm["tow_slope_rad_per_m"]), slope_ratio=_f(pm["slope_ratio"]),
    )


def phase_matching(
    scenario: Optional[str] = None,
    *,
    freq: Optional[float] = None,
    distances: Optional[Sequence[float]] = None,
    phases: Optional[int] = None,
    periods: Optional[int] = None,
    speed: Optional[float] = None,
    power: Optional[str] = None,
    lateral: Optional[float] = None,
    duration: Optional[float] = None,
    dt: Optional[float] = None,
    seed: Optional[int] = None,
    wake: Optional[Mapping[str, Any]] = None,
    threads: Optional[int] = None,
    progress: ProgressArg = False,
) -> PhaseMatchingResult:
    """The vortex phase-matching sweep (issue 18, ``kind = "phase_matching"``;
    Li et al. 2020): a leader and a follower held in line in a flume, the
    follower's power over distance x phase lag, phi* per distance and the
    fitted line phi* = a + b d against 2 pi f / U_wake.

    ``scenario``: TOML text or a ``.toml`` path of ``kind = "phase_matching"``
    (None: scenarios/phase_matching.toml: 9 distances x 16 lags, 8 s each,
    a few minutes). The keywords given replace the scenario's
    ``[phase_matching]`` keys (``freq`` Hz, ``distances`` body lengths,
    ``phases``, ``periods``, ``speed`` m/s, ``power`` "net"/"positive",
    ``lateral`` the follower's left-right offset G in body lengths), its
    ``duration``, ``dt``, ``seed`` and ``[wake]`` keys (a mapping, e.g.
    ``{"decay_time": 1.0}``). Invalid values raise
    :class:`~shoal.errors.ParameterError` (bad TOML :class:`~shoal.errors.ParseError`)
    with the simulator's message. The grid points run in parallel on
    ``threads`` threads (None: all cores; the result is the same bit for bit
    for any count), GIL released; Ctrl-C raises KeyboardInterrupt.
    ``progress``: True for a tqdm bar, or a callable receiving the fraction
    done. The numbers are those of ``shoal sim run --json``, bit for bit."""
    text, file = (None, "<string>") if scenario is None else _scenario_text(scenario)
    ov = _overrides(freq=freq, distances=_floats("distances", distances),
                    phases=_count("phases", phases), periods=_count("periods", periods),
                    speed=speed, power=power, lateral=lateral)
    cb, close = _progress(progress, "phase matching")
    try:
        summary = _shoal.sim_phase_matching(
            text, file, overrides=ov, duration=duration, dt=dt, seed=_count("seed", seed),
            wake=None if wake is None else dict(wake), threads=_count("threads", threads),
            progress=cb)
    finally:
        close()
    return _phase_matching_result(summary)


@dataclass
class GroupEnergy:
    """One group under one controller of :func:`formation_energy`.

    Per fish (F,): ``fish`` index (0 = front), ``column`` (0 = front),
    ``cot_j_m`` and ``cot_ci95_j_m`` the cost of transport (positive work /
    (U T), J/m) mean and 95 % CI half-width over the seeds, ``net_cot_j_m``,
    ``net_cot_ci95_j_m`` the same from net work, ``lag_rad`` the mean lag behind
    the fish ahead (NaN for a front fish); ``cot_per_seed`` (F, seeds);
    ``learned_lag_rad`` (F, seeds) the extremum seekers' final lags (NaN
    where none; None unless a seeking controller). ``group_mean_j_m`` /
    ``group_ci95_j_m`` and ``follower_mean_j_m`` / ``follower_ci95_j_m``
    (NaN for the solo fish); ``settings`` the controller's table."""

    group: str
    controller: str
    settings: "JsonObject"
    fish: np.ndarray
    column: np.ndarray
    cot_j_m: np.ndarray
    cot_ci95_j_m: np.ndarray
    net_cot_j_m: np.ndarray
    net_cot_ci95_j_m: np.ndarray
    lag_rad: np.ndarray
    cot_per_seed: np.ndarray
    learned_lag_rad: Optional[np.ndarray]
    group_mean_j_m: float
    group_ci95_j_m: float
    follower_mean_j_m: float
    follower_ci95_j_m: float


class EnergyRecord(TypedDict):
    """One row of :meth:`FormationEnergyResult.records`."""

    group: str
    controller: str
    fish: int
    column: int
    cot_j_m: float
    cot_ci95_j_m: float
    net_cot_j_m: float
    net_cot_ci95_j_m: float
    lag_rad: float


@dataclass
class FormationEnergyResult:
    """The formation energy comparison (issue 18 part 5;
    docs/formation-energy.md): ``results`` one :class:`GroupEnergy` per
    (group, controller), groups outermost; the flume (``flume_speed_m_s``,
    ``flume_speed_measured``), ``freq_hz``, ``body_length_m``, the spacings,
    ``seeds`` and the measured interval ``measured_s``; ``summary`` the run's
    whole summary (``shoal sim run --json``)."""

    summary: "JsonObject"
    freq_hz: float
    flume_speed_m_s: float
    flume_speed_measured: bool
    body_length_m: float
    column_spacing_m: float
    lateral_spacing_m: float
    seeds: int
    measured_s: float
    results: List[GroupEnergy]

    def get(self, group: str, controller: str) -> GroupEnergy:
        """The result of ``group`` under the first controller named
        ``controller`` ("antiphase", "model", "seeking"); KeyError if none."""
        for r in self.results:
            if r.group == group and r.controller == controller:
                return r
        raise KeyError((group, controller))

    def records(self) -> List[EnergyRecord]:
        """The table as one record per (group, controller, fish): group,
        controller, fish, column, cot_j_m, cot_ci95_j_m, net_cot_j_m,
        net_cot_ci95_j_m, lag_rad (e.g. for ``pandas.DataFrame``)."""
        out: List[EnergyRecord] = []
        for r in self.results:
            for k in range(r.fish.size):
                out.append({"group": r.group, "controller": r.controller,
                            "fish": int(r.fish[k]), "column": int(r.column[k]),
                            "cot_j_m": float(r.cot_j_m[k]), "cot_ci95_j_m": float(r.cot_ci95_j_m[k]),
                            "net_cot_j_m": float(r.net_cot_j_m[k]),
                            "net_cot_ci95_j_m": float(r.net_cot_ci95_j_m[k]),
                            "lag_rad": float(r.lag_rad[k])})
        return out


def _group_energy(g: Any) -> GroupEnergy:
    fish = g["fish"]
    learned = [f.get("learned_lag_rad") for f in fish]
    learned_arr: Optional[np.ndarray] = None
    if any(x is not None for x in learned):
        width = max(len(x) for x in learned if x is not None)
        learned_arr = np.full((len(fish), width), np.nan)
        for i, x in enumerate(learned):
            if x is not None:
                learned_arr[i, : len(x)] = [_f(v) for v in x]
    fm = g.get("follower_mean_j_m")
    return GroupEnergy(
        group=str(g["group"]), controller=str(g["controller"]), settings=g["settings"],
        fish=np.array([f["fish"] for f in fish], dtype=np.int64),
        column=np.array([f["column"] for f in fish], dtype=np.int64),
        cot_j_m=np.array([_f(f["cot_j_m"]["mean"]) for f in fish]),
        cot_ci95_j_m=np.array([_f(f["cot_j_m"]["ci95"]) for f in fish]),
        net_cot_j_m=np.array([_f(f["net_cot_j_m"]["mean"]) for f in fish]),
        net_cot_ci95_j_m=np.array([_f(f["net_cot_j_m"]["ci95"]) for f in fish]),
        lag_rad=np.array([_f(f.get("lag_rad")) for f in fish]),
        cot_per_seed=np.array([[_f(v) for v in f["cot_per_seed"]] for f in fish], dtype=float),
        learned_lag_rad=learned_arr,
        group_mean_j_m=_f(g["group_mean_j_m"]["mean"]), group_ci95_j_m=_f(g["group_mean_j_m"]["ci95"]),
        follower_mean_j_m=math.nan if fm is None else _f(fm["mean"]),
        follower_ci95_j_m=math.nan if fm is None else _f(fm["ci95"]),
    )


def _formation_energy_result(summary: "JsonObject") -> FormationEnergyResult:
    fe: Any = summary["formation_energy"]
    return FormationEnergyResult(
        summary=summary, freq_hz=_f(fe["freq_hz"]), flume_speed_m_s=_f(fe["flume_speed_m_s"]),
        flume_speed_measured=bool(fe["flume_speed_measured"]), body_length_m=_f(fe["body_length_m"]),
        column_spacing_m=_f(fe["column_spacing_m"]), lateral_spacing_m=_f(fe["lateral_spacing_m"]),
        seeds=int(fe["seeds"]), measured_s=_f(fe["measured_s"]),
        results=[_group_energy(g) for g in fe["results"]],
    )


def formation_energy(
    scenario: Optional[str] = None,
    *,
    groups: Optional[Sequence[str]] = None,
    controllers: Optional[Sequence[Mapping[str, Any]]] = None,
    seeds: Optional[int] = None,
    freq: Optional[float] = None,
    speed: Optional[float] = None,
    column_spacing: Optional[float] = None,
    lateral_spacing: Optional[float] = None,
    diamond: Optional[Sequence[int]] = None,
    gamma: Optional[float] = None,
    coupling_start: Optional[float] = None,
    settle: Optional[float] = None,
    duration: Optional[float] = None,
    dt: Optional[float] = None,
    seed: Optional[int] = None,
    wake: Optional[Mapping[str, Any]] = None,
    threads: Optional[int] = None,
    progress: ProgressArg = False,
    **more: Any,
) -> FormationEnergyResult:
    """The formation energy comparison (issue 18 part 5, ``kind =
    "formation_energy"``): the cost of transport of every fish of the solo
    fish, the pair and the diamond under each formation controller, with
    95 % CIs over ``seeds`` replicates.

    ``scenario``: TOML text or a ``.toml`` path of ``kind =
    "formation_energy"`` (None: scenarios/formation_energy.toml, 3 groups x
    4 controllers x 5 seeds of 50 s: long). The keywords given replace the
    scenario's ``[formation_energy]`` keys (``groups`` of "solo", "pair",
    "diamond"; ``controllers`` a list of tables such as ``{"kind":
    "antiphase"}`` or ``{"kind": "model", "intercept_rad": -10.7,
    "slope_rad_per_m": 37.78, "pattern": "ahead"}``; any other key of the
    table through ``**more``, e.g. ``rate=10.0``), its ``duration``, ``dt``,
    ``seed`` and ``[wake]``. Errors, threads, interruption, progress and
    bit-for-bit equality with ``shoal sim run --json`` as
    :func:`phase_matching`."""
    text, file = (None, "<string>") if scenario is None else _scenario_text(scenario)
    ov = _overrides(
        groups=None if groups is None else [str(g) for g in groups],
        controllers=None if controllers is None else [dict(c) for c in controllers],
        seeds=_count("seeds", seeds), freq=freq, speed=speed, column_spacing=column_spacing,
        lateral_spacing=lateral_spacing,
        diamond=None if diamond is None else [_count("diamond", c) for c in diamond],
        gamma=gamma, coupling_start=coupling_start, settle=settle)
    ov.update(more)
    cb, close = _progress(progress, "formation energy")
    try:
        summary = _shoal.sim_formation_energy(
            text, file, overrides=ov, duration=duration, dt=dt, seed=_count("seed", seed),
            wake=None if wake is None else dict(wake), threads=_count("threads", threads),
            progress=cb)
    finally:
        close()
    return _formation_energy_result(summary)
