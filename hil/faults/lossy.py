"""Waiting for a reply that a faulty link may have lost, in lockstep (proposed for hil/session.py).

The session's own lockstep wait raises LinkTimeout when the reply to a frame never comes,
which is right on a clean link but ends every session with drop/corrupt/stall faults. This
wait keeps the plant on its fixed schedule instead, as a board in real time does:

- the reply to frame ``seq`` counts if it arrives before the next control instant t_k + dt;
- a HIL_ACTUATOR with status LINK_LOSS arriving meanwhile is the reply (the board's motors
  are at zero, so the plant gets zero torques);
- otherwise the reply is lost: (None, None), the session holds the last torques;
- LinkTimeout only when nothing at all has come from the firmware for ``timeout_s``.
"""

from __future__ import annotations

from hil.errors import LinkTimeout
from hil.session import STATUS_LINK_LOSS, Session


def _take_link_loss(session):
    for i, (t_ns, msg) in enumerate(session._pending):
        if msg.get_type() == "HIL_ACTUATOR" and msg.status & STATUS_LINK_LOSS:
            del session._pending[: i + 1]
            return t_ns, msg
    return None


def _check_silence(session, now: int) -> None:
    heard = session.decoder.counters.bytes
    mark = session.__dict__.get("_lossy_heard")
    if mark is None or mark[0] != heard:
        session.__dict__["_lossy_heard"] = (heard, now)
        return
    if now - mark[1] >= int(session.cfg.timeout_s * 1e9):
        raise LinkTimeout(f"nothing from the firmware for {session.cfg.timeout_s:g} s of emulated time "
                          f"on {session.cfg.target}", session._silence_hint())


def await_actuator_lossy(session, seq: int, t_k: int, dt_ns: int):
    """Lockstep: (arrival ns, HIL_ACTUATOR) answering ``seq`` or reporting LINK_LOSS, or (None, None) if lost."""
    horizon = t_k + dt_ns
    while True:
        hit = session._take_actuator(seq)
        if hit is not None:
            return hit
        loss = _take_link_loss(session)
        if loss is not None:
            session._log(3, f"firmware reports link loss at frame seq {loss[1].frame_seq}: zero torques")
            return loss
        now = session._link_now()
        _check_silence(session, now)
        if now >= horizon:
            return None, None
        session._ingest(session.link.advance_to(horizon))


class LossTolerantSession(Session):
    """A Session whose lockstep wait tolerates lost replies (await_actuator_lossy) when faults are on.

    Stop-gap until hil/session.py takes the same rule; identical to Session without faults.
    """

    def _await_actuator(self, seq, t_k, dt_ns, realtime):
        if self.link.lockstep and self.faults is not None:
            return await_actuator_lossy(self, seq, t_k, dt_ns)
        return super()._await_actuator(seq, t_k, dt_ns, realtime)
