"""HostProcessLink: start-up errors, and a round trip through a real process serving a real pty.

The stand-in host program (written to tmp_path) behaves like the firmware's host build's
start-up: prints ``PTY <path>`` and echoes on that pty. Once the real host build exists,
the last test runs it as well.
"""

from __future__ import annotations

import sys
import textwrap

import pytest

from hil.link import HostProcessError, HostProcessLink, open_link
from hil.paths import HOST_BINARY

STAND_IN = textwrap.dedent("""\
    #!{python}
    import os, sys, tty, signal
    if "--say" in sys.argv:
        print(sys.argv[sys.argv.index("--say") + 1], flush=True); sys.exit(0)
    if "--die" in sys.argv:
        print("cannot bind the pty: out of ptys", file=sys.stderr); sys.exit(5)
    if "--silent" in sys.argv:
        signal.pause()
    master, slave = os.openpty()
    tty.setraw(slave)
    print("PTY " + os.ttyname(slave), flush=True)
    print("clock=" + sys.argv[sys.argv.index("--clock") + 1], flush=True)
    while True:
        data = os.read(master, 256)
        if data == b"quit":
            sys.exit(0)
        os.write(master, data[::-1])
    """)


@pytest.fixture
def stand_in(tmp_path):
    path = tmp_path / "fake_host"
    path.write_text(STAND_IN.format(python=sys.executable))
    path.chmod(0o755)
    return path


def read_all(link, n):
    got = b""
    for _ in range(100):
        got += b"".join(c.data for c in link.poll(0.02))
        if len(got) >= n:
            break
    return got


def test_round_trip_and_close_terminates(stand_in):
    link = HostProcessLink(stand_in, clock="frame")
    assert link.kind == "host" and not link.lockstep
    assert link.pty_path.startswith("/dev/pts/")
    link.write(b"abc")
    assert read_all(link, 3) == b"cba"
    proc = link.process
    link.close()
    assert proc.poll() is not None


def test_reset_restarts_the_process(stand_in):
    with HostProcessLink(stand_in) as link:
        first_pid, first_pty = link.process.pid, link.pty_path
        link.reset()
        assert link.process.pid != first_pid and link.process.poll() is None
        link.write(b"xy")
        assert read_all(link, 2) == b"yx"
        assert first_pty  # (a new pty may reuse the number; the process is new)


def test_process_exit_is_reported(stand_in):
    with HostProcessLink(stand_in) as link:
        link.write(b"quit")
        with pytest.raises(HostProcessError, match="exited with code 0"):
            for _ in range(100):
                link.poll(0.02)


def test_missing_binary(tmp_path):
    with pytest.raises(HostProcessError, match="does not exist.*make"):
        HostProcessLink(tmp_path / "mecanum_hil_host")


def test_wrong_first_line(stand_in):
    with pytest.raises(HostProcessError, match="said 'hello world' instead of 'PTY <path>'"):
        HostProcessLink(stand_in, extra_args=("--say", "hello world"))


def test_exit_before_pty_shows_stderr(stand_in):
    with pytest.raises(HostProcessError, match="exited with code 5.*out of ptys"):
        HostProcessLink(stand_in, extra_args=("--die",))


def test_silent_binary_times_out(stand_in):
    with pytest.raises(HostProcessError, match="did not print 'PTY <path>' within 0.3 s"):
        HostProcessLink(stand_in, start_timeout_s=0.3, extra_args=("--silent",))


def test_open_link_host(stand_in):
    with open_link("host", host_binary=stand_in, clock="monotonic", elf="ignored.elf") as link:
        assert isinstance(link, HostProcessLink) and link.clock == "monotonic"


@pytest.mark.parametrize("clock", ["frame", "monotonic"])
def test_real_host_build_answers_a_heartbeat_and_restarts(clock, host_binary):   # not built: fails (conftest)
    from hil.protocol import FrameDecoder, FrameEncoder

    encoder, decoder = FrameEncoder(), FrameDecoder()
    with HostProcessLink(HOST_BINARY, clock=clock) as link:
        for _ in range(2):  # before and after reset()
            link.write(encoder.heartbeat()[1])
            seen = []
            for _ in range(100):
                seen += [m.get_type() for c in link.poll(0.02) for m in decoder.feed(c.data)]
                if "HIL_FIRMWARE_INFO" in seen:
                    break
            assert "HIL_FIRMWARE_INFO" in seen
            link.reset()
            decoder.resync()
