"""The plan file (``nonholo plan --out FILE.npz``): a plan as plain arrays, with a version.

A file holds the plan's :class:`~nonholo.results.Samples` at a rate (t, q, dq, ddq, tau,
phase), its s-tables and scalars (Sec. 3.2: κ_A, κ_B, the durations) and the chain's points for
the top view, so that ``nonholo plot FILE.npz`` needs no robot and no re-planning.

Format 2 stores ``format``; files without it (format 1) still load. Format 3 adds ``kind``:
"exact", or "polished" for a polished motion (:mod:`nonholo.polish`), whose s-tables and κ
are those of the exact plan it polished. SI units, rad.
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError
from .output import atomic_write_bytes, check_output_path
from .results import Plan, Samples

#: The version this module writes; it reads this one and every earlier one.
FORMAT_VERSION = 3
_SAMPLES = ("t", "q", "dq", "ddq", "tau", "phase")
_TABLES = ("s", "s_b", "table_a", "table_b", "active_a", "active_b", "kappa", "durations",
           "points")


@dataclass(frozen=True)
class PlanFile:
    """A plan as plain arrays (SI units, rad).

    Attributes:
        joints: Joint names, model order; ``passive`` the passive joint's index.
        samples: The plan sampled at a rate (:meth:`~nonholo.results.Plan.sample_rate`).
        s, s_b: Nodes of Swing A's and Swing B's s-tables.
        table_a, table_b: (2, m) θ_p(s) and dθ_p/ds of each swing (κ = 1); Swing B's shifted
            by 2π·turns.
        active_a, active_b: (2, m, n-1) θ_a(s) and dθ_a/ds of each swing.
        kappa: (κ_A, κ_B), 1/s; durations: (swing A, free rotation, swing B), s.
        points: (m, k, 3) positions of the joints and the passive link's tip, m.
        kind: "exact" (two swings) or "polished" (the samples are a polished motion; the
            tables, κ and swings are the exact plan's it polished).
    """

    joints: list[str]
    passive: int
    samples: Samples
    s: np.ndarray
    s_b: np.ndarray
    table_a: np.ndarray
    table_b: np.ndarray
    active_a: np.ndarray
    active_b: np.ndarray
    kappa: np.ndarray
    durations: np.ndarray
    points: np.ndarray
    kind: str = "exact"

    @classmethod
    def from_plan(cls, plan: Plan, rate: float = 1000.0) -> PlanFile:
        r = plan.robot
        smp = plan.sample_rate(rate)
        # A polished motion's tables are the exact plan's it polished (its own turns).
        shift = 2 * np.pi * getattr(plan, "exact", plan).turns
        act = []
        for sw, s in ((plan.swing_a, plan.path_a.s), (plan.swing_b, plan.path_b.s)):
            f, df = sw.profile.f(s), sw.profile.df(s)
            act.append(np.stack([sw.start + np.outer(f, sw.delta), np.outer(df, sw.delta)]))
        d = plan.durations
        return cls(
            joints=list(r.joint_names), passive=r.p, samples=smp, s=plan.path_a.s,
            s_b=plan.path_b.s,
            table_a=np.stack([plan.path_a.theta[0], plan.path_a.dtheta[0]]),
            table_b=np.stack([plan.path_b.theta[0] + shift, plan.path_b.dtheta[0]]),
            active_a=act[0], active_b=act[1],
            kappa=np.array([plan.kappa_a, plan.kappa_b]),
            durations=np.array([d.swing_a, d.free, d.swing_b]),
            points=r.chain_points(smp.q),
            kind=plan.kind,
        )

    def arrays(self) -> dict[str, np.ndarray]:
        """The file's arrays (what ``np.savez`` writes), ``format`` included."""
        out = {k: np.asarray(getattr(self.samples, k)) for k in _SAMPLES}
        out.update({k: np.asarray(getattr(self, k)) for k in _TABLES})
        out["passive"] = np.asarray(self.passive)
        out["kind"] = np.asarray(self.kind)
        out["format"] = np.asarray(FORMAT_VERSION)
        return out

    def save(self, path: str | Path) -> Path:
        """Write the file whole or not at all (``.npz``)."""
        path = check_output_path(path, (".npz",), "plan file")
        buf = io.BytesIO()
        np.savez(buf, joints=np.array(self.joints), **self.arrays())
        atomic_write_bytes(path, buf.getvalue())
        return path

    @classmethod
    def load(cls, path: str | Path) -> PlanFile:
        """Read a plan file of any format up to :data:`FORMAT_VERSION`."""
        path = Path(path)
        if not path.is_file():
            raise InputError(f"plan file not found: {path}")
        try:
            with np.load(path) as z:
                data = {k: z[k] for k in z.files}
        except Exception as exc:
            raise InputError(f"{path} is not a plan file written by 'nonholo plan --out "
                             f"FILE.npz' ({exc})") from exc
        version = int(data.get("format", 1))
        if version > FORMAT_VERSION:
            raise InputError(f"{path} is a plan file of format {version}; this nonholo reads "
                             f"formats up to {FORMAT_VERSION}: upgrade nonholo")
        data.setdefault("s_b", data.get("s"))  # format 1 before Swing B had its own nodes
        missing = [k for k in ("joints", "passive", *_SAMPLES, *_TABLES) if k not in data]
        if missing:
            raise InputError(f"{path} lacks {', '.join(missing)}: write it with "
                             "'nonholo plan --out FILE.npz'")
        samples = Samples(**{k: data[k] for k in _SAMPLES})
        return cls(joints=[str(j) for j in data["joints"]], passive=int(data["passive"]),
                   samples=samples, kind=str(data.get("kind", "exact")),
                   **{k: data[k] for k in _TABLES})


@dataclass(frozen=True)
class Motion:
    """A sampled motion with its joint names: what a replay needs of a plan file or of a
    simulated run (``nonholo simulate --out FILE.npz``)."""

    joints: list[str]
    samples: Samples
    passive: int | None = None  # the passive joint's index, where the file says


def load_motion(path: str | Path) -> PlanFile | Motion:
    """A plan file, or the samples (t, q, dq, ddq, tau) of any .npz nonholo wrote."""
    if not Path(path).is_file():
        raise InputError(f"file not found: {path}")
    try:
        return PlanFile.load(path)
    except InputError:
        pass
    path = Path(path)
    try:
        with np.load(path) as z:
            data = {k: z[k] for k in z.files}
    except Exception as exc:
        raise InputError(f"{path} is not a .npz file written by nonholo ({exc})") from None
    missing = [k for k in ("joints", "t", "q", "dq", "ddq", "tau") if k not in data]
    if missing:
        raise InputError(f"{path} lacks {', '.join(missing)}: write it with 'nonholo plan "
                         "--out FILE.npz' or 'nonholo simulate --out FILE.npz'")
    phase = data.get("phase", np.zeros(data["t"].size, dtype=int))
    passive = int(data["passive"]) if "passive" in data else None
    return Motion([str(j) for j in data["joints"]],
                  Samples(t=data["t"], q=data["q"], dq=data["dq"], ddq=data["ddq"],
                          tau=data["tau"], phase=phase), passive)
