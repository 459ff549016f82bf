"""Bad files: FIFOs and devices, another tool's MCAP, a flipped bit, a full disk, a closed pipe.

Every case runs the real command line in a subprocess under a timeout (a FIFO used to hang every
command): exit 2 and one line naming the problem, or, for a closed stdout, a quiet exit.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from mcap.writer import Writer

from conftest import ROOT
from hil.record import open_recording, recover
from hil.record.errors import RecordingError
from helpers.sample import write_sample

PY = sys.executable
TIMEOUT = 60
GOLDEN = ROOT / "recordings" / "golden" / "rect-h2.mcap"


def hil(*args, timeout=TIMEOUT, **kw):
    return subprocess.run([PY, "-m", "hil", *map(str, args)], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, **kw)


def one_line(done, *words, code=2):
    lines = done.stderr.strip().splitlines()
    assert done.returncode == code, done.stderr
    assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def d(tmp_path_factory):
    folder = tmp_path_factory.mktemp("badfiles")
    os.mkfifo(folder / "fifo")
    shutil.copy(GOLDEN, folder / "good.mcap")
    return folder


FIFO_CASES = {
    "info": ["info", "{d}/fifo"],
    "check": ["check", "{d}/fifo"],
    "replay": ["replay", "{d}/fifo", "--target", "reference"],
    "plot": ["plot", "{d}/fifo", "--out", "{d}/figs"],
    "recover-src": ["recover", "{d}/fifo", "{d}/r.mcap"],
    "recover-dst": ["recover", "{d}/good.mcap", "{d}/fifo"],
    "run-record": ["run", "--profile", "paper", "--duration", "0.2", "--quiet", "--record", "{d}/fifo"],
    "run-firmware": ["run", "--profile", "paper", "--duration", "0.2", "--quiet", "--firmware", "{d}/fifo"],
    "run-host-binary": ["run", "--target", "host", "--quiet", "--host-binary", "{d}/fifo"],
    "run-signing-key": ["run", "--quiet", "--signing-key", "{d}/fifo"],
    "replay-out": ["replay", "{d}/good.mcap", "--target", "reference", "--out", "{d}/fifo"],
    "replay-firmware": ["replay", "{d}/good.mcap", "--firmware", "{d}/fifo"],
    "check-firmware": ["check", "{d}/good.mcap", "--firmware", "{d}/fifo"],
    "check-baseline": ["check", "{d}/good.mcap", "--baseline", "{d}/fifo"],
    "check-junit": ["check", "{d}/good.mcap", "--junit", "{d}/fifo"],
    "check-tolerances": ["check", "{d}/good.mcap", "--tolerances", "{d}/fifo"],
}


@pytest.fixture(scope="module")
def fifo_results(d):
    """All FIFO cases at once (each is a fresh interpreter; a hang shows as a timeout)."""
    def one(name):
        return name, hil(*[a.format(d=d) for a in FIFO_CASES[name]], timeout=30)

    with ThreadPoolExecutor(max_workers=4) as pool:
        return dict(pool.map(one, FIFO_CASES))


@pytest.mark.parametrize("name", FIFO_CASES)
def test_a_fifo_is_refused_never_waited_on(fifo_results, name):
    one_line(fifo_results[name], "fifo", "not a regular file")


def test_the_reader_refuses_a_fifo_without_opening_it(d):
    with pytest.raises(RecordingError, match="not a regular file"):
        open_recording(d / "fifo")          # open() of a FIFO would block until a writer comes


# -- another tool's MCAP with hil's topic names --------------------------------------------------

def _foreign(path: Path, topic: str, encoding: str, schema_name: str, payload: bytes) -> Path:
    with open(path, "wb") as f:
        w = Writer(f)
        w.start("", "another-tool 1.0")
        sid = w.register_schema(schema_name, "jsonschema", b'{"type": "object"}') if schema_name else 0
        cid = w.register_channel(topic, encoding, sid)
        for i in range(5):
            w.add_message(cid, i * 10_000_000, payload, i * 10_000_000)
        w.finish()
    return path


FOREIGN = {
    # name: (topic, encoding, schema, payload, words)
    "raw-as-json": ("/link/tx", "json", "bytes", b'{"data": [1, 2]}', ["/link/tx", "not written by hil"]),
    "mavlink-other-schema": ("/mavlink/rx/HIL_ACTUATOR", "json", "other.Actuator", b'{"torque": 1}',
                             ["/mavlink/rx/HIL_ACTUATOR", "not written by hil"]),
    "mavlink-wrong-fields": ("/mavlink/tx/HIL_SENSOR_FRAME", "json", "mecanum_hil.HIL_SENSOR_FRAME",
                             b'{"time_us": "soon"}', ["HIL_SENSOR_FRAME", "lacks the field"]),
    "truth-not-object": ("/plant/truth", "json", "hil.PlantTruth", b'[1, 2, 3]', ["/plant/truth", "not an object"]),
}


FOREIGN_RUNS = [(name, command) for name in FOREIGN for command in ("check", "plot", "replay")
                if command == "plot" or name in ("raw-as-json", "mavlink-other-schema")]


@pytest.mark.parametrize("case", FOREIGN_RUNS, ids=[f"{c}-{n}" for n, c in FOREIGN_RUNS])
def test_another_tools_mcap_with_hils_topic_names_is_named(tmp_path, capsys, case):
    from hil.cli import main     # the command line in this process: nothing here can block

    name, command = case
    topic, encoding, schema, payload, words = FOREIGN[name]
    path = _foreign(tmp_path / "other.mcap", topic, encoding, schema, payload)
    args = {"check": ["check", path], "plot": ["plot", path, "--out", tmp_path / "figs"],
            "replay": ["replay", path, "--target", "reference"]}[command]
    code = main([str(a) for a in args])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    for w in words:                          # hil check words its exit 2 itself ("could not check: ...")
        assert w in err, err


@pytest.mark.parametrize("name", FOREIGN)
def test_the_reader_names_another_tools_channel_or_payload(tmp_path, name):
    topic, encoding, schema, payload, words = FOREIGN[name]
    path = _foreign(tmp_path / "other.mcap", topic, encoding, schema, payload)
    with pytest.raises(RecordingError) as exc:
        list(open_recording(path).iter_messages())
    for w in words:
        assert w in str(exc.value), exc.value


def test_info_shows_a_foreign_channel_and_does_not_fail(tmp_path):
    path = _foreign(tmp_path / "other.mcap", "/link/tx", "json", "bytes", b"{}")
    done = hil("info", path)
    assert done.returncode == 0, done.stderr
    assert "foreign:   channel /link/tx has encoding 'json'" in done.stdout


# -- a flipped bit ----------------------------------------------------------------------------------

def _flip(src: Path, dst: Path, offset: int) -> Path:
    data = bytearray(src.read_bytes())
    data[offset] ^= 0x10
    dst.write_bytes(bytes(data))
    return dst


def test_a_bit_flipped_in_the_middle_is_damage_not_truncation_and_check_refuses(d, tmp_path):
    size = GOLDEN.stat().st_size
    bad = _flip(GOLDEN, tmp_path / "flipped.mcap", size // 2)
    done = hil("info", bad)
    assert done.returncode == 0, done.stderr
    assert "DAMAGED" in done.stdout and "TRUNCATED" not in done.stdout
    assert "damage:    chunk 1 at byte " in done.stdout and "is damaged" in done.stdout
    done = hil("check", bad)
    assert done.returncode == 2, done.stdout + done.stderr     # today: "truncated", then exit 0
    assert "is damaged: chunk 1 at byte" in done.stderr and "Traceback" not in done.stderr
    line = one_line(hil("replay", bad, "--target", "reference"), "is damaged: chunk 1 at byte")
    assert "hil recover" in line


def _chunk_offsets(data: bytes) -> list[int]:
    """Byte offsets of the chunk records of an MCAP file (record by record after the magic)."""
    offsets, pos = [], 8
    while pos < len(data) - 8:
        opcode, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], "little")
        if opcode == 0x06:
            offsets.append(pos)
        pos += 9 + length
    return offsets


def test_a_damaged_chunk_is_skipped_by_recover_and_named_with_its_times(tmp_path):
    src = tmp_path / "s.mcap"
    write_sample(src, steps=300, chunk_size=4096)     # many small chunks
    rec = open_recording(src)
    n = rec.message_count
    offsets = _chunk_offsets(src.read_bytes())
    assert len(offsets) > 5
    bad = _flip(src, tmp_path / "bad.mcap", offsets[2] + 100)
    with pytest.raises(RecordingError, match=rf"damaged: chunk 3 at byte {offsets[2]} .*log time"):
        open_recording(bad)
    lenient = open_recording(bad, strict=False)
    assert not lenient.truncated and lenient.corrupt and 0 < lenient.message_count < n
    report = recover(bad, tmp_path / "fixed.mcap")
    assert report.messages_kept == lenient.message_count and "chunk 3" in report.damage
    fixed = open_recording(tmp_path / "fixed.mcap")
    assert not fixed.corrupt and not fixed.truncated and fixed.message_count == lenient.message_count


def test_a_flip_outside_chunks_fails_the_data_crc_and_one_in_the_summary_its_crc(tmp_path):
    src = tmp_path / "s.mcap"
    write_sample(src, steps=50)
    data = src.read_bytes()
    meta_at = data.index(b"hil.session")       # the metadata record, outside any chunk
    bad = _flip(src, tmp_path / "meta.mcap", meta_at + 30)
    with pytest.raises(RecordingError, match="data section CRC mismatch"):
        open_recording(bad)
    summary_at = data.rindex(b"/plant/truth")  # the channel record repeated in the summary
    bad = _flip(src, tmp_path / "summary.mcap", summary_at + 2)
    with pytest.raises(RecordingError, match=r"summary section \(bytes \d+\.\.\d+\) is damaged"):
        open_recording(bad)


def test_a_flipped_length_is_damage_when_the_file_ends_with_its_magic(tmp_path):
    src = tmp_path / "s.mcap"
    write_sample(src, steps=50)
    data = bytearray(src.read_bytes())
    first = 8 + 9 + int.from_bytes(data[9:17], "little")     # the record after the header
    data[first + 8] ^= 0x40                                   # the top byte of its length
    (tmp_path / "len.mcap").write_bytes(bytes(data))
    with pytest.raises(RecordingError, match="not cut short"):
        open_recording(tmp_path / "len.mcap")
    cut = tmp_path / "cut.mcap"                               # a real cut stays a truncation
    cut.write_bytes(src.read_bytes()[: len(data) // 2])
    rec = open_recording(cut)
    assert rec.truncated and not rec.corrupt


# -- full disk and closed pipes -----------------------------------------------------------------

FSIZE_CHILD = """
import resource, signal, sys
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (int(sys.argv[1]), int(sys.argv[1])))
from hil.cli import main
sys.exit(main(sys.argv[2:]))
"""


def test_plot_on_a_full_disk_says_so_and_leaves_no_half_figure(tmp_path):
    out = tmp_path / "figs"
    done = subprocess.run([PY, "-c", FSIZE_CHILD, "20000", "plot", str(GOLDEN), "--out", str(out)], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    line = one_line(done, "writing figure", "File too large", "free disk space")
    assert "partial" not in line
    for png in out.iterdir():                         # the figures that fitted are whole; nothing else
        assert png.suffix == ".png" and ".partial" not in png.name
        assert png.read_bytes().endswith(b"IEND\xaeB`\x82")


def test_plot_into_a_device_is_refused(tmp_path):
    one_line(hil("plot", GOLDEN, "--out", "/dev/full"), "/dev/full", "not a regular file")


@pytest.mark.parametrize("args", [["info", GOLDEN], ["info", GOLDEN, "--json"], ["check", GOLDEN]])
def test_a_closed_stdout_ends_the_command_quietly(args):
    proc = subprocess.Popen([PY, "-m", "hil", *map(str, args)], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()                     # `| head -0`: the reader is gone before the first write
    _, err = proc.communicate(timeout=TIMEOUT)
    assert err == b"", err.decode()
    assert proc.returncode == 141           # what a shell shows for a program ended by SIGPIPE


def test_info_json_lists_damage(tmp_path):
    bad = _flip(GOLDEN, tmp_path / "flipped.mcap", GOLDEN.stat().st_size // 2)
    done = hil("info", bad, "--json")
    d = json.loads(done.stdout)
    assert done.returncode == 0 and d["damaged"] and d["damaged"][0].startswith("chunk 1 at byte ")
