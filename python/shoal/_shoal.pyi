# Stubs of the native module shoal._shoal, checked by `python -m mypy.stubtest shoal._shoal --allowlist python/stubtest-allowlist.txt`.
# Each area keeps its own section; keep them in the order of the thesis chapters.
__version__: str

# Records returned by the native functions are TypedDicts: they exist for
# type checkers only (`@type_check_only`; at run time they are plain dicts),
# import them under `if TYPE_CHECKING:`.
from typing import Callable, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Type, TypeVar, Union, type_check_only

import numpy as np
import numpy.typing as npt
from typing_extensions import NotRequired, TypeAlias, TypedDict, final

_T = TypeVar("_T")

#: A JSON value as Python objects (packets, summaries).
Json: TypeAlias = Union[None, bool, int, float, str, List["Json"], Dict[str, "Json"]]
#: A JSON object.
JsonObject: TypeAlias = Dict[str, Json]

def cli(argv: List[str]) -> int: ...

# ---- cpg (thesis ch. 3) ----
@type_check_only
class CpgCommand(TypedDict):
    freq: float
    amplitudes: List[float]
    biases: List[float]
    offsets: List[float]

@type_check_only
class TimedCommand(TypedDict):
    t: float
    freq: float
    amplitudes: List[float]
    biases: List[float]
    offsets: List[float]

@type_check_only
class ScheduleEntry(TypedDict):
    t: float
    freq: float
    amplitudes: NotRequired[List[float]]
    biases: NotRequired[List[float]]
    offsets: NotRequired[List[float]]
    direction: NotRequired[float]
    clamp: NotRequired[bool]

@type_check_only
class ClampedValues(TypedDict, total=False):
    freq: float
    direction: float

@type_check_only
class CpgState(TypedDict):
    r: npt.NDArray[np.float64]
    dr: npt.NDArray[np.float64]
    x: npt.NDArray[np.float64]
    dx: npt.NDArray[np.float64]
    phi: npt.NDArray[np.float64]
    dphi: npt.NDArray[np.float64]

@type_check_only
class ApsoHistory(TypedDict):
    iteration: List[int]
    inertia: npt.NDArray[np.float64]
    best: npt.NDArray[np.float64]
    mean: npt.NDArray[np.float64]

@type_check_only
class ApsoResult(TypedDict):
    best_position: npt.NDArray[np.float64]
    best_fitness: float
    best_iteration: int
    evaluations: int
    history: ApsoHistory

@final
class CpgModel:
    def __new__(
        cls,
        model: str,
        freq: float,
        amplitudes: List[float],
        biases: List[float],
        offsets: Optional[List[float]] = None,
        *,
        method: Optional[str] = None,
        alpha: Optional[float] = None,
        beta: Optional[float] = None,
        mu: Optional[float] = None,
        a_r: Optional[float] = None,
        a_x: Optional[float] = None,
        coupling: Optional[float] = None,
    ) -> CpgModel: ...
    @property
    def model(self) -> str: ...
    @property
    def method(self) -> str: ...
    @property
    def joints(self) -> int: ...
    @property
    def time(self) -> float: ...
    def set_command(
        self,
        freq: float,
        amplitudes: List[float],
        biases: List[float],
        offsets: Optional[List[float]] = None,
    ) -> None: ...
    def command(self) -> CpgCommand: ...
    def step(
        self, dt: float, steps: int = 1, correction: Optional[npt.NDArray[np.float64]] = None
    ) -> None: ...
    @property
    def theta(self) -> npt.NDArray[np.float64]: ...
    @property
    def theta_dot(self) -> npt.NDArray[np.float64]: ...
    @property
    def phases(self) -> npt.NDArray[np.float64]: ...
    @property
    def phase_velocities(self) -> npt.NDArray[np.float64]: ...
    @property
    def amplitudes(self) -> npt.NDArray[np.float64]: ...
    @property
    def offsets(self) -> npt.NDArray[np.float64]: ...
    def get_state(self) -> CpgState: ...
    def set_state(
        self,
        r: List[float],
        dr: List[float],
        x: List[float],
        dx: List[float],
        phi: List[float],
        dphi: List[float],
    ) -> None: ...

@final
class CpgTransitionLayer:
    def __new__(
        cls, speed_table: Optional[str] = None, max_direction: Optional[float] = None
    ) -> CpgTransitionLayer: ...
    @staticmethod
    def from_toml(text: str) -> CpgTransitionLayer: ...
    def command(self, freq: float, direction: float) -> CpgCommand: ...
    def command_clamped(
        self, freq: float, direction: float
    ) -> Tuple[CpgCommand, ClampedValues]: ...
    def lookup(self, freq: float) -> Tuple[List[float], List[float]]: ...
    def rows(self) -> List[Tuple[float, List[float], List[float], str]]: ...
    @property
    def freq_range(self) -> Tuple[float, float]: ...
    @property
    def max_direction(self) -> float: ...
    def to_toml(self) -> str: ...

def cpg_simulate(
    model: str,
    schedule: Sequence[Union[ScheduleEntry, TimedCommand]],
    duration: Optional[float] = None,
    dt: Optional[float] = None,
    *,
    method: Optional[str] = None,
    alpha: Optional[float] = None,
    beta: Optional[float] = None,
    mu: Optional[float] = None,
    a_r: Optional[float] = None,
    a_x: Optional[float] = None,
    coupling: Optional[float] = None,
    speed_table: Optional[str] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def cpg_load_schedule(path: str, speed_table: Optional[str] = None) -> List[TimedCommand]: ...
def cpg_fig35_commands() -> List[Tuple[float, float, float, str]]: ...
def cpg_servo_pulses(
    theta: List[float],
    *,
    center_us: Optional[float] = None,
    us_per_rad: Optional[float] = None,
    min_us: Optional[float] = None,
    max_us: Optional[float] = None,
) -> Tuple[List[float], List[bool]]: ...
def apso_optimize(
    fitness: Callable[[npt.NDArray[np.float64]], float],
    bounds: List[Tuple[float, float]],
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
) -> ApsoResult: ...

# ---- end cpg ----

# ---- formation (thesis ch. 4) ----
@type_check_only
class MonteCarloResult(TypedDict):
    converged: int
    fraction: float
    final_errors: npt.NDArray[np.float64]
    sync_times: List[Optional[float]]

@type_check_only
class ChannelResult(TypedDict):
    times: npt.NDArray[np.float64]
    errors: npt.NDArray[np.float64]
    final_phases: npt.NDArray[np.float64]
    steady_max: float
    steady_mean: float

@final
class FormationLayout:
    @staticmethod
    def diamond(lengths: List[int]) -> FormationLayout: ...
    @staticmethod
    def from_positions(positions: List[Tuple[int, int]]) -> FormationLayout: ...
    def __len__(self) -> int: ...
    def positions(self) -> List[Tuple[int, int]]: ...
    def column_of(self) -> List[int]: ...
    def column_lengths(self) -> List[int]: ...
    def neighbors(self, rule: str = "front-left") -> List[List[int]]: ...
    def graph(self, rule: str = "front-left") -> PhaseGraph: ...

@final
class PhaseGraph:
    @staticmethod
    def from_neighbor_lists(lists: List[List[int]], one_based: bool = False) -> PhaseGraph: ...
    @staticmethod
    def from_edges(n: int, edges: List[Tuple[int, int]]) -> PhaseGraph: ...
    @staticmethod
    def from_adjacency(a: npt.NDArray[np.float64]) -> PhaseGraph: ...
    def __len__(self) -> int: ...
    def edge_count(self) -> int: ...
    def neighbors(self) -> List[List[int]]: ...
    def edges(self) -> List[Tuple[int, int]]: ...
    def has_spanning_tree(self) -> bool: ...
    def root_set(self) -> List[int]: ...
    def is_connected(self) -> bool: ...
    def is_weakly_connected(self) -> bool: ...
    def two_colouring(self) -> Optional[List[int]]: ...
    def antiphase_set_nonempty(self) -> bool: ...
    def antiphase_point(self, base: float = 0.0) -> npt.NDArray[np.float64]: ...
    def laplacian(self) -> npt.NDArray[np.float64]: ...
    def laplacian_spectrum(self) -> npt.NDArray[np.complex128]: ...

def formation_simulate(
    graph: PhaseGraph,
    theta0: Optional[npt.NDArray[np.float64]] = None,
    *,
    seed: Optional[int] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
    sample_interval: Optional[float] = None,
    adaptive_tol: Optional[float] = None,
    parallel: bool = False,
    arithmetic: Literal["exact", "f64", "f32"] = "exact",
    resync_steps: Optional[int] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def formation_random_phases(seed: int, n: int, run: int = 0) -> npt.NDArray[np.float64]: ...
def formation_error_series(graph: PhaseGraph, phases: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]: ...
def formation_pair_differences(
    graph: PhaseGraph, phases: npt.NDArray[np.float64]
) -> Tuple[List[int], List[int], npt.NDArray[np.float64]]: ...
def formation_lyapunov(graph: PhaseGraph, groups: List[int], theta: npt.NDArray[np.float64]) -> List[float]: ...
def formation_sync_time(times: List[float], errors: List[float], tol: float) -> Optional[float]: ...
def formation_order(graph: PhaseGraph, theta: npt.NDArray[np.float64]) -> Tuple[float, Optional[float]]: ...
def formation_jacobian(
    graph: PhaseGraph,
    theta: npt.NDArray[np.float64],
    *,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
) -> npt.NDArray[np.float64]: ...
def formation_monte_carlo(
    graph: PhaseGraph,
    runs: int,
    *,
    seed: Optional[int] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    tol: Optional[float] = None,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
) -> MonteCarloResult: ...
def formation_monte_carlo_check(
    graph: PhaseGraph,
    runs: int,
    *,
    seed: Optional[int] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    tol: Optional[float] = None,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
) -> None: ...
def formation_monte_carlo_unit(
    graph: PhaseGraph,
    runs: int,
    start: int,
    end: int,
    *,
    seed: Optional[int] = None,
    t_end: Optional[float] = None,
    dt: Optional[float] = None,
    tol: Optional[float] = None,
    omega: Optional[float] = None,
    gamma: Optional[float] = None,
) -> Tuple[npt.NDArray[np.float64], List[Optional[float]]]: ...
def formation_monte_carlo_reduce(
    runs: int,
    final_errors: List[float],
    sync_times: List[Optional[float]],
    *,
    tol: Optional[float] = None,
) -> MonteCarloResult: ...
def formation_channel(
    graph: PhaseGraph,
    theta0: npt.NDArray[np.float64],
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
) -> ChannelResult: ...
def formation_coupled_cpgs(
    graph: PhaseGraph,
    first_phases: List[float],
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
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

# ---- end formation ----


# ---- games5: cooperation in robot water polo (thesis ch. 5) ----
@type_check_only
class NashRecord(TypedDict):
    extreme: List[Tuple[List[float], List[float], Tuple[float, float]]]
    subsets: List[Tuple[List[List[float]], List[List[float]]]]

@type_check_only
class CorrelatedRecord(TypedDict):
    p: npt.NDArray[np.float64]
    payoffs: Tuple[float, float]
    welfare: float

# "class" is a keyword: functional form (listed in stubtest-allowlist.txt).
RestSetRecord = TypedDict(
    "RestSetRecord",
    {
        "kind": str,
        "class": str,
        "nash": bool,
        "neutrally_stable": bool,
        "stable": bool,
        "support": List[int],
        "vertices": npt.NDArray[np.float64],
        "eigenvalues": List[Tuple[float, float]],
        "parent": Optional[int],
    },
)

@type_check_only
class BifurcationRow(TypedDict):
    k_lo: float
    k_hi: float
    at_bifurcation: bool
    k: float
    rest_points: List[RestSetRecord]

@type_check_only
class BifurcationTable(TypedDict):
    bifurcations: List[float]
    bifurcations_raw: List[float]
    rows: List[BifurcationRow]

@type_check_only
class FermiRecord(TypedDict):
    eta: npt.NDArray[np.float64]
    shares: npt.NDArray[np.float64]
    eps_k: npt.NDArray[np.float64]
    frac_k_max: npt.NDArray[np.float64]
    mean_k: npt.NDArray[np.float64]
    mean_games: npt.NDArray[np.float64]
    absorbed: npt.NDArray[np.float64]
    stage_games: int

GAMES_ALLC: Tuple[float, float, float]
GAMES_TFT: Tuple[float, float, float]
GAMES_STFT: Tuple[float, float, float]
GAMES_THESIS_ETAS: List[float]
GAMES_EQUILIBRIA_K: float
GAMES_FERMI_RUNS: int

def games_snowdrift(
    b: Optional[float] = None, c: Optional[float] = None, k: Optional[float] = None
) -> Tuple[npt.NDArray[np.float64], List[Tuple[float, float]], List[float]]: ...
def games_stage_matrix(
    strategies: str,
    b: Optional[float] = None,
    c: Optional[float] = None,
    m: Optional[int] = None,
    k: Optional[float] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def games_nash(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> List[NashRecord]: ...
def games_correlated(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], objective: str = "max"
) -> CorrelatedRecord: ...
def games_is_correlated(
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    p: npt.NDArray[np.float64],
    tol: Optional[float] = None,
) -> bool: ...
def games_rest_points(a: npt.NDArray[np.float64]) -> List[RestSetRecord]: ...
def games_rest_point_objects(cls: Type[_T], a: npt.NDArray[np.float64]) -> List[_T]: ...
def games_replicator(
    a: npt.NDArray[np.float64],
    x0: List[float],
    t_end: float,
    dt: Optional[float] = None,
    every: Optional[int] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def games_flow_grid(
    a: npt.NDArray[np.float64], resolution: Optional[int] = None
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def games_table(
    strategies: str,
    b: Optional[float] = None,
    c: Optional[float] = None,
    m: Optional[int] = None,
    k_min: Optional[float] = None,
    k_max: Optional[float] = None,
    grid: Optional[int] = None,
) -> BifurcationTable: ...
def games_fermi_sweep(
    strategies: str,
    etas: List[float],
    *,
    b: Optional[float] = None,
    c: Optional[float] = None,
    m: Optional[int] = None,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    population: Optional[int] = None,
    beta: Optional[float] = None,
    k0: Optional[float] = None,
    k_min: Optional[float] = None,
    k_max: Optional[float] = None,
    max_games: Optional[int] = None,
    fixed_games: Optional[int] = None,
) -> FermiRecord: ...

# ---- end games5 ----

# ---- games6: obstacle-removal game (thesis ch. 6) ----
OBSTACLE_BETA: float
OBSTACLE_MAX_FISH: int
OBSTACLE_SWEEP_N: List[int]
OBSTACLE_SWEEP_LAMBDAS: List[float]
OBSTACLE_SWEEP_THRESHOLD_FRACS: List[float]
OBSTACLE_SWEEP_RUNS: int
OBSTACLE_SIM_TASKS: int
OBSTACLE_EXPERIMENT_TASKS: int
OBSTACLE_TABLE_6_2: List[Tuple[float, float, float, float]]
OBSTACLE_TABLE_6_3: List[Tuple[int, int, float, float, float]]

@type_check_only
class ObstacleTrace(TypedDict):
    role_percent: npt.NDArray[np.float64]
    role_counts: npt.NDArray[np.uint64]
    personalities: npt.NDArray[np.float64]
    roles: npt.NDArray[np.uint8]
    initiator: npt.NDArray[np.uint32]
    n_c: npt.NDArray[np.uint32]
    n_b: npt.NDArray[np.uint32]
    success: npt.NDArray[np.bool_]
    threshold: npt.NDArray[np.float64]

@type_check_only
class ObstacleQuantities(TypedDict):
    n_c: float
    n_b: float
    n_c_frac: float
    n_b_frac: float
    mean_s: float
    success_rate: float

# "lambda" is a keyword: functional form (listed in stubtest-allowlist.txt).
ObstacleRunRecord = TypedDict(
    "ObstacleRunRecord",
    {
        "n_c": float,
        "n_b": float,
        "n_c_frac": float,
        "n_b_frac": float,
        "mean_s": float,
        "success_rate": float,
        "ci95": ObstacleQuantities,
        "n": int,
        "lambda": float,
        "threshold": float,
        "threshold_frac": float,
        "beta": float,
        "tasks": int,
        "runs": int,
        "seed": int,
        "wall_seconds": float,
    },
)
ObstacleSweepRecord = TypedDict(
    "ObstacleSweepRecord",
    {
        "n": npt.NDArray[np.uint64],
        "lambda": npt.NDArray[np.float64],
        "threshold": npt.NDArray[np.float64],
        "threshold_frac": npt.NDArray[np.float64],
        "n_c": npt.NDArray[np.float64],
        "n_c_ci95": npt.NDArray[np.float64],
        "n_b": npt.NDArray[np.float64],
        "n_b_ci95": npt.NDArray[np.float64],
        "n_c_frac": npt.NDArray[np.float64],
        "n_c_frac_ci95": npt.NDArray[np.float64],
        "n_b_frac": npt.NDArray[np.float64],
        "n_b_frac_ci95": npt.NDArray[np.float64],
        "mean_s": npt.NDArray[np.float64],
        "mean_s_ci95": npt.NDArray[np.float64],
        "success_rate": npt.NDArray[np.float64],
        "success_rate_ci95": npt.NDArray[np.float64],
        "tasks": int,
        "runs": int,
        "seed": int,
        "beta": float,
        "total_tasks": int,
        "wall_seconds": float,
        "threads": int,
    },
)

@type_check_only
class ObstacleFit(TypedDict):
    label: str
    beta: float
    T: float
    sse: float
    r2: float
    rmse: float

@type_check_only
class FixedTaskCase(TypedDict):
    figure: str
    n: int
    lam: float
    threshold: float
    tasks: int

@type_check_only
class ChangedTaskCase(TypedDict):
    figure: str
    n: int
    lam: float
    segments: List[Tuple[int, float]]
    tasks: int

def obstacle_success_probability(n_c: float, threshold: float, beta: float = ...) -> float: ...
def obstacle_evolve(
    n: int,
    lam: float,
    schedule: List[Tuple[int, float]],
    tasks: int,
    *,
    seed: int = 0,
    run: int = 0,
    beta: float = ...,
    initial: Optional[List[float]] = None,
    literal: bool = False,
) -> ObstacleTrace: ...
def obstacle_run(
    n: int,
    lam: float,
    schedule: List[Tuple[int, float]],
    tasks: int,
    runs: int,
    *,
    seed: int = 0,
    beta: float = ...,
    initial: Optional[List[float]] = None,
    threads: Optional[int] = None,
) -> ObstacleRunRecord: ...
def obstacle_sweep(
    ns: List[int],
    lambdas: List[float],
    threshold_fracs: List[float],
    tasks: int,
    runs: int,
    *,
    seed: int = 0,
    beta: float = ...,
    threads: Optional[int] = None,
) -> ObstacleSweepRecord: ...
def games_fermi_check(
    strategies: str,
    etas: List[float],
    *,
    b: Optional[float] = None,
    c: Optional[float] = None,
    m: Optional[int] = None,
    runs: Optional[int] = None,
    seed: Optional[int] = None,
    population: Optional[int] = None,
    beta: Optional[float] = None,
    k0: Optional[float] = None,
    k_min: Optional[float] = None,
    k_max: Optional[float] = None,
    max_games: Optional[int] = None,
    fixed_games: Optional[int] = None,
) -> None: ...
def games_fermi_unit(
    strategies: str,
    etas: List[float],
    point: int,
    runs: int,
    start: int,
    end: int,
    *,
    b: Optional[float] = None,
    c: Optional[float] = None,
    m: Optional[int] = None,
    seed: Optional[int] = None,
    population: Optional[int] = None,
    beta: Optional[float] = None,
    k0: Optional[float] = None,
    k_min: Optional[float] = None,
    k_max: Optional[float] = None,
    max_games: Optional[int] = None,
    fixed_games: Optional[int] = None,
) -> FermiUnitRecord: ...
@type_check_only
class FermiUnitRecord(TypedDict):
    counts: npt.NDArray[np.uint32]
    k: npt.NDArray[np.float64]
    games: npt.NDArray[np.uint64]
    absorbed: List[bool]

def games_fermi_reduce(
    strategies: str,
    etas: List[float],
    runs: int,
    counts: List[List[int]],
    k: List[float],
    games: List[int],
    absorbed: List[bool],
    *,
    b: Optional[float] = None,
    c: Optional[float] = None,
    m: Optional[int] = None,
    population: Optional[int] = None,
    beta: Optional[float] = None,
    k0: Optional[float] = None,
    k_min: Optional[float] = None,
    k_max: Optional[float] = None,
    max_games: Optional[int] = None,
    fixed_games: Optional[int] = None,
) -> FermiRecord: ...
def obstacle_sweep_check(
    ns: List[int],
    lambdas: List[float],
    threshold_fracs: List[float],
    tasks: int,
    runs: int,
    *,
    beta: float = ...,
) -> int: ...
def obstacle_sweep_unit(
    ns: List[int],
    lambdas: List[float],
    threshold_fracs: List[float],
    tasks: int,
    runs: int,
    point: int,
    start: int,
    end: int,
    *,
    seed: int = 0,
    beta: float = ...,
) -> ObstacleUnitRecord: ...
@type_check_only
class ObstacleUnitRecord(TypedDict):
    tasks: npt.NDArray[np.uint64]
    n_c: npt.NDArray[np.float64]
    n_b: npt.NDArray[np.float64]
    success_rate: npt.NDArray[np.float64]
    mean_s: npt.NDArray[np.float64]

def obstacle_sweep_reduce(
    ns: List[int],
    lambdas: List[float],
    threshold_fracs: List[float],
    tasks: int,
    runs: int,
    summaries: Mapping[str, List[float]],
    *,
    seed: int = 0,
    beta: float = ...,
    wall_seconds: float = 0.0,
    threads: int = 0,
) -> ObstacleSweepRecord: ...
def obstacle_fit(
    n_c: List[float], rates: List[float], beta: float = ..., label: str = ...
) -> ObstacleFit: ...
def obstacle_table_6_1() -> List[Tuple[str, List[float], List[float]]]: ...
def obstacle_parse_table(text: str) -> List[Tuple[str, List[float], List[float]]]: ...
def obstacle_min_acceptable_beta(
    tables: List[Tuple[str, List[float], List[float]]],
    rmse_max: float = 0.001,
    lo: float = 1.0,
    hi: float = 50.0,
) -> Optional[float]: ...
def obstacle_changed_schedule(n: int = 10) -> List[Tuple[int, float]]: ...
def obstacle_fixed_tasks() -> List[FixedTaskCase]: ...
def obstacle_changed_tasks() -> List[ChangedTaskCase]: ...

# ---- end games6 ----

# ---- link (shoal-link, thesis ch. 2) ----
# The robots of link_simulate and LinkHost.virtual_robot run shoal-fish.
# Packet dicts: {"seq", "src", "dst", "flags", "epoch", "message": {"type", ...}};
# link_encode takes the header fields as optional (epoch 0 by default),
# link_decode and LinkDecoder.feed always return all of them. The message's
# fields depend on its type (docs/link-protocol.md).
LINK_MESSAGE_TYPES: List[str]

@type_check_only
class LinkPacket(TypedDict):
    seq: int
    src: int
    dst: int
    flags: int
    epoch: int
    message: JsonObject

@type_check_only
class LinkPacketIn(TypedDict, total=False):
    seq: int
    src: int
    dst: int
    flags: int
    epoch: int
    message: JsonObject

@type_check_only
class LinkDecoderStats(TypedDict):
    bytes: int
    frames: int
    errors: int
    cobs: int
    too_long: int
    too_short: int
    bad_version: int
    unknown_message: int
    bad_length: int
    crc: int
    bad_payload: int

@type_check_only
class LinkMessageSpec(TypedDict):
    id: int
    name: str
    payload_len: int
    wire_len: int
    crc_extra: int
    definition: str
    command: bool

@type_check_only
class LinkBudget(TypedDict):
    bytes_per_s: float
    phase_frame_bytes: int
    heartbeat_frame_bytes: int
    heartbeat_bytes_per_s: float
    phase_bytes_per_s: float
    max_phase_hz: float
    max_phase_hz_no_heartbeat: float

@type_check_only
class LinkRobotStatus(TypedDict):
    t_ms: int
    mode: str
    cmd_nu: float
    cmd_x: float
    nu: float
    theta: List[float]
    r: List[float]
    host_link_up: bool
    host_last_heard_ms: Optional[int]
    commands: int
    decoder: LinkDecoderStats
    transitions: List[Tuple[int, str]]

@type_check_only
class LinkRadioStats(TypedDict):
    writes: int
    bytes_sent: int
    bytes_delivered: int
    lost: int
    bits_flipped: int

@type_check_only
class LinkSimulation(TypedDict):
    acked: int
    failed: int
    tries: int
    feedback: int
    phases: int
    gaps: List[int]
    host_decoder: LinkDecoderStats
    radio: LinkRadioStats
    robots: List[LinkRobotStatus]
    events: List[JsonObject]
    samples: List[Tuple[float, int, float, float]]

def link_from_hex(text: str) -> bytes: ...
def link_encode(packet: Union[LinkPacket, LinkPacketIn]) -> bytes: ...
def link_decode(data: bytes) -> LinkPacket: ...
def link_message_specs() -> List[LinkMessageSpec]: ...
def link_budget(
    baud: int, fish: int, utilization: Optional[float] = None, heartbeat_hz: Optional[float] = None
) -> LinkBudget: ...
def link_simulate(
    fish: int,
    duration: float,
    seed: Optional[int] = None,
    schedule: Optional[List[Tuple[float, float, float]]] = None,
    *,
    baud: Optional[int] = None,
    loss: Optional[float] = None,
    ber: Optional[float] = None,
    latency_ms: Optional[float] = None,
    host_silent_after: Optional[float] = None,
    feedback_hz: Optional[float] = None,
    phase_hz: Optional[float] = None,
    mcap_path: Optional[str] = None,
) -> LinkSimulation: ...

@final
class LinkDecoder:
    def __new__(cls) -> LinkDecoder: ...
    def feed(self, data: bytes) -> List[LinkPacket]: ...
    def stats(self) -> LinkDecoderStats: ...
    def reset(self) -> None: ...

@final
class LinkHost:
    def __new__(
        cls,
        port: str,
        baud: int = 115200,
        id: int = 0,
        heartbeat_ms: int = 1000,
        link_timeout_ms: int = 4500,
        ack_timeout_ms: int = 300,
        max_tries: int = 4,
        epoch: Optional[int] = None,
    ) -> LinkHost: ...
    @staticmethod
    def virtual_robot(
        robot_id: int = 1,
        heartbeat_ms: int = 200,
        link_timeout_ms: int = 3000,
        ack_timeout_ms: int = 500,
        max_tries: int = 20,
        control_hz: float = 50.0,
        feedback_hz: float = 10.0,
        phase_hz: float = 4.0,
        epoch: Optional[int] = None,
    ) -> LinkHost: ...
    def set_gait(self, robot: int, nu: float, x: float) -> None: ...
    def set_cpg(
        self, robot: int, nu: float, r: List[float], bias: List[float], x: List[float]
    ) -> None: ...
    def stop(self, robot: int) -> None: ...
    def command(self, robot: int, message: JsonObject) -> None: ...
    def timesync(self, robot: int, timeout: float = 5.0) -> Tuple[float, float]: ...
    def pump(self, timeout: float = 0.05) -> None: ...
    def recv(self, timeout: float = 1.0) -> Optional[LinkPacket]: ...
    def events(self) -> List[JsonObject]: ...
    def link_up(self, robot: int) -> bool: ...
    def decoder_stats(self) -> LinkDecoderStats: ...
    def close(self) -> None: ...
    def is_open(self) -> bool: ...
    def robot_status(self) -> Optional[LinkRobotStatus]: ...
    def stop_robot(self) -> Optional[LinkRobotStatus]: ...

# ---- end link ----

# ---- sim (shoal-sim2d) ----
@type_check_only
class SimRunRecord(TypedDict):
    summary: JsonObject
    t: npt.NDArray[np.float64]
    pose: npt.NDArray[np.float64]
    com: npt.NDArray[np.float64]
    joints: npt.NDArray[np.float64]
    targets: npt.NDArray[np.float64]
    phases: npt.NDArray[np.float64]
    command: npt.NDArray[np.float64]
    obstacle: npt.NDArray[np.float64]
    camera: npt.NDArray[np.float64]
    tasks: npt.NDArray[np.float64]
    events: List[Tuple[float, str, int, str]]
    pairs: npt.NDArray[np.int64]
    antiphase_error: npt.NDArray[np.float64]
    phase_differences: npt.NDArray[np.float64]
    agents: npt.NDArray[np.float64]

def sim_run(
    toml: str,
    file: str = "<string>",
    mcap: Optional[str] = None,
    png: Optional[str] = None,
    seed: Optional[int] = None,
) -> SimRunRecord: ...
def sim_check(toml: str, file: str = "<string>") -> None: ...
@type_check_only
class TunedRow(TypedDict):
    freq: float
    amplitudes: List[float]
    biases: List[float]
    speed: float
    history: List[float]

def sim_tune(
    *,
    freqs: Optional[List[float]] = None,
    particles: Optional[int] = None,
    iterations: Optional[int] = None,
    duration: Optional[float] = None,
    seed: Optional[int] = None,
    servo_tracking: Optional[float] = None,
    servo_limit_freq: Optional[float] = None,
) -> List[TunedRow]: ...
def sim_gait_speeds(
    freq: float, positions: List[List[float]], duration: float, settle: float, dt: float
) -> List[float]: ...
@final
class SimTune:
    def __new__(
        cls,
        *,
        freqs: Optional[List[float]] = None,
        particles: Optional[int] = None,
        iterations: Optional[int] = None,
        duration: Optional[float] = None,
        seed: Optional[int] = None,
        servo_tracking: Optional[float] = None,
        servo_limit_freq: Optional[float] = None,
    ) -> SimTune: ...
    def evaluation(self) -> Tuple[float, float, float]: ...
    def pending(self) -> List[Tuple[int, int, float, List[List[float]]]]: ...
    def tell(self, k: int, speeds: List[float]) -> None: ...
    def rows(self) -> List[TunedRow]: ...

def sim_measure(
    freq: float,
    offset: Optional[float] = None,
    *,
    duration: Optional[float] = None,
    settle: Optional[float] = None,
    dt: Optional[float] = None,
) -> Tuple[float, float, float, npt.NDArray[np.float64]]: ...
def sim_default_scenario() -> str: ...
def sim_formation_scenario() -> str: ...
def sim_single_scenario(
    kind: str,
    *,
    freq: Optional[float] = None,
    offset: Optional[float] = None,
    duration: Optional[float] = None,
    seed: Optional[int] = None,
    dt: Optional[float] = None,
) -> str: ...
def sim_obstacle_scenario(
    *,
    fish: Optional[int] = None,
    number: Optional[int] = None,
    tasks: Optional[int] = None,
    seed: Optional[int] = None,
    fixed_pushers: Optional[int] = None,
    dt: Optional[float] = None,
) -> str: ...
def sim_formation_scenario_toml(
    *,
    diamond: Optional[List[int]] = None,
    gamma: Optional[float] = None,
    duration: Optional[float] = None,
    freq: Optional[float] = None,
    bits: Optional[int] = None,
    delay: Optional[float] = None,
    rate: Optional[float] = None,
    coupling: Optional[bool] = None,
    coupling_start: Optional[float] = None,
    loss: Optional[float] = None,
    estimator: Optional[str] = None,
    initial_phases: Optional[List[float]] = None,
    tank_length: Optional[float] = None,
    seed: Optional[int] = None,
    dt: Optional[float] = None,
    log_period: Optional[float] = None,
) -> str: ...
def sim_normalize_scenario(toml: str, file: str = "<string>") -> str: ...

# ---- end sim ----

# ---- experiments: phase matching, formation energy (issue 18), fish agents (issue 19) ----
# The summaries and sweeps are returned as the CLI's --json prints them
# (JsonObject); shoal.sim and shoal.agents turn them into numpy arrays.
def sim_phase_matching(
    toml: Optional[str] = None,
    file: str = "<string>",
    *,
    overrides: Optional[Dict[str, object]] = None,
    duration: Optional[float] = None,
    dt: Optional[float] = None,
    seed: Optional[int] = None,
    wake: Optional[Dict[str, object]] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[float], object]] = None,
) -> JsonObject: ...
def sim_formation_energy(
    toml: Optional[str] = None,
    file: str = "<string>",
    *,
    overrides: Optional[Dict[str, object]] = None,
    duration: Optional[float] = None,
    dt: Optional[float] = None,
    seed: Optional[int] = None,
    wake: Optional[Dict[str, object]] = None,
    threads: Optional[int] = None,
    progress: Optional[Callable[[float], object]] = None,
) -> JsonObject: ...
def sim_experiment_scenario(name: str) -> str: ...
def agents_states(
    *,
    space: str = "3d",
    n: Optional[int] = None,
    delta_ro: Optional[Sequence[float]] = None,
    delta_ra: Optional[float] = None,
    settle: Optional[int] = None,
    measure: Optional[int] = None,
    hysteresis: bool = False,
    runs: Optional[int] = None,
    seed: int = 1,
    threads: Optional[int] = None,
    progress: Optional[Callable[[float], object]] = None,
) -> JsonObject: ...
def agents_informed(
    *,
    sizes: Optional[Sequence[int]] = None,
    fractions: Optional[Sequence[float]] = None,
    omega: Optional[float] = None,
    steps: Optional[int] = None,
    runs: Optional[int] = None,
    seed: int = 1,
    threads: Optional[int] = None,
    progress: Optional[Callable[[float], object]] = None,
) -> JsonObject: ...
def agents_leadership(
    *,
    fish: Optional[int] = None,
    robots: Optional[Sequence[int]] = None,
    acceptance: Optional[float] = None,
    duration: Optional[float] = None,
    runs: Optional[int] = None,
    seed: int = 1,
    threads: Optional[int] = None,
    progress: Optional[Callable[[float], object]] = None,
) -> JsonObject: ...

# ---- end experiments ----

# ---- fish (the on-board program, ch. 2-4) ----
@type_check_only
class FishLinkCounters(TypedDict):
    host_frames: int
    duplicates: int
    gaps: int
    late: int
    host_restarts: int
    stale_commands: int
    commands: int
    ignored: int
    phases: int
    link_losses: int
    tx_packets: int
    tx_dropped: int
    decode_errors: int

@type_check_only
class FishStatus(TypedDict):
    t_us: int
    mode: str
    cmd_nu: float
    cmd_x: float
    nu: float
    phase: float
    theta: List[float]
    r: List[float]
    host_link_up: bool
    coupling: float
    neighbours_heard: int
    overruns: int
    heading_hold: bool
    heading: float
    heading_target: float
    heading_error: float
    steer_x: float
    link: FishLinkCounters

@final
class FishController:
    def __new__(
        cls,
        id: int,
        *,
        host: int = 0,
        epoch: int = 0,
        control_period_us: int = 20000,
        feedback_period_us: int = 100000,
        phase_period_us: int = 250000,
        phase_offset_us: int = 0,
        phase_bits: int = 16,
        heartbeat_ms: int = 1000,
        link_timeout_ms: int = 4500,
        safe: Optional[Tuple[float, float]] = None,
        battery_v: float = 5.0,
        speed_table: Optional[str] = None,
    ) -> FishController: ...
    def tick(self, now_us: int, rx: Optional[bytes] = None) -> Tuple[npt.NDArray[np.float64], bytes]: ...
    def set_coupling(self, gamma: float, neighbours: List[int], latency_us: Optional[int] = None) -> None: ...
    def set_lagged_coupling(self, gamma: float, neighbours: List[int], lags: List[float], latency_us: Optional[int] = None) -> None: ...
    def lags(self) -> List[float]: ...
    def clear_coupling(self) -> None: ...
    def command_gait(self, nu: float, x: float) -> str: ...
    def command_stop(self) -> str: ...
    def shift_phases(self, delta: float) -> None: ...
    def set_battery(self, volts: float) -> None: ...
    def set_heading(self, yaw: float) -> None: ...
    def set_heading_hold(self, target: float, gain: float, limit: float = 1.0) -> None: ...
    def clear_heading_hold(self) -> None: ...
    def reset(self, epoch: int) -> None: ...
    def status(self) -> FishStatus: ...

# ---- control (the host's controllers, sections 2.2, 3.3, 4.3, 6.3) ----
import os
from typing import Sequence, Union

@type_check_only
class ControlPose(TypedDict):
    x: float
    y: float
    heading: float

@type_check_only
class ControlObservation(TypedDict):
    id: int
    x: float
    y: float
    heading: float
    speed: NotRequired[float]

@type_check_only
class ControlFrame(TypedDict):
    t_us: int
    fish: List[ControlObservation]
    obstacle: NotRequired[Optional[ControlPose]]

@type_check_only
class ControlCommand(TypedDict):
    fish: int
    type: str
    nu: NotRequired[float]
    x: NotRequired[float]

@type_check_only
class ControlEvent(TypedDict):
    t_us: int
    kind: str
    fish: Optional[int]
    text: str

@final
class ControlScenario:
    @staticmethod
    def load(path: Union[str, os.PathLike[str]]) -> ControlScenario: ...
    @staticmethod
    def from_toml(text: str, file: str = "<string>") -> ControlScenario: ...
    @property
    def addresses(self) -> List[int]: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def controller_name(self) -> str: ...
    def to_toml(self) -> str: ...
    def controller(self) -> ControlController: ...

@final
class ControlController:
    @property
    def name(self) -> str: ...
    def step(self, frame: ControlFrame) -> List[ControlCommand]: ...
    @property
    def done(self) -> bool: ...
    def take_events(self) -> List[ControlEvent]: ...
    def summary(self) -> Json: ...
    def next_task(self) -> bool: ...

def control_run(
    scenario: ControlScenario,
    poses: str,
    radio: Optional[str] = None,
    log: Optional[Union[str, os.PathLike[str]]] = None,
    duration: Optional[float] = None,
) -> str: ...

@final
class ControlSetup:
    def __new__(
        cls, fish: Sequence[int], rate_hz: float = 25.0, baud: int = 115200, utilization: float = 0.8
    ) -> ControlSetup: ...
    @property
    def addresses(self) -> List[int]: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def baud(self) -> int: ...
    @property
    def utilization(self) -> float: ...

def control_run_python(
    setup: ControlSetup,
    step: Callable[..., object],
    events: Optional[Callable[[], object]],
    summary: Optional[Callable[[], object]],
    poses: str,
    radio: Optional[str] = None,
    log: Optional[Union[str, os.PathLike[str]]] = None,
    duration: Optional[float] = None,
) -> str: ...
