"""Non-finite values fail closed at every comparison point (issue 34 item 1).

NaN compares false both ways and Python's max() keeps its first argument when the other is NaN
(max(0.0, nan) == 0.0), so a NaN can read as "no error" anywhere a figure is compared. Each test
injects NaN or inf at one comparison point and shows the failure names where it came from:
the float64 twin, the session verdict (with a real host-build session whose replies are made to
lie on the wire), the plant, campaign gates, and the benchmark's targets and baseline.
"""
from __future__ import annotations

import json
import math
from types import SimpleNamespace

import pytest

from hil.errors import ConfigError
from hil.session.twin import Agreement
from hil.session.verdict import VerdictCriteria, judge

NAN, INF = math.nan, math.inf
TORQUE = [0.5, -0.25, 0.125, 1.0]


def _reply(t, torque):
    return SimpleNamespace(time_us=t, torque=list(torque))


def _agree(pairs):
    """Agreement over (firmware torque, twin torque) pairs, frames 1000 us apart."""
    a = Agreement()
    for i, (fw, ref) in enumerate(pairs):
        a.expect({"time_us": 1000 * i, "torque": list(ref)})
        a.add(_reply(1000 * i, fw))
    return a


# -- the twin ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("wheel", [0, 1, 3])
@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_one_nonfinite_wheel_from_the_firmware_is_counted_not_swallowed(wheel, bad):
    fw = list(TORQUE)
    fw[wheel] = bad
    f = _agree([(TORQUE, TORQUE), (fw, TORQUE), (TORQUE, TORQUE)]).figures()
    assert f["ref_torque_nonfinite"] == 1 and f["ref_steps_compared"] == 3
    assert f["ref_torque_max_abs_err"] is None and f["ref_torque_rms_err"] is None   # not 0.0: not measured
    wheel_name = ("FL", "FR", "RL", "RR")[wheel]
    assert f["ref_torque_first_nonfinite"] == (f"firmware's HIL_ACTUATOR torque {wheel_name} = {bad!r} "
                                               "for the frame at time_us=1000")


def test_nan_on_all_four_wheels_and_in_the_twin_are_named_by_side():
    f = _agree([([NAN] * 4, TORQUE)]).figures()
    assert f["ref_torque_nonfinite"] == 1 and "firmware's HIL_ACTUATOR torque FL = nan" in f["ref_torque_first_nonfinite"]
    f = _agree([(TORQUE, TORQUE), (TORQUE, [0.0, 0.0, NAN, 0.0])]).figures()
    assert f["ref_torque_nonfinite"] == 1
    assert f["ref_torque_first_nonfinite"] == "float64 twin torque RL = nan for the frame at time_us=1000"


def test_the_reply_arriving_before_its_twin_step_is_checked_too():
    a = Agreement()
    a.add(_reply(5, [NAN, 0, 0, 0]))        # pins mode: the reply comes in before the twin's step
    a.expect({"time_us": 5, "torque": TORQUE})
    assert a.figures()["ref_torque_nonfinite"] == 1


def test_finite_disagreement_is_still_the_largest_wheel_error():
    f = _agree([(TORQUE, [0.5, -0.25, 0.125, 0.75]), ([0.5, 0.0, 0.125, 1.0], TORQUE)]).figures()
    assert f["ref_torque_max_abs_err"] == 0.25 and f["ref_torque_nonfinite"] == 0
    assert f["ref_torque_rms_err"] == pytest.approx(math.sqrt((0.25 ** 2 + 0.25 ** 2) / 2))


# -- the session verdict --------------------------------------------------------------------------------

def _judge(**kw):
    args = dict(steps=100, answered=100, misses=0, rms_m=0.01, max_m=0.02, realtime=False, board="avr",
                step_cycles_max=1000.0, cycles_per_period=160000.0)
    args.update(kw)
    return judge(VerdictCriteria(), **args)


def test_a_clean_set_of_figures_passes():
    assert _judge().passed


@pytest.mark.parametrize("field", ["rms_m", "max_m", "step_cycles_max"])
@pytest.mark.parametrize("bad", [NAN, INF, -INF])
def test_a_nonfinite_figure_fails_its_criterion(field, bad):
    v = _judge(**{field: bad})
    assert not v.passed
    name = {"rms_m": "rms_position_error_m", "max_m": "max_position_error_m",
            "step_cycles_max": "step_period_fraction"}[field]
    assert v.failed[0].name == name


def test_a_nonfinite_cycles_per_period_fails_the_step_budget():
    assert _judge(cycles_per_period=INF).failed[0].name == "step_period_fraction"   # 1000/inf = 0 must not pass
    assert _judge(cycles_per_period=NAN).failed[0].name == "step_period_fraction"


def test_a_nonfinite_deadline_figure_fails_in_real_time():
    v = _judge(realtime=True, misses=NAN)
    assert [c.name for c in v.failed] == ["deadline_miss_fraction"]


def test_nonfinite_torques_fail_whatever_the_flags_and_name_the_first():
    loose = VerdictCriteria(min_steps=1, min_reply_fraction=0.0, max_rms_position_error_m=1e9,
                            max_position_error_m=1e9, max_deadline_miss_fraction=1.0, max_step_period_fraction=1e9)
    v = judge(loose, steps=100, answered=100, misses=0, rms_m=0.01, max_m=0.02, realtime=False, board="avr",
              step_cycles_max=1000.0, cycles_per_period=160000.0,
              nonfinite=(3, "the firmware's HIL_ACTUATOR at step 7"))
    assert not v.passed and [c.name for c in v.failed] == ["nonfinite_torques"]
    assert v.reason() == ("session failed: nonfinite_torques 3 > 0 (first: the firmware's HIL_ACTUATOR at step 7; "
                          "no flag relaxes it)")


def test_a_real_session_whose_firmware_replies_nan_fails_naming_the_step(host_binary, monkeypatch):
    """The host build runs; on the wire back to the rig, the replies to frames 40..42 carry a NaN torque."""
    import hil.link as link_pkg
    from hil.link.base import LinkWrapper, RxChunk
    from hil.session import Session, SessionConfig
    from hil import dialect

    class LyingLink(LinkWrapper):
        """Re-packs the firmware's HIL_ACTUATOR with a NaN front-left torque for the chosen frames (CRC valid)."""

        def __init__(self, inner):
            super().__init__(inner)
            self.parse = dialect.codec()
            self.n = 0

        def _lie(self, chunks):
            out = []
            for c in chunks:
                data = b""
                for msg in self.parse.parse_buffer(c.data) or ():
                    if msg.get_type() == "HIL_ACTUATOR":
                        self.n += 1
                        if 40 <= self.n <= 42:
                            msg.torque = [NAN] + list(msg.torque)[1:]
                            mav = dialect.codec(msg.get_srcSystem(), msg.get_srcComponent())
                            mav.seq = msg.get_seq()
                            data += msg.pack(mav)
                            continue
                    data += bytes(msg.get_msgbuf())
                out.append(RxChunk(data, c.host_ns, c.link_ns, None))
            return out

        def poll(self, timeout_s):
            return self._lie(self.inner.poll(timeout_s))

        def advance_to(self, t_ns):
            return self._lie(self.inner.advance_to(t_ns))

    real_open = link_pkg.open_link
    monkeypatch.setattr(link_pkg, "open_link", lambda *a, **kw: LyingLink(real_open(*a, **kw)))
    res = Session(SessionConfig(target="host", scenario="rect", controller="ah2", duration_s=1.0, seed=3)).run()
    assert res.timing["steps"] == 100 and res.timing["replies"] == 100       # every frame answered...
    assert not res.ok
    assert res.verdict["failed"] == ["nonfinite_torques"]                    # ...but three answers were no numbers
    nf = next(c for c in res.verdict["criteria"] if c["name"] == "nonfinite_torques")
    assert nf["measured"] == 3
    step = nf["note"].split("at step ")[1]
    assert res.failure == (f"session failed: nonfinite_torques 3 > 0 (first: the firmware's HIL_ACTUATOR at step "
                           f"{step}; no flag relaxes it)")
    assert 30 <= int(step) <= 42              # the 40th HIL_ACTUATOR on the wire (the hand-shake's come first)
    assert res.reference["ref_torque_nonfinite"] == 3 and res.reference["ref_torque_max_abs_err"] is None
    assert math.isfinite(res.metrics["rms_position_error_m"])                # the plant never saw the NaN


def test_the_plant_refuses_a_nonfinite_torque_instead_of_clamping_it():
    from plant.world import World, WorldConfig

    for bad in (NAN, INF, -INF):
        w = World(WorldConfig(scenario="rect", duration_s=1.0))
        with pytest.raises(ConfigError, match="non-finite torque"):
            w.advance([0.0, bad, 0.0, 0.0])


# -- campaign gates ------------------------------------------------------------------------------------

def _rows(tmp_path):
    from hil.cli import main
    from hil.campaign.results import read_results

    out = tmp_path / "r.parquet"
    assert main(["campaign", "run", "--out", str(out), "--target", "reference", "--scenario", "rect",
                 "--controller", "h2,ah2", "--uncertainty", "0.2", "--variation", "const", "--duration", "2",
                 "--seeds", "0..2", "--jobs", "1", "--quiet"]) == 0
    return read_results(out)[0]


@pytest.mark.parametrize("bad", [NAN, INF])
def test_a_campaign_gate_fails_on_a_nonfinite_run_naming_it(tmp_path, bad):
    from hil.campaign.report import build_report, evaluate_gates
    from hil.campaign.spec import Gate

    rows = _rows(tmp_path)
    gates = [Gate(metric="rms_position_error_m", below=5.0, stat="mean"),
             Gate(metric="rms_position_error_m", below=5.0, stat="upper", ratio="ah2/h2")]
    assert all(g.passed for g in evaluate_gates(build_report(rows), gates))
    victim = next(r for r in rows if r["controller"] == "ah2" and r["seed"] == 1)
    victim["rms_position_error_m"] = bad
    results = evaluate_gates(build_report(rows), gates)
    for g in results:
        assert not g.passed
        assert g.detail.startswith(f"rms_position_error_m {bad!r} in run {victim['run_id']} (seed 1")


def test_a_gate_limit_that_is_not_finite_is_refused():
    from hil.campaign.spec import spec_from_dict

    for below in (NAN, INF, -INF):
        with pytest.raises(ConfigError, match="not a finite number"):
            spec_from_dict({"campaign": {}, "gate": [{"metric": "rms_position_error_m", "below": below}]})


# -- the benchmark's targets and baseline --------------------------------------------------------------

def test_a_nonfinite_bench_figure_does_not_meet_its_target():
    from hil.bench.figures import HIGHER, LOWER, Figure
    from hil.bench.report import format_report

    for better in (HIGHER, LOWER):
        for bad in (NAN, INF, -INF):
            f = Figure("sim_rate", "sim rate", bad, "x", "how", target=10.0, better=better, section="speed")
            assert f.met is False
            assert "NOT met (not finite)" in format_report([f], [], {})
        assert Figure("k", "l", 5.0, "x", "h", target=NAN, better=better).met is False
        assert Figure("k", "l", None, "x", "h", target=1.0, better=better).met is None    # not run: no verdict


def test_a_nonfinite_baseline_or_figure_is_named_in_the_comparison(tmp_path):
    from hil.bench.figures import HIGHER, Figure, compare, load_baseline
    from hil.bench.report import format_report

    base = tmp_path / "base.json"
    base.write_text('{"a": NaN, "b": 2.0, "c": Infinity, "d": 4.0}')   # what json.dump writes for them
    figs = [Figure("a", "A", 1.0, "", "", 1.0, HIGHER, "speed"), Figure("b", "B", 2.0, "", "", 1.0, HIGHER, "speed"),
            Figure("c", "C", 3.0, "", "", None, HIGHER, "speed"), Figure("d", "D", NAN, "", "", None, HIGHER, "speed")]
    by = {c.key: c for c in compare(figs, load_baseline(base))}
    assert by["a"].verdict == "not finite (baseline)" and by["c"].verdict == "not finite (baseline)"
    assert by["d"].verdict == "not finite (now)" and by["b"].verdict == "same"
    text = format_report(figs, [], {}, list(by.values()))
    assert "3 not finite: a (baseline), c (baseline), d (now)" in text
    json.dumps([c.__dict__ for c in by.values()])       # still printable by hil bench --json
