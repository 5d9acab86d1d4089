"""Small fixed-base URDF chains for the refusal tests, in the style of urdf/planar_2r.urdf
(z axes, links of 0.3 m, 1 kg). Shared by test_refusals.py and test_cli.py."""

from __future__ import annotations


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
