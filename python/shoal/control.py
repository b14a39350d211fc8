"""The host's controllers (``shoal-control``), for scripting a host
controller from Python: camera frames in, commands for fish addresses out.

A :class:`Scenario` is one experiment read from a TOML file
(``scenarios/control/``): the fish, the arena, the loop and one controller
(``goto``, ``sequence``, ``circle``, ``formation`` or ``obstacle``).
:meth:`Scenario.controller` builds a fresh :class:`Controller`, the very
Rust controller that ``shoal control`` runs, and :meth:`Controller.step`
drives it one camera frame at a time. See ``docs/control.md``.

A frame is a dict::

    {"t_us": 1_000_000,                       # capture time, µs (int >= 0)
     "fish": [{"id": 1, "x": 0.4, "y": 0.5,   # link address 1..=254, m
               "heading": 0.0,                # rad, counter-clockwise from +x
               "speed": 0.0}],                # m/s (optional, default 0)
     "obstacle": {"x": 1.5, "y": 1.0, "heading": 0.0}}  # or None / absent

and every command a dict ``{"fish": 1, "type": "gait", "nu": 1.5, "x": -0.4}``
(frequency nu in Hz, direction offset X in rad, X > 0 turns right) or
``{"fish": 1, "type": "stop"}``.

>>> from shoal.control import Scenario
>>> sc = Scenario.load("scenarios/control/goto.toml")  # doctest: +SKIP
>>> ctl = sc.controller()                               # doctest: +SKIP
>>> ctl.step({"t_us": 0, "fish": [{"id": 1, "x": 0.4, "y": 0.5, "heading": 0.0},
...                               {"id": 2, "x": 0.4, "y": 1.5, "heading": 0.0}]})
... # doctest: +SKIP
[{'fish': 1, 'type': 'gait', 'nu': 1.5, 'x': -1.0}, ...]

Malformed TOML, unknown keys and unreadable files raise
:class:`shoal.errors.ParseError`, values out of range
:class:`shoal.errors.ParameterError` (both ``ValueError``, with the
``file:line:column:`` of the offending key). A bad frame (a missing key, an
unknown key, a non-finite number, an address outside 1..=254, a fish twice)
raises :class:`~shoal.errors.ParameterError` naming the field.

:func:`run` runs a scenario in the real-time loop of ``shoal control``
(a UDP pose feed or an MCAP replay, the serial radio or a dry one, an
optional MCAP log) and returns its report.

A host controller can also be written in Python: a :class:`PyController`
(or any object with the same ``step`` method) runs with
``run(Setup(fish=[1, 2]), controller=obj, poses=...)``; the loop calls
``obj.step(frame, link)`` every cycle with a new frame and checks the
commands it returns before anything is sent. A :class:`Setup` holds what
the loop itself reads (the fish, the rate, the radio's budget); the
controller's own parameters (targets, arena, gains) live in the object.
"""

import abc
import json
import os
from typing import TYPE_CHECKING, Any, List, Optional, Tuple, TypedDict, Union

from ._shoal import ControlController as Controller
from ._shoal import ControlScenario as Scenario
from ._shoal import ControlSetup as Setup
from ._shoal import control_run, control_run_python
from .errors import ParameterError

if TYPE_CHECKING:
    from ._shoal import JsonObject

__all__ = ["Controller", "PyController", "Scenario", "Setup", "run"]


class PoseDict(TypedDict):
    """The obstacle's pose in a frame: m, m, rad."""

    x: float
    y: float
    heading: float


class ObservationDict(TypedDict):
    """One fish the camera saw: link address, m, m, rad, m/s."""

    id: int
    x: float
    y: float
    heading: float
    speed: float


class FrameDict(TypedDict):
    """A camera frame as :meth:`PyController.step` gets it (``t_us`` µs on
    the pose feed's clock; ``obstacle`` None without one)."""

    t_us: int
    fish: List[ObservationDict]
    obstacle: Optional[PoseDict]


class _CommandRequired(TypedDict):
    fish: int
    type: str


class CommandDict(_CommandRequired, total=False):
    """A command: ``{"fish": 1, "type": "gait", "nu": 1.5, "x": -0.4}`` or
    ``{"fish": 1, "type": "stop"}``."""

    nu: float
    x: float


class FishState(TypedDict):
    """The link's state of one fish, as :meth:`PyController.step` gets it."""

    fish: int
    link_up: bool
    last_command_accepted: Optional[bool]
    safe: bool


class _EventRequired(TypedDict):
    kind: str


class EventDict(_EventRequired, total=False):
    """An event for the log (:meth:`PyController.events`): only ``kind``
    is required; ``t_us`` defaults to the frame's."""

    text: str
    fish: Optional[int]
    t_us: int

#: What :meth:`PyController.step` returns: the commands, or the commands
#: and whether the experiment is over.
StepResult = Union[List[CommandDict], Tuple[List[CommandDict], bool]]


class PyController(abc.ABC):
    """A host controller written in Python, for :func:`run` with
    ``controller=``. Subclass it and write :meth:`step`; :meth:`events`
    and :meth:`summary` are optional. Any object with a ``step`` method of
    the same signature (and, if wanted, ``events`` and ``summary``) works
    too: this class documents the protocol and gives the defaults.

    The loop calls the methods from its own thread and holds the GIL only
    for the calls: ``step`` once per cycle with a new camera frame (25 Hz
    by default), then ``events`` if the class defines it; ``summary`` once
    at the end. Keep ``step`` short and non-blocking: the loop cannot stop
    (not even on Ctrl-C) while a call runs, its time is the cycle's (the
    report's ``loop.controller_cost`` and ``python_cost``), and another
    busy Python thread in the process delays it (the GIL).
    """

    @abc.abstractmethod
    def step(self, frame: FrameDict, link: List[FishState]) -> StepResult:
        """One cycle: the newest camera frame and the link's state in,
        commands out.

        ``frame``: ``{"t_us", "fish": [{"id", "x", "y", "heading",
        "speed"}], "obstacle"}`` (µs on the pose feed's clock, m, rad, m/s;
        ``obstacle`` None without one; a fish the camera did not see is
        left out). ``link``: one dict per fish of the :class:`Setup`, in
        its order: ``{"fish", "link_up", "last_command_accepted" (bool or
        None), "safe"}``. Both are new objects at every call.

        Returns a list of command dicts, at most one per fish:
        ``{"fish": addr, "type": "gait", "nu": Hz, "x": rad}`` with nu in
        [0.5, 3] and x in [-1, 1] (X > 0 turns right), or ``{"fish": addr,
        "type": "stop"}``; or a tuple ``(commands, done)``, where ``done``
        True ends the run after these commands are handed to the radio
        (every fish then gets STOP). The radio sends a command only when it
        differs from the last one sent (in its units, 1 mHz and 1e-4 rad)
        and within its byte budget. A bad return value ends the run with
        :class:`~shoal.errors.ParameterError`; an exception ends it and is
        raised again by :func:`run`.
        """

    def events(self) -> List[EventDict]:
        """Events since the last call, for the log (``/control/events``):
        dicts ``{"kind": str, "text": str, "fish": addr or None, "t_us":
        int}``, only ``kind`` required (``t_us`` defaults to the frame's).
        Called after every ``step`` if a subclass defines it."""
        return []

    def summary(self) -> Any:
        """The controller's results, any JSON-serialisable object without
        NaN or infinity: the report's ``controller``. Called once, at the
        end of the run."""
        return None


def _method(obj: Any, name: str) -> Any:
    """``obj.name`` if it exists and is not :class:`PyController`'s default."""
    f = getattr(obj, name, None)
    if f is None or getattr(type(obj), name, None) is getattr(PyController, name):
        return None
    if not callable(f):
        raise ParameterError(f"the controller's `{name}` must be a method, got {type(f).__name__}")
    return f


def run(
    scenario: Union[Scenario, Setup, str, "os.PathLike[str]"],
    *,
    poses: str,
    controller: Optional[Any] = None,
    radio: Optional[str] = None,
    log: Optional[Union[str, "os.PathLike[str]"]] = None,
    duration: Optional[float] = None,
) -> "JsonObject":
    """Runs a controller in the real-time loop (``shoal control``) and
    returns the report.

    Without ``controller``: ``scenario`` is a :class:`Scenario` or the path
    of a scenario file, and its own (Rust) controller runs (a fresh one
    either way), with the GIL released throughout.

    With ``controller`` (a :class:`PyController`, or an object with its
    ``step`` method): ``scenario`` must be a :class:`Setup`, the fish and
    the loop without a controller; a :class:`Scenario` or a file is
    rejected, since its controller table would go unused. The loop calls
    ``controller.step(frame, link)`` each cycle with a new frame, taking
    the GIL for the call only. What it returns is checked before anything
    is sent: something other than a list, a dict with a missing or unknown
    key, a fish not in the setup, a second command for a fish, nu outside
    [0.5, 3] Hz, x outside [-1, 1] rad, NaN or a wrong type stops the run
    and raises :class:`~shoal.errors.ParameterError` naming the step and
    the field (``Python controller, step 12 (frame t_us 480000): invalid
    `commands[0].nu`: ...``). An exception in ``step``, ``events`` or
    ``summary`` stops the run and is raised again: the same exception
    with its traceback (on Python 3.11+ with a note naming the step).
    Either way, as on Ctrl-C, every fish gets STOP (acknowledged or
    retried) and the log is closed first, with the failure logged as a
    ``python_error`` event. Nothing of a failed step is sent.

    ``poses``: ``"udp://HOST:PORT"`` (bind and receive the JSON pose
    datagrams of docs/control.md) or ``"mcap:FILE"`` (replay a log's
    camera frames at their times). ``radio``: a serial device shared by
    every fish, ``"ADDR=DEVICE,..."`` for one device per fish, or ``None``
    for a dry radio that sends nothing. ``log``: write the MCAP log there.
    ``duration``: end after this many seconds (otherwise when the
    controller is done, the replay ends, or on Ctrl-C, which stops every
    fish and then raises ``KeyboardInterrupt``).

    Returns ``shoal control --json``'s object: ``schema_version`` (1),
    ``loop`` (cycles, frames, latency / jitter / cycle time / controller
    cost percentiles in µs, overruns, the STOP report, link state, ...) and
    ``controller`` (the controller's summary); with a Python controller
    also ``python_cost``, the parts of each step: ``gil_wait``,
    ``to_python`` (building the frame and link dicts), ``python`` (the
    ``step`` and ``events`` calls), ``from_python`` (checking and
    converting the commands) and ``total``, each ``{count, p50_us, p99_us,
    max_us, mean_us}`` in µs at ns resolution (``loop.controller_cost`` is
    the same step in whole µs). Bad settings raise
    :class:`~shoal.errors.ParameterError`, devices and ports that cannot be
    opened :class:`~shoal.errors.LinkError`.
    """
    logpath = None if log is None else os.fspath(log)
    if controller is None:
        if isinstance(scenario, Setup):
            raise ParameterError("a Setup has no controller: pass controller= (a PyController), or run a Scenario")
        if not isinstance(scenario, Scenario):
            scenario = Scenario.load(scenario)
        text = control_run(scenario, poses, radio=radio, log=logpath, duration=duration)
    else:
        if not isinstance(scenario, Setup):
            what = (
                f"its [controller.{scenario.controller_name}] table"
                if isinstance(scenario, Scenario)
                else "a scenario file's controller table"
            )
            raise ParameterError(
                "a Python controller runs with a Setup (the fish and the loop), not a scenario: "
                f"{what} would go unused; use Setup(fish=[...], rate_hz=...)"
            )
        if isinstance(controller, Controller):
            raise ParameterError(
                "controller= takes a Python controller (a PyController); "
                "a scenario's Rust controller runs with run(scenario) and no controller="
            )
        step = getattr(controller, "step", None)
        if not callable(step):
            raise ParameterError(f"the controller ({type(controller).__name__}) has no step(frame, link) method")
        text = control_run_python(
            scenario,
            step,
            _method(controller, "events"),
            _method(controller, "summary"),
            poses,
            radio=radio,
            log=logpath,
            duration=duration,
        )
    report: "JsonObject" = json.loads(text)
    return report
