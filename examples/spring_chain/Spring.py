"""A linear spring with a damper between two points on a line (a pythonfmu FMU).

Inputs  left.x, left.v, right.x, right.v [m, m/s]: its two ends.
Outputs left.force, right.force [N]: the forces it puts on the bodies at its ends, equal and opposite:
        right.force = -k (right.x - left.x - length) - c (right.v - left.v), left.force = -right.force.
"""

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class Spring(Fmi2Slave):
    """The spring of the module docstring."""

    author = "spring_chain example"
    description = "a linear spring and damper between two points"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.c, self.length = 10.0, 0.0, 1.0
        self.ends = {"left.x": 0.0, "left.v": 0.0, "right.x": 0.0, "right.v": 0.0}
        for name in ("k", "c", "length"):
            self.register_variable(Real(name, causality=Fmi2Causality.parameter, variability=Fmi2Variability.fixed))
        for name in self.ends:
            self.register_variable(Real(name, causality=Fmi2Causality.input, getter=lambda n=name: self.ends[n],
                                        setter=lambda value, n=name: self.ends.__setitem__(n, value)))
        self.register_variable(Real("left.force", causality=Fmi2Causality.output, getter=lambda: -self._pull()))
        self.register_variable(Real("right.force", causality=Fmi2Causality.output, getter=self._pull))

    def _pull(self) -> float:
        """The force on the right end [N] (negative when stretched: it pulls the right end back)."""
        e = self.ends
        return -self.k * (e["right.x"] - e["left.x"] - self.length) - self.c * (e["right.v"] - e["left.v"])

    def do_step(self, current_time, step_size):
        """Nothing to integrate: the forces follow the ends at once."""
        return True
