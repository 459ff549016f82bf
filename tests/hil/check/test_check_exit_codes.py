"""``hil check`` says 0 / 1 / 2 for the right reasons, and its JSON and JUnit outputs are well formed."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from hil.check import CheckConfig, CheckError, Tolerances, run_check, ulp_distance
from hil.record import Recorder
from hil.session import Session, SessionConfig
from helpers.sessions import hil, record_sim_session

ROOT = Path(__file__).resolve().parents[3]
GOLDEN = ROOT / "recordings" / "golden"


@pytest.fixture(scope="module")
def recording(tmp_path_factory, avr_elf):
    return record_sim_session(tmp_path_factory.mktemp("chk"), avr_elf, duration_s=3.0)


@pytest.fixture(scope="module")
def golden_like(tmp_path_factory, avr_elf):
    """A fresh 3 s session of the rect-ah2 golden's configuration: checked against the golden (an
    independent baseline, recorded by another run), never against itself."""
    path = tmp_path_factory.mktemp("chk_golden") / "rect-ah2-3s.mcap"
    Session(SessionConfig(profile="paper", target="sim", scenario="rect", controller="ah2", uncertainty=0.2, variation="const",
                          seed=1, duration_s=3.0, record=path, elf=avr_elf)).run()
    return path


def _tolerances(tmp_path, old: str, new: str) -> Path:
    """hil/tolerances.toml with one line changed (the line must be there)."""
    text = (ROOT / "hil" / "tolerances.toml").read_text()
    assert old in text, old
    out = tmp_path / "tol.toml"
    out.write_text(text.replace(old, new, 1))
    return out


def test_ulp_distance_counts_float32_steps():
    one = np.float32(1.0)
    nxt = np.nextafter(one, np.float32(2.0))
    assert ulp_distance([one], [1.0])[0] == 0
    assert ulp_distance([nxt], [1.0])[0] == 1
    assert ulp_distance([np.float32(-0.0)], [0.0])[0] == 0
    tiny = np.nextafter(np.float32(0.0), np.float32(1.0))
    assert ulp_distance([tiny], [-float(tiny)])[0] == 2          # across zero


def test_recording_against_the_golden_passes_every_check(golden_like):
    rep = run_check(CheckConfig(file=golden_like, baseline=GOLDEN / "rect-ah2.mcap", until_s=3.0))
    assert rep.exit_code == 0 and rep.reasons() == [], [(i.name, i.value, i.limit) for i in rep.failed]
    assert set(rep.reasons()) <= {"budget"}
    names = {i.name for i in rep.items}
    assert {"numerics.torque.ulp_p99", "numerics.lambda_hat.growth", "timing.step_cycles_p99_vs_baseline",
            "resources.stack_high_water_vs_baseline", "tracking.rms_position_error_m_vs_baseline"} <= names
    assert rep.figures["resources"]["flash_bytes"] > 10_000      # avr-size of the recording's ELF


@pytest.mark.parametrize("key", ["flash_bytes", "sram_static_bytes"])
def test_a_build_over_its_resource_limit_fails_and_one_at_it_passes(golden_like, tmp_path, key):
    """The limit is compared with what the build measures: one byte under it fails, exactly at it passes."""
    used = run_check(CheckConfig(file=golden_like)).figures["resources"][key]
    limit = {"flash_bytes": "flash_bytes = 253952", "sram_static_bytes": "sram_static_bytes = 4096"}[key]
    under = run_check(CheckConfig(file=golden_like, tolerances=_tolerances(tmp_path, limit, f"{key} = {used - 1}")))
    assert [i.name for i in under.failed] == [f"resources.{key}"] and under.exit_code == 1
    at = run_check(CheckConfig(file=golden_like, tolerances=_tolerances(tmp_path, limit, f"{key} = {used}")))
    assert at.exit_code == 0, [(i.name, i.value, i.limit) for i in at.failed]


def test_error_growth_beyond_its_ratio_fails(golden_like, tmp_path):
    tol = _tolerances(tmp_path, "growth_ratio = 10.0\ngrowth_floor = 5.0e-5",
                      "growth_ratio = 1.0e-9\ngrowth_floor = 1.0e-12")
    rep = run_check(CheckConfig(file=golden_like, tolerances=tol))
    assert "numerics.lambda_hat.growth" in [i.name for i in rep.failed] and rep.exit_code == 1


@pytest.mark.parametrize("other, key", [("field-ah2", "scenario"), ("rect-h2", "controller")])
def test_a_baseline_of_another_scenario_or_controller_is_refused(golden_like, other, key):
    want = {"scenario": "field", "controller": "h2"}[key]
    with pytest.raises(CheckError, match=f"the baseline's {key} is {want}, the recording's"):
        run_check(CheckConfig(file=golden_like, baseline=GOLDEN / f"{other}.mcap"))
    proc = hil("check", golden_like, "--baseline", GOLDEN / f"{other}.mcap")
    assert proc.returncode == 2 and f"the baseline's {key} is {want}" in proc.stderr


def test_tighter_tolerances_make_it_fail(recording, tmp_path):
    text = (ROOT / "hil" / "tolerances.toml").read_text()
    tight = tmp_path / "tight.toml"
    tight.write_text(text.replace("max_abs = 1.0e-4", "max_abs = 1.0e-12", 1))
    rep = run_check(CheckConfig(file=recording, tolerances=tight))
    assert "numerics.torque.max_abs" in [i.name for i in rep.failed]
    assert rep.exit_code == 1


def test_json_and_junit(golden_like, tmp_path):
    junit = tmp_path / "out.xml"
    proc = hil("check", golden_like, "--baseline", GOLDEN / "rect-ah2.mcap", "--until", "3", "--json", "--junit", junit)
    report = json.loads(proc.stdout)
    assert proc.returncode == report["exit_code"] == 0, proc.stderr
    assert report["tolerances_version"] == Tolerances.load().version
    suite = ET.parse(junit).getroot().find("testsuite")
    assert int(suite.get("tests")) == len(report["items"]) == len(suite.findall("testcase"))
    assert int(suite.get("failures")) == sum(1 for i in report["items"] if not i["passed"] and not i["skipped"])


def test_missing_file_exits_2():
    proc = hil("check", "/nonexistent/x.mcap")
    assert proc.returncode == 2 and "does not exist" in proc.stderr


def test_not_mcap_exits_2(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"this is not an mcap file" * 10)
    proc = hil("check", bad, "--junit", tmp_path / "j.xml")
    assert proc.returncode == 2 and "cannot read recording" in proc.stderr
    assert ET.parse(tmp_path / "j.xml").getroot().find("testsuite/testcase/error") is not None


def test_missing_channel_exits_2(tmp_path):
    path = tmp_path / "events-only.mcap"
    r = Recorder(path, metadata={"target": "sim"})
    r.event(2, "nothing happened", 0)
    r.close()
    with pytest.raises(CheckError, match="lacks channel /link/tx"):
        run_check(CheckConfig(file=path))
    assert hil("check", path).returncode == 2


def test_wrong_dialect_exits_2(recording, tmp_path):
    from hil.cli.golden import compact_copy
    from hil.record import open_recording

    rec = open_recording(recording)
    meta = dict(rec.metadata["hil.session"], dialect_hash="0xdeadbeef")
    other = tmp_path / "other-dialect.mcap"
    compact_copy(recording, other, {"hil.session": meta})     # a later record overrides the key
    proc = hil("check", other)
    assert proc.returncode == 2 and "dialect 0xdeadbeef" in proc.stderr


def test_missing_elf_exits_2(recording):
    proc = hil("check", recording, "--firmware", "/nonexistent/fw.elf")
    assert proc.returncode == 2 and "fw.elf does not exist" in proc.stderr


def test_truncated_recording_is_checked_up_to_its_last_chunk(recording, tmp_path):
    from hil.cli.golden import compact_copy
    from hil.record import open_recording

    chunked = tmp_path / "chunked.mcap"
    compact_copy(recording, chunked, {}, chunk_size=32 * 1024)   # many small chunks, as a long run has
    cut = tmp_path / "cut.mcap"
    data = chunked.read_bytes()
    cut.write_bytes(data[: int(len(data) * 0.7)])
    assert open_recording(cut).truncated
    proc = hil("check", cut, "--baseline", recording, "--json")
    report = json.loads(proc.stdout)
    assert report["figures"]["run"]["truncated"] is True
    assert any("last complete chunk" in n for n in report["notes"])
    assert 0 < report["figures"]["run"]["actuators"] < 300
    assert proc.returncode in (0, 1)


def test_session_summary_and_check_share_one_timing_function(tmp_path, avr_elf):
    """The session's summary and hil check compute step and loop cycles with the same function."""
    import hil.summary
    import hil.timing
    from hil.check import load_run, timing_figures

    assert hil.summary.timing_figures is hil.timing.timing_figures
    path = tmp_path / "one.mcap"
    res = Session(SessionConfig(profile="paper", target="sim", scenario="rect", controller="ah2", duration_s=1.0, record=path,
                                elf=avr_elf)).run()
    fig = timing_figures(load_run(path))
    for key in ("steps", "step_cycles_min", "step_cycles_median", "step_cycles_p99", "step_cycles_max"):
        assert fig[key] == res.timing[key], key
    assert fig["latency_ms_median"] is None and res.timing["latency_ms_median"] is not None
