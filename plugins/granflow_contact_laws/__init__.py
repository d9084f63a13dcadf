"""Built-in contact and rolling-resistance laws.

Contact laws (kind ``contact``): ``hertz_mindlin`` (:class:`HertzMindlin`) and
``linear_spring_dashpot`` (:class:`LinearSpringDashpot`); their normal damping is
calibrated to the requested restitution with the normal force clamped at zero (see
:mod:`granflow_contact_laws.restitution`). Rolling laws (kind ``rolling``):
``constant_torque`` (:class:`ConstantTorque`) and ``epsd`` (:class:`EPSD`).
:mod:`granflow_contact_laws.reference` holds plain-Python oracles of every kernel.
"""

from granflow.hooks import hookimpl

from .hertz_mindlin import HertzMindlin
from .linear_spring_dashpot import LinearSpringDashpot
from .rolling import EPSD, ConstantTorque

__all__ = ["EPSD", "ConstantTorque", "HertzMindlin", "LinearSpringDashpot",
           "granflow_register"]


@hookimpl
def granflow_register(registry) -> None:
    registry.add("contact", HertzMindlin)
    registry.add("contact", LinearSpringDashpot)
    registry.add("rolling", ConstantTorque)
    registry.add("rolling", EPSD)
