"""The paper's figure set (path, x/y/theta vs time, errors, torques, Lambda_hat) as PNG, H2 and AH2 overlaid."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .sim import SimResult  # noqa: E402

STYLES = {"H2": dict(color="tab:red", lw=1.0), "AH2": dict(color="tab:blue", lw=1.0)}


def _style(label: str) -> dict:
    return STYLES.get(label, dict(lw=1.0))


FIGURES = ("path.png", "pose.png", "errors.png", "torques.png", "lambda.png")   # what plot_comparison writes


def _save(fig, path: Path, write=None) -> Path:
    """Lay out, write and close one figure; ``write(path, png_bytes)`` if given (the rig's output rule), else
    matplotlib's own savefig."""
    fig.tight_layout()
    if write is None:
        fig.savefig(path, dpi=80)
    else:
        import io

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=80)
        write(path, buf.getvalue())
    plt.close(fig)
    return path


def _decimate(r: SimResult, n: int = 4000) -> slice:
    return slice(None, None, max(1, len(r.t) // n))


def plot_comparison(results: dict[str, SimResult], out_dir: Path, write=None) -> list[Path]:
    """Write path.png, pose.png, errors.png, torques.png, lambda.png into out_dir; return their paths.
    ``write(path, png_bytes)``: how each file is written (default: matplotlib's savefig)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    first = next(iter(results.values()))
    name = first.config.scenario
    paths = []

    fig, ax = plt.subplots(figsize=(7, 4))
    d = _decimate(first)
    ax.plot(first.ref_pose[d, 0], first.ref_pose[d, 1], "k--", lw=1.0, label="DT")
    for lab, r in results.items():
        d = _decimate(r)
        ax.plot(r.pose[d, 0], r.pose[d, 1], label=lab, **_style(lab))
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)"), ax.set_title(f"{name}: path"), ax.axis("equal"), ax.legend()
    paths.append(_save(fig, out_dir / "path.png", write))

    fig, axs = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for i, lab_y in enumerate(("x (m)", "y (m)", "theta (deg)")):
        k = 180 / np.pi if i == 2 else 1.0
        d = _decimate(first)
        axs[i].plot(first.t[d], first.ref_pose[d, i] * k, "k--", lw=1.0, label="DT")
        for lab, r in results.items():
            d = _decimate(r)
            axs[i].plot(r.t[d], r.pose[d, i] * k, label=lab, **_style(lab))
        axs[i].set_ylabel(lab_y)
    axs[0].legend(), axs[-1].set_xlabel("t (s)"), axs[0].set_title(f"{name}: pose")
    paths.append(_save(fig, out_dir / "pose.png", write))

    fig, axs = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for i, lab_y in enumerate(("x error (mm)", "y error (mm)", "theta error (deg)")):
        k = 180 / np.pi if i == 2 else 1000.0
        for lab, r in results.items():
            d = _decimate(r)
            axs[i].plot(r.t[d], r.errors[d, i] * k, label=lab, **_style(lab))
        axs[i].set_ylabel(lab_y)
    axs[0].legend(), axs[-1].set_xlabel("t (s)"), axs[0].set_title(f"{name}: tracking errors")
    paths.append(_save(fig, out_dir / "errors.png", write))

    fig, axs = plt.subplots(4, 1, figsize=(7, 7), sharex=True)
    for i, wheel in enumerate(("FL", "FR", "RL", "RR")):
        for lab, r in results.items():
            d = _decimate(r)
            axs[i].plot(r.t[d], r.torques[d, i], label=lab, **_style(lab))
        axs[i].set_ylabel(f"T {wheel} (N.m)")
    axs[0].legend(), axs[-1].set_xlabel("t (s)"), axs[0].set_title(f"{name}: wheel torques")
    paths.append(_save(fig, out_dir / "torques.png", write))

    fig, axs = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    for i, lab_y in enumerate(("m_p (kg)", "m_p l (kg m)", "I_p + 2 m_p l^2 (kg m^2)")):
        d = _decimate(first)
        axs[i].plot(first.t[d], first.true_lambda[d, i], "k--", lw=1.0, label="true")
        for lab, r in results.items():
            d = _decimate(r)
            axs[i].plot(r.t[d], r.lambda_hat[d, i], label=lab, **_style(lab))
        axs[i].set_ylabel(lab_y)
    axs[0].legend(), axs[-1].set_xlabel("t (s)"), axs[0].set_title(f"{name}: Lambda_hat")
    paths.append(_save(fig, out_dir / "lambda.png", write))
    return paths
