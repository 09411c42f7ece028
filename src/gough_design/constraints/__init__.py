"""The constraint kinds, one module each (see :mod:`.base` for the interface)."""

from __future__ import annotations

from types import ModuleType

from ..problem import JointAngle, LegLength, LegVelocity
from . import joint_angle, leg_length, leg_velocity

KINDS: dict[type, ModuleType] = {
    LegVelocity: leg_velocity,
    LegLength: leg_length,
    JointAngle: joint_angle,
}

__all__ = ["KINDS"]
