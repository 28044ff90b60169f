"""Pieces of an FMI 2.0 modelDescription.xml from the Variable declarations: units, ranges, the model structure
and the build parameters, for the native FMUs' generator (fmus/native/generate.py), which writes it whole.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from xml.etree.ElementTree import Element, SubElement

from .variables import UNIT_BASES, Variable


def declare_range(element: Element, variable: Variable) -> None:
    """min/max attributes on the <Real>/<Integer> element from the variable's bounds (Integers rounded inwards).

    FMI's min and max are inclusive; an open end (mass > 0) is declared as its limit and
    refused by the FMU itself.
    """
    bounds = variable.bounds
    if bounds is None or variable.type not in ("Real", "Integer"):
        return
    for attribute, bound in (("min", bounds.low), ("max", bounds.high)):
        if bound is None:
            continue
        if variable.type == "Integer":
            element.set(attribute, str(math.ceil(bound) if attribute == "min" else math.floor(bound)))
        else:
            element.set(attribute, repr(float(bound)))


def write_unit_definitions(root: Element, units: Sequence[str], position: int | None = None) -> None:
    """<UnitDefinitions> with the SI base-unit exponents of ``units``, at ``position`` (default: after CoSimulation)."""
    definitions = Element("UnitDefinitions")
    for name in units:
        unit = SubElement(definitions, "Unit", {"name": name})
        SubElement(unit, "BaseUnit", {k: str(v) for k, v in UNIT_BASES[name].items()})
    if position is None:
        position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, definitions)


#: The tool name under which an FMU records the parameters it was built with (modelDescription.xml
#: ``<VendorAnnotations><Tool name="balloon-cosim"><Build robots="6"/></Tool></VendorAnnotations>``).
BUILD_TOOL = "balloon-cosim"


def write_build_parameters(root: Element, parameters: Mapping[str, int]) -> None:
    """Record the build's ``parameters`` (name -> whole number, e.g. robots = 6) as a VendorAnnotations entry
    of tool BUILD_TOOL, placed before ModelVariables as FMI 2.0's schema orders it; nothing if empty."""
    if not parameters:
        return
    annotations = Element("VendorAnnotations")
    tool = SubElement(annotations, "Tool", {"name": BUILD_TOOL})
    SubElement(tool, "Build", {name: str(int(value)) for name, value in sorted(parameters.items())})
    root.insert(list(root).index(root.find("ModelVariables")), annotations)


def read_build_parameters(root: Element) -> dict[str, int]:
    """The parameters write_build_parameters recorded in a parsed modelDescription.xml ({} if none)."""
    build = root.find(f"VendorAnnotations/Tool[@name='{BUILD_TOOL}']/Build")
    return {} if build is None else {name: int(value) for name, value in build.attrib.items()}


def write_model_structure(structure: Element, variables: Sequence[Variable], index: dict[str, int]) -> None:
    """<Outputs> with each output's declared dependencies and <InitialUnknowns> (every output) into ``structure``.

    ``index`` maps a variable name to its 1-based position in ModelVariables.
    """
    outputs = [v for v in variables if v.causality == "output"]
    if not outputs:
        return
    outputs_node = SubElement(structure, "Outputs")
    initial_node = SubElement(structure, "InitialUnknowns")
    for v in outputs:
        dependencies = " ".join(str(index[name]) for name in v.depends_on)
        SubElement(outputs_node, "Unknown", {"index": str(index[v.name]), "dependencies": dependencies})
        SubElement(initial_node, "Unknown", {"index": str(index[v.name])})
