"""Helpers shared by the tests: small fixed-base URDF chains in the style of
urdf/planar_2r.urdf (z axes, links of 0.3 m, 1 kg), refusals through the API and the CLI, and
the console script."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

from nonholo.cli import main
from nonholo.errors import NonholoError


def refused(exc_type: type[Exception], func, *args, **kwargs) -> str:  # type: ignore[no-untyped-def]
    """Call ``func``; require exactly ``exc_type`` (not a parent or sibling) and a one-line
    message (the CLI prints it as one line); return the message."""
    with pytest.raises(NonholoError) as info:
        func(*args, **kwargs)
    assert type(info.value) is exc_type, f"{type(info.value).__name__}: {info.value}"
    msg = str(info.value)
    assert msg and "\n" not in msg, "the CLI prints the message as one line"
    return msg


def run_cli(argv: list[str], capfd: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """main(argv) in-process; stdout and stderr captured at the file descriptors."""
    code = main(argv)
    out, err = capfd.readouterr()
    return code, out, err


def assert_one_line_refusal(code: int | None, out: str, err: str, *needles: str,
                            prefix: tuple[str, ...] = ("nonholo: error: ",)) -> str:
    """Exit code 2, one line on stderr starting with ``prefix`` and naming every needle, no
    traceback, nothing on stdout; returns the line."""
    assert code == 2, f"exit code {code}; stderr: {err!r}"
    assert "Traceback" not in err and "Traceback" not in out
    lines = err.splitlines()
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}: {err!r}"
    assert err.endswith("\n")
    line = lines[0]
    assert line.startswith(prefix), line
    for needle in needles:
        assert needle in line, f"{needle!r} not in {line!r}"
    assert out == "", f"nothing on stdout for a refusal, got {out!r}"
    return line


def console() -> list[str]:
    """The installed ``nonholo`` console script (or ``python -m nonholo.cli``)."""
    exe = (shutil.which("nonholo", path=str(Path(sys.executable).parent))
           or shutil.which("nonholo"))
    return [exe] if exe else [sys.executable, "-m", "nonholo.cli"]


def write_urdf(folder: Path, name: str, body: str) -> Path:
    """A URDF robot ``name`` with ``body`` (links and joints) written to ``folder``."""
    path = Path(folder) / f"{name}.urdf"
    path.write_text(_robot(name, body))
    return path


def _link(name: str, com: str = "0.15 0 0", mass: float | None = 1.0) -> str:
    if mass is None:
        return f'  <link name="{name}"/>\n'
    return (
        f'  <link name="{name}">\n'
        f'    <inertial>\n'
        f'      <origin xyz="{com}" rpy="0 0 0"/>\n'
        f'      <mass value="{mass}"/>\n'
        f'      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0075" iyz="0" izz="0.0075"/>\n'
        f'    </inertial>\n'
        f'  </link>\n'
    )


def _joint(name: str, kind: str, parent: str, child: str, *, origin: str = "0 0 0",
           axis: str = "0 0 1", effort: float | None = 100.0, extra: str = "") -> str:
    if effort is None or kind in ("fixed", "floating", "planar"):
        limit = ""
    elif kind in ("revolute", "prismatic"):
        limit = f'<limit effort="{effort}" velocity="100" lower="-1" upper="1"/>'
    else:
        limit = f'<limit effort="{effort}" velocity="100"/>'
    return (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n'
        f'    <origin xyz="{origin}" rpy="0 0 0"/>\n'
        f'    <axis xyz="{axis}"/>\n'
        f'    {limit}{extra}\n'
        f'  </joint>\n'
    )


def _robot(name: str, body: str) -> str:
    return f'<?xml version="1.0"?>\n<robot name="{name}">\n  <link name="base_link"/>\n{body}</robot>\n'


def two_link(second: str = "continuous", *, effort2: float | None = 0.0,
             com2: str = "0.15 0 0", axis2: str = "0 0 1", extra2: str = "",
             parent1: str = "base_link") -> str:
    """A continuous joint j1 about z, then joint j2 of kind ``second`` 0.3 m further."""
    return (_joint("j1", "continuous", parent1, "l1") + _link("l1")
            + _joint("j2", second, "l1", "l2", origin="0.3 0 0", axis=axis2, effort=effort2,
                     extra=extra2)
            + _link("l2", com=com2))
