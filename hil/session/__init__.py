"""A HIL session: the plant on this side of a link, the firmware on the other.

One part per job; this package may import hil's lower layers (link, faults, record,
protocol, replay's reference, summary) and plant, and nothing above it (no cmd_*):

- ``config``: SessionConfig, its defaults and validation (``checks``), and ``verdict``:
  when a session passes (the criteria and the one place they are judged);
- ``port``: the rig's end of the link (send, decode, wait for a message; reset detection);
- ``handshake``: who is at the other end, the parameters, HIL_RESET;
- ``loop``: the control loop that advances plant and link together;
- ``tap``: the one recording point (raw and decoded bytes of each direction, after the
  tx faults), which feeds ``twin``, the live float64 reference, the decoded frames;
- ``result``: what a session measured; ``metadata``: what its recording says about it;
- ``runner``: Session, which opens the link stack and the recorder, runs, and closes.

Every wait uses ``hil.timeout.Timeout``.

May import: hil.replay, hil.live, hil.faults, hil.record, hil.link and hil's base modules, and plant; never
check, campaign, bench or cli.
"""

from .config import (CONTROLLERS, DEFAULT_ELF, DEFAULT_HOST, REPO_ROOT, SCENARIOS, STATUS_LINK_LOSS, VARIATIONS,
                     SessionConfig)
from .metadata import file_sha256, git_revision, portable_path
from .result import SessionResult, StepRecord
from .runner import Session
from .verdict import Criterion, Verdict, VerdictCriteria, judge

__all__ = ["Session", "SessionConfig", "SessionResult", "StepRecord", "VerdictCriteria", "Verdict", "Criterion",
           "judge", "CONTROLLERS", "SCENARIOS", "VARIATIONS", "STATUS_LINK_LOSS", "DEFAULT_ELF", "DEFAULT_HOST",
           "REPO_ROOT", "git_revision", "file_sha256", "portable_path"]
