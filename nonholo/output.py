"""Writing sampled trajectories: ``.npz`` (arrays t, q, dq, ddq, tau) or ``.csv``.

A file is written whole or not at all: data go to a temporary file in the same folder, which
is then renamed over the target (``os.replace`` is atomic on POSIX).
"""

from __future__ import annotations

import io
import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import InputError

#: Suffixes of sample files, figures and HTML replays.
SUFFIXES = (".npz", ".csv")
FIGURE_SUFFIXES = (".png", ".svg")
HTML_SUFFIXES = (".html", ".htm")


def check_output_path(path: str | Path, suffixes: tuple[str, ...] = SUFFIXES,
                      what: str = "output file") -> Path:
    """Refuse, before any work, an output path we could not write: a name not ending in one
    of ``suffixes``, a missing folder, a folder in place of a file. ``what`` names the file in
    the message (e.g. ``"figure file"``, ``"--csv"``)."""
    path = Path(path)
    if path.suffix.lower() not in suffixes:
        names = [s for s in suffixes if s != ".htm"]
        ends = " or ".join([", ".join(names[:-1]), names[-1]] if len(names) > 1 else names)
        raise InputError(f"{what} {path}: the name must end in {ends}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(f"{what} {path}: folder {parent} does not exist; create it first")
    if path.is_dir():
        raise InputError(f"{what} {path} is a folder; give a file name")
    return path


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or ".")
    try:
        # mkstemp makes the file private (0600); give it the mode a plain open() would (the
        # umask's), or keep the mode of the file it replaces.
        try:
            mode = os.stat(path).st_mode & 0o777
        except FileNotFoundError:
            umask = os.umask(0)
            os.umask(umask)
            mode = 0o666 & ~umask
        os.chmod(tmp, mode)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def write_samples(path: str | Path, joint_names: list[str], arrays: dict[str, np.ndarray]) -> Path:
    """Write arrays ``t`` (m,) and (m, n) arrays such as ``q, dq, ddq, tau`` to .npz or .csv.

    The CSV header names each column ``<array>_<joint>`` (e.g. ``q_joint1``); angles in rad,
    rates in rad/s, accelerations in rad/s², torques in N m, time in s.
    """
    path = check_output_path(path)
    if path.suffix.lower() == ".npz":
        buf = io.BytesIO()
        np.savez(buf, joints=np.array(joint_names), **arrays)
        atomic_write_bytes(path, buf.getvalue())
        return path
    cols, header = [], []
    for key, arr in arrays.items():
        arr = np.asarray(arr)
        if arr.ndim == 1:
            cols.append(arr[:, None])
            header.append(key)
        else:
            cols.append(arr)
            header.extend(f"{key}_{j}" for j in joint_names[: arr.shape[1]])
    table = np.hstack([c.astype(float) for c in cols])
    buf = io.StringIO()
    np.savetxt(buf, table, delimiter=",", header=",".join(header), comments="", fmt="%.10g")
    atomic_write_bytes(path, buf.getvalue().encode())
    return path
