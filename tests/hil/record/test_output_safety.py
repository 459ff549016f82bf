"""Nothing recorded is ever destroyed: every file a command writes goes through hil.record.output.

Each case runs the real command line (a subprocess, real simavr / host build / ptys) against an
existing file and asserts that file is byte-for-byte unchanged, and that what a failed session
recorded is kept beside it under the partial name the error line gives.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from conftest import ROOT
from hil.record import open_recording
from hil.record.output import OutputError, OutputFile, partial_name, partials_of, same_file, write_output

PY = sys.executable
TIMEOUT = 120


def hil(*args, timeout=TIMEOUT, cwd=ROOT):
    return subprocess.run([PY, "-m", "hil", *map(str, args)], cwd=cwd, capture_output=True, text=True,
                          timeout=timeout, env=dict(os.environ, PYTHONPATH=str(ROOT)))


def hil_here(capsys, *args):
    """The command line in this process (for refusals that cannot block): (exit code, stderr)."""
    from hil.cli import main

    code = main([str(a) for a in args])
    cap = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, cap.out, cap.err)


def one_line(done, code=2):
    lines = done.stderr.strip().splitlines()
    assert done.returncode == code, done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    return lines[0]


@pytest.fixture(scope="module")
def good(tmp_path_factory, avr_elf):
    """A real 0.3 s sim recording, made once."""
    path = tmp_path_factory.mktemp("good") / "good.mcap"
    done = hil("run", "--profile", "paper", "--target", "sim", "--duration", "0.3", "--quiet", "--record", path)
    assert done.returncode == 0, done.stderr
    return path


@pytest.fixture
def existing(tmp_path, good):
    """An existing recording X in an empty folder, and its bytes."""
    x = tmp_path / "x.mcap"
    x.write_bytes(good.read_bytes())
    return x, x.read_bytes()


FAILING_RUNS = {
    # name: (extra args, words of the error line, a partial is kept)
    "absent-port": (["--target", "/dev/ttyNOPE9", "--no-reset"], ["does not exist"], False),
    "handshake-failure": (["--target", "sim", "--firmware", "{echo}", "--timeout", "0.5"],
                          ["HIL_FIRMWARE_INFO"], True),
    "host-binary-true": (["--target", "host", "--host-binary", "/bin/true", "--timeout", "0.5"],
                         ["exited with code 0"], False),
    "wrong-key": (["--target", "host", "--signing-key", "{key}", "--timeout", "0.5"],
                  ["PARAM_VALUE acknowledging"], True),
    "param-refused": (["--target", "sim", "--param", "TELEM_DIV=2.5"], ["rejected TELEM_DIV=2.5"], True),
}


@pytest.mark.parametrize("name", FAILING_RUNS)
def test_a_failing_run_never_replaces_the_existing_recording(name, existing, tmp_path, avr_elf, host_binary):
    x, before = existing
    key = tmp_path / "k.key"
    subprocess.run([PY, "-m", "hil.signing", "keygen", str(key)], cwd=ROOT, check=True, capture_output=True, timeout=120)
    extra, words, kept = FAILING_RUNS[name]
    echo = ROOT / "build" / "tools" / "testfw_echo.elf"
    extra = [a.format(echo=echo, key=key) for a in extra]
    done = hil("run", "--profile", "paper", *extra, "--duration", "0.3", "--quiet", "--record", x, "--overwrite")
    line = one_line(done)
    for w in words:
        assert w in line, line
    assert x.read_bytes() == before                          # byte for byte
    partial = partial_name(x)
    if kept:
        assert f"kept in {partial}" in line and f"hil recover {partial} {x}" in line, line
        assert open_recording(partial).message_count > 0     # what the failed session recorded
    else:
        assert not partial.exists()                          # nothing was recorded: no stub left either


def test_an_existing_recording_is_refused_without_overwrite(existing):
    x, before = existing
    line = one_line(hil("run", "--profile", "paper", "--target", "sim", "--duration", "0.3", "--quiet", "--record", x))
    assert f"{x} already exists" in line and "--overwrite" in line
    assert x.read_bytes() == before and not partials_of(x)


def test_a_good_run_with_overwrite_replaces_it_and_leaves_no_partial(existing):
    x, before = existing
    done = hil("run", "--profile", "paper", "--target", "sim", "--duration", "0.2", "--quiet", "--record", x, "--overwrite")
    assert done.returncode == 0, done.stderr
    assert x.read_bytes() != before and not open_recording(x).truncated
    assert not partials_of(x)


def test_a_session_that_runs_to_a_failing_verdict_takes_the_name(existing):
    # exit 1 (the firmware reset mid-session): a complete recording, the evidence, not a stub
    x, before = existing
    done = hil("run", "--profile", "paper", "--target", "sim", "--duration", "0.6", "--quiet", "--fault", "reset@0.3s",
               "--record", x, "--overwrite")
    assert done.returncode == 1 and "reset" in done.stderr, done.stderr
    rec = open_recording(x)
    assert x.read_bytes() != before and not rec.truncated and not partials_of(x)
    assert any("reset detected" in p["message"] for _, _, _, p in rec.iter_messages(["/events"]))


def test_the_firmware_is_never_the_recording(tmp_path, avr_elf):
    elf = tmp_path / "fw.elf"
    elf.write_bytes(avr_elf.read_bytes())
    before = elf.read_bytes()
    line = one_line(hil("run", "--profile", "paper", "--target", "sim", "--firmware", elf, "--duration", "0.2", "--quiet",
                        "--record", tmp_path / "." / "fw.elf", "--overwrite"))
    assert "same file as the input" in line and elf.read_bytes() == before


def _aliases(x: Path, tmp_path: Path) -> dict[str, Path]:
    hard = tmp_path / "hard.mcap"
    os.link(x, hard)
    sym = tmp_path / "sym.mcap"
    sym.symlink_to(x)
    return {"same": x, "hard-link": hard, "symlink": sym, "dot-path": x.parent / "." / ".." / x.parent.name / x.name}


@pytest.mark.parametrize("alias", ["same", "hard-link", "symlink", "dot-path"])
def test_replay_never_writes_over_its_source(alias, existing, tmp_path, capsys):
    x, before = existing
    out = _aliases(x, tmp_path)[alias]
    line = one_line(hil_here(capsys, "replay", x, "--target", "reference", "--out", out, "--overwrite"))
    assert "same file as the input" in line, line
    assert x.read_bytes() == before and not partials_of(x)


@pytest.mark.parametrize("alias", ["same", "hard-link", "symlink", "dot-path"])
def test_recover_never_writes_over_its_source(alias, existing, tmp_path, capsys):
    x, before = existing
    dst = _aliases(x, tmp_path)[alias]
    line = one_line(hil_here(capsys, "recover", x, dst, "--overwrite"))
    assert "overwrite its source" in line, line
    assert x.read_bytes() == before and not partials_of(x)


def test_replay_and_recover_refuse_an_existing_output_without_overwrite(existing, tmp_path, good):
    x, before = existing
    line = one_line(hil("replay", good, "--target", "reference", "--out", x))
    assert "already exists" in line and "--overwrite" in line
    line = one_line(hil("recover", good, x))
    assert "already exists" in line and "--overwrite" in line
    assert x.read_bytes() == before
    done = hil("replay", good, "--target", "reference", "--out", x, "--overwrite")
    assert done.returncode == 0, done.stderr
    assert open_recording(x).metadata.get("hil.replay") and not partials_of(x)


def test_a_killed_session_leaves_a_partial_that_info_and_recover_find(tmp_path, avr_elf):
    x = tmp_path / "killed.mcap"
    child = subprocess.Popen([PY, "-m", "hil", "run", "--profile", "paper", "--target", "sim", "--quiet", "--record", str(x)],
                             cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    partial = partial_name(x)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:       # wait for the first flushed chunks (1 s flush interval)
            if partial.exists() and open_recording(partial).message_count > 200:
                break
            time.sleep(0.2)
        else:
            pytest.fail("the session wrote nothing in 60 s")
    finally:
        os.kill(child.pid, signal.SIGKILL)
        child.wait(timeout=10)
    assert not x.exists()
    line = one_line(hil("info", x))
    assert "does not exist" in line and f"hil info {partial}" in line and f"hil recover {partial} {x}" in line
    line = one_line(hil("recover", x, tmp_path / "other.mcap"))
    assert "does not exist" in line and f"hil recover {partial} {x}" in line
    done = hil("info", partial)
    assert done.returncode == 0 and "TRUNCATED" in done.stdout, done.stderr
    done = hil("recover", partial, x)
    assert done.returncode == 0, done.stderr
    assert not open_recording(x).truncated and open_recording(x).message_count > 200


def test_plot_refuses_existing_figures_unless_overwrite(good, tmp_path):
    out = tmp_path / "fig"
    out.mkdir()
    (out / "link.png").write_bytes(b"mine")
    line = one_line(hil("plot", good, "--out", out))
    assert "link.png already exists" in line and "--overwrite" in line
    assert sorted(p.name for p in out.iterdir()) == ["link.png"] and (out / "link.png").read_bytes() == b"mine"
    done = hil("plot", good, "--out", out, "--overwrite")
    assert done.returncode == 0, done.stderr
    assert (out / "link.png").read_bytes()[:4] == b"\x89PNG" and not list(out.glob("*.partial*"))


# -- the mechanism itself ---------------------------------------------------------------------------

def test_output_file_commits_by_rename_and_keeps_an_older_partial(tmp_path):
    x = tmp_path / "r.mcap"
    older = partial_name(x)
    older.write_bytes(b"an older killed session")
    out = OutputFile(x, what="recording", keep_failed=True)
    assert out.partial == partial_name(x, 2)                 # never clobbers the older partial
    out.file.write(b"new")
    assert out.commit() == x and x.read_bytes() == b"new" and older.read_bytes() == b"an older killed session"
    assert partials_of(x) == [older]


def test_output_file_abandon_keeps_recordings_and_removes_the_rest(tmp_path):
    x = tmp_path / "r.mcap"
    x.write_bytes(b"old")
    kept = OutputFile(x, overwrite=True, keep_failed=True)
    kept.file.write(b"half")
    assert kept.abandon() == kept.partial and kept.partial.read_bytes() == b"half" and x.read_bytes() == b"old"
    gone = OutputFile(tmp_path / "j.xml", keep_failed=False)
    gone.file.write(b"<half")
    assert gone.abandon() is None and not list(tmp_path.glob("j*"))


def test_write_output_refuses_inputs_devices_and_existing_files(tmp_path):
    src = tmp_path / "in.mcap"
    src.write_bytes(b"input")
    link = tmp_path / "alias"
    os.link(src, link)
    assert same_file(src, link) and not same_file(src, tmp_path / "missing")
    with pytest.raises(OutputError, match="same file as the input"):
        write_output(link, "x", overwrite=True, inputs=[src])
    with pytest.raises(OutputError, match="not a regular file"):
        write_output("/dev/full", "x", overwrite=True)
    with pytest.raises(OutputError, match="already exists; pass --overwrite"):
        write_output(src, "x")
    assert src.read_bytes() == b"input"
    assert write_output(tmp_path / "report.xml", "<ok/>").read_text() == "<ok/>"
