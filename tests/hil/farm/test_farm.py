"""A board farm on labgrid, end to end with labgrid's real programs: `hil farm up` (labgrid-coordinator,
labgrid-exporter per board, ser2net, virtual Megas), sessions and a flash through a place, campaigns over
places, labgrid's pytest plugin, and each way it fails. Tests run in file order: the last ones on each farm
break a place on purpose (an unplugged board, a killed exporter) and then stop the farm."""

from __future__ import annotations

import json
from pathlib import Path
import signal
import socket
import subprocess
import threading
import time

import pyarrow.parquet as pq
import pytest

from helpers.farm import HEX, HIL, RELAXED, ROOT, SESSION, RunningFarm, alive, descendants, kill_leftovers

# the farms these tests share (module scope; not a conftest.py: a second module named conftest would
# shadow tests/conftest.py for the modules that import from it)


@pytest.fixture(scope="module")
def hex_file() -> Path:
    if not HEX.exists():
        pytest.fail(f"{HEX.relative_to(ROOT)} is missing: run 'make build' (make test does it)")
    return HEX


@pytest.fixture(scope="module")
def farm(hex_file):
    """`hil farm up --virtual 2 --load HEX`: places mega-0 and mega-1 running the firmware."""
    running = RunningFarm("--virtual", "2", "--load", str(hex_file))
    yield running
    kill_leftovers(running)


@pytest.fixture(scope="module")
def bare_farm(hex_file):
    """`hil farm up --virtual 1 --prefix bench`: one erased board (place bench-0), for a flash."""
    running = RunningFarm("--virtual", "1", "--prefix", "bench")
    yield running
    kill_leftovers(running)

pytestmark = pytest.mark.farm
pytest_plugins = ["pytester"]


def one_error_line(stderr: str) -> str:
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith("hil: error:")]
    assert len(errors) == 1, stderr
    return errors[0]


def wait_for(predicate, timeout_s: float, what: str):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"{what} did not happen within {timeout_s:g} s")


def rx_bytes(farm, place: str) -> int:
    """Bytes the virtual board behind a place has received, over every session it has run so far."""
    return int(farm.board_status(place)[0].get("rx_bytes", 0))


# --------------------------------------------------------------------------- farm up and a session
def test_farm_up_creates_matched_places_labgrid_client_sees(farm):
    assert farm.places == ["mega-0", "mega-1"]
    assert farm.address.startswith("127.0.0.1:")
    assert farm.client("places").stdout.split() == ["mega-0", "mega-1"]
    resources = farm.client("resources").stdout.split()
    assert resources == ["farm-mega-0/mega-0/NetworkSerialPort", "farm-mega-1/mega-1/NetworkSerialPort"]
    for place in farm.places:
        show = farm.client("-p", place, "show").stdout
        assert f"farm-{place}/{place}/NetworkSerialPort" in show
        assert farm.holder(place) == "None"


def test_session_through_a_place_resets_the_board_and_releases_it(farm, tmp_path):
    before, _ = farm.board_status("mega-0")
    record = tmp_path / "s.mcap"
    out = farm.hil("run", "--target", "labgrid:mega-0", *SESSION, *RELAXED, "--duration", "2",
                   "--record", str(record), "--json")
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout)
    assert figures["ok"] is True and figures["steps"] == 50
    assert figures["target"].startswith("rfc2217://127.0.0.1:") and "ign_set_control" in figures["target"]
    assert "labgrid place mega-0 acquired" in out.stderr
    after, _ = farm.board_status("mega-0")
    assert after["resets"] > before["resets"]                 # the open through ser2net reset it
    from hil.record import open_recording

    rec = open_recording(record)
    assert not rec.truncated and rec.metadata["hil.session"]["target"] == figures["target"]
    assert farm.holder("mega-0") == "None"                     # released


def test_a_place_this_user_holds_is_used_and_left_held(farm):
    assert farm.client("-p", "mega-0", "acquire").returncode == 0
    try:
        out = farm.hil("run", "--target", "labgrid:mega-0", *SESSION, *RELAXED, "--duration", "1", "--json")
        assert out.returncode == 0, out.stderr
        assert "already held by you" in out.stderr
        assert farm.holder("mega-0") != "None"                 # still held: it was not ours to release
    finally:
        farm.client("-p", "mega-0", "release")


def test_a_place_held_by_someone_else_is_one_line_exit_2(farm):
    assert farm.client("-p", "mega-1", "acquire", user="alice").returncode == 0
    try:
        out = farm.hil("run", "--target", "labgrid:mega-1", *SESSION, "--duration", "1")
        assert out.returncode == 2
        assert "place mega-1 is held by" in one_error_line(out.stderr) and "/alice" in out.stderr
        assert farm.holder("mega-1").endswith("/alice")         # untouched
    finally:
        farm.client("-p", "mega-1", "release", user="alice")


def test_an_unknown_place_is_one_line_exit_2(farm):
    out = farm.hil("run", "--target", "labgrid:nowhere", *SESSION, "--duration", "1")
    assert out.returncode == 2
    line = one_error_line(out.stderr)
    assert "no place 'nowhere'" in line and "mega-0, mega-1" in line


def test_a_coordinator_that_does_not_answer_is_one_line_exit_2(farm):
    # nothing listens
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        free = s.getsockname()[1]
    out = farm.hil("run", "--target", "labgrid:mega-0", "--coordinator", f"127.0.0.1:{free}", *SESSION,
                   "--duration", "1", timeout=120)
    assert out.returncode == 2
    assert f"coordinator at 127.0.0.1:{free} does not answer" in one_error_line(out.stderr)
    # something accepts the connection and never speaks gRPC
    server = socket.create_server(("127.0.0.1", 0))
    held = []
    stop = threading.Event()

    def accept():
        server.settimeout(0.2)
        while not stop.is_set():
            try:
                held.append(server.accept()[0])
            except OSError:
                continue

    t = threading.Thread(target=accept, daemon=True)
    t.start()
    try:
        port = server.getsockname()[1]
        out = farm.hil("run", "--target", "labgrid:mega-0", "--coordinator", f"127.0.0.1:{port}", *SESSION,
                       "--duration", "1", timeout=120)
        assert out.returncode == 2
        assert f"coordinator at 127.0.0.1:{port} does not answer" in one_error_line(out.stderr)
    finally:
        stop.set()
        t.join(2)
        server.close()
        for c in held:
            c.close()


def _session_under_way(farm, place: str, record, duration_s: int) -> subprocess.Popen:
    """`hil run --target labgrid:PLACE` started and waited for until it holds the place and its session's
    traffic is on the board (2,000 bytes more than before: the board's count goes on over earlier sessions)."""
    before = rx_bytes(farm, place)
    proc = subprocess.Popen([*HIL, "run", "--target", f"labgrid:{place}", *SESSION, *RELAXED,
                             "--duration", str(duration_s), "--record", str(record)], cwd=ROOT,
                            env=farm.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: farm.holder(place) != "None", 60, f"acquiring {place}")
        wait_for(lambda: rx_bytes(farm, place) > before + 2000, 60, "the session's traffic")
    except BaseException:
        proc.kill()
        proc.communicate(timeout=60)
        raise
    return proc


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_or_sigterm_mid_session_releases_the_place(farm, tmp_path, sig):
    record = tmp_path / "cut.mcap"
    proc = _session_under_way(farm, "mega-0", record, 60)
    try:
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert farm.holder("mega-0") == "None"
    kept = list(tmp_path.glob("cut*.mcap"))
    assert kept and kept[0].stat().st_size > 0                 # what was recorded is kept


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_or_sigterm_as_the_place_is_acquired_releases_it(farm, sig):
    """The signal lands while the acquire is in flight or just granted, before the session opens: the
    coordinator's grant must still be given back (it was left held by nobody, and the next runs refused)."""
    proc = subprocess.Popen([*HIL, "run", "--target", "labgrid:mega-0", *SESSION, *RELAXED, "--duration", "60"],
                            cwd=ROOT, env=farm.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: farm.holder("mega-0") != "None", 60, "acquiring mega-0")
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    assert farm.holder("mega-0") == "None"


# --------------------------------------------------------------------------- labgrid's pytest plugin
def test_lg_env_gives_hil_session_the_labgrid_targets_port(farm, pytester):
    env = pytester.path / "env.yaml"
    env.write_text(f"targets:\n  main:\n    resources:\n      RemotePlace:\n        name: mega-1\n"
                   f"options:\n  coordinator_address: {farm.address}\n")
    pytester.makepyfile(
        """
        from hil.session import VerdictCriteria

        def test_on_the_farm(hil_session, hil_target, target):
            assert hil_target.startswith("rfc2217://127.0.0.1:")
            from labgrid.resource import NetworkSerialPort
            port = target.get_resource(NetworkSerialPort)
            assert hil_target == f"rfc2217://{port.host}:{port.port}?ign_set_control"
            result = hil_session(scenario="rect", controller="ah2", duration_s=1.0, rate_hz=25.0,
                                 verdict=VerdictCriteria(max_deadline_miss_fraction=1.0, min_reply_fraction=0.5))
            assert result.ok and result.timing["steps"] == 25
        """
    )
    out = pytester.runpytest_subprocess("--lg-env", str(env), "-p", "no:cacheprovider")
    out.assert_outcomes(passed=1)
    assert farm.holder("mega-1") == "None"                     # acquired for the run, released after


# --------------------------------------------------------------------------- campaigns over places
def rows(path) -> list[dict]:
    return sorted(pq.read_table(path).to_pylist(), key=lambda r: r["index"])


def ran_on_a_place(row: dict, places) -> bool:
    """The run went through a place to a verdict: its steps all ran; a failed verdict only on the real-time
    criteria (deadline misses, late replies) of a loaded machine, not on the farm."""
    if row.get("place") not in places or row.get("steps") != 50:
        return False
    if row["status"] == "ok":
        return True
    failed = json.loads(row["verdict"])["failed"]
    return row["error"] == "session reported failure" and set(failed) <= {"deadline_miss_fraction", "reply_fraction"}


def test_a_campaign_over_two_places_and_its_resume(farm, tmp_path):
    out_file = tmp_path / "farm.parquet"
    args = ["campaign", "run", "--target", "labgrid:*", "--controller", "ah2", "--duration", "2", "--rate", "25",
            "--out", str(out_file), "--quiet", "--json"]
    first = farm.hil(*args, "--seeds", "0..3", "--record-dir", str(tmp_path / "rec"))
    assert first.returncode in (0, 1), first.stderr
    got = rows(out_file)
    assert [r["seed"] for r in got] == [0, 1, 2, 3]
    assert all(ran_on_a_place(r, farm.places) for r in got), [(r["place"], r["error"]) for r in got]
    assert {r["place"] for r in got} == {"mega-0", "mega-1"}    # spread over both
    assert all(r["target"] == "labgrid:*" for r in got)
    assert all(json.loads(r["config"])["target"].startswith("rfc2217://") for r in got)
    assert len(list((tmp_path / "rec").glob("*.mcap"))) == 4
    again = farm.hil(*args, "--seeds", "0..5", "--resume")
    assert again.returncode in (0, 1), again.stderr
    summary = json.loads(again.stdout)
    assert summary["ran"] == 2 and summary["rows"] == 6
    resumed = rows(out_file)
    assert [r["run_id"] for r in resumed[:4]] == [r["run_id"] for r in got]
    assert all(ran_on_a_place(r, farm.places) for r in resumed)
    assert farm.holder("mega-0") == "None" and farm.holder("mega-1") == "None"


def test_ctrl_c_mid_campaign_keeps_the_rows_and_releases_every_place(farm, tmp_path):
    out_file = tmp_path / "cut.parquet"
    proc = subprocess.Popen([*HIL, "campaign", "run", "--target", "labgrid:*", "--controller", "ah2", "--duration", "2",
                             "--rate", "25", "--seeds", "0..40", "--out", str(out_file), "--quiet", "--checkpoint", "0.5"], cwd=ROOT,
                            env=farm.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: out_file.exists() and len(rows(out_file)) >= 2, 240, "two finished runs")
        workers = descendants(proc.pid)                         # the places' worker processes among them
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "failed" not in err                                 # an interrupt is not a place failing
    kept = rows(out_file)
    assert 2 <= len(kept) < 41 and all(ran_on_a_place(r, farm.places) for r in kept)
    assert farm.holder("mega-0") == "None" and farm.holder("mega-1") == "None"
    wait_for(lambda: not any(alive(p) for p in workers), 10, "the workers ending")


def test_a_campaign_whose_place_fails_keeps_going_on_the_other(farm, tmp_path):
    out_file = tmp_path / "broken.parquet"
    env = farm.env
    proc = subprocess.Popen([*HIL, "campaign", "run", "--target", "labgrid:mega-0,labgrid:mega-1",
                             "--controller", "ah2", "--duration", "2", "--rate", "25", "--seeds", "0..5",
                             "--out", str(out_file), "--quiet"], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        start = farm.board_status("mega-1")[0]["resets"]
        wait_for(lambda: farm.board_status("mega-1")[0]["resets"] > start, 120, "a session on mega-1")
        _, sock = farm.board_status("mega-1")
        with socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM) as s:
            s.sendto(b"unplug", str(sock))                     # mega-1's USB cable pulled
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    assert "place mega-1 failed" in err
    got = rows(out_file)
    assert [r["seed"] for r in got] == [0, 1, 2, 3, 4, 5]       # every run has its row
    broken = [r for r in got if r["status"] != "ok" and r.get("place") == "mega-1" and not ran_on_a_place(r, ["mega-1"])]
    assert len(broken) == 1 and broken[0]["error"].split(":")[0] in ("PortLost", "PortError", "LinkTimeout",
                                                                     "HandshakeError", "PlaceLost")
    rest = [r for r in got if r is not broken[0]]
    assert all(ran_on_a_place(r, farm.places) for r in rest)
    assert any(r["place"] == "mega-0" for r in rest)
    assert farm.holder("mega-0") == "None" and farm.holder("mega-1") == "None"


def test_ctrl_c_stops_the_farm_and_leaves_no_process(farm):
    below = descendants(farm.proc.pid)
    assert len(below) >= 5          # coordinator, 2 exporters, 2 boards (ser2net runs only while acquired)
    code, left = farm.stop(signal.SIGINT)
    assert code == 0
    assert left == set()
    assert not farm.state.exists()                              # its state folder goes with it


# --------------------------------------------------------------------------- flash, and an exporter that vanishes
def test_flash_through_a_place_with_verify_then_a_session(bare_farm, hex_file, tmp_path):
    from hil.board.image import BOOT_START, hex_bytes

    want = bytes(hex_bytes(hex_file)[:BOOT_START])             # the application section avrdude writes
    image = bare_farm.state / "bench-0.img"
    app = lambda: image.read_bytes()[:BOOT_START] if image.exists() else b""  # noqa: E731
    assert app() != want                                       # erased: no firmware yet
    out = bare_farm.hil("flash", "--port", "labgrid:bench-0", str(hex_file), timeout=600)
    assert out.returncode == 0, out.stderr + out.stdout
    assert "labgrid place bench-0 acquired" in out.stdout
    wait_for(lambda: app() == want, 30, "the flash image written back with the HEX's bytes")
    assert bare_farm.holder("bench-0") == "None"
    run = bare_farm.hil("run", "--target", "labgrid:bench-0", *SESSION, *RELAXED, "--duration", "1", "--json")
    assert run.returncode == 0, run.stderr
    assert json.loads(run.stdout)["steps"] == 25


def test_an_exporter_that_vanishes_mid_session_is_exit_1_with_the_recording_complete(bare_farm, tmp_path):
    record = tmp_path / "vanish.mcap"
    proc = _session_under_way(bare_farm, "bench-0", record, 120)
    try:
        import os

        os.kill(bare_farm.exporter_pid("bench-0"), signal.SIGKILL)   # its ser2net lives on: the watch must see it
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, err
    line = one_error_line(err)
    assert "the exporter of place bench-0 vanished" in line and "mid-session" in line
    from hil.record import open_recording

    rec = open_recording(record)                               # complete: indexed, summary written
    assert not rec.truncated and rec.metadata["hil.session"]["target"].startswith("rfc2217://")
    assert bare_farm.holder("bench-0") == "None"
    code, left = bare_farm.stop(signal.SIGTERM)                # the killed exporter's ser2net goes too
    assert code == 0 and left == set()
