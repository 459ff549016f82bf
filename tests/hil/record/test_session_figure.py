"""The session picture of ``hil plot`` (issue 17 item 5): arena, paths, robot and six beams at mid-run
from a real recording's Foxglove channels, and a plain picture from a recording without them."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import pytest
from matplotlib.patches import Polygon

from hil.plots import load_series, session_figure
from hil.session import Session, SessionConfig

@pytest.fixture(scope="module")
def recording(tmp_path_factory, avr_elf):
    path = tmp_path_factory.mktemp("picture") / "field.mcap"
    Session(SessionConfig(profile="paper", target="sim", scenario="field", duration_s=1.0, record=path)).run()
    return path


def without_foxglove_channels(src: Path, dst: Path) -> Path:
    """A copy of a recording as it was before the Foxglove channels (every other record kept)."""
    from mcap.reader import make_reader
    from mcap.writer import Writer

    from hil.record.foxglove import foxglove_channels

    drop = set(foxglove_channels())
    with open(src, "rb") as f, open(dst, "wb") as out:
        reader = make_reader(f)
        w = Writer(out)
        w.start()
        for meta in reader.iter_metadata():
            w.add_metadata(meta.name, meta.metadata)
        schemas, channels = {}, {}
        for schema, channel, message in reader.iter_messages():
            if channel.topic in drop:
                continue
            if channel.id not in channels:
                sid = 0
                if schema is not None:
                    sid = schemas.get(schema.id) or w.register_schema(schema.name, schema.encoding, schema.data)
                    schemas[schema.id] = sid
                channels[channel.id] = w.register_channel(channel.topic, channel.message_encoding, sid,
                                                          channel.metadata)
            w.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        w.finish()
    return dst


def test_the_picture_shows_arena_paths_robot_and_six_beams(recording):
    path = recording
    fig = session_figure(path, load_series(path))
    try:
        ax = fig.axes[0]
        labels = [line.get_label() for line in ax.get_lines()]
        assert {"arena walls", "desired path", "true path (plant)", "estimated (firmware)"} <= set(labels)
        polygons = [p for p in ax.patches if isinstance(p, Polygon)]
        assert len(polygons) == 1 + 6                      # the robot and its six beams
        assert len(fig.axes[1].get_lines()[0].get_xdata()) > 50   # the error strip, one point a step
    finally:
        plt.close(fig)


def test_a_recording_without_foxglove_channels_still_gets_its_picture(recording, tmp_path):
    old = without_foxglove_channels(recording, tmp_path / "old.mcap")
    fig = session_figure(old, load_series(old))
    try:
        assert not [p for p in fig.axes[0].patches if isinstance(p, Polygon)]
        assert "true path (plant)" in [line.get_label() for line in fig.axes[0].get_lines()]
    finally:
        plt.close(fig)
