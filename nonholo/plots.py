"""The paper's figures as matplotlib plots, from a plan's own arrays.

- Figs. 1 and 2: the active and the passive joint in their state spaces (θ against θ̇): the
  κ = 1 swings (thin) and the time-scaled ones (thick), joined by the free rotation.
- Fig. 5: time histories of the positioning.
- Fig. 6: a strip of arm postures, seen from above.
- Fig. 7: the tracking error e_p against time, one line per controller.

Everything here reads a :class:`PlanArrays` (what ``nonholo plan --out FILE.npz`` stores), so
``nonholo plot FILE.npz`` needs no robot and no re-planning. matplotlib is imported lazily
(the ``plot`` extra).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import InputError

if TYPE_CHECKING:
    from .planner import Plan

PHASE_COLOURS = ("#d0e4f7", "#f7ecd0", "#d7f0d2")
PHASE_NAMES = ("Swing A", "free rotation", "Swing B")


@dataclass(frozen=True)
class PlanArrays:
    """A plan as plain arrays (SI units, rad): samples, s-tables and the scalars of Sec. 3.2."""

    joints: list[str]
    passive: int
    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    phase: np.ndarray
    s: np.ndarray  # nodes of Swing A's s-table (and of Swing B's, unless ``s_b`` says)
    table_a: np.ndarray  # (2, m): θ_p(s), dθ_p/ds of Swing A (κ = 1)
    table_b: np.ndarray  # (2, m): the same for Swing B, shifted by 2π·turns
    active_a: np.ndarray  # (2, m, n-1): θ_a(s), dθ_a/ds of Swing A
    active_b: np.ndarray
    kappa: np.ndarray  # (κ_A, κ_B)
    durations: np.ndarray  # (swing A, free, swing B)
    points: np.ndarray  # (m, k, 3): positions of the joints and the passive link's tip
    #: Nodes of Swing B's s-table: profiles with kinks put theirs elsewhere (older files: ``s``).
    s_b: np.ndarray | None = None

    @classmethod
    def from_plan(cls, plan: Plan, rate: float = 1000.0) -> PlanArrays:
        r = plan.robot
        smp = plan.sample_rate(rate)
        shift = 2 * np.pi * plan.turns
        act = []
        for sw, s in ((plan.swing_a, plan.path_a.s), (plan.swing_b, plan.path_b.s)):
            f, df = sw.profile.f(s), sw.profile.df(s)
            act.append(np.stack([sw.start + np.outer(f, sw.delta), np.outer(df, sw.delta)]))
        d = plan.durations
        return cls(
            joints=list(r.joint_names), passive=r.p, t=smp.t, q=smp.q, dq=smp.dq, ddq=smp.ddq,
            tau=smp.tau, phase=smp.phase, s=plan.path_a.s, s_b=plan.path_b.s,
            table_a=np.stack([plan.path_a.theta[0], plan.path_a.dtheta[0]]),
            table_b=np.stack([plan.path_b.theta[0] + shift, plan.path_b.dtheta[0]]),
            active_a=act[0], active_b=act[1],
            kappa=np.array([plan.kappa_a, plan.kappa_b]),
            durations=np.array([d.swing_a, d.free, d.swing_b]),
            points=chain_points(plan, smp.q),
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """Everything but ``joints``, for ``np.savez``."""
        return {k: np.asarray(v) for k, v in self.__dict__.items()
                if k != "joints" and v is not None}

    @classmethod
    def load(cls, path: str | Path) -> PlanArrays:
        """Read a plan written by ``nonholo plan --out FILE.npz``."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f"plan file not found: {path}")
        try:
            with np.load(path) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:
            raise InputError(f"{path} is not a plan file written by 'nonholo plan --out "
                             f"FILE.npz' ({exc})") from exc
        fields = [f for f in cls.__dataclass_fields__ if f != "joints"]
        data.setdefault("s_b", data.get("s"))  # written before Swing B had its own nodes
        missing = [f for f in fields if f not in data]
        if missing:
            raise InputError(f"{path} lacks {', '.join(missing)}: write it with "
                             "'nonholo plan --out FILE.npz'")
        return cls(joints=[str(j) for j in data["joints"]],
                   **{f: (int(data[f]) if f == "passive" else data[f]) for f in fields})


def chain_points(plan: Plan, q: np.ndarray) -> np.ndarray:
    """World positions (m) of every joint and of the passive link's tip, per sample.

    The tip is the passive joint's origin plus twice the vector to the centre of mass of the
    links it carries (the far end of a uniform link such as planar_2r's).
    """
    import pinocchio as pin

    r = plan.robot
    model, data = r.model, r.model.createData()
    pj = r.p + 1  # Pinocchio joint index of the passive joint
    subtree = [j for j in range(pj, model.njoints) if pj in model.supports[j]]
    out = np.empty((q.shape[0], model.njoints + 1, 3))
    for k in range(q.shape[0]):
        pin.forwardKinematics(model, data, r.configuration(q[k]))
        for j in range(model.njoints):
            out[k, j] = data.oMi[j].translation
        masses = np.array([model.inertias[j].mass for j in subtree])
        coms = np.array([data.oMi[j].act(model.inertias[j].lever) for j in subtree])
        com = masses @ coms / max(masses.sum(), 1e-12)
        out[k, -1] = out[k, pj] + 2.0 * (com - out[k, pj])
    return out


def _pyplot() -> Any:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise InputError("plots need matplotlib: pip install 'nonholo[plot]'") from exc
    return plt


def _shade(ax: Any, arr: PlanArrays) -> None:
    t0 = 0.0
    for dur, colour, name in zip(arr.durations, PHASE_COLOURS, PHASE_NAMES):
        if dur > 0:
            ax.axvspan(t0, t0 + dur, color=colour, lw=0, label=name)
        t0 += dur


def figure_state_space(arr: PlanArrays) -> Any:
    """Figs. 1 and 2: θ against θ̇ for the first active joint and for the passive joint."""
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    ka, kb = arr.kappa
    th_a = arr.active_a[0][:, 0], arr.active_b[0][:, 0]
    dth_a = arr.active_a[1][:, 0], arr.active_b[1][:, 0]
    active = [i for i in range(len(arr.joints)) if i != arr.passive][0]
    for th, d, k, name in ((th_a[0], dth_a[0], ka, "A"), (th_a[1], dth_a[1], kb, "B")):
        ax1.plot(th, d, lw=0.8, color="grey", label=f"Swing {name}, κ = 1")
        ax1.plot(th, k * d, lw=2.5, label=f"Swing {name}, κ = {k:.3f}")
    ax1.set(xlabel=f"θ {arr.joints[active]} (rad)", ylabel="θ̇ (rad/s)",
            title="Fig. 1: active joint")
    pa, pb = arr.table_a, arr.table_b
    ax2.plot(pa[0], pa[1], lw=0.8, color="grey", label="Swing A, κ = 1 (forward)")
    ax2.plot(pb[0], pb[1], lw=0.8, color="black", ls="--", label="Swing B, κ = 1 (backward)")
    ax2.plot(pa[0], ka * pa[1], lw=2.5, label="Swing A, scaled")
    ax2.plot([pa[0, -1], pb[0, 0]], [ka * pa[1, -1], kb * pb[1, 0]], lw=2.5,
             label="free rotation")
    ax2.plot(pb[0], kb * pb[1], lw=2.5, label="Swing B, scaled")
    ax2.set(xlabel=f"θ {arr.joints[arr.passive]} (rad)", ylabel="θ̇ (rad/s)",
            title="Fig. 2: passive joint")
    for ax in (ax1, ax2):
        ax.axhline(0, color="k", lw=0.5)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def figure_time_histories(arr: PlanArrays) -> Any:
    """Fig. 5: joint angles, rates and active torques against time, phases shaded."""
    plt = _pyplot()
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    for ax, data, label in ((axes[0], arr.q, "θ (rad)"), (axes[1], arr.dq, "θ̇ (rad/s)"),
                            (axes[2], arr.tau, "τ (N m)")):
        _shade(ax, arr)
        for j, name in enumerate(arr.joints):
            if data is arr.tau and j == arr.passive:
                continue
            ax.plot(arr.t, data[:, j], label=name + (" (passive)" if j == arr.passive else ""))
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, ncol=2)
    axes[0].set_title("Fig. 5: planned trajectory")
    axes[-1].set_xlabel("t (s)")
    fig.tight_layout()
    return fig


def figure_postures(arr: PlanArrays, count: int = 16) -> Any:
    """Fig. 6: arm postures seen from above (x–y), from start (light) to goal (dark)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    idx = np.unique(np.linspace(0, len(arr.t) - 1, count).round().astype(int))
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


def figure_tracking_error(curves: dict[str, tuple[np.ndarray, np.ndarray]]) -> Any:
    """Fig. 7: the passive joint's path error e_p against time, one line per controller
    (name -> (t, e_p); e_p is NaN off the swings)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    for (name, (t, e_p)), lw in zip(curves.items(), (1.0, 2.5, 1.5, 1.5, 1.5, 1.5)):
        ax.plot(t, e_p, lw=lw, label=name)
    ax.axhline(0, color="k", lw=0.5)
    ax.set(xlabel="t (s)", ylabel="e_p (rad)", title="Fig. 7: tracking error")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


FIGURES = {"state": figure_state_space, "time": figure_time_histories,
           "postures": figure_postures}


def save(fig: Any, path: str | Path) -> Path:
    """Save a figure as PNG or SVG (by extension), whole or not at all."""
    import io

    from .output import atomic_write_bytes

    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg"):
        raise InputError(f"figure file {path}: the name must end in .png or .svg")
    if not (path.parent if str(path.parent) else Path(".")).is_dir():
        raise InputError(f"figure file {path}: folder {path.parent} does not exist")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=110)
    atomic_write_bytes(path, buf.getvalue())
    _pyplot().close(fig)
    return path
