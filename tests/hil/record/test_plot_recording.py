"""``hil plot`` writes the figure set from a real recording; link utilisation bins count every byte."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from hil.plots import PlotError, link_bins, plot_recording  # noqa: F401
from helpers.sessions import record_sim_session

ROOT = Path(__file__).resolve().parents[3]
FIGURES = {"path.png", "pose.png", "errors.png", "torques.png", "lambda.png", "step_cycles.png", "link.png",
           "session.png"}


@pytest.fixture(scope="module")
def recording(tmp_path_factory, avr_elf):
    return record_sim_session(tmp_path_factory.mktemp("plot"), avr_elf, duration_s=2.0)


def test_plot_cli_writes_every_figure(recording, tmp_path):
    proc = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), "-m", "hil", "plot", str(recording),
                           "--out", str(tmp_path / "cli")], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr
    paths = [Path(line) for line in proc.stdout.split()]
    assert {p.name for p in paths} == FIGURES
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000


def test_link_bins_keep_every_byte():
    t = np.array([0.0, 0.05, 0.15, 0.31])
    n = np.array([10, 20, 30, 40])
    starts, counts = link_bins(t, n, t_end=0.4)
    assert counts.tolist() == [30, 30, 0, 40]
    assert counts.sum() == n.sum() and np.allclose(starts, [0.0, 0.1, 0.2, 0.3])


def test_plot_refuses_recording_without_frames(tmp_path):
    from hil.record import Recorder

    path = tmp_path / "e.mcap"
    r = Recorder(path, metadata={"target": "sim"})
    r.event(2, "x", 0)
    r.close()
    with pytest.raises(PlotError, match="neither sensor frames"):
        plot_recording(path, tmp_path / "o")
