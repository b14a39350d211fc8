"""shoal.link: the radio protocol between the host and robotic fish.

The thesis's fish (Wang 2014, sections 2.1-2.2) talk to the host through a
duplex wireless serial module; this is the wire protocol, byte by byte in
``docs/link-protocol.md``. Packets are dicts in SI units::

    {"seq": 7, "src": 0, "dst": 3, "flags": 0, "epoch": 0,
     "message": {"type": "set_gait", "nu": 1.5, "x": -0.3}}

``epoch`` (protocol version 2) is the sender's session epoch, 0..=255: a
receiver that sees it change resets what it knows of the sender (a restarted
host or a rebooted robot). :class:`RobotLink` hosts draw a random one.

- :func:`encode` / :func:`decode`: one frame to and from bytes (or hex).
- :class:`Decoder`: streaming decoder (any chunking, resynchronizes, counts drops).
- :func:`budget`: maximum phase-broadcast rate per fish for a baud rate.
- :class:`RobotLink`: open a serial link to a robot (or a virtual robot on a
  pseudo-terminal), send commands, iterate telemetry.
- :func:`simulate`: a host and robots on the simulated radio, optionally
  logged to an MCAP file that Foxglove and the ``mcap`` package read.

The robots of :meth:`RobotLink.virtual` and :func:`simulate` run shoal-fish's
on-board program (``shoal_fish::serve`` and ``shoal_fish::simulate``; the
same controller as :class:`shoal.fish.FishController` and a real board).
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any, cast, Iterator, List, Optional, Sequence, Tuple, Union

from . import _shoal
from .errors import ParameterError

if TYPE_CHECKING:
    from ._shoal import (
        JsonObject,
        LinkBudget,
        LinkDecoderStats,
        LinkMessageSpec,
        LinkPacket,
        LinkPacketIn,
        LinkRobotStatus,
        LinkSimulation,
    )

Decoder = _shoal.LinkDecoder
"""Streaming decoder: ``Decoder().feed(data) -> list of packet dicts``, ``.stats()``."""

#: The message types' names, indexed by message id (shoal-link's ``json::TYPE_NAMES``).
MESSAGE_TYPES: Tuple[str, ...] = tuple(_shoal.LINK_MESSAGE_TYPES)


def encode(
    message: Union[str, "LinkPacketIn", "JsonObject"],
    *,
    seq: Optional[int] = None,
    src: Optional[int] = None,
    dst: Optional[int] = None,
    flags: Optional[int] = None,
    epoch: Optional[int] = None,
    **fields: Any,
) -> bytes:
    """Encode one packet to wire bytes.

    ``message`` is either a message type name with its fields as keywords
    (``encode("set_gait", nu=1.5, x=-0.3, dst=3, seq=7)``), a message dict
    (``{"type": "stop"}``) or a full packet dict with a ``"message"`` key
    (its header fields are optional there too). ``epoch`` is the sender's
    session epoch (0..=255). Header fields left at None keep shoal-link's
    defaults (``packet_from_json``: seq, src, flags, epoch 0; dst 255,
    broadcast).
    Out-of-range values raise :class:`~shoal.errors.ParameterError`.
    """
    if not isinstance(message, (str, dict)):
        raise ParameterError(
            f"message must be a type name or a dict, not {type(message).__name__}"
        )
    # Header fields not given are left out: shoal-link's packet_from_json
    # fills in its defaults (seq, src, flags, epoch 0; dst broadcast, 255).
    header: "LinkPacketIn" = {}
    if seq is not None:
        header["seq"] = seq
    if src is not None:
        header["src"] = src
    if dst is not None:
        header["dst"] = dst
    if flags is not None:
        header["flags"] = flags
    if epoch is not None:
        header["epoch"] = epoch
    if isinstance(message, str):
        packet: "LinkPacketIn" = {**header, "message": cast("JsonObject", {"type": message, **fields})}
    elif "message" in message:
        if fields:
            raise ParameterError("extra fields given with a full packet dict")
        packet = cast("LinkPacketIn", dict(message))
    else:
        packet = {**header, "message": cast("JsonObject", {**message, **fields})}
    msg = packet.get("message")
    if isinstance(msg, dict):
        for key, value in msg.items():
            values = value if isinstance(value, (list, tuple)) else [value]
            for v in values:
                if isinstance(v, float) and not math.isfinite(v):
                    raise ParameterError(f"field {key!r} = {v} is not finite")
    return bytes(_shoal.link_encode(packet))


def _bytes(data: Union[bytes, bytearray, memoryview, str]) -> bytes:
    if isinstance(data, str):
        return _shoal.link_from_hex(data)
    if isinstance(data, (bytes, bytearray, memoryview)):
        return bytes(data)
    if isinstance(data, (list, tuple)):
        try:
            return bytes(data)
        except (TypeError, ValueError) as e:
            raise ParameterError(f"byte values must be integers in 0..=255: {e}") from None
    raise ParameterError(
        f"expected bytes, a hex string or a list of byte values, not {type(data).__name__}"
    )


def _int(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ParameterError(f"{name} must be an integer, got {v!r}")
    if not lo <= v <= hi:
        raise ParameterError(f"{name} = {v} is outside [{lo}, {hi}]")
    return v


def decode(data: Union[bytes, bytearray, memoryview, str]) -> LinkPacket:
    """Decode exactly one frame (bytes or a hex string) into a packet dict
    (``seq``, ``src``, ``dst``, ``flags``, ``epoch``, ``message``).

    A corrupted, truncated or malformed frame (including one of protocol
    version 1, which has no epoch byte) raises
    :class:`~shoal.errors.DecodeError` with the reason.
    """
    return _shoal.link_decode(_bytes(data))


def message_specs() -> List[LinkMessageSpec]:
    """The message table: id, name, payload and wire length, CRC_EXTRA."""
    return list(_shoal.link_message_specs())


def budget(
    baud: int, fish: int, utilization: Optional[float] = None, heartbeat_hz: Optional[float] = None
) -> LinkBudget:
    """Phase-broadcast budget of a shared 8N1 channel (``max_phase_hz`` per fish).
    ``utilization`` and ``heartbeat_hz`` left at None keep shoal-link's
    ``BudgetConfig::new`` (1, 1 Hz)."""
    return _shoal.link_budget(
        _int("baud", baud, 1, 2**32 - 1),
        _int("fish", fish, 1, 254),
        utilization,
        heartbeat_hz,
    )


def simulate(
    fish: int,
    duration: float,
    seed: Optional[int] = None,
    schedule: Optional[Sequence[Tuple[float, float, float]]] = None,
    *,
    baud: Optional[int] = None,
    loss: Optional[float] = None,
    ber: Optional[float] = None,
    latency_ms: Optional[float] = None,
    host_silent_after: Optional[float] = None,
    feedback_hz: Optional[float] = None,
    phase_hz: Optional[float] = None,
    mcap_path: Optional[str] = None,
) -> LinkSimulation:
    """Run a host and ``fish`` robots (shoal-fish's on-board program, 50 Hz
    control) on the simulated radio, in simulated time.

    ``schedule`` lists ``(t_s, nu, x)`` gait commands sent to every robot.
    ``feedback_hz`` and ``phase_hz`` are 0 (off) or at most 50 Hz.
    Deterministic for a given ``seed``. With ``mcap_path`` the run is logged
    (``/link/rx``, ``/fish_k/telemetry``, ``/events``).

    Settings left at None keep the native defaults (shoal-fish's
    ``SimLinkConfig::new``): seed 1, one command ``(0.5, 1.0, 0.0)``, 9600
    baud, no loss, no bit errors, no latency, the robot's feedback and
    phase rates (10 Hz, 4 Hz).
    """
    steps: Optional[List[Tuple[float, float, float]]] = None
    if schedule is not None:
        try:
            steps = [(float(t), float(nu), float(x)) for t, nu, x in schedule]
        except (TypeError, ValueError) as e:
            raise ParameterError(f"schedule must be (t_s, nu, x) triples: {e}") from None
    return _shoal.link_simulate(
        _int("fish", fish, 1, 254),
        duration,
        None if seed is None else _int("seed", seed, 0, 2**64 - 1),
        steps,
        baud=None if baud is None else _int("baud", baud, 1, 2**32 - 1),
        loss=loss,
        ber=ber,
        latency_ms=latency_ms,
        host_silent_after=host_silent_after,
        feedback_hz=feedback_hz,
        phase_hz=phase_hz,
        mcap_path=mcap_path,
    )


class RobotLink:
    """A host-side link to one robot.

    ``RobotLink.open("/dev/ttyUSB0", robot=3)`` opens a serial port;
    ``RobotLink.virtual(robot=3)`` starts a virtual robot (shoal-fish's
    on-board program, served in a background thread as ``shoal robot`` serves
    it) on a pseudo-terminal pair. Commands wait for the robot's ACK (retrying);
    :meth:`telemetry` iterates FEEDBACK dicts. Call :meth:`pump` (or iterate)
    regularly: a silent host makes the robot fall back to its safe state.
    The host's session epoch is random unless ``epoch=`` is given, so a
    robot recognises a restarted host at once (event ``peer_restarted``).
    """

    def __init__(self, host: Any, robot: int) -> None:
        self._host = host
        self.robot = robot

    @classmethod
    def open(
        cls, port: str, robot: int = 1, baud: int = 115200, host_id: int = 0, **session: int
    ) -> "RobotLink":
        """Open a serial port (8N1)."""
        return cls(_shoal.LinkHost(port, baud, host_id, **session), robot)

    @classmethod
    def virtual(cls, robot: int = 1, **options: Any) -> "RobotLink":
        """Start a virtual robot (shoal-fish) on a pseudo-terminal pair and
        connect to it. Options: ``heartbeat_ms``, ``link_timeout_ms``,
        ``ack_timeout_ms``, ``max_tries`` (both ends where they apply),
        ``control_hz`` (1 to 10000), ``feedback_hz``, ``phase_hz`` (0 or at
        most ``control_hz``) and the host's ``epoch``."""
        return cls(_shoal.LinkHost.virtual_robot(robot, **options), robot)

    def set_gait(self, nu: float, x: float = 0.0) -> None:
        """SET_GAIT: frequency nu (Hz) and direction offset X (rad)."""
        self._host.set_gait(self.robot, nu, x)

    def set_cpg(
        self,
        nu: float,
        r: Sequence[float],
        bias: Sequence[float],
        x: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        """SET_CPG: nu, amplitudes R1..R3, biases phi12, phi13, offsets X1..X3."""
        self._host.set_cpg(self.robot, nu, list(r), list(bias), list(x))

    def stop(self) -> None:
        """STOP."""
        self._host.stop(self.robot)

    def timesync(self, timeout: float = 5.0) -> Tuple[float, float]:
        """Round trip and clock offset (robot minus host), in ms."""
        return tuple(self._host.timesync(self.robot, timeout))  # type: ignore[return-value]

    def pump(self, timeout: float = 0.05) -> None:
        """Send heartbeats and retries, read for at most ``timeout`` s."""
        self._host.pump(timeout)

    def recv(self, timeout: float = 1.0) -> Optional[LinkPacket]:
        """The next packet (any type) or None."""
        p = self._host.recv(timeout)
        return p

    def telemetry(
        self, duration: Optional[float] = None, timeout: float = 5.0
    ) -> Iterator[JsonObject]:
        """Iterate FEEDBACK messages of this robot (message dicts with ``t_ms``,
        ``phase``, ``nu``, ``x``, ``theta``, ``mode``), for ``duration`` seconds
        (forever if None); stops if nothing arrives for ``timeout`` seconds."""
        end = None if duration is None else time.monotonic() + duration
        last = time.monotonic()
        while end is None or time.monotonic() < end:
            p = self._host.recv(0.1)
            now = time.monotonic()
            if p is None:
                if now - last > timeout:
                    return
                continue
            if p["src"] == self.robot and p["message"]["type"] == "feedback":
                last = now
                yield dict(p["message"])

    def events(self) -> List[JsonObject]:
        """Session events so far (link up/lost, acks, time sync, and
        ``{"event": "peer_restarted", "peer", "epoch"}`` when a robot rebooted)."""
        return list(self._host.events())

    @property
    def link_up(self) -> bool:
        """Whether the robot is heard."""
        return bool(self._host.link_up(self.robot))

    def decoder_stats(self) -> LinkDecoderStats:
        """The host decoder's counters."""
        return self._host.decoder_stats()

    def robot_status(self) -> Optional[LinkRobotStatus]:
        """A virtual robot's status (mode, measured nu, theta ...), else None."""
        s = self._host.robot_status()
        return s

    def close(self) -> None:
        """Close the port (as if the host died); a virtual robot keeps running."""
        self._host.close()

    def stop_robot(self) -> Optional[LinkRobotStatus]:
        """Stop a virtual robot's thread; returns its final status."""
        s = self._host.stop_robot()
        return s

    def __enter__(self) -> "RobotLink":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
        self.stop_robot()


__all__ = [
    "Decoder",
    "MESSAGE_TYPES",
    "RobotLink",
    "budget",
    "decode",
    "encode",
    "message_specs",
    "simulate",
]
