"""Mock FMU with an Integer port and Real ports that carry units (m, s), for connection checks."""

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real


class Typed(Fmi2Slave):
    UNITS = {"length_out": "m", "length_in": "m", "time_in": "s"}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.count_out = 0
        self.count_in = 0
        self.length_out = 1.0
        self.length_in = 0.0
        self.time_in = 0.0
        self.register_variable(Integer("count_out", causality=Fmi2Causality.output, variability=Fmi2Variability.discrete))
        self.register_variable(Integer("count_in", causality=Fmi2Causality.input, variability=Fmi2Variability.discrete))
        self.register_variable(Real("length_out", causality=Fmi2Causality.output))
        self.register_variable(Real("length_in", causality=Fmi2Causality.input))
        self.register_variable(Real("time_in", causality=Fmi2Causality.input))

    def do_step(self, current_time, step_size):
        self.count_out += 1
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        units = Element("UnitDefinitions")
        for name, base in (("m", {"m": "1"}), ("s", {"s": "1"})):
            SubElement(SubElement(units, "Unit", {"name": name}), "BaseUnit", base)
        root.insert(list(root).index(root.find("CoSimulation")) + 1, units)
        for scalar in root.find("ModelVariables"):
            if scalar.get("name") in self.UNITS:
                scalar.find("Real").set("unit", self.UNITS[scalar.get("name")])
        return root
