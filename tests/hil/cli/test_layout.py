"""``hil layout`` (issue 17 item 2): valid JSON in Foxglove's layout format, whose every topic and plot
path resolves in a real recording, written the safe way (an existing file is refused)."""

from __future__ import annotations

import json
import re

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
    assert main(["layout", "--out", str(out)]) == 0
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
    assert main(["layout", "--out", str(out), "--overwrite"]) == 0
    assert json.loads(out.read_text())["version"] == 1
