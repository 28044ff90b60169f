"""The controller kinds, by the name Mpc.fmu's ``controller.kind`` takes.

A new controller is one class implementing cosim.controllers.law.ControlLaw
(with ``from_setup`` and ``check`` classmethods) and one line here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ..errors import ParameterError
from .baseline import BaselineLaw
from .law import ControllerKind, ControllerSetup, ControlLaw
from .mpc_law import LtvMpc, NonlinearMpc

#: controller.kind -> the class that implements it.
CONTROLLERS: dict[str, ControllerKind] = {
    "ltv": LtvMpc,  # the paper's linear time-varying MPC (cosim.mpc)
    "nmpc": NonlinearMpc,  # nonlinear MPC by SQP (cosim.mpc)
    "baseline": BaselineLaw,  # a PD law, not an MPC (cosim.controllers.baseline)
}


def check_controllers(values: Mapping[str, Any]) -> None:
    """ParameterError listing every bad parameter of every kind (whichever one runs)."""
    problems = []
    for kind in dict.fromkeys(CONTROLLERS.values()):
        try:
            kind.check(values)
        except ParameterError as error:
            problems += [p for p in error.problems if p not in problems]
    if problems:
        raise ParameterError(problems)


def build_controller(kind: object, setup: ControllerSetup) -> ControlLaw:
    """The controller of ``kind`` (ParameterError naming the kinds there are)."""
    if kind not in CONTROLLERS:
        raise ParameterError([f"controller.kind = {kind!r}: allowed: {', '.join(CONTROLLERS)}"])
    return CONTROLLERS[str(kind)].from_setup(setup)
