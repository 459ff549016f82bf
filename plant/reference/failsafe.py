"""Stage 5, failsafe: link-loss state logic (PIPELINE.md stage 5); the reference models no motor outputs."""
from __future__ import annotations

from dataclasses import dataclass, replace

from ..params import ControllerParams


@dataclass(frozen=True)
class FailsafeState:
    """Control periods since the last valid frame, whether in link loss, episodes counted."""

    periods_without_frame: int = 0
    in_loss: bool = False
    link_losses: int = 0


def on_period_without_frame(state: FailsafeState, params: ControllerParams) -> FailsafeState:
    """One control period of board time passed with no valid frame; enters loss at LINK_LOSS_N."""
    n = state.periods_without_frame + 1
    if not state.in_loss and n >= params.LINK_LOSS_N:
        return FailsafeState(n, True, state.link_losses + 1)
    return replace(state, periods_without_frame=n)


def on_frame(state: FailsafeState) -> tuple[FailsafeState, bool]:
    """A valid frame arrived: leave loss; the bool says the estimator must re-baseline its encoders."""
    if state.periods_without_frame == 0 and not state.in_loss:
        return state, False
    return FailsafeState(0, False, state.link_losses), state.in_loss
