"""The default run's MCAP log decoded with Foxglove's official schemas
(issue 13, acceptance 1, first half): every protobuf channel's schema is a
FileDescriptorSet that `google.protobuf` parses, every message decodes with
`mcap_protobuf`'s decoder and with the `foxglove-schemas-protobuf` classes to
the same message, and every JSON message validates against its channel's
JSON schema (`jsonschema`). The scene has the tank, each fish's body and the
obstacle."""

from __future__ import annotations

import json
from typing import Any, Dict

import pytest

from shoal import sim

jsonschema = pytest.importorskip("jsonschema")
pytest.importorskip("foxglove_schemas_protobuf")
pytest.importorskip("mcap_protobuf")

from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402


def _official(name: str) -> Any:
    """The class of foxglove-schemas-protobuf for `foxglove.X`."""
    assert name.startswith("foxglove."), name
    short = name.split(".", 1)[1]
    module = __import__(f"foxglove_schemas_protobuf.{short}_pb2", fromlist=[short])
    return getattr(module, short)


@pytest.fixture(scope="module")
def default_log(tmp_path_factory) -> str:
    path = str(tmp_path_factory.mktemp("fox") / "default.mcap")
    # The scenario and the writer of `cargo run --release` (shoal sim default).
    sim.run(sim.default_scenario(), mcap=path)
    return path


def test_every_message_decodes_with_the_official_schemas(default_log: str) -> None:
    factory = DecoderFactory()
    decoders: Dict[int, Any] = {}
    validators: Dict[int, Any] = {}
    classes: Dict[int, Any] = {}
    counts: Dict[str, int] = {}
    last_scene = None
    with open(default_log, "rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        assert header.profile == "shoal"
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        assert meta["shoal"]["scenario"] == "obstacle" and meta["shoal"]["seed"].isdigit()
        assert meta["shoal"]["shoal_version"]
        for schema, channel, message in reader.iter_messages():
            assert schema is not None, channel.topic
            if channel.message_encoding == "protobuf":
                assert schema.encoding == "protobuf" and schema.name.startswith("foxglove.")
                if channel.id not in decoders:
                    # The schema is a FileDescriptorSet google.protobuf parses.
                    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
                    pool = descriptor_pool.DescriptorPool()
                    for fd in fds.file:
                        pool.Add(fd)
                    pool.FindMessageTypeByName(schema.name)
                    decoders[channel.id] = factory.decoder_for(channel.message_encoding, schema)
                    classes[channel.id] = _official(schema.name)
                    assert message_factory.GetMessageClass(
                        pool.FindMessageTypeByName(schema.name)
                    ).DESCRIPTOR.full_name == schema.name
                decoded = decoders[channel.id](message.data)
                official = classes[channel.id]()
                official.ParseFromString(message.data)
                # The same message, field by field, and nothing unknown to
                # the official schema (re-encoding gives the same bytes).
                assert json_format.MessageToDict(decoded) == json_format.MessageToDict(official)
                assert official.SerializeToString() == message.data, channel.topic
                if schema.name == "foxglove.SceneUpdate":
                    last_scene = official
            else:
                assert channel.message_encoding == "json", channel.topic
                assert schema.encoding == "jsonschema", channel.topic
                if channel.id not in validators:
                    s = json.loads(schema.data)
                    cls = jsonschema.validators.validator_for(s)
                    cls.check_schema(s)
                    validators[channel.id] = cls(s)
                validators[channel.id].validate(json.loads(message.data))
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
    fish = [t.split("/")[1] for t in counts if t.endswith("/state")]
    assert len(fish) == 5, counts
    for topic in ["/tf", "/scene", "/events", "/obstacle", "/link/tx"] + [
        f"/{f}/{k}" for f in fish for k in ("state", "camera")
    ]:
        assert counts.get(topic, 0) > 0, (topic, counts)
    # The last scene: the tank's walls, every fish's body (head, links, fin
    # as lines, joints as spheres), the obstacle as a cube.
    assert last_scene is not None
    ents = {e.id: e for e in last_scene.entities}
    assert len(ents["tank"].lines) >= 1 and len(ents["tank"].lines[0].points) == 4
    assert len(ents["obstacle"].cubes) == 1
    for f in fish:
        body = ents[f]
        assert len(body.lines) == 3 and len(body.spheres) == 3, f
        assert {kv.key for kv in body.metadata} >= {"joint_1", "joint_2", "joint_3"}
        assert len(ents[f + "_trail"].lines[0].points) > 1
        assert len(ents[f + "_camera"].arrows) == 1


def _leaves(node: Any) -> list:
    """The panel ids of a Foxglove mosaic layout tree."""
    if isinstance(node, str):
        return [node]
    return _leaves(node["first"]) + _leaves(node["second"])


def test_the_shipped_layout_names_what_the_logs_have(default_log: str, tmp_path) -> None:
    """docs/foxglove-layout.json by the app's own rules for a layout: every
    panel of the mosaic tree has its config and every config a place in the
    tree; the panel types are Foxglove's; every topic a panel reads is a
    channel of the default run's log or of a formation run's; every message
    path a plot draws resolves in a message of its channel."""
    import os
    import re

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    with open(os.path.join(root, "docs", "foxglove-layout.json")) as f:
        layout = json.load(f)
    panels = _leaves(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"]), "tree and configs differ"
    assert {p.split("!")[0] for p in panels} <= {"3D", "Plot", "RosOut", "RawMessages"}
    formation = str(tmp_path / "formation.mcap")
    sim.run(sim.formation(duration=3.0, log_period=0.1), mcap=formation)
    first: Dict[str, Any] = {}
    for path in (default_log, formation):
        with open(path, "rb") as f:
            for _, channel, message in make_reader(f).iter_messages():
                if channel.topic not in first and channel.message_encoding == "json":
                    first[channel.topic] = json.loads(message.data)
                first.setdefault(channel.topic, None)
    cfg = layout["configById"]
    read = set(cfg["3D!shoal-tank"]["topics"])
    read.add(cfg["RosOut!shoal-events"]["topicToRender"])
    read.add(cfg["RawMessages!shoal-raw"]["topicPath"])
    assert read <= set(first), read - set(first)
    for pid in (p for p in panels if p.startswith("Plot!")):
        for item in cfg[pid]["paths"]:
            topic, _, field = item["value"].partition(".")
            assert topic in first and first[topic] is not None, item
            v = first[topic]
            for name, idx in re.findall(r"(\w+)(?:\[(\d+)\])?", field):
                v = v[name]
                if idx:
                    v = v[int(idx)]
            assert isinstance(v, (int, float)), item
