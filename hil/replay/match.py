"""Whether a replay's firmware answered as the source's did: its HIL_ACTUATOR replies against the
recording's, in order (frame_seq and torques bit for bit), for ``hil replay``'s match report."""

from __future__ import annotations

from dataclasses import asdict, dataclass

ACTUATOR_TOPIC = "/mavlink/rx/HIL_ACTUATOR"


@dataclass(frozen=True)
class Match:
    """The replies compared (the shorter run's count), how many are identical, what only one side has."""

    compared: int
    identical: int
    source_only: int
    replay_only: int
    max_torque_diff: float | None
    first_difference: str
    cut: bool = False            # the replay stopped early on purpose (--until): replies only the source has are fine

    @property
    def matched(self) -> bool:
        return (self.compared > 0 and self.identical == self.compared and self.replay_only == 0
                and (self.cut or self.source_only == 0))

    def to_json(self) -> dict:
        return {**asdict(self), "matched": self.matched}

    def sentence(self) -> str:
        """One line for the terminal."""
        if self.compared == 0:
            return "not compared: no HIL_ACTUATOR on one side"
        head = (f"matched the source: {self.identical} of {self.compared} HIL_ACTUATOR replies identical "
                f"(frame_seq and torques bit for bit)" if self.matched else
                f"differs from the source: {self.identical} of {self.compared} HIL_ACTUATOR replies identical, "
                f"largest torque difference {self.max_torque_diff:.3g} N.m; first: {self.first_difference}")
        tail = []
        if self.source_only:
            tail.append(f"{self.source_only} more in the source" + (" (cut by --until)" if self.cut else
                                                                     " (the replay's firmware stopped answering)"))
        if self.replay_only:
            tail.append(f"{self.replay_only} more in the replay")
        return head + ("; " + ", ".join(tail) if tail else "")


def source_replies(recording, link_loss: int) -> list[tuple[int, tuple[float, ...]]]:
    """(frame_seq, torques) of the recording's HIL_ACTUATOR replies, in order (LINK_LOSS ones left out)."""
    if ACTUATOR_TOPIC not in recording.channels:
        return []
    return [(int(m["frame_seq"]), tuple(float(t) for t in m["torque"]))
            for _, _, _, m in recording.iter_messages([ACTUATOR_TOPIC]) if not int(m["status"]) & link_loss]


def compare(source: list, replayed: list, cut: bool = False) -> Match:
    """Reply k of the replay against reply k of the source; ``cut``: the replay was cut short (--until)."""
    n = min(len(source), len(replayed))
    identical, worst, first = 0, 0.0, ""
    for k in range(n):
        (seq_a, tq_a), (seq_b, tq_b) = source[k], replayed[k]
        if seq_a == seq_b and tq_a == tq_b:
            identical += 1
            continue
        worst = max([worst, *(abs(a - b) for a, b in zip(tq_a, tq_b))])
        if not first:
            first = (f"reply {k} (frame_seq {seq_a} vs {seq_b}): torque "
                     f"{[round(t, 6) for t in tq_a]} vs {[round(t, 6) for t in tq_b]}")
    return Match(n, identical, max(0, len(source) - n), max(0, len(replayed) - n),
                 worst if n else None, first, cut)
