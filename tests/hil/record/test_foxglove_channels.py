"""Foxglove-native channels in every recording (issue 17 item 1): real session, real MCAP read back,
every message valid against Foxglove's schema and carrying the plant's and firmware's numbers."""

from __future__ import annotations

import json
import math

import jsonschema
import pytest
from google.protobuf import json_format

from hil.cli import main
from hil.record import open_recording
from hil.record.foxglove import foxglove_channels
from hil.record.foxglove_schemas import FoxgloveSchemaError, json_schema
from hil.session import Session, SessionConfig


@pytest.fixture(scope="module")
def session(tmp_path_factory, avr_elf):
    path = tmp_path_factory.mktemp("fox") / "field.mcap"
    result = Session(SessionConfig(profile="paper", target="sim", scenario="field", duration_s=1.0, record=path)).run()
    return path, result.flat()


@pytest.fixture(scope="module")
def recording(session):
    return session[0]


def messages(path, topic):
    return [(log, m) for _, log, _, m in open_recording(path).iter_messages([topic])]


def test_every_foxglove_message_validates_against_the_schema_in_the_file(recording):
    rec = open_recording(recording)
    specs = foxglove_channels()
    assert set(specs) <= set(rec.channels)
    for topic, spec in specs.items():
        info = rec.channels[topic]
        assert info.schema_name == spec.schema_name and info.schema_encoding == "jsonschema"
        stored = json.loads(info.schema_data)
        assert stored == spec.schema and (spec.schema_name.startswith("hil.") or stored == json_schema(spec.schema_name))
        validator = jsonschema.Draft202012Validator(stored)
        rows = messages(recording, topic)
        assert rows, topic
        for _, m in rows:
            validator.validate(m)


def _proto_json(value):
    """Foxglove's {sec, nsec} times as protobuf's JSON (RFC 3339 / seconds strings)."""
    if isinstance(value, dict):
        if set(value) == {"sec", "nsec"}:
            return f"{value['sec'] + value['nsec'] / 1e9:.9f}s"
        return {k: _proto_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_proto_json(v) for v in value]
    return value


@pytest.mark.parametrize("topic,cls", [("/tf", "FrameTransform"), ("/pose/true", "PoseInFrame"),
                                       ("/path/desired", "PosesInFrame"), ("/scene/beams", "SceneUpdate"),
                                       ("/scene/wheels", "SceneUpdate"), ("/scene/arena", "SceneUpdate")])
def test_field_names_are_foxglove_s_own(recording, topic, cls):
    # Foxglove's protobuf definitions accept every field name and nesting (ignore_unknown_fields=False)
    import importlib

    msg_cls = getattr(importlib.import_module(f"foxglove_schemas_protobuf.{cls}_pb2"), cls)
    _, m = messages(recording, topic)[0]
    body = _proto_json(m)
    if cls == "FrameTransform" or cls.endswith("InFrame"):
        body["timestamp"] = "1970-01-01T00:00:%09.6fZ" % float(body["timestamp"][:-1])
    else:
        for ent in body.get("entities", []):
            ent["timestamp"] = "1970-01-01T00:00:%09.6fZ" % float(ent["timestamp"][:-1])
    json_format.ParseDict(body, msg_cls())


def test_tf_and_true_pose_are_the_plants_truth(recording):
    truth = dict(messages(recording, "/plant/truth"))
    tf = messages(recording, "/tf")
    assert len(tf) == len(truth) > 50
    for log, m in tf:
        x, y, th = truth[log]["pose"]
        assert m["parent_frame_id"] == "world" and m["child_frame_id"] == "body"
        assert m["timestamp"] == {"sec": log // 10**9, "nsec": log % 10**9}
        assert (m["translation"]["x"], m["translation"]["y"]) == (x, y)
        q = m["rotation"]
        assert math.isclose(2 * math.atan2(q["z"], q["w"]), th, abs_tol=1e-12)


def test_estimate_beams_and_wheels_carry_the_wire_values(recording):
    tel = dict(messages(recording, "/mavlink/rx/HIL_TELEMETRY"))
    est = messages(recording, "/pose/estimate")
    assert len(est) == len(tel) > 3
    for log, m in est:
        assert m["pose"]["position"]["x"] == pytest.approx(tel[log]["est_pos"][0], abs=1e-9)
    ranges = dict(messages(recording, "/mavlink/tx/HIL_RANGES"))
    beams = messages(recording, "/scene/beams")
    assert len(beams) == len(ranges) > 3
    log, m = beams[-1]
    lines = m["entities"][0]["lines"]
    assert len(lines) == 6 and m["entities"][0]["frame_id"] == "body"
    for line, mm in zip(lines, ranges[log]["range_mm"]):
        p0, mid = line["points"][0], line["points"][3]      # mount and the cone's axis at the range
        if mm != 65535:
            assert math.hypot(mid["x"] - p0["x"], mid["y"] - p0["y"]) == pytest.approx(mm / 1000.0)
    acts = dict(messages(recording, "/mavlink/rx/HIL_ACTUATOR"))
    wheels = messages(recording, "/scene/wheels")
    log, m = wheels[-1]
    lengths = [a["shaft_length"] for a in m["entities"][0]["arrows"]]
    assert lengths == pytest.approx([max(1e-3, abs(t) * 0.5) for t in acts[log]["torque"]])
    walls = messages(recording, "/scene/arena")[0][1]["entities"][0]["lines"]
    assert walls and walls[0]["points"][0]["x"] == pytest.approx(0.0)


def test_pose_error_is_the_sessions_error(recording, session):
    err = [m for _, m in messages(recording, "/pose/error")]
    assert len(err) == len(messages(recording, "/plant/truth"))
    assert max(m["position"] for m in err) == pytest.approx(session[1]["max_position_error_m"], rel=1e-9)
    assert all(abs(m["heading"]) <= math.pi for m in err)


def test_existing_channels_still_pass_hil_check(recording):
    assert main(["check", str(recording)]) == 0


def test_unknown_schema_name_is_refused():
    with pytest.raises(FoxgloveSchemaError):
        json_schema("foxglove.NoSuchThing")
