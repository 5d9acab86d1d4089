"""The paper's figures as matplotlib plots, from a plan's own arrays.

- Figs. 1 and 2: the active and the passive joint in their state spaces (θ against θ̇): the
  κ = 1 swings (thin) and the time-scaled ones (thick), joined by the free rotation.
- Fig. 5: time histories of the positioning.
- Fig. 6: a strip of arm postures, seen from above.
- Fig. 7: the tracking error e_p against time, one line per controller.

Everything here reads a :class:`~nonholo.planfile.PlanFile` (what ``nonholo plan --out
FILE.npz`` stores), so ``nonholo plot FILE.npz`` needs no robot and no re-planning; the Fig. 4
map reads a :class:`~nonholo.maps.FeasibilityMap`. matplotlib is imported lazily (the ``plot``
extra).
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InputError
from .output import FIGURE_SUFFIXES, atomic_write_bytes, check_output_path
from .results import Phase

if TYPE_CHECKING:
    from .maps import FeasibilityMap
    from .planfile import PlanFile

PHASE_COLOURS = ("#d0e4f7", "#f7ecd0", "#d7f0d2")


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise InputError("plots need matplotlib: pip install 'nonholo[plot]'") from exc
    return plt


def _shade(ax: Any, arr: PlanFile) -> None:
    if arr.kind == "polished":
        ax.axvspan(0.0, float(arr.durations[0]), color=PHASE_COLOURS[0], lw=0,
                   label=Phase.MOTION.label)
        return
    t0 = 0.0
    for dur, colour, name in zip(arr.durations, PHASE_COLOURS, (Phase.SWING_A.label, Phase.FREE.label, Phase.SWING_B.label)):
        if dur > 0:
            ax.axvspan(t0, t0 + dur, color=colour, lw=0, label=name)
        t0 += dur


def figure_state_space(arr: PlanFile) -> Any:
    """Figs. 1 and 2: θ against θ̇ for the first active joint and for the passive joint. For
    a polished motion: the motion itself, over the exact plan's swings it polished (thin)."""
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    ka, kb = arr.kappa
    th_a = arr.active_a[0][:, 0], arr.active_b[0][:, 0]
    dth_a = arr.active_a[1][:, 0], arr.active_b[1][:, 0]
    active = [i for i in range(len(arr.joints)) if i != arr.passive][0]
    polished = arr.kind == "polished"
    wide = 0.8 if polished else 2.5
    for th, d, k, name in ((th_a[0], dth_a[0], ka, "A"), (th_a[1], dth_a[1], kb, "B")):
        ax1.plot(th, d, lw=0.8, color="grey", label=f"Swing {name}, κ = 1")
        ax1.plot(th, k * d, lw=wide, label=f"Swing {name}, κ = {k:.3f}"
                 + (" (exact plan)" if polished else ""))
    ax1.set(xlabel=f"θ {arr.joints[active]} (rad)", ylabel="θ̇ (rad/s)",
            title="Fig. 1: active joint")
    pa, pb = arr.table_a, arr.table_b
    ax2.plot(pa[0], pa[1], lw=0.8, color="grey", label="Swing A, κ = 1 (forward)")
    ax2.plot(pb[0], pb[1], lw=0.8, color="black", ls="--", label="Swing B, κ = 1 (backward)")
    ax2.plot(pa[0], ka * pa[1], lw=wide, label="Swing A, scaled")
    ax2.plot([pa[0, -1], pb[0, 0]], [ka * pa[1, -1], kb * pb[1, 0]], lw=wide,
             label="free rotation")
    ax2.plot(pb[0], kb * pb[1], lw=wide, label="Swing B, scaled")
    if polished:
        smp = arr.samples
        moving = smp.t <= float(arr.durations[0])
        ax1.plot(smp.q[moving, active], smp.dq[moving, active], lw=2.5, color="black",
                 label=Phase.MOTION.label)
        ax2.plot(smp.q[moving, arr.passive], smp.dq[moving, arr.passive], lw=2.5,
                 color="black", label=Phase.MOTION.label)
    ax2.set(xlabel=f"θ {arr.joints[arr.passive]} (rad)", ylabel="θ̇ (rad/s)",
            title="Fig. 2: passive joint")
    for ax in (ax1, ax2):
        ax.axhline(0, color="k", lw=0.5)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_time_histories(arr: PlanFile) -> Any:
    """Fig. 5: joint angles, rates and active torques against time, phases shaded."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for ax, data, label in ((axes[0], arr.samples.q, "θ (rad)"), (axes[1], arr.samples.dq, "θ̇ (rad/s)"),
                            (axes[2], arr.samples.tau, "τ (N m)")):
        _shade(ax, arr)
        for j, name in enumerate(arr.joints):
            if data is arr.samples.tau and j == arr.passive:
                continue
            ax.plot(arr.samples.t, data[:, j], label=name + (" (passive)" if j == arr.passive else ""))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=2)
    axes[0].set_title("Fig. 5: planned trajectory")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    return fig


def figure_postures(arr: PlanFile, count: int = 16) -> Any:
    """Fig. 6: arm postures seen from above (x–y), from start (light) to goal (dark)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    idx = np.unique(np.linspace(0, len(arr.samples.t) - 1, count).round().astype(int))
    cmap = plt.get_cmap("viridis")
    for n, k in enumerate(idx):
        pts = arr.points[k]
        ax.plot(pts[:, 0], pts[:, 1], "-o", ms=3, lw=1.5, color=cmap(n / max(len(idx) - 1, 1)))
    tip = arr.points[:, -1]
    ax.plot(tip[:, 0], tip[:, 1], color="red", lw=0.8, label="passive link tip")
    ax.set(aspect="equal", xlabel="x (m)", ylabel="y (m)",
           title="Fig. 6: motion of the manipulator (top view)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_tracking_error(curves: dict[str, tuple[np.ndarray, np.ndarray]],
                          marks: list[tuple[float, str]] | tuple[()] = (),
                          title: str = "Fig. 7: tracking error") -> Any:
    """Fig. 7: the passive joint's path error e_p against time, one line per controller
    (name -> (t, e_p); e_p is NaN off the swings), with instants ``marks`` (t in s, label:
    e.g. a landing controller's re-plans) drawn as labelled vertical lines."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    for (name, (t, e_p)), lw in zip(curves.items(), (1.0, 2.5, 1.5, 1.5, 1.5, 1.5)):
        ax.plot(t, e_p, lw=lw, label=name)
    ax.axhline(0, color="k", lw=0.5)
    merged: dict[float, list[str]] = {}
    for t, label in marks:  # several at one instant share a line
        merged.setdefault(round(float(t), 9), []).append(label)
    for t, labels in merged.items():
        label = ", ".join(dict.fromkeys(labels))
        ax.axvline(t, color="0.4", lw=0.8, ls="--")
        ax.annotate(label, (t, 1.0), xycoords=("data", "axes fraction"), rotation=90,
                    va="top", ha="right", fontsize=7, color="0.3")
    ax.set(xlabel="t (s)", ylabel="e_p (rad)", title=title)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_map(fmap: FeasibilityMap, bound: float = 10.0) -> Any:
    """The paper's Fig. 4: the interval (s) at each goal, '+' above ``bound``, '-' for none,
    'x' where no motion keeps the clearance (collides)."""
    plt = _pyplot()
    totals = fmap.totals()
    outcomes = fmap.outcomes()
    v0, v1 = fmap.values
    present = np.zeros_like(totals, dtype=bool)  # the start is no goal: its cell stays blank
    i0, i1 = (fmap.joint_names.index(a) for a in fmap.axes)
    for g in fmap.goals:
        present[int(np.argmin(np.abs(v0 - g[i0]))), int(np.argmin(np.abs(v1 - g[i1])))] = True
    fig, ax = plt.subplots(figsize=(1.0 + 0.42 * len(v0), 1.0 + 0.3 * len(v1)))
    shown = np.where(totals <= bound, totals, np.nan)
    mesh = ax.imshow(shown.T, origin="lower", aspect="auto", cmap="viridis_r",
                     extent=(v0[0] - 0.5 * _step(v0), v0[-1] + 0.5 * _step(v0),
                             v1[0] - 0.5 * _step(v1), v1[-1] + 0.5 * _step(v1)))
    for i, a in enumerate(v0):
        for j, b in enumerate(v1):
            t = totals[i, j]
            if not present[i, j]:
                txt = "start"
            else:
                txt = ("x" if outcomes[i, j] == "collides" else "-" if np.isnan(t)
                       else "+" if t > bound else f"{t:.1f}")
            ax.text(a, b, txt, ha="center", va="center", fontsize=6)
    fig.colorbar(mesh, ax=ax, label="positioning interval (s)")
    ax.set(xlabel=f"θ {fmap.axes[0]} (rad)", ylabel=f"θ {fmap.axes[1]} (rad)",
           title=f"Fig. 4: positioning intervals ('+' > {bound:g} s, '-' no plan"
                 + (", 'x' collides)" if (outcomes == "collides").any() else ")"))
    fig.tight_layout()
    return fig


def _step(v: np.ndarray) -> float:
    return float(v[1] - v[0]) if len(v) > 1 else 1.0


FIGURES = {"state": figure_state_space, "time": figure_time_histories,
           "postures": figure_postures}


def save(fig: Any, path: str | Path) -> Path:
    """Save a figure as PNG or SVG (by extension), whole or not at all."""
    path = check_output_path(path, FIGURE_SUFFIXES, "figure file")
    fmt = path.suffix.lower().lstrip(".")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110)
    atomic_write_bytes(path, buf.getvalue())
    _pyplot().close(fig)
    return path
