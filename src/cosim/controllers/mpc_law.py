"""The MPCs as controller kinds: cosim.mpc.MpcController behind the ControlLaw interface."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import fields
from typing import Any

import numpy as np

from ..parameters import build_parameters
from ..mpc.codegen import CompileReport
from ..mpc.controller import MpcController, MpcSettings
from ..mpc.prediction import DISTURBANCE_FIELDS
from .law import Command, ControllerSetup, Measurement
from ..controller_status import ControllerStatus


def mpc_setting_names() -> list[str]:
    """The MpcSettings fields the FMU takes as mpc.* parameters (the formulation is controller.kind; the
    latency is the FMU's communication step)."""
    return [f.name for f in fields(MpcSettings) if f.name not in ("formulation", "latency")]


def mpc_settings(values: Mapping[str, Any], formulation: str) -> Any:
    """MpcSettings from the mpc.* parameter values (ParameterError naming them)."""
    given = {n: values[f"mpc.{n}"] for n in mpc_setting_names()}
    sample_time = given["sample_time"]
    # a whole sample until the FMU's first step tells the latency (set_latency); a bad sample time is reported alone
    latency = sample_time if isinstance(sample_time, (int, float)) and 0 < sample_time < float("inf") else 1.0
    (settings,) = build_parameters([("MpcSettings", "mpc", lambda: MpcSettings(
        **given, formulation=formulation, latency=latency))])
    return settings


def compile_notes(reports: list[CompileReport]) -> list[str]:
    """What the controller's model code costs this run, for the log: compiled now (the build's libraries did not
    have it: another mpc.substeps or CasADi version), or not compiled at all (CasADi's interpreter, slower)."""
    notes = []
    for report in reports:
        if report.library is None:
            notes.append(f"{report.name} runs in CasADi's interpreter (slower): {report.reason}")
        elif report.built:
            notes.append(f"{report.name} compiled on first use into {report.library} (not among the build's libraries)")
    return notes


class MpcLaw:
    """A formulation of cosim.mpc as a controller kind (settings from the FMU's mpc.* parameters)."""

    formulation = "ltv"

    def __init__(self, setup: ControllerSetup):
        plant, settings = build_parameters([("model", "model", setup.model),
                                            ("mpc", "", lambda: mpc_settings(setup.values, self.formulation))])
        self.controller = MpcController(plant, setup.ugv, settings, setup.compiled_folders)
        self.horizon = settings.horizon
        self.notes = compile_notes(self.controller.compile_reports)

    @classmethod
    def from_setup(cls, setup: ControllerSetup) -> "MpcLaw":
        """The controller for ``setup``."""
        return cls(setup)

    @classmethod
    def check(cls, values: Mapping[str, Any]) -> None:
        """ParameterError for bad mpc.* values (checked whichever kind runs)."""
        mpc_settings(values, cls.formulation)

    def set_latency(self, latency: float) -> None:
        """The MPC's first interval: ``latency`` [s] (ParameterError if it exceeds the sample time)."""
        self.controller.set_latency(latency)

    def sample(self, t: float, measured: Measurement, preview: np.ndarray) -> Command:
        """One MPC solve from the measured state (the controller's state layout, cosim.mpc.prediction)."""
        m = measured
        state = self.controller.model.layout.assemble(m.balloon_position, m.balloon_attitude, m.swing,
                                                      m.balloon_velocity, m.balloon_rates, m.swing_rates, m.ugv)
        result = self.controller.solve(state, preview, measured.wind, m.payload_position, m.ground_force)
        estimates = dict(zip(DISTURBANCE_FIELDS, map(float, self.controller.estimate)))
        return Command(result.accelerations, ControllerStatus(result.status), result.message, estimates)

    def memory(self) -> Any:
        """The plan it warm-starts from."""
        return self.controller.memory()

    def restore(self, memory: Any) -> None:
        """Back to an earlier plan."""
        self.controller.restore(memory)


class LtvMpc(MpcLaw):
    """The paper's linear time-varying MPC: one QP per sample along the previous plan."""

    formulation = "ltv"


class NonlinearMpc(MpcLaw):
    """The nonlinear MPC: SQP iterations on the multiple-shooting problem."""

    formulation = "nmpc"
