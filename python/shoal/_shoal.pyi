# Stubs of the native module shoal._shoal, checked by `python -m mypy.stubtest shoal._shoal --allowlist python/stubtest-allowlist.txt`.
# Each area keeps its own section; keep them in the order of the thesis chapters.
__version__: str

# ---- cpg (thesis ch. 3) ----
from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt
from typing_extensions import final

@final
class CpgModel:
    def __new__(
        cls,
        model: str,
        freq: float,
        amplitudes: List[float],
        biases: List[float],
        offsets: Optional[List[float]] = None,
        options: Optional[Dict[str, Any]] = None,
    ) -> CpgModel: ...
    @property
    def model(self) -> str: ...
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
    def command(self) -> Dict[str, Any]: ...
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
    def get_state(self) -> Dict[str, npt.NDArray[np.float64]]: ...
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
    def command(self, freq: float, direction: float) -> Dict[str, Any]: ...
    def command_clamped(
        self, freq: float, direction: float
    ) -> Tuple[Dict[str, Any], Dict[str, float]]: ...
    def lookup(self, freq: float) -> Tuple[List[float], List[float]]: ...
    def rows(self) -> List[Tuple[float, List[float], List[float], str]]: ...
    @property
    def freq_range(self) -> Tuple[float, float]: ...
    @property
    def max_direction(self) -> float: ...
    def to_toml(self) -> str: ...

def cpg_simulate(
    model: str,
    schedule: List[Dict[str, Any]],
    duration: float,
    dt: float,
    options: Optional[Dict[str, Any]] = None,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def cpg_load_schedule(path: str, speed_table: Optional[str] = None) -> List[Dict[str, Any]]: ...
def cpg_fig35_commands() -> List[Tuple[float, float, float, str]]: ...
def cpg_servo_pulses(
    theta: List[float],
    center_us: float = 1500.0,
    us_per_rad: float = ...,
    min_us: float = 600.0,
    max_us: float = 2400.0,
) -> Tuple[List[float], List[bool]]: ...
def apso_optimize(
    fitness: Callable[[npt.NDArray[np.float64]], float],
    bounds: List[Tuple[float, float]],
    options: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]: ...

# ---- end cpg ----

# ---- formation (thesis ch. 4) ----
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
    theta0: npt.NDArray[np.float64],
    t_end: float,
    dt: float = 0.01,
    omega: float = 0.0,
    gamma: float = 1.0,
    sample_interval: float = 0.1,
    adaptive_tol: Optional[float] = None,
    parallel: bool = False,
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
    graph: PhaseGraph, theta: npt.NDArray[np.float64], omega: float = 0.0, gamma: float = 1.0
) -> npt.NDArray[np.float64]: ...
def formation_monte_carlo(
    graph: PhaseGraph,
    runs: int,
    seed: int,
    t_end: float,
    dt: float = 0.02,
    tol: float = 1e-6,
    omega: float = 0.0,
    gamma: float = 1.0,
) -> Dict[str, Any]: ...
def formation_channel(
    graph: PhaseGraph,
    theta0: npt.NDArray[np.float64],
    t_end: float,
    dt: float = 0.01,
    omega: float = 4.69,
    gamma: float = 1.5,
    sample_period: float = 0.01,
    delay: float = 0.0,
    bits: Optional[int] = None,
    receiver: str = "from-sample",
    steady_fraction: float = 0.2,
) -> Dict[str, Any]: ...
def formation_coupled_cpgs(
    graph: PhaseGraph,
    first_phases: List[float],
    t_end: float,
    dt: float = 1e-3,
    sample: float = 0.01,
    omega: float = 4.69,
    amplitudes: Tuple[float, float, float] = ...,
    biases: Tuple[float, float] = ...,
    alpha: float = 8.72,
    mu: float = 4.36,
    gamma: float = 1.5,
    t_on: float = 2.0,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...

# ---- end formation ----


# ---- games5: cooperation in robot water polo (thesis ch. 5) ----
def games_snowdrift(
    b: float, c: float, k: float
) -> Tuple[npt.NDArray[np.float64], List[Tuple[float, float]], List[float]]: ...
def games_stage_matrix(
    strategies: str, b: float, c: float, m: int, k: float
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def games_nash(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
) -> List[Dict[str, Any]]: ...
def games_correlated(
    a: npt.NDArray[np.float64], b: npt.NDArray[np.float64], objective: str = "max"
) -> Dict[str, Any]: ...
def games_is_correlated(
    a: npt.NDArray[np.float64],
    b: npt.NDArray[np.float64],
    p: npt.NDArray[np.float64],
    tol: float = 1e-9,
) -> bool: ...
def games_rest_points(a: npt.NDArray[np.float64]) -> List[Dict[str, Any]]: ...
def games_replicator(
    a: npt.NDArray[np.float64], x0: List[float], t_end: float, dt: float = 0.01, every: int = 1
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def games_flow_grid(
    a: npt.NDArray[np.float64], resolution: int
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
def games_table(
    strategies: str,
    b: float,
    c: float,
    m: int,
    k_min: float = 0.01,
    k_max: float = 2.5,
    grid: int = 200,
) -> Dict[str, Any]: ...
def games_fermi_sweep(
    strategies: str,
    b: float,
    c: float,
    m: int,
    etas: List[float],
    runs: int,
    seed: int,
    population: int = 12,
    beta: float = 2.0,
    k0: float = 0.5,
    k_min: float = 0.1,
    k_max: float = 1.5,
    max_games: int = 10000000,
    fixed_games: Optional[int] = None,
) -> Dict[str, Any]: ...

# ---- end games5 ----

# ---- games6: obstacle-removal game (thesis ch. 6) ----
from typing import Any, Dict, List, Optional, Tuple

def obstacle_success_probability(n_c: float, threshold: float, beta: float = 10.0) -> float: ...
def obstacle_evolve(
    n: int,
    lam: float,
    schedule: List[Tuple[int, float]],
    tasks: int,
    options: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]: ...
def obstacle_run(
    n: int,
    lam: float,
    schedule: List[Tuple[int, float]],
    tasks: int,
    runs: int,
    options: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]: ...
def obstacle_sweep(
    ns: List[int],
    lambdas: List[float],
    threshold_fracs: List[float],
    tasks: int,
    runs: int,
    options: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]: ...
def obstacle_fit(
    n_c: List[float], rates: List[float], beta: float = 10.0, label: str = ...
) -> Dict[str, Any]: ...
def obstacle_table_6_1() -> List[Tuple[str, List[float], List[float]]]: ...
def obstacle_parse_table(text: str) -> List[Tuple[str, List[float], List[float]]]: ...
def obstacle_min_acceptable_beta(
    tables: List[Tuple[str, List[float], List[float]]],
    rmse_max: float = 0.001,
    lo: float = 1.0,
    hi: float = 50.0,
) -> Optional[float]: ...

# ---- end games6 ----

# ---- link (shoal-link, thesis ch. 2) ----
# The robots of link_simulate and LinkHost.virtual_robot run shoal-fish.
# Packet dicts: {"seq", "src", "dst", "flags", "epoch", "message": {"type", ...}};
# link_encode takes the header fields as optional (epoch 0 by default),
# link_decode and LinkDecoder.feed always return all of them.
def link_encode(packet: Any) -> bytes: ...
def link_decode(data: bytes) -> Any: ...
def link_message_specs() -> Any: ...
def link_budget(
    baud: int, fish: int, utilization: float = 1.0, heartbeat_hz: float = 1.0
) -> Any: ...
def link_simulate(
    fish: int,
    duration: float,
    seed: int,
    schedule: List[Tuple[float, float, float]],
    baud: int = 9600,
    loss: float = 0.0,
    ber: float = 0.0,
    latency_ms: float = 0.0,
    host_silent_after: Optional[float] = None,
    feedback_hz: float = 10.0,
    phase_hz: float = 4.0,
    mcap_path: Optional[str] = None,
) -> Any: ...

@final
class LinkDecoder:
    def __new__(cls) -> LinkDecoder: ...
    def feed(self, data: bytes) -> List[Any]: ...
    def stats(self) -> Any: ...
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
    def command(self, robot: int, message: Any) -> None: ...
    def timesync(self, robot: int, timeout: float = 5.0) -> Tuple[float, float]: ...
    def pump(self, timeout: float = 0.05) -> None: ...
    def recv(self, timeout: float = 1.0) -> Optional[Any]: ...
    def events(self) -> List[Any]: ...
    def link_up(self, robot: int) -> bool: ...
    def decoder_stats(self) -> Any: ...
    def close(self) -> None: ...
    def is_open(self) -> bool: ...
    def robot_status(self) -> Optional[Any]: ...
    def stop_robot(self) -> Optional[Any]: ...

# ---- end link ----

# ---- sim (shoal-sim2d) ----
def sim_run(
    toml: str, file: str = "<string>", mcap: Optional[str] = None, png: Optional[str] = None
) -> Dict[str, Any]: ...
def sim_measure(
    freq: float, offset: float, duration: float = 12.0, settle: float = 6.0, dt: float = 0.001
) -> Tuple[float, float, float, Any]: ...
def sim_default_scenario() -> str: ...
def sim_formation_scenario() -> str: ...

# ---- end sim ----

# ---- fish (the on-board program, ch. 2-4) ----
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
    def clear_coupling(self) -> None: ...
    def command_gait(self, nu: float, x: float) -> str: ...
    def command_stop(self) -> str: ...
    def shift_phases(self, delta: float) -> None: ...
    def set_battery(self, volts: float) -> None: ...
    def reset(self, epoch: int) -> None: ...
    def status(self) -> Dict[str, Any]: ...

# ---- control (the host's controllers, sections 2.2, 3.3, 4.3, 6.3) ----
import os
from typing import Sequence, Union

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
    def step(self, frame: Dict[str, Any]) -> List[Dict[str, Any]]: ...
    @property
    def done(self) -> bool: ...
    def take_events(self) -> List[Dict[str, Any]]: ...
    def summary(self) -> Any: ...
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
    step: Callable[..., Any],
    events: Optional[Callable[[], Any]],
    summary: Optional[Callable[[], Any]],
    poses: str,
    radio: Optional[str] = None,
    log: Optional[Union[str, os.PathLike[str]]] = None,
    duration: Optional[float] = None,
) -> str: ...
