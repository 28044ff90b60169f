"""A point mass on a line, pushed by the springs on its left and right (a pythonfmu FMU).

Inputs  left.force, right.force [N]: the forces of the springs on its left and right (positive: +x).
Outputs x [m], v [m/s].
Each doStep holds the inputs over the step and integrates exactly: v += a h, x += v h + a h^2 / 2.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class Mass(Fmi2Slave):
    """The mass of the module docstring."""

    author = "spring_chain example"
    description = "a point mass on a line, pushed by two springs"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.x0, self.v0 = 1.0, 0.0, 0.0
        self.x, self.v = 0.0, 0.0
        self.left_force, self.right_force = 0.0, 0.0
        for name in ("m", "x0", "v0"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        self.register_variable(Real("left.force", causality=Fmi2Causality.input,
                                    getter=lambda: self.left_force, setter=lambda f: setattr(self, "left_force", f)))
        self.register_variable(Real("right.force", causality=Fmi2Causality.input,
                                    getter=lambda: self.right_force, setter=lambda f: setattr(self, "right_force", f)))
        self.register_variable(Real("x", causality=Fmi2Causality.output))
        self.register_variable(Real("v", causality=Fmi2Causality.output))

    def exit_initialization_mode(self):
        """Start at x0 with speed v0."""
        self.x, self.v = self.x0, self.v0

    def do_step(self, current_time, step_size):
        """Move over one step under the forces held at their values (refused for a mass that is not > 0)."""
        if not self.m > 0:
            self.log(f"m = {self.m!r} kg: must be > 0", Fmi2Status.error)
            return False
        a = (self.left_force + self.right_force) / self.m
        self.x += self.v * step_size + 0.5 * a * step_size**2
        self.v += a * step_size
        return True
