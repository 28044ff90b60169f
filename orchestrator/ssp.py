"""SSP 1.0 scenario files that libcosim and fmpy.ssp also run.

Written the way both read them: ``SystemStructure.ssd`` at the archive root,
FMUs under ``resources/``, the prefixes ssd:/ssc:/ssv:/osp:, every connected
connector declared with its type, inline ``ssd:ParameterBindings``, the OSP
annotations for the base step (``osp:FixedStepAlgorithm@baseStepSize``) and
per-component steps (``osp:StepSizeHint@value``), no transformations. The
master algorithm (Jacobi / Gauss-Seidel and its order) and the shared
parameters (orchestrator.shared: which component parameters each one is bound
to, and the preset) are kept in annotations of type ``org.cosim-orchestrator``
that other tools ignore; the shared values themselves are in each bound
component's ParameterBindings, where libcosim and fmpy.ssp read them.
"""

from __future__ import annotations

import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable
from xml.etree import ElementTree as ET

from .archives import write_reproducible_zip
from .cache import extracted
from .errors import ScenarioError
from .scenario import ALGORITHMS, Component, Connection, Endpoint, Scenario, SharedParameter
from .timebase import ns_to_seconds, seconds_to_ns

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "cx": "urn:cosim-orchestrator:ssp",
}
OSP_ANNOTATION = "com.opensimulationplatform"
OWN_ANNOTATION = "org.cosim-orchestrator"
#: The annotation of a scenario's [task] criteria (one element per ssc:Annotation, as the SSP schema wants).
TASK_ANNOTATION = "org.cosim-orchestrator.task"
SSD_NAME = "SystemStructure.ssd"
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def _tag(prefix: str, name: str) -> str:
    return f"{{{NS[prefix]}}}{name}"


# -- reading -------------------------------------------------------------------------------
def locate_ssd(path: Path) -> Path:
    """The SystemStructure.ssd of a .ssp (unpacked once into the cache), a folder or a .ssd."""
    path = Path(path)
    if not path.exists():
        raise ScenarioError(f"scenario {path} does not exist")
    if path.is_dir():
        ssd = path / SSD_NAME
        if not ssd.exists():
            raise ScenarioError(f"scenario folder {path} has no {SSD_NAME}")
        return ssd
    if path.suffix == ".ssp":
        if not zipfile.is_zipfile(path):
            raise ScenarioError(f"scenario {path} is not a zip archive (.ssp)")
        with zipfile.ZipFile(path) as archive:
            if SSD_NAME not in archive.namelist():
                raise ScenarioError(f"scenario {path} has no {SSD_NAME} at its root")
        return extracted(path, "ssp") / SSD_NAME
    return path


def read_ssd(ssd: Path, label: Path | None = None) -> Scenario:
    """Parse a SystemStructure.ssd into a Scenario (FMU paths made absolute).

    ``label`` is the file the user named (the .ssp an .ssd was unpacked from):
    messages and ``Scenario.source`` name it.
    """
    user_file = Path(label) if label is not None else Path(ssd)
    try:
        root = ET.parse(ssd).getroot()
    except ET.ParseError as error:
        raise ScenarioError(f"{user_file}: malformed XML in {SSD_NAME}: {error}") from None
    if root.tag != _tag("ssd", "SystemStructureDescription"):
        raise ScenarioError(f"{user_file}: root element must be ssd:SystemStructureDescription")
    system = root.find("ssd:System", NS)
    if system is None:
        raise ScenarioError(f"{user_file}: no ssd:System element")
    where = _Where(ssd.parent, user_file)
    components = tuple(_read_component(c, where) for c in system.findall("ssd:Elements/ssd:Component", NS))
    connections = tuple(_read_connection(c, where) for c in system.findall("ssd:Connections/ssd:Connection", NS))
    experiment = root.find("ssd:DefaultExperiment", NS)
    base_step, start, stop, algorithm, order = _read_experiment(experiment, where)
    shared, preset = _read_shared(system, components, where)
    task = _read_task(system, where)
    return Scenario(
        name=root.get("name") or system.get("name") or ssd.parent.name,
        components=components,
        connections=connections,
        base_step_ns=base_step,
        start_ns=start,
        stop_ns=stop,
        algorithm=algorithm,
        order=order,
        source=user_file,
        shared=shared,
        preset=preset,
        description=root.get("description", ""),
        task=task,
    )


def _read_task(system: ET.Element, where: "_Where") -> tuple[tuple[str, Any], ...]:
    """The task criteria of our annotation (cx:Task/cx:Criterion name, type, value), in order."""
    criteria = []
    for block in system.findall(f"ssd:Annotations/ssc:Annotation[@type='{TASK_ANNOTATION}']/cx:Task", NS):
        for element in block.findall("cx:Criterion", NS):
            name, kind, text = (_required(element, key, where) for key in ("name", "type", "value"))
            try:
                value = {"Real": float, "Integer": int, "Boolean": _boolean, "String": str}[kind](text)
            except (KeyError, ValueError):
                raise ScenarioError(f"{where}: task criterion {name!r}: {kind} value {text!r} cannot be read") from None
            criteria.append((name, value))
    return tuple(criteria)


def _read_shared(system: ET.Element, components: tuple[Component, ...],
                 where: "_Where") -> tuple[tuple[SharedParameter, ...], str | None]:
    """The shared parameters of our annotation; each value is read from its bindings, which must agree."""
    parameters = {c.name: c.parameters for c in components}
    shared, preset = [], None
    for annotation in system.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") != OWN_ANNOTATION:
            continue
        block = annotation.find("cx:SharedParameters", NS)
        if block is None:
            continue
        preset = block.get("preset") or None
        for element in block.findall("cx:SharedParameter", NS):
            name = _required(element, "name", where)
            bindings = tuple(Endpoint(_required(b, "component", where), _required(b, "parameter", where))
                             for b in element.findall("cx:Binding", NS))
            values = {str(b): parameters.get(b.component, {}).get(b.variable) for b in bindings}
            if not values or None in values.values() or len({repr(v) for v in values.values()}) > 1:
                raise ScenarioError(f"{where}: shared parameter {name!r}: its bound component parameters must all "
                                    f"exist and agree, found {values}")
            shared.append(SharedParameter(name, next(iter(values.values())), bindings))
    return tuple(shared), preset


@dataclass(frozen=True)
class _Where:
    """Where an SSD is read: its folder (FMU paths are relative to it) and the file the user named."""

    folder: Path
    user_file: Path

    def __str__(self) -> str:
        return str(self.user_file)


def _required(element: ET.Element, attribute: str, where: _Where) -> str:
    value = element.get(attribute)
    if value is None:
        name = element.tag.split("}")[-1]
        raise ScenarioError(f"{where}: <{name}> lacks the attribute {attribute!r}")
    return value


def _read_component(element: ET.Element, where: _Where) -> Component:
    name = _required(element, "name", where)
    source = _required(element, "source", where)
    step = None
    for annotation in element.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == OSP_ANNOTATION:
            hint = annotation.find("osp:StepSizeHint", NS)
            if hint is not None:
                step = seconds_to_ns(_required(hint, "value", where), f"{name}: osp:StepSizeHint")
    parameters: dict[str, Any] = {}
    bound = "ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters/ssv:Parameter"
    for parameter in element.findall(bound, NS):
        parameters[_required(parameter, "name", where)] = _parameter_value(parameter, name, where)
    return Component(name=name, fmu=(where.folder / source).resolve(), step_ns=step, parameters=parameters)


def _parameter_value(parameter: ET.Element, component: str, where: _Where) -> Any:
    for kind, convert in (("Real", float), ("Integer", int), ("Boolean", _boolean), ("String", str)):
        node = parameter.find(f"ssv:{kind}", NS)
        if node is not None:
            text = _required(node, "value", where)
            try:
                return convert(text)
            except ValueError:
                raise ScenarioError(f"{where}: {component}.{parameter.get('name')} = {text!r}: not a valid {kind}") from None
    raise ScenarioError(f"{where}: parameter {component}.{parameter.get('name')} has no ssv:Real/Integer/Boolean/String value")


def _boolean(text: str) -> bool:
    if text not in ("true", "false", "1", "0"):
        raise ValueError(text)
    return text in ("true", "1")


def _read_connection(element: ET.Element, where: _Where) -> Connection:
    if element.find("ssc:LinearTransformation", NS) is not None or element.find("ssd:LinearTransformation", NS) is not None:
        raise ScenarioError(f"{where}: connection transformations are not supported (libcosim and fmpy treat them differently)")
    return Connection(
        Endpoint(_required(element, "startElement", where), _required(element, "startConnector", where)),
        Endpoint(_required(element, "endElement", where), _required(element, "endConnector", where)),
    )


def _read_experiment(experiment: ET.Element | None, where: _Where) -> tuple[int, int, int | None, str, tuple[str, ...]]:
    if experiment is None:
        raise ScenarioError(f"{where}: no ssd:DefaultExperiment (it carries the base step)")
    start = seconds_to_ns(experiment.get("startTime", "0"), "startTime")
    stop_text = experiment.get("stopTime")
    stop = seconds_to_ns(stop_text, "stopTime") if stop_text is not None else None
    base_step, algorithm, order = None, "jacobi", ()
    for annotation in experiment.findall("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") == OSP_ANNOTATION:
            fixed = annotation.find("osp:Algorithm/osp:FixedStepAlgorithm", NS)
            if fixed is not None:
                base_step = seconds_to_ns(_required(fixed, "baseStepSize", where), "baseStepSize")
        elif annotation.get("type") == OWN_ANNOTATION:
            node = annotation.find("cx:MasterAlgorithm", NS)
            if node is not None:
                algorithm = node.get("kind", "jacobi")
                order = tuple(node.get("order", "").split())
    if base_step is None:
        raise ScenarioError(f"{where}: no osp:FixedStepAlgorithm baseStepSize in ssd:DefaultExperiment")
    if algorithm not in ALGORITHMS:
        raise ScenarioError(f"{where}: master algorithm {algorithm!r}: allowed: {', '.join(ALGORITHMS)}")
    return base_step, start, stop, algorithm, order


# -- writing -------------------------------------------------------------------------------
VariableType = Callable[[Endpoint], str]
"""Returns the FMI type ('Real', 'Integer', 'Boolean', 'String') of a component's variable."""


def write_ssd(scenario: Scenario, path: Path, sources: dict[str, str], variable_type: VariableType) -> None:
    """Write ``scenario`` as SystemStructure.ssd; ``sources`` maps component -> FMU path in the SSP."""
    attributes = {"name": scenario.name, "version": "1.0"}
    if scenario.description:
        attributes["description"] = scenario.description
    root = ET.Element(_tag("ssd", "SystemStructureDescription"), attributes)
    system = ET.SubElement(root, _tag("ssd", "System"), {"name": scenario.name})
    elements = ET.SubElement(system, _tag("ssd", "Elements"))
    for component in scenario.components:
        _write_component(elements, component, sources[component.name], scenario, variable_type)
    connections = ET.SubElement(system, _tag("ssd", "Connections"))
    for c in scenario.connections:
        ET.SubElement(
            connections,
            _tag("ssd", "Connection"),
            {"startElement": c.source.component, "startConnector": c.source.variable,
             "endElement": c.target.component, "endConnector": c.target.variable},
        )
    _write_shared(system, scenario)
    _write_experiment(root, scenario)
    ET.indent(root, space="  ")
    ET.ElementTree(root).write(path, encoding="UTF-8", xml_declaration=True)


def _write_component(parent: ET.Element, component: Component, source: str, scenario: Scenario,
                     variable_type: VariableType) -> None:
    element = ET.SubElement(parent, _tag("ssd", "Component"), {"name": component.name, "source": source})
    connectors = ET.SubElement(element, _tag("ssd", "Connectors"))
    for kind, endpoints in (
        ("input", [c.target for c in scenario.connections if c.target.component == component.name]),
        ("output", [c.source for c in scenario.connections if c.source.component == component.name]),
    ):
        for endpoint in dict.fromkeys(endpoints):  # unique, in order
            connector = ET.SubElement(connectors, _tag("ssd", "Connector"), {"name": endpoint.variable, "kind": kind})
            ET.SubElement(connector, _tag("ssc", variable_type(endpoint)))
    if component.parameters:
        bindings = ET.SubElement(element, _tag("ssd", "ParameterBindings"))
        binding = ET.SubElement(bindings, _tag("ssd", "ParameterBinding"))
        values = ET.SubElement(binding, _tag("ssd", "ParameterValues"))
        parameter_set = ET.SubElement(values, _tag("ssv", "ParameterSet"), {"version": "1.0", "name": "initial"})
        parameters = ET.SubElement(parameter_set, _tag("ssv", "Parameters"))
        for name, value in component.parameters.items():
            parameter = ET.SubElement(parameters, _tag("ssv", "Parameter"), {"name": name})
            kind = variable_type(Endpoint(component.name, name))
            ET.SubElement(parameter, _tag("ssv", kind), {"value": _format_value(value)})
    if component.step_ns is not None:
        annotations = ET.SubElement(element, _tag("ssd", "Annotations"))
        annotation = ET.SubElement(annotations, _tag("ssc", "Annotation"), {"type": OSP_ANNOTATION})
        ET.SubElement(annotation, _tag("osp", "StepSizeHint"), {"value": _format_seconds(component.step_ns)})


def _write_task(annotations: ET.Element, scenario: Scenario) -> None:
    own = ET.SubElement(annotations, _tag("ssc", "Annotation"), {"type": TASK_ANNOTATION})
    block = ET.SubElement(own, _tag("cx", "Task"))
    for name, value in scenario.task:
        kind = "Boolean" if isinstance(value, bool) else "Integer" if isinstance(value, int) else \
            "Real" if isinstance(value, float) else "String"
        ET.SubElement(block, _tag("cx", "Criterion"), {"name": name, "type": kind, "value": _format_value(value)})


def _write_shared(system: ET.Element, scenario: Scenario) -> None:
    if not scenario.shared and not scenario.task:
        return
    annotations = ET.SubElement(system, _tag("ssd", "Annotations"))
    if scenario.task:
        _write_task(annotations, scenario)
    if not scenario.shared:
        return
    own = ET.SubElement(annotations, _tag("ssc", "Annotation"), {"type": OWN_ANNOTATION})
    block = ET.SubElement(own, _tag("cx", "SharedParameters"), {"preset": scenario.preset} if scenario.preset else {})
    for parameter in scenario.shared:
        element = ET.SubElement(block, _tag("cx", "SharedParameter"), {"name": parameter.name})
        for binding in parameter.bindings:
            ET.SubElement(element, _tag("cx", "Binding"), {"component": binding.component, "parameter": binding.variable})


def _write_experiment(root: ET.Element, scenario: Scenario) -> None:
    attributes = {"startTime": _format_seconds(scenario.start_ns)}
    if scenario.stop_ns is not None:
        attributes["stopTime"] = _format_seconds(scenario.stop_ns)
    experiment = ET.SubElement(root, _tag("ssd", "DefaultExperiment"), attributes)
    annotations = ET.SubElement(experiment, _tag("ssd", "Annotations"))
    osp = ET.SubElement(annotations, _tag("ssc", "Annotation"), {"type": OSP_ANNOTATION})
    algorithm = ET.SubElement(osp, _tag("osp", "Algorithm"))
    ET.SubElement(algorithm, _tag("osp", "FixedStepAlgorithm"), {"baseStepSize": _format_seconds(scenario.base_step_ns)})
    own = ET.SubElement(annotations, _tag("ssc", "Annotation"), {"type": OWN_ANNOTATION})
    ET.SubElement(own, _tag("cx", "MasterAlgorithm"), {"kind": scenario.algorithm, "order": " ".join(scenario.order)})


def _format_seconds(ns: int) -> str:
    return repr(ns_to_seconds(ns))


def _format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def pack_ssp(scenario: Scenario, out: Path, variable_type: VariableType, missing_hint: str = "build it first") -> Path:
    """Write ``out`` (.ssp): SystemStructure.ssd at the root, each distinct FMU once under resources/;
    ``missing_hint``: what the user does about a missing FMU (ModelLibrary.missing_fmu_hint)."""
    sources: dict[str, str] = {}
    files: dict[Path, str] = {}
    for component in scenario.components:
        if component.fmu not in files:
            files[component.fmu] = f"resources/{component.fmu.name}"
        sources[component.name] = files[component.fmu]
    with tempfile.TemporaryDirectory(prefix="cosim-pack-") as scratch:
        ssd = Path(scratch) / SSD_NAME
        write_ssd(scenario, ssd, sources, variable_type)
        for fmu in files:
            if not fmu.exists():
                raise ScenarioError(f"{scenario.name}: FMU {fmu} of the scenario does not exist ({missing_hint})")
        out.parent.mkdir(parents=True, exist_ok=True)
        write_reproducible_zip(out, {SSD_NAME: ssd.read_bytes(), **{name: fmu for fmu, name in files.items()}})
    return out
