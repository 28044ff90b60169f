"""Glue between a Component and a pythonfmu Fmi2Slave.

pythonfmu writes no units and no InitialUnknowns (its issue #131) and turns
every Python exception into fmi2Fatal. This module:

- registers the component's variables with getters/setters (``bind``);
- completes the modelDescription.xml that pythonfmu generates: UnitDefinitions
  with SI base units, a unit on every Real, ModelStructure/Outputs with the
  declared dependencies, and InitialUnknowns (``complete_model_description``);
- never lets a Python exception reach pythonfmu: pythonfmu 0.7.0 turns any
  exception into fmi2Fatal, after which fmi2FreeInstance crashes the host
  process (segmentation fault, seen here under fmpy). Instead, a user-caused
  problem is logged through the FMI logger with status error: invalid
  parameters at fmi2ExitInitializationMode (which then still returns fmi2OK,
  the only other status pythonfmu can return), after which every fmi2DoStep
  returns fmi2Discard; a bad input or a diverging step makes that fmi2DoStep
  return fmi2Discard and leaves the state at the step start. A master should
  treat an error-level log message during initialisation as a failed
  initialisation (the orchestrator does).
"""

from __future__ import annotations

import abc
import atexit
import ctypes
import os
import sys
from pathlib import Path
from typing import Any
from xml.etree.ElementTree import Element

from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real, String

from ..errors import CosimError
from .component import Component, StepError
from .description import declare_range, write_build_parameters, write_model_structure, write_unit_definitions

_TYPES = {"Real": Real, "Integer": Integer, "String": String, "Boolean": Boolean}


def bind(slave: Any, component: Component) -> Component:
    """Register every variable of ``component`` on the pythonfmu ``slave``; returns the component.

    Also arranges the release of pythonfmu's interpreter state at interpreter exit
    (``release_at_exit``), whatever the host.
    """
    release_at_exit(slave)
    for variable in component.variables:
        kind = _TYPES[variable.type]
        scalar = kind(
            variable.name,
            causality=getattr(Fmi2Causality, variable.causality),
            variability=getattr(Fmi2Variability, variable.variability),
            description=variable.description,
            getter=_getter(component, variable.name),
            setter=None if variable.causality == "output" else _setter(component, variable.name),
        )
        slave.register_variable(scalar, nested=False)
    return component


#: The FMU libraries whose release is registered with atexit (one registration per library in the process).
_RELEASE_REGISTERED: set[str] = set()


def release_at_exit(slave: Any) -> None:
    """Reset pythonfmu 0.7's global interpreter state when the host's interpreter exits.

    The library's destructor (run by the C runtime after the C++ static destructors
    have already destroyed that global shared_ptr) assigns to it: a use-after-free
    that aborts the host process at exit in a few per cent of runs (seen under plain
    fmpy.simulate_fmu). Resetting it earlier, from Python's atexit, while it is still
    valid, makes the destructor's assignment a no-op. Instances still alive keep
    their own reference to the state. Linux only (Windows uses DllMain, no such race).
    """
    if slave.resources is None or not sys.platform.startswith("linux"):
        return  # building the model description: no library is loaded
    library = str(Path(slave.resources).parent / "binaries" / "linux64" / f"{type(slave).__name__}.so")
    if library not in _RELEASE_REGISTERED:
        _RELEASE_REGISTERED.add(library)
        atexit.register(_release_interpreter_state, library)


def _release_interpreter_state(library: str) -> None:
    try:
        loaded = ctypes.CDLL(library, mode=os.RTLD_NOLOAD | os.RTLD_NOW)
    except OSError:
        return  # already unloaded: its destructor has run
    release = getattr(loaded, "finalizePythonInterpreter", None)
    if release is not None:
        release.restype = None
        release()


def _getter(component: Component, name: str):
    return lambda: component.get_safely(name)


def _setter(component: Component, name: str):
    return lambda value: component.set(name, value)


class InitialisationRefused(RuntimeError):
    """Raised out of the doStep after a refused initialisation, so that every host sees the refusal.

    pythonfmu returns it as fmi2Fatal (the only failing status other than fmi2Discard
    it can give, and fmpy.simulate_fmu ends silently on fmi2Discard). Before it is
    raised, ``_balance_pythonfmu_release`` makes the later fmi2FreeInstance safe.
    """


def initialize(slave: Any, component: Component) -> None:
    """fmi2ExitInitializationMode: validate and set up; a problem is logged (status error) and remembered.

    The call itself returns fmi2OK: pythonfmu can fail it only with fmi2Fatal, which
    libcosim turns into std::terminate of the whole host process. The refusal is
    raised by the next fmi2DoStep instead (see ``step``).
    """
    mismatch = library_mismatch(slave.resources)
    if mismatch is not None:
        _fail(slave, component, f"cannot initialise: {mismatch}")
        return
    try:
        component.initialize()
    except CosimError as error:
        _fail(slave, component, f"cannot initialise: {error}")
    except Exception as error:  # a bug must not crash the host either
        _fail(slave, component, f"internal error during initialisation: {type(error).__name__}: {error}")
    finally:
        _log_warnings(slave, component)


def _log_warnings(slave: Any, component: Component) -> None:
    """Log what the component warned of (status warning) and forget it."""
    for warning in component.warnings:
        slave.log(f"{slave.instance_name}: {warning}", Fmi2Status.warning)
    component.warnings.clear()


def library_mismatch(resources: str | None) -> str | None:
    """Why the ``cosim`` this process runs is not the one the FMU carries in ``resources``, or None.

    Python imports a package once per process: if the host had already imported another
    cosim (an FMU built from older sources, run by a newer installation, or the other way
    round), the FMU would run code other than the one its modelDescription.xml was made
    from, with variables at shifted value references. Compared by the contents of the .py files.
    """
    if resources is None:
        return None
    import cosim

    bundled, loaded = Path(resources) / "cosim", Path(cosim.__file__).resolve().parent
    if not bundled.is_dir() or bundled.resolve() == loaded:
        return None
    ours, theirs = _sources(bundled), _sources(loaded)
    differing = sorted(name for name in ours.keys() | theirs.keys() if ours.get(name) != theirs.get(name))
    if not differing:
        return None
    return (f"this process had already imported the cosim library from {loaded}, which differs from the one this FMU "
            f"carries ({len(differing)} of its files differ, first {differing[0]}); rebuild the FMU from that library "
            "(cosim build), or load it in a process of its own")


def _sources(folder: Path) -> dict[str, bytes]:
    return {str(path.relative_to(folder)): path.read_bytes() for path in sorted(folder.rglob("*.py"))}


def _balance_pythonfmu_release(slave: Any) -> None:
    """Give the instance, its class and its log queue the reference pythonfmu 0.7 will drop too many.

    pythonfmu's C++ exception handler (PySlaveInstance::handle_py_exception) calls
    cleanPyObject(), which Py_XDECREFs pInstance_, pClass_ and pMessages_ without
    clearing them; the destructor run by fmi2FreeInstance calls it again. Without one
    extra reference each, the second release frees objects that are still in use
    (a segmentation fault at fmi2FreeInstance, seen under fmpy and libcosim).
    """
    for obj in (slave, type(slave), slave.log_queue):
        ctypes.pythonapi.Py_IncRef(ctypes.py_object(obj))


def step(slave: Any, component: Component, t: float, dt: float) -> bool:
    """fmi2DoStep: True on success; False (fmi2Discard) with an error log otherwise."""
    if component.failure is not None:
        slave.log(f"{slave.instance_name}: cannot step: {component.failure}", Fmi2Status.error)
        _balance_pythonfmu_release(slave)
        raise InitialisationRefused(component.failure)
    try:
        component.step(t, dt)
    except StepError as error:
        slave.log(f"{slave.instance_name}: {error}", Fmi2Status.error)
        return False
    except Exception as error:
        _fail(slave, component, f"internal error at t = {t:.6g} s: {type(error).__name__}: {error}")
        return False
    finally:
        _log_warnings(slave, component)
    return True


def terminate(slave: Any, component: Component) -> None:
    """fmi2Terminate: let the component release its resources; problems are logged, never raised."""
    try:
        component.terminate()
    except Exception as error:  # noqa: BLE001 - must not reach pythonfmu
        slave.log(f"{slave.instance_name}: terminate: {type(error).__name__}: {error}", Fmi2Status.warning)


def _fail(slave: Any, component: Component, reason: str) -> None:
    component.failure = reason
    slave.log(f"{slave.instance_name}: {reason}", Fmi2Status.error)


#: The file in an FMU's resources holding the parameters it was built with (JSON: {"robots": 6}), written by
#: fmus/build.py and read by the slave scripts (build_parameters).
BUILD_PARAMETERS_FILE = "build.json"


def build_parameters(slave: Any) -> dict[str, int]:
    """The build parameters in the pythonfmu ``slave``'s resources (BUILD_PARAMETERS_FILE; {} if it has none)."""
    import json

    path = Path(slave.resources or ".") / BUILD_PARAMETERS_FILE
    return json.loads(path.read_text()) if path.is_file() else {}


def complete_model_description(root: Element, component: Component, built_with: dict[str, int]) -> Element:
    """Add units, ranges, UnitDefinitions, output dependencies, InitialUnknowns and the build parameters
    ``built_with`` (cosim.fmi.description.write_build_parameters) to pythonfmu's XML."""
    variables = {v.name: v for v in component.variables}
    model_variables = root.find("ModelVariables")
    index = {sv.get("name"): k + 1 for k, sv in enumerate(model_variables)}
    used_units = set()
    for scalar in model_variables:
        variable = variables[scalar.get("name")]
        if variable.type == "Real" and variable.unit is not None:
            scalar.find("Real").set("unit", variable.unit)
            used_units.add(variable.unit)
        declare_range(scalar.find(variable.type), variable)
    position = list(root).index(root.find("CoSimulation")) + 1
    write_unit_definitions(root, sorted(used_units), position)
    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    write_model_structure(structure, component.variables, index)
    write_build_parameters(root, built_with)
    return root



def component_slave(cls: type) -> type:
    """Class decorator: make a pythonfmu Fmi2Slave subclass serve the Component its ``__init__`` binds.

        @component_slave
        class Mpc(Fmi2Slave):
            description = "..."

            def __init__(self, **kwargs):
                super().__init__(**kwargs)
                robots = glue.build_parameters(self).get("robots", N_UGV)  # fmus/build.py --robots
                self.component = glue.bind(self, ControllerComponent(robots))

    The scripts subclass Fmi2Slave directly (pythonfmu 0.7 looks for the literal line
    ``class Name(Fmi2Slave):``) and keep their own ``__init__`` (one installed by the decorator
    crashed libcosim when a second host loaded the FMU in the same process); the other methods
    come from here: the life cycle through this module's glue, FMU state, the model description.
    """
    def setup_experiment(self, start_time: float, stop_time: float | None = None,
                         tolerance: float | None = None) -> None:
        """Start the component's clock at ``start_time`` [s]."""
        self.component.time = start_time

    def exit_initialization_mode(self) -> None:
        """Validate the parameters and set the component up (a refusal is logged: module docstring)."""
        initialize(self, self.component)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """Advance the component over [current_time, current_time + step_size] [s]."""
        return step(self, self.component, current_time, step_size)

    def terminate_slave(self) -> None:
        """Release what the component holds."""
        terminate(self, self.component)

    def get_fmu_state(self) -> Any:
        return self.component.state()

    def set_fmu_state(self, state: Any) -> None:
        self.component.restore(state)

    def to_xml(self, model_options: dict | None = None) -> Element:
        """pythonfmu's modelDescription.xml completed with units, ranges and the model structure."""
        return complete_model_description(super(cls, self).to_xml(model_options or {}), self.component,
                                          build_parameters(self))

    for name, method in (("setup_experiment", setup_experiment),
                         ("exit_initialization_mode", exit_initialization_mode), ("do_step", do_step),
                         ("terminate", terminate_slave), ("_get_fmu_state", get_fmu_state),
                         ("_set_fmu_state", set_fmu_state), ("to_xml", to_xml)):
        setattr(cls, name, method)
    cls.author = "balloon-cosim"
    return abc.update_abstractmethods(cls)  # do_step is abstract in Fmi2Slave: now it is defined
