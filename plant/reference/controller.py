"""Stage 2, controller: H2 / AH2 generalized force tau_bar and the adaptation law (PIPELINE.md stage 2)."""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

from ..params import ControllerParams
from ..sensors import wrap_pi


class ControlOutput(NamedTuple):
    """tau_bar (generalized force), s (sliding variable), Omega (3x3 rows) and the updated Lambda_hat."""

    tau_bar: tuple
    s: tuple
    omega: tuple
    lambda_hat: tuple


def regressor(p: Sequence[float], v: Sequence[float], v_ref: Sequence[float], a_ref: Sequence[float]) -> tuple:
    """Omega(p, v, v_ref, a_ref) as a tuple of 3 rows (PIPELINE.md)."""
    sn, cs = math.sin(p[2]), math.cos(p[2])
    w, a = v[2], a_ref
    return ((a[0], -(sn + cs) * a[2] - w * (cs - sn) * v_ref[2], 0.0),
            (a[1], (cs - sn) * a[2] - w * (sn + cs) * v_ref[2], 0.0),
            (0.0, -(sn + cs) * a[0] + (cs - sn) * a[1], a[2]))


def errors(p, v, pr, vr, ar, k: float):
    """pe (heading wrapped), ve, s = ve + k pe, v_ref = vr - k pe, a_ref = ar - k ve."""
    pe = (p[0] - pr[0], p[1] - pr[1], wrap_pi(p[2] - pr[2]))
    ve = (v[0] - vr[0], v[1] - vr[1], v[2] - vr[2])
    s = (ve[0] + k * pe[0], ve[1] + k * pe[1], ve[2] + k * pe[2])
    v_ref = (vr[0] - k * pe[0], vr[1] - k * pe[1], vr[2] - k * pe[2])
    a_ref = (ar[0] - k * ve[0], ar[1] - k * ve[1], ar[2] - k * ve[2])
    return pe, ve, s, v_ref, a_ref


def tau_bar(p, v, pr, vr, ar, lambda_hat: Sequence[float], params: ControllerParams) -> ControlOutput:
    """tau_bar = G0 a_ref + Omega Lambda_hat - s / beta^2, then (AH2) Lambda_hat += dt (-Gamma^-1 Omega^T s)."""
    _, _, s, v_ref, a_ref = errors(p, v, pr, vr, ar, params.PD_RATIO)
    om = regressor(p, v, v_ref, a_ref)
    m0, j0 = params.M0, params.J0
    kb = 1.0 / params.BETA ** 2
    l0, l1, l2 = lambda_hat
    o0, o1, o2 = om
    tb = (m0 * a_ref[0] + o0[0] * l0 + o0[1] * l1 - kb * s[0],
          m0 * a_ref[1] + o1[0] * l0 + o1[1] * l1 - kb * s[1],
          j0 * a_ref[2] + o2[1] * l1 + o2[2] * l2 - kb * s[2])
    if params.CTRL_MODE == 1:
        dt = 1.0 / params.CTRL_RATE
        lam = (l0 - dt * (o0[0] * s[0] + o1[0] * s[1]) / params.GAMMA_1,
               l1 - dt * (o0[1] * s[0] + o1[1] * s[1] + o2[1] * s[2]) / params.GAMMA_2,
               l2 - dt * (o2[2] * s[2]) / params.GAMMA_3)
    else:
        lam = params.lam0
    return ControlOutput(tb, s, om, lam)
