"""UgvSerialBridge: a real (or emulated) robot in place of Ugv.fmu, over a serial link.

The variables of Ugv.fmu (cosim.fmi.ugv_component), plus the parameters
``port`` (a device path or a pyserial URL), ``baud`` and ``reply_timeout`` [s],
and two outputs on the link: ``link.round_trip`` [s] of the last exchange and
``link.frames_dropped``, the invalid frames received so far.
Ugv.fmu's ``slip``, ``drive`` and ``wheel.*`` are accepted and ignored: a real robot has its own
wheels and slips as it does. Its true_* outputs are its odometry: the bridge knows nothing truer.

Each doStep(t, dt): the commanded accelerations (saturated) are integrated into
a velocity reference, as in the paper: v_ref = v_0 + a (t - t_0), where v_0 is
the velocity measured when the commanded acceleration last changed (the start
of the controller's interval). It is turned into four wheel-speed references
by the same CKM code as Ugv.fmu (T_kin R_0i) and sent as a COMMAND frame
(docs/protocol.md).
The robot's FEEDBACK (measured wheel speeds) gives the velocity through the
forward kinematics; the pose is integrated from it (odometry, trapezoidal).
No feedback within ``reply_timeout``, or a closed port, is a StepError naming
the robot, the port and the time. Termination commands the wheels to stop, and so does every
step while the input ``hold`` is true (the velocity reference is then zero).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..errors import CosimError
from ..ugv import WHEEL_NAMES
from ..wire import Command, Feedback, FrameDecoder, baud_problem, encode
from .component import StepError
from .ugv_component import UgvComponent
from .variables import Variable


def bridge_variables(base: list[Variable]) -> list[Variable]:
    """UgvSerialBridge.fmu's variables: Ugv.fmu's ``base`` plus port, baud, reply timeout."""
    return base + [
        Variable("port", "parameter", "serial device path or pyserial URL of the robot", None, "", "String"),
        Variable("baud", "parameter", "serial baud rate (ignored by pseudo-terminals)", None, 115200, "Integer"),
        Variable("reply_timeout", "parameter", "longest wait for the robot's feedback in a step", "s", 0.1),
        Variable("link.round_trip", "output", "time from sending the last command to its feedback", "s"),
        Variable("link.frames_dropped", "output", "invalid frames received from the robot so far", None, type="Integer"),
    ]


class BridgeComponent(UgvComponent):
    """Ugv.fmu's interface, served by a robot over a serial link."""

    def __init__(self) -> None:
        super().__init__()
        self.variables = tuple(bridge_variables(list(self.variables)))
        self.by_name = {v.name: v for v in self.variables}
        self.values.update({v.name: v.start for v in self.variables if v.start is not None and v.name not in self.values})
        self._serial = None
        self._decoder = FrameDecoder()
        self._sequence = 0
        self._velocity_reference: np.ndarray | None = None
        self._last_command: np.ndarray | None = None
        self._round_trip = 0.0

    def setup(self) -> None:
        """Validate the parameters and build the model (ParameterError listing every problem)."""
        super().setup()
        port, timeout = str(self.values["port"]), float(self.values["reply_timeout"])
        if not port:
            raise CosimError("port is empty: give the robot's serial device or pyserial URL")
        if not timeout > 0:
            raise CosimError(f"reply_timeout = {timeout!r} s: must be > 0")
        baud = int(self.values["baud"])
        if baud_problem(baud):
            raise CosimError(f"baud = {baud}: {baud_problem(baud)}")
        import serial

        try:
            self._serial = serial.serial_for_url(port, baudrate=int(self.values["baud"]), timeout=0)
        except (serial.SerialException, ValueError) as error:
            raise CosimError(f"cannot open the robot's port {port!r}: {error}") from None

    def _drive(self) -> str:
        return "kinematic"  # the robot's own wheels turn: the model only integrates its odometry

    def advance(self, t: float, dt: float) -> None:
        """Advance the model from t over dt [s] (Component.advance)."""
        u = np.asarray(self.model.saturate(self._command())).ravel()
        if self._last_command is None or not np.array_equal(u, self._last_command):
            self._velocity_reference = self._x[3:6].copy()  # re-anchor on the measured velocity
        self._last_command = u
        self._velocity_reference = np.zeros(3) if self.held() else self._velocity_reference + u * dt
        reference = self._x.copy()
        reference[3:6] = self._velocity_reference
        wheels = np.asarray(self.model.wheel_speeds(reference)).ravel()
        feedback = self._exchange(wheels, t)
        velocity = np.asarray(self.model.odometry(self._x[2], np.asarray(feedback.wheel_speeds))).ravel()
        x = self._x.copy()
        x[0:3] = self._x[0:3] + 0.5 * (self._x[3:6] + velocity) * dt
        x[3:6] = velocity
        self._x = x
        self._wheel_references = wheels

    def _exchange(self, wheels: np.ndarray, t: float) -> Feedback:
        port = self.values["port"]
        self._sequence = (self._sequence + 1) & 0xFFFF
        command = Command(self._sequence, int(t * 1e6) & 0xFFFFFFFF, tuple(float(w) for w in wheels))
        try:
            sent = time.monotonic()
            self._serial.write(encode(command))
            deadline = sent + float(self.values["reply_timeout"])
            while time.monotonic() < deadline:
                for message in self._decoder.feed(self._serial.read(4096)):
                    if isinstance(message, Feedback) and message.answered_sequence == self._sequence:
                        self._round_trip = time.monotonic() - sent
                        return message
                time.sleep(0.0002)
        except OSError as error:  # serial.SerialException is an OSError
            raise StepError(f"robot on {port}: link lost at t = {t:.6g} s: {error}") from None
        raise StepError(f"robot on {port}: no feedback within {self.values['reply_timeout']} s at t = {t:.6g} s "
                        f"({self._decoder.frames_dropped} bad frames dropped so far)")

    def compute_outputs(self) -> dict[str, float]:
        """The outputs at the current time, by FMU variable name."""
        outputs = super().compute_outputs()
        if getattr(self, "_wheel_references", None) is not None:
            outputs.update(zip(WHEEL_NAMES, self._wheel_references.tolist()))
        outputs["link.round_trip"] = float(self._round_trip)
        outputs["link.frames_dropped"] = int(self._decoder.frames_dropped)
        return outputs

    def terminate(self) -> None:
        """Command the wheels to stop and close the port."""
        if self._serial is not None:
            try:
                self._sequence = (self._sequence + 1) & 0xFFFF
                self._serial.write(encode(Command(self._sequence, 0, (0.0, 0.0, 0.0, 0.0))))
                self._serial.close()
            except OSError:
                pass
            self._serial = None

    def internal_state(self) -> Any:
        """The model's own state, as plain data (for FMU get/set state)."""
        return {
            "x": self._x.tolist(),
            "sequence": self._sequence,
            "velocity_reference": None if self._velocity_reference is None else self._velocity_reference.tolist(),
            "last_command": None if self._last_command is None else self._last_command.tolist(),
        }

    def restore_internal(self, internal: Any) -> None:
        """Go back to a state internal_state returned."""
        self._x = np.array(internal["x"])
        self._sequence = internal["sequence"]
        self._velocity_reference = None if internal["velocity_reference"] is None else np.array(internal["velocity_reference"])
        self._last_command = None if internal["last_command"] is None else np.array(internal["last_command"])

