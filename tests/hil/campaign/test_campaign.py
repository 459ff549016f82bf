"""hil campaign: specs, a small campaign end to end (in this process), failures as rows, gates, resume, files."""
from __future__ import annotations

import json

import pyarrow.parquet as pq
import pytest

from hil.cli import main
from hil.errors import ConfigError
from hil.campaign.results import read_results
from hil.campaign.spec import default_spec_path, load_spec, parse_seeds, spec_from_dict

GRID = ["--target", "reference", "--profile", "paper", "--scenario", "rect", "--controller", "h2,ah2", "--uncertainty", "0,0.2",
        "--variation", "const", "--duration", "3", "--jobs", "1", "--quiet"]


def _campaign(tmp_path, *extra, out="r.parquet"):
    return main(["campaign", "run", "--out", str(tmp_path / out), *GRID, *extra])


def test_seed_ranges_and_bad_specs_are_refused():
    assert parse_seeds("0..3") == [0, 1, 2, 3]
    assert parse_seeds([7, "2..3", 2]) == [2, 3, 7]
    for bad in ("3..1", "x", [-1], True):
        with pytest.raises(ConfigError):
            parse_seeds(bad)
    for data in ({"campaign": {"scenaro": ["rect"]}},             # a typo is an error, not a default
                 {"campaign": {"scenario": ["moon"]}},
                 {"campaign": {"profile": ["realistic"]}},        # paper and robot only
                 {"campaign": {"uncertainty": [1.5]}},
                 {"campaign": {"params": {"NO_SUCH_PARAM": [1.0]}}},
                 {"campaign": {}, "gate": [{"metric": "rms_position_error_m"}]},
                 {"campaign": {}, "gate": [{"metric": "m", "below": 1, "stat": "median"}]}):
        with pytest.raises(ConfigError):
            spec_from_dict(data)


def test_grid_expands_in_a_fixed_order_with_stable_ids():
    spec = spec_from_dict({"campaign": {"controller": ["h2", "ah2"], "uncertainty": [0.0, 0.2], "seeds": "0..4",
                                        "params": {"BETA": [0.4, 0.5]}}})
    runs = spec.expand()
    assert len(runs) == 2 * 2 * 2 * 5
    assert [r.run_id for r in runs] == [r.run_id for r in spec.expand()]
    assert len({r.run_id for r in runs}) == len(runs)
    assert [r.index for r in runs] == list(range(len(runs)))


def test_shipped_quick_spec_is_a_few_dozen_short_reference_runs():
    runs = load_spec(default_spec_path("quick")).expand()
    assert 24 <= len(runs) <= 60
    assert {r.target for r in runs} == {"reference"} and max(r.duration_s for r in runs) <= 30.0
    for name in ("readme", "regression"):
        assert load_spec(default_spec_path(name)).expand()


def test_small_campaign_rows_failures_and_report(tmp_path, capsys):
    """12 runs, seed 2 fails on purpose: a row with its error, the others complete, exit 1 naming it."""
    rc = _campaign(tmp_path, "--seeds", "0..2", "--fail-seeds", "2")
    err = capsys.readouterr().err
    assert rc == 1
    assert "4 run(s) failed" in err and "fail_seeds" in err
    table = pq.read_table(tmp_path / "r.parquet")
    rows = table.to_pylist()
    assert len(rows) == 12
    bad = [r for r in rows if r["status"] != "ok"]
    assert {r["seed"] for r in bad} == {2} and all("FailedOnPurpose" in r["error"] for r in bad)
    ok = [r for r in rows if r["status"] == "ok"]
    for r in ok:
        assert r["git_revision"] and r["sim_s"] == 3.0 and r["wall_s"] >= 0.0
        assert json.loads(r["config"])["controller_params"]["CTRL_RATE"] == 100.0
    # a row is the run: the same figures as the one-at-a-time loop of that configuration
    from plant.params import ControllerParams
    from plant.sim import run_closed_loop
    from plant.world import WorldConfig

    r = next(x for x in ok if x["controller"] == "ah2" and x["uncertainty"] == 0.2 and x["seed"] == 1)
    want = run_closed_loop(WorldConfig(scenario="rect", controller="ah2", uncertainty=0.2, variation="const", seed=1,
                                       duration_s=3.0), ControllerParams.from_toml()).metrics
    assert r["rms_position_error_m"] == want["rms_position_error_m"]
    assert r["final_position_error_m"] == want["final_position_error_m"]
    # the report: statistics, Markdown, plots; exit 1 because the table holds failed runs
    md, plots = tmp_path / "r.md", tmp_path / "plots"
    rc = main(["campaign", "report", str(tmp_path / "r.parquet"), "--markdown", str(md), "--plots", str(plots)])
    out = capsys.readouterr()
    assert rc == 1 and "4 run(s) failed" in out.err
    assert "rms_position_error_m: AH2 / H2, paired by seed" in out.out
    assert "| controller | uncertainty | n | mean | std | 95 % CI |" in md.read_text()
    assert (plots / "rms_position_error_m_cells.png").stat().st_size > 0
    assert (plots / "rms_position_error_m_ratio_vs_uncertainty.png").stat().st_size > 0


def test_gates_pass_or_fail_with_one_line(tmp_path, capsys):
    assert _campaign(tmp_path, "--seeds", "0..3", "--gate", "rms_position_error_m:ah2/h2:upper<5") == 0
    capsys.readouterr()
    rc = main(["campaign", "report", str(tmp_path / "r.parquet"), "--json"])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0 and out["gates"][0]["passed"] and out["ok"] == 16
    pair = out["pairs"]["rms_position_error_m"]
    assert len(pair) == 2 and all(p["n"] == 4 and p["ci"][0] <= p["ratio"] <= p["ci"][1] for p in pair)
    # the gate the spec carries is read back from the results file; one tightened on the command line fails
    rc = _campaign(tmp_path, "--seeds", "0..3", "--gate", "rms_position_error_m:ah2/h2:upper<0.01", out="g.parquet")
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1
    assert err == [next(e for e in err if e.startswith("hil campaign: gate failed: AH2/H2 rms_position_error_m ratio "
                                                       "upper 95 % bound below 0.01: "))]
    assert main(["campaign", "report", str(tmp_path / "g.parquet")]) == 1
    # a gate that matches no cell fails closed
    rc = main(["campaign", "report", str(tmp_path / "r.parquet"), "--spec", str(_spec(tmp_path, 'variation = "sin"'))])
    assert rc == 1 and "no cell of the results matches it" in capsys.readouterr().err


def _spec(tmp_path, where: str):
    p = tmp_path / "gate.toml"
    p.write_text(f'[campaign]\n[[gate]]\nmetric = "rms_position_error_m"\nbelow = 1.0\nstat = "mean"\n'
                 f'where = {{ {where} }}\n')
    return p


def test_existing_results_are_never_replaced_by_accident(tmp_path, capsys):
    assert _campaign(tmp_path, "--seeds", "0") == 0
    before = (tmp_path / "r.parquet").read_bytes()
    assert _campaign(tmp_path, "--seeds", "0..1") == 2
    assert "exists; add --resume to continue it or --overwrite to replace it" in capsys.readouterr().err
    assert (tmp_path / "r.parquet").read_bytes() == before
    assert _campaign(tmp_path, "--seeds", "0..1", "--overwrite") == 0
    assert len(read_results(tmp_path / "r.parquet")[0]) == 8
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]     # no temporary file left behind


def test_resume_runs_only_the_missing_rows(tmp_path, capsys):
    assert _campaign(tmp_path, "--seeds", "0..1") == 0
    first = {r["run_id"]: r for r in read_results(tmp_path / "r.parquet")[0]}
    capsys.readouterr()
    assert _campaign(tmp_path, "--seeds", "0..3", "--resume", "--json") == 0
    out = json.loads(capsys.readouterr().out)
    assert out["ran"] == 8 and out["rows"] == 16
    rows = {r["run_id"]: r for r in read_results(tmp_path / "r.parquet")[0]}
    drop = lambda r: {k: v for k, v in r.items() if k != "index"}     # index: the place in the new grid
    assert all(drop(rows[k]) == drop(v) for k, v in first.items())   # kept rows untouched, wall time included
    assert sorted(r["index"] for r in rows.values()) == list(range(16))
    # rows of another revision are not mixed in silently (a run's id does not cover the code)
    from hil.campaign.results import write_results

    write_results([{**r, "git_revision": "0123456789ab"} if r["seed"] == 0 else r for r in rows.values()],
                  tmp_path / "r.parquet")
    before = (tmp_path / "r.parquet").read_bytes()
    assert _campaign(tmp_path, "--seeds", "0..4", "--resume") == 2
    err = capsys.readouterr().err
    assert "come from revision 0123456789ab; this checkout is" in err and "--mixed-revisions" in err
    assert (tmp_path / "r.parquet").read_bytes() == before
    assert _campaign(tmp_path, "--seeds", "0..4", "--resume", "--mixed-revisions") == 0
    assert len(read_results(tmp_path / "r.parquet")[0]) == 20


def test_csv_results_and_report_with_a_spec(tmp_path, capsys):
    assert _campaign(tmp_path, "--seeds", "0..1", out="r.csv") == 0
    rows, spec_text = read_results(tmp_path / "r.csv")
    assert len(rows) == 8 and spec_text == "" and isinstance(rows[0]["rms_position_error_m"], float)
    assert main(["campaign", "report", str(tmp_path / "r.csv"), "--spec", str(_spec(tmp_path, "uncertainty = 0.2"))]) == 0
    assert "gate passed: rms_position_error_m mean below 1, uncertainty=0.2" in capsys.readouterr().out


def test_unreadable_results_file_is_exit_2(tmp_path, capsys):
    bad = tmp_path / "x.parquet"
    bad.write_text("not parquet")
    assert main(["campaign", "report", str(bad)]) == 2
    assert "cannot read results file" in capsys.readouterr().err
    assert bad.read_text() == "not parquet"


def test_firmware_axis_and_the_workers_hash_check(tmp_path, avr_elf):
    """Several builds are an axis (by sha256); bytes that do not match the spec's hash are refused on the worker."""
    from hil.campaign.firmware import materialize, sha256_file

    other = tmp_path / "other.elf"
    other.write_bytes(avr_elf.read_bytes() + b"\0")
    spec = spec_from_dict({"campaign": {"target": ["sim"], "controller": ["ah2"], "seeds": "0..1",
                                        "firmware": [str(avr_elf), str(other)]}})
    runs = spec.expand()
    assert [r.firmware_sha256 for r in runs] == [sha256_file(avr_elf)] * 2 + [sha256_file(other)] * 2
    assert len({r.run_id for r in runs}) == 4
    data = other.read_bytes()
    assert materialize("other.elf", data, sha256_file(other)).read_bytes() == data
    with pytest.raises(ConfigError, match="sha256"):
        materialize("other.elf", data, sha256_file(avr_elf))
    with pytest.raises(ConfigError, match="does not exist"):
        spec_from_dict({"campaign": {"target": ["sim"], "firmware": [str(tmp_path / "gone.elf")]}}).expand()


def _rows(values_h2, values_ah2, unc=0.2):
    rows = []
    for ctrl, vals in (("h2", values_h2), ("ah2", values_ah2)):
        for seed, v in enumerate(vals):
            rows.append({"run_id": f"{ctrl}{seed}{unc}", "index": len(rows), "status": "ok", "target": "reference",
                         "scenario": "rect", "controller": ctrl, "uncertainty": unc, "seed": seed,
                         "rms_position_error_m": v})
    return rows


def test_statistics_of_known_samples():
    """Cell mean/std/interval, the paired ratio with its interval and the Wilcoxon p, against direct formulas."""
    import numpy as np
    from scipy.stats import wilcoxon

    from hil.campaign.report import build_report, evaluate_gates
    from hil.campaign.spec import Gate

    h2 = [4.0, 5.0, 6.0, 5.5, 4.5, 6.5, 5.0, 4.0]
    ah2 = [1.0, 1.5, 1.1, 2.0, 1.2, 1.4, 0.9, 1.3]
    rows = _rows(h2, ah2) + _rows([2.0] * 8, [1.0] * 8, unc=0.0)
    rep = build_report(rows, ("rms_position_error_m",))
    assert rep.shown == ["controller", "uncertainty"]
    cell = next(c for c in rep.cells["rms_position_error_m"] if c.key == ("h2", 0.2))
    assert cell.n == 8 and cell.mean == pytest.approx(np.mean(h2)) and cell.std == pytest.approx(np.std(h2, ddof=1))
    assert cell.lo < cell.mean < cell.hi and cell.hi - cell.lo < 2.0
    pair = {p.key: p for p in rep.pairs["rms_position_error_m"]}
    p = pair[(0.2,)]
    assert p.ratio == pytest.approx(np.mean(ah2) / np.mean(h2)) and p.lo < p.ratio < p.hi
    assert p.p == pytest.approx(wilcoxon(ah2, h2).pvalue)
    same = pair[(0.0,)]                 # a constant ratio: the interval is the point
    assert (same.ratio, same.lo, same.hi) == (0.5, 0.5, 0.5)
    from hil.campaign.report import advantage, tables

    paired = [t for t in tables(rep) if "paired" in t[0]][0]
    assert paired[1][-1] == "AH2 better?" and [row[-1] for row in paired[2]] == ["yes", "yes"]
    assert (advantage(0.9, 1.1), advantage(1.01, 1.2), advantage(0.5, 0.99)) == ("no difference", "no, H2", "yes")
    g = evaluate_gates(rep, [Gate("rms_position_error_m", below=0.4, ratio="ah2/h2", where={"uncertainty": 0.2}),
                             Gate("rms_position_error_m", below=0.4, ratio="ah2/h2"),
                             Gate("rms_position_error_m", below=7.0, stat="max"),
                             Gate("rms_position_error_m", below=6.0, stat="max", where={"controller": "h2"})])
    assert [x.passed for x in g] == [True, False, True, False]
    assert g[1].detail.startswith("0.5 at uncertainty=0")


def test_a_figure_of_mixed_kinds_is_kept_as_text(tmp_path):
    """One run reports a figure as a number, another as text: the table is still written, nothing lost."""
    from hil.campaign.results import write_results

    rows = [{"run_id": "a", "index": 0, "status": "ok", "x": 1.5, "n": 2},
            {"run_id": "b", "index": 1, "status": "ok", "x": "n/a", "n": 3.5}]
    write_results(rows, tmp_path / "m.parquet")
    back, _ = read_results(tmp_path / "m.parquet")
    assert [r["x"] for r in back] == ["1.5", "n/a"] and [r["n"] for r in back] == [2.0, 3.5]


def test_profile_axis_runs_robot_runs_one_at_a_time_and_says_so(tmp_path):
    """paper rows come from the batched kernel, robot rows from the one-at-a-time loop (the kernel does not
    model the robot's motors): each row names its loop and equals plant.sim's run of its configuration."""
    from plant.params import ControllerParams
    from plant.profiles import ROBOT_TOML
    from plant.sim import run_closed_loop
    from plant.world import WorldConfig
    from hil.campaign.firmware import sha256_file

    rc = main(["campaign", "run", "--out", str(tmp_path / "p.parquet"), "--target", "reference", "--scenario", "rect",
               "--controller", "h2,ah2", "--profile", "paper,robot", "--uncertainty", "0.2", "--duration", "1.5",
               "--seeds", "0..1", "--jobs", "1", "--quiet"])
    assert rc == 0
    rows = read_results(tmp_path / "p.parquet")[0]
    assert len(rows) == 8 and all(r["status"] == "ok" for r in rows)
    assert {(r["profile"], r["loop"]) for r in rows} == {("paper", "batch"), ("robot", "per_run")}
    assert {r["profile_sha256"] for r in rows if r["profile"] == "robot"} == {sha256_file(ROBOT_TOML)}
    assert {r["profile_sha256"] for r in rows if r["profile"] == "paper"} == {None}     # NULL in Parquet, was ""
    table = pq.read_table(tmp_path / "p.parquet")
    assert table.column("profile_sha256").null_count == 4 and table.column("firmware").null_count == 8
    cp = ControllerParams.from_toml()
    for prof in ("paper", "robot"):
        r = next(x for x in rows if x["profile"] == prof and x["controller"] == "ah2" and x["seed"] == 1)
        want = run_closed_loop(WorldConfig(scenario="rect", controller="ah2", uncertainty=0.2, seed=1, duration_s=1.5,
                                           profile=prof), cp).metrics
        assert r["rms_position_error_m"] == want["rms_position_error_m"]
        assert r["energy_tau2"] == want["energy_tau2"] and r["max_position_error_m"] == want["max_position_error_m"]
    robot = [r for r in rows if r["profile"] == "robot"]
    paper = [r for r in rows if r["profile"] == "paper"]
    # the two profiles are different plants: the same seed does not give the same error
    assert {r["rms_position_error_m"] for r in robot}.isdisjoint({r["rms_position_error_m"] for r in paper})
    assert json.loads(robot[0]["config"])["controller_params"]["LAM_PROJECT"] == 1


def test_progress_counts_failures_rate_and_prices_the_eta_by_cost():
    """runs done of total, failures, sim-s per wall-s, and an ETA that weighs what is left by its loop's cost:
    after 10 cheap batched runs and 1 dear per-run one, 9 dear ones left take about 9 of the dear one's time."""
    import io

    from hil.campaign.driver import CampaignProgress

    now = [100.0]
    pending = [(f"b{i}", "batch", 60.0) for i in range(10)] + [(f"r{i}", "per_run", 60.0) for i in range(10)]
    out = io.StringIO()
    prog = CampaignProgress(20, stream=out, every_s=0.0, pending=pending, clock=lambda: now[0])
    assert prog.line() == "campaign: 0/20 runs, 0 failed, ETA ?, 0 sim-s/wall-s"
    now[0] += 1.0                         # 10 batched runs of 60 s in 1 s of one worker (0.1 s each)
    prog.update([{"run_id": f"b{i}", "status": "ok", "sim_s": 60.0, "wall_s": 0.1, "loop": "batch"} for i in range(10)])
    # nothing priced for per_run yet: the dearest kind seen (batch) prices it: 10 x 60 s x (1/600) s / 1 s done
    assert prog.eta_s() == pytest.approx(1.0 * 1.0 / 1.0)
    now[0] += 3.0                         # one robot-profile run: 60 sim-s in 3 s
    prog.update([{"run_id": "r0", "status": "ok", "sim_s": 60.0, "wall_s": 3.0, "loop": "per_run"}])
    # left: 9 per_run runs at 3 s each = 27 worker-s; done 4 worker-s in 4 s: ETA 27 s (a count would say 36 s)
    assert prog.eta_s() == pytest.approx(27.0)
    now[0] += 1.0
    prog.update([{"run_id": "r1", "status": "error", "error": "x", "wall_s": 1.0, "loop": "per_run"}])
    line = prog.line()
    assert line.startswith("campaign: 12/20 runs, 1 failed, ETA ") and line.endswith(f"{660 / 5:.3g} sim-s/wall-s")
    assert out.getvalue().count("\n") == 3 and "campaign: 11/20 runs, 0 failed, ETA 27 s, 165 sim-s/wall-s" in out.getvalue()


def test_progress_on_stderr_of_a_real_campaign(tmp_path, capsys):
    """The progress line of a campaign with both loops ends with every run counted and its aggregate rate."""
    rc = main(["campaign", "run", "--out", str(tmp_path / "p.parquet"), "--profile", "paper,robot", "--scenario", "rect", "--duration", "1",
               "--seeds", "0..1", "--controller", "h2,ah2", "--uncertainty", "0.2", "--jobs", "1", "--json"])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    outcome, err = json.loads(cap.out), cap.err
    assert outcome["ran"] == 8
    last = [line for line in err.splitlines() if line.startswith("campaign: ")][-1]
    rate = outcome["sim_s"] / outcome["wall_s"]
    assert outcome["sim_s"] == 8.0 and last.startswith("campaign: 8/8 runs, 0 failed, ETA 0 s, ")
    shown = float(last.split(", ")[-1].split()[0].replace(",", ""))
    assert 0.5 * rate < shown < 2.0 * rate        # the driver's clock starts a moment before the outcome's


def test_host_and_sim_campaign_records_one_mcap_per_run(tmp_path, host_binary, avr_elf, bridge_binary):
    """A tiny campaign on the host build (over a pty) and on the AVR build under simavr, both plant profiles:
    a row per run from its session, and its MCAP in the folder, read back with the mcap library's reader:
    100 HIL_ACTUATOR in 1 s at 100 Hz, the session metadata naming the run's configuration and build."""
    from mcap.reader import make_reader

    from hil.campaign.firmware import sha256_file

    rec = tmp_path / "mcap"
    rc = main(["campaign", "run", "--out", str(tmp_path / "s.parquet"), "--target", "host,sim", "--controller", "h2,ah2",
               "--profile", "paper,robot", "--scenario", "rect", "--duration", "1", "--seeds", "3", "--record-dir", str(rec), "--jobs", "1",
               "--quiet"])
    rows = read_results(tmp_path / "s.parquet")[0]
    assert rc == 0, [r["error"] for r in rows]
    assert len(rows) == 8 and {(r["target"], r["profile"]) for r in rows} == {
        (t, p) for t in ("host", "sim") for p in ("paper", "robot")}
    sha = {"host": sha256_file(host_binary), "sim": sha256_file(avr_elf)}
    assert sorted(p.name for p in rec.iterdir()) == sorted(f"{r['run_id']}.mcap" for r in rows)
    for row in rows:
        assert row["status"] == "ok" and row["loop"] == "session" and row["sim_s"] == pytest.approx(1.0)
        assert row["firmware_sha256"] == sha[row["target"]] and row["recording"] == f"{row['run_id']}.mcap"
        with open(rec / row["recording"], "rb") as fh:
            reader = make_reader(fh)
            meta = {m.name: m.metadata for m in reader.iter_metadata()}["hil.session"]
            actuators = sum(1 for _ in reader.iter_messages(topics=["/mavlink/rx/HIL_ACTUATOR"]))
        assert actuators == 100
        assert (meta["target"], meta["controller"], meta["profile"], meta["seed"]) == (
            row["target"], row["controller"], row["profile"], "3")
        assert meta["firmware_sha256"] == row["firmware_sha256"]
    # the robot profile is a different plant in the loop too: same seed, same controller, another error
    err = {(r["target"], r["profile"], r["controller"]): r["rms_position_error_m"] for r in rows}
    assert err[("host", "paper", "ah2")] != err[("host", "robot", "ah2")]
    # a run run again (--retry-errors) records beside, never over, its earlier recording
    from hil.campaign.runner import recording_path

    assert recording_path(rec, rows[0]["run_id"]).name == f"{rows[0]['run_id']}.1.mcap"


def test_a_parameter_the_kernel_does_not_model_takes_the_per_run_loop(tmp_path):
    """LAM_PROJECT=1 on the paper profile: the kernel lacks the projection, so the row comes from plant.sim's
    loop (and says so), equal to it; LAM_PROJECT=0 stays batched."""
    from plant.params import ControllerParams
    from plant.sim import run_closed_loop
    from plant.world import WorldConfig

    rc = main(["campaign", "run", "--out", str(tmp_path / "l.parquet"), "--profile", "paper", "--scenario", "rect", "--controller", "ah2",
               "--uncertainty", "0.5",
               "--param", "LAM_PROJECT=0,1", "--duration", "2", "--seeds", "0", "--jobs", "1", "--quiet"])
    rows = read_results(tmp_path / "l.parquet")[0]
    assert rc == 0 and {(r["param_LAM_PROJECT"], r["loop"]) for r in rows} == {(0.0, "batch"), (1.0, "per_run")}
    r = next(x for x in rows if x["param_LAM_PROJECT"] == 1.0)
    want = run_closed_loop(WorldConfig(controller="ah2", uncertainty=0.5, seed=0, duration_s=2.0),
                           ControllerParams.from_toml(LAM_PROJECT=1)).metrics
    assert r["rms_position_error_m"] == want["rms_position_error_m"]
