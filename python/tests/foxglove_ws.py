"""A minimal Foxglove WebSocket client for tests (issue 13's live view).

It speaks the protocol the Foxglove SDK's server speaks (subprotocol
``foxglove.sdk.v1``, https://github.com/foxglove/ws-protocol): it reads the
server's ``serverInfo`` and ``advertise`` messages, subscribes to the
channels asked for and collects the binary ``messageData`` frames (opcode
0x01, u32 LE subscription id, u64 LE log time, payload). Decoding is left to
the caller, who checks each payload against the schema the server
advertised, as the Foxglove app does.
"""

from __future__ import annotations

import base64
import json
import struct
import time
from dataclasses import dataclass, field

from websockets.sync.client import connect

SUBPROTOCOL = "foxglove.sdk.v1"
MESSAGE_DATA = 0x01
TIME = 0x02


@dataclass
class Channel:
    """One advertised channel."""

    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str
    schema: bytes

    @staticmethod
    def from_json(c: dict) -> "Channel":
        enc = c.get("schemaEncoding", "")
        raw = c["schema"]
        # Binary schemas (protobuf FileDescriptorSets) are base64 in JSON.
        schema = base64.b64decode(raw) if enc in ("protobuf", "flatbuffer") else raw.encode()
        return Channel(c["id"], c["topic"], c["encoding"], c["schemaName"], enc, schema)


@dataclass
class Session:
    """What a connection saw."""

    server_info: dict = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    # (channel, log time ns, payload) in arrival order.
    messages: list[tuple[Channel, int, bytes]] = field(default_factory=list)
    # Times the server broadcast (ns).
    times: list[int] = field(default_factory=list)

    def on(self, topic: str) -> list[tuple[Channel, int, bytes]]:
        """The messages received on `topic`."""
        return [m for m in self.messages if m[0].topic == topic]


def receive(
    url: str,
    topics: list[str],
    count: int,
    timeout: float = 30.0,
    connect_timeout: float = 30.0,
) -> Session:
    """Connects to `url` (retrying until `connect_timeout`), subscribes to
    `topics` as soon as they are advertised, and returns once `count`
    messages arrived on each of them, or raises TimeoutError after
    `timeout` seconds."""
    deadline = time.monotonic() + connect_timeout
    while True:
        try:
            ws = connect(url, subprotocols=[SUBPROTOCOL], open_timeout=5)
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)
    s = Session()
    subscribed: dict[int, Channel] = {}
    with ws:
        if ws.subprotocol != SUBPROTOCOL:
            raise AssertionError(f"server chose subprotocol {ws.subprotocol!r}")
        end = time.monotonic() + timeout
        while True:
            left = end - time.monotonic()
            if left <= 0:
                got = {t: len(s.on(t)) for t in topics}
                raise TimeoutError(f"after {timeout} s: {got} messages, advertised {sorted(c.topic for c in s.channels.values())}")
            try:
                m = ws.recv(timeout=left)
            except TimeoutError:
                continue
            if isinstance(m, str):
                j = json.loads(m)
                op = j.get("op")
                if op == "serverInfo":
                    s.server_info = j
                elif op == "advertise":
                    new = []
                    for c in j["channels"]:
                        ch = Channel.from_json(c)
                        s.channels[ch.id] = ch
                        if ch.topic in topics and ch.id not in subscribed:
                            subscribed[ch.id] = ch
                            new.append({"id": ch.id, "channelId": ch.id})
                    if new:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": new}))
                elif op == "unadvertise":
                    for i in j.get("channelIds", []):
                        s.channels.pop(i, None)
            else:
                op = m[0]
                if op == MESSAGE_DATA:
                    sub, t = struct.unpack_from("<IQ", m, 1)
                    ch = subscribed.get(sub)
                    if ch is None:
                        raise AssertionError(f"message for unknown subscription {sub}")
                    s.messages.append((ch, t, bytes(m[13:])))
                elif op == TIME:
                    s.times.append(struct.unpack_from("<Q", m, 1)[0])
            if all(len(s.on(t)) >= count for t in topics):
                return s


def decode(ch: Channel, payload: bytes):
    """Decodes `payload` of channel `ch` by its advertised schema, as the
    app would: protobuf with the official `foxglove-schemas-protobuf` class
    of the schema's name (and re-encoding gives the same bytes, so nothing
    is unknown to the official schema), JSON validated against the
    advertised JSON schema. Returns the decoded message."""
    if ch.encoding == "protobuf":
        assert ch.schema_encoding == "protobuf" and ch.schema_name.startswith("foxglove."), ch
        from google.protobuf import descriptor_pb2

        # The advertised schema is a FileDescriptorSet naming the message.
        fds = descriptor_pb2.FileDescriptorSet.FromString(ch.schema)
        names = {f"{fd.package}.{m.name}" for fd in fds.file for m in fd.message_type}
        assert ch.schema_name in names, (ch.schema_name, names)
        short = ch.schema_name.split(".", 1)[1]
        module = __import__(f"foxglove_schemas_protobuf.{short}_pb2", fromlist=[short])
        msg = getattr(module, short)()
        msg.ParseFromString(payload)
        assert msg.SerializeToString() == payload, ch.topic
        return msg
    assert ch.encoding == "json" and ch.schema_encoding == "jsonschema", ch
    import jsonschema

    schema = json.loads(ch.schema)
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    value = json.loads(payload)
    cls(schema).validate(value)
    return value
