"""``hil layout`` (issue 17 item 2, issue 32 item 3): by default the layout data Foxglove's Layouts > Import
from file reads, checked against a JSON schema written from Foxglove's published types (studio-base's
LayoutData), every topic and plot path resolving in a real recording; the SDK's own form on --format sdk;
written the safe way (an existing file is refused)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from hil.cli import main
from hil.record import open_recording
from hil.record.foxglove_layout import layout_topics
from hil.session import Session, SessionConfig


@pytest.fixture(scope="module")
def recording(tmp_path_factory, avr_elf):
    path = tmp_path_factory.mktemp("layout") / "field.mcap"
    Session(SessionConfig(profile="paper", target="sim", scenario="field", duration_s=0.5, record=path)).run()
    return path


def _plot_paths(node):
    if isinstance(node, dict):
        if node.get("panelType") == "Plot":
            yield from (s["value"] for s in node["config"]["paths"])
        for v in node.values():
            yield from _plot_paths(v)
    elif isinstance(node, list):
        for v in node:
            yield from _plot_paths(v)


def _resolve(msg, path):
    for part in re.findall(r"[A-Za-z_]+|\[\d+\]", path):
        msg = msg[int(part[1:-1])] if part.startswith("[") else msg[part]
    return msg


def test_layout_is_json_and_names_only_what_a_recording_holds(tmp_path, recording, capsys):
    out = tmp_path / "hil.json"
    assert main(["layout", "--out", str(out), "--format", "sdk"]) == 0
    layout = json.loads(out.read_text())
    assert layout["version"] == 1 and layout["content"]["type"] == "split"
    panels = {m.group(1) for m in re.finditer(r'"panelType": "(\w+)"', out.read_text())}
    assert panels == {"ThreeDee", "Plot", "Log"}
    rec = open_recording(recording)
    topics = layout_topics(layout)
    assert {"/scene/beams", "/path/desired", "/pose/error", "/events"} <= topics
    assert topics <= set(rec.channels)
    paths = list(_plot_paths(layout))
    assert len(paths) >= 10
    for path in paths:
        topic, _, field = path.partition(".")
        _, _, _, msg = next(iter(rec.iter_messages([topic])))
        assert isinstance(_resolve(msg, field), (int, float)), path


def test_an_existing_file_is_refused_unless_overwrite(tmp_path, capsys):
    out = tmp_path / "mine.json"
    out.write_text("keep me")
    assert main(["layout", "--out", str(out)]) == 2
    assert out.read_text() == "keep me"
    assert "--overwrite" in capsys.readouterr().err
    assert main(["layout", "--out", str(out), "--overwrite", "--format", "sdk"]) == 0
    assert json.loads(out.read_text())["version"] == 1
    assert main(["layout", "--out", str(out), "--overwrite"]) == 0
    assert set(json.loads(out.read_text())) == {"configById", "layout", "globalVariables", "userNodes",
                                                "playbackConfig"}


SCHEMA = Path(__file__).with_name("foxglove_layout_data.schema.json")


def _mosaic_panels(node):
    if isinstance(node, str):
        return [node]
    return _mosaic_panels(node["first"]) + _mosaic_panels(node["second"])


def test_the_default_layout_is_foxglove_s_exported_layout_data(tmp_path, recording):
    import jsonschema

    out = tmp_path / "import-me.json"
    assert main(["layout", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    schema = json.loads(SCHEMA.read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.Draft202012Validator(schema).validate(data)
    panels = _mosaic_panels(data["layout"])              # every panel in the tree has its config, and no other
    assert sorted(panels) == sorted(data["configById"]) and len(set(panels)) == len(panels) == 6
    assert {p.split("!")[0] for p in panels} == {"3D", "Plot", "RosOut"}
    three_d = next(cfg for pid, cfg in data["configById"].items() if pid.startswith("3D!"))
    assert three_d["followTf"] == "world" and "/scene/arena" in three_d["topics"]
    log = next(cfg for pid, cfg in data["configById"].items() if pid.startswith("RosOut!"))
    assert log["topicToRender"] == "/events"
    rec = open_recording(recording)
    assert {"/scene/beams", "/path/desired", "/pose/error", "/events"} <= layout_topics(data) <= set(rec.channels)
    paths = [p["value"] for pid, cfg in data["configById"].items() if pid.startswith("Plot!") for p in cfg["paths"]]
    assert len(paths) >= 10
    for path in paths:
        topic, _, field = path.partition(".")
        _, _, _, msg = next(iter(rec.iter_messages([topic])))
        assert isinstance(_resolve(msg, field), (int, float)), path


def test_the_schema_refuses_the_sdk_form_and_a_plot_path_without_its_timestamp_method():
    import jsonschema

    from hil.record.foxglove_layout import layout_json

    validator = jsonschema.Draft202012Validator(json.loads(SCHEMA.read_text()))
    assert not validator.is_valid(json.loads(layout_json("sdk")))        # version + content: not importable
    data = json.loads(layout_json())
    data["configById"]["Plot!hil2"]["paths"][0].pop("timestampMethod")
    assert not validator.is_valid(data)
