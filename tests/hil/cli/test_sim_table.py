"""`hil sim --table`: a profile's per-configuration results table; `hil run` defaults to the robot profile."""
import argparse

from hil.cli import run as cli_run
from hil.cli import sim as cli_sim


def _sim(argv, capsys):
    p = argparse.ArgumentParser()
    cli_sim.add_arguments(p)
    rc = cli_sim.run(p.parse_args(argv))
    return rc, capsys.readouterr()


def test_table_has_a_row_per_configuration_with_both_errors(capsys):
    rc, cap = _sim(["--table", "--profile", "robot", "--seed", "0", "--duration", "0.5", "--jobs", "2"], capsys)
    assert rc == 0, cap.err
    lines = cap.out.strip().splitlines()
    assert lines[0].startswith("Profile robot, seed 0, the first 0.5 s") and "--duration 0.5" in lines[0]
    head, rows = lines[2], lines[4:]
    assert "RMS est err (mm)" in head and "RMS err (mm)" in head and "slip (m)" in head
    assert len(rows) == 12                                  # 3 scenarios x H2/AH2 x 0/20 %
    cells = [r.strip("|").split("|") for r in rows]
    assert [c[0].strip() for c in cells[::4]] == ["rect", "triangle", "field"]
    assert {c[1].strip() for c in cells} == {"H2", "AH2"} and {c[2].strip() for c in cells} == {"0%", "20%"}
    assert all(float(c[3]) > 0 and c[-1].strip() != "-" for c in cells)        # robot: slip is measured
    rc, cap = _sim(["--table", "--profile", "paper", "--duration", "0.3"], capsys)
    assert rc == 0 and all(r.rstrip(" |").endswith("-") for r in cap.out.strip().splitlines()[4:])   # no slip


def test_table_refuses_a_bad_job_count(capsys):
    rc, cap = _sim(["--table", "--jobs", "0"], capsys)
    assert rc == 2 and "--jobs 0" in cap.err


def test_hil_run_defaults_to_the_robot_profile_and_says_so():
    p = argparse.ArgumentParser()
    cli_run.add_arguments(p)
    assert p.parse_args([]).profile == "robot"
    assert "(default robot)" in " ".join(p.format_help().split())
