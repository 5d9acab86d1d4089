"""Typed errors: every refusal names the problem and, where there is one, the fix.

All derive from :class:`NonholoError` (itself a ``ValueError``), so a caller can catch one type;
the CLI turns any of them into a one-line message and exit code 2.
"""

from __future__ import annotations


class NonholoError(ValueError):
    """Base class of every error nonholo raises on purpose."""


class InputError(NonholoError):
    """Bad user input: wrong number of angles, NaN, an unknown joint, a bad limit, a bad path."""


class RobotLoadError(NonholoError):
    """The robot cannot be loaded: missing file, malformed URDF, unknown robot name."""


class UnsupportedRobotError(NonholoError):
    """The robot has joints the method does not cover (more than one DoF, mimic joints, ...)."""


class PassiveJointError(NonholoError):
    """The chosen passive joint is outside the paper's assumptions (Sec. 2)."""


class NotRevoluteError(PassiveJointError):
    """The passive joint is not a revolute joint."""


class IntegrableConstraintError(PassiveJointError):
    """M(θ) does not depend on θ_p, so the constraint Eq. 2 is integrable (Oriolo and Nakamura)."""


class GravityOnPassiveError(PassiveJointError):
    """Gravity exerts a torque on the passive joint, which the method excludes (Sec. 2)."""


class NoPlanError(NonholoError):
    """No intermediate posture satisfies the sign condition of Sec. 3.2 (or another requirement)."""


class CollisionError(InputError, NoPlanError):
    """The motion cannot keep its clearance: a start or goal within it, or no posture whose
    swings and free rotation do (:mod:`nonholo.collision`). ``pair`` names the closest pair
    (``"link – obstacle"``)."""

    def __init__(self, message: str, pair: str = "") -> None:
        super().__init__(message)
        self.pair = pair
