"""``hil check`` of a truncated recording fails unless ``--allow-truncated`` is given, and a ``--target host``
recording is judged on host figures (nanoseconds of the host's clock against the control period), not on the
AVR's cycle budget (issue 27: a host recording always exited 1, 842,136 ns > 40,000 cycles)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hil.check import CheckConfig, run_check
from helpers.sessions import hil

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "recordings" / "golden" / "rect-ah2.mcap"


@pytest.fixture(scope="module")
def cut_in_second_chunk(tmp_path_factory) -> Path:
    """The rect golden with small chunks, cut in the middle of its second chunk."""
    from mcap.reader import make_reader

    from hil.cli.golden import compact_copy
    from hil.record import open_recording

    folder = tmp_path_factory.mktemp("cut")
    chunked = folder / "chunked.mcap"
    compact_copy(GOLDEN, chunked, {}, chunk_size=64 * 1024)
    with open(chunked, "rb") as fh:
        chunks = sorted(make_reader(fh).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) > 3
    second = chunks[1]
    cut = folder / "cut.mcap"
    cut.write_bytes(chunked.read_bytes()[: second.chunk_start_offset + second.chunk_length // 2])
    assert open_recording(cut).truncated
    return cut


def test_a_recording_cut_inside_its_second_chunk_fails(cut_in_second_chunk):
    rep = run_check(CheckConfig(file=cut_in_second_chunk))
    assert rep.exit_code == 1
    item = next(i for i in rep.failed if i.name == "recording.complete")
    assert "truncated" in item.detail and "--allow-truncated" in item.detail
    proc = hil("check", cut_in_second_chunk, "--json")
    assert proc.returncode == 1, proc.stderr
    report = json.loads(proc.stdout)
    assert "recording" in report["regressions"] and report["figures"]["run"]["truncated"] is True


def test_allow_truncated_checks_what_survived(cut_in_second_chunk):
    rep = run_check(CheckConfig(file=cut_in_second_chunk, allow_truncated=True))
    item = next(i for i in rep.items if i.name == "recording.complete")
    assert item.passed and "--allow-truncated" in item.detail
    assert "recording" not in rep.reasons()
    assert 0 < rep.figures["run"]["actuators"] < 2000
    proc = hil("check", cut_in_second_chunk, "--allow-truncated", "--json")
    assert proc.returncode in (0, 1) and "recording" not in json.loads(proc.stdout)["regressions"]


@pytest.fixture(scope="module")
def host_recording(tmp_path_factory, host_binary) -> Path:
    from hil.session import Session, SessionConfig

    path = tmp_path_factory.mktemp("host") / "host.mcap"
    Session(SessionConfig(target="host", scenario="rect", controller="ah2", duration_s=2.0, record=path,
                          host_binary=host_binary)).run()
    return path


def test_a_host_recording_is_judged_on_host_figures(host_recording, tmp_path):
    rep = run_check(CheckConfig(file=host_recording, baseline=host_recording))
    names = {i.name for i in rep.items}
    assert {"budget.host_step", "budget.host_loop"} <= names
    assert not {"budget.step_cycles", "budget.loop_cycles"} & names        # no AVR cycle budget for ns
    assert rep.exit_code == 0, [(i.name, i.value, i.limit) for i in rep.failed]
    step = next(i for i in rep.items if i.name == "budget.host_step")
    assert step.limit == pytest.approx(0.5 * 1e9 / 100) and "ns of the host's clock" in step.detail
    skipped = next(i for i in rep.items if i.name == "timing.vs_baseline")
    assert skipped.skipped and "host clock" in skipped.detail
    assert next(i for i in rep.items if i.name == "timing.measured").skipped   # not a simavr run: nothing to measure
    # the host figures are judged: a period fraction too small for any step fails
    tight = tmp_path / "tight.toml"
    tight.write_text((ROOT / "hil" / "tolerances.toml").read_text().replace("step_period_fraction = 0.5",
                                                                             "step_period_fraction = 1e-9"))
    rep = run_check(CheckConfig(file=host_recording, tolerances=tight))
    assert [i.name for i in rep.failed] == ["budget.host_step"]
