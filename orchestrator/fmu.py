"""The FMI layer of the master: FMUs loaded with fmpy, every call checked in one place.

``Fmu`` is an unpacked .fmu file (model description + extracted folder);
``FmuInstance`` is one co-simulation slave of it. Every FMI call goes through
``FmuInstance._call``, which turns a failing status into ``FmuCallError`` (or
``FmuStepDiscarded`` for a discarded doStep) carrying the instance name, the
function, the status and the instance's own log messages.

This module knows no model: it works for any FMI 2.0
co-simulation FMU.
"""

from __future__ import annotations

import threading
import weakref
from ctypes import byref
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    calloc,
    fmi2Integer,
    fmi2Real,
    fmi2ValueReference,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    free,
)
from fmpy.logging import addLoggerProxy

from .cache import extracted
from .errors import FmuCallError, FmuStepDiscarded, ScenarioError
from .values import FMI_TYPES, group_by_type

STATUS_NAMES = ("ok", "warning", "discard", "error", "fatal", "pending")


@dataclass(frozen=True)
class LogMessage:
    """One message an FMU sent to the FMI logger."""

    instance: str
    status: str
    category: str
    text: str


class Fmu:
    """An FMU file, unpacked once; instantiate it as many times as needed."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.exists():
            raise ScenarioError(f"FMU file {self.path} does not exist")
        self.unzip_dir = extracted(self.path, "fmu")  # ScenarioError for a file that is no (safe) zip archive
        try:  # from the unpacked folder: the archive is not decompressed twice
            self.model_description = read_model_description(str(self.unzip_dir))
        except Exception as error:  # fmpy raises plain exceptions for unreadable files
            raise ScenarioError(f"FMU file {self.path} cannot be read: {error}") from None
        if self.model_description.coSimulation is None:
            raise ScenarioError(f"FMU file {self.path} has no co-simulation interface")
        self.variables = {v.name: v for v in self.model_description.modelVariables}
        self._signature = file_signature(self.path)

    def instantiate(self, name: str, on_message: Callable[[LogMessage], None] | None = None) -> "FmuInstance":
        """A new co-simulation instance called ``name``; ``on_message`` also receives its log messages."""
        return FmuInstance(self, name, on_message)

    def signature(self) -> tuple[str, int, int]:
        """The file's file_signature, as it was when read."""
        return self._signature

    def cleanup(self) -> None:
        """Nothing to delete: the unpacked folder is the shared cache's (orchestrator.cache)."""


def file_signature(path: Path) -> tuple[str, int, int]:
    """(resolved path, size, modification time [ns]) of an FMU file: what an InstancePool tells files apart by."""
    status = path.stat()
    return str(path.resolve()), status.st_size, status.st_mtime_ns


class FmuInstance:
    """One instantiated co-simulation slave.

    Call order: set_values (parameters, start values) -> setup_experiment ->
    enter_initialization_mode -> set_values -> exit_initialization_mode ->
    [get_*/set_*/do_step]* -> terminate -> free.
    """

    def __init__(self, fmu: Fmu, name: str, on_message: Callable[[LogMessage], None] | None = None):
        self.fmu = fmu
        self.name = name
        self.messages: list[LogMessage] = []
        self._on_message = on_message
        self.variables = fmu.variables
        md = fmu.model_description
        self._slave = FMU2Slave(
            guid=md.guid,
            unzipDirectory=str(fmu.unzip_dir),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        _INSTANCES[name] = self
        self._callbacks = _shared_callbacks()
        self._do_step = self._slave.dll.fmi2DoStep  # argument types set by fmpy
        slave = self._slave
        self._getters = dict(zip(FMI_TYPES, (slave.getReal, slave.getInteger, slave.getBoolean, slave.getString)))
        self._setters = dict(zip(FMI_TYPES, (slave.setReal, slave.setInteger, slave.setBoolean, slave.setString)))
        try:
            self._slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        except Exception:
            raise FmuCallError(name, "fmi2Instantiate", "error", self.messages) from None
        self._freed = False

    # -- logging ---------------------------------------------------------------------------
    def _log(self, status: int, category: bytes, message: bytes) -> None:
        label = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else str(status)
        entry = LogMessage(
            instance=self.name,
            status=label,
            category=(category or b"").decode("utf-8", "replace"),
            text=(message or b"").decode("utf-8", "replace"),
        )
        self.messages.append(entry)
        if self._on_message is not None:
            self._on_message(entry)

    # -- the one place every call is checked -----------------------------------------------
    def _call(self, function: str, method: Callable, *args: Any) -> Any:
        try:
            return method(*args)
        except FMICallException as error:
            self._fail(function, int(error.status))

    def _fail(self, function: str, code: int) -> None:
        """Raise FmuCallError (FmuStepDiscarded for a discarded doStep) for a failing status code."""
        status = STATUS_NAMES[code] if 0 <= code < len(STATUS_NAMES) else str(code)
        kind = FmuStepDiscarded if function == "fmi2DoStep" and status == "discard" else FmuCallError
        raise kind(self.name, function, status, self.messages) from None

    def block(self, kind: str, refs: list[int]) -> "NumberBlock | None":
        """Fast repeated get/set of one fixed list of Real or Integer value references (the master's hot path);
        None for the other types."""
        return NumberBlock(self, kind, refs) if kind in NumberBlock.C_TYPES else None

    # -- variables -------------------------------------------------------------------------
    def value_reference(self, name: str) -> int:
        """The value reference of a variable, by name."""
        return self._variable(name).valueReference

    def set_values(self, values: Mapping[str, Any]) -> None:
        """Set variables by name; each value is converted to the variable's FMI type."""
        variables = [self._variable(name) for name in values]
        converted = [_convert(v.type, value, f"{self.name}.{v.name}") for v, value in zip(variables, values.values())]
        for kind, (positions, refs) in group_by_type(variables).items():
            self.set_typed(kind, refs, [converted[p] for p in positions])

    def get_values(self, names: Iterable[str]) -> dict[str, Any]:
        """Current values of variables by name, in the order given."""
        variables = [self._variable(name) for name in names]
        values: list[Any] = [None] * len(variables)
        for kind, (positions, refs) in group_by_type(variables).items():
            for position, value in zip(positions, self.get_typed(kind, refs)):
                values[position] = value
        return {v.name: value for v, value in zip(variables, values)}

    def get_typed(self, kind: str, refs: list[int]) -> list[Any]:
        """fmi2Get<kind> of ``refs`` (Strings decoded from UTF-8)."""
        values = self._call(f"fmi2Get{kind}", self._getters[kind], refs)
        if kind == "String":
            return [v.decode("utf-8") if isinstance(v, bytes) else v for v in values]
        return list(values)

    def set_typed(self, kind: str, refs: list[int], values: list[Any]) -> None:
        """fmi2Set<kind> of ``refs`` (values already of that type)."""
        self._call(f"fmi2Set{kind}", self._setters[kind], refs, values)

    def _variable(self, name: str) -> Any:
        variable = self.variables.get(name)
        if variable is None:
            raise ScenarioError(f"{self.name}: FMU has no variable {name!r}")
        return variable

    # -- life cycle ------------------------------------------------------------------------
    def setup_experiment(self, start_time: float = 0.0, stop_time: float | None = None) -> None:
        """fmi2SetupExperiment from ``start_time`` [s] (to ``stop_time`` if given)."""
        self._call("fmi2SetupExperiment", self._slave.setupExperiment, None, start_time, stop_time)

    def enter_initialization_mode(self) -> None:
        """fmi2EnterInitializationMode."""
        self._call("fmi2EnterInitializationMode", self._slave.enterInitializationMode)

    def exit_initialization_mode(self) -> None:
        """Leave initialisation; an error-level log message during it counts as a failure
        (some FMUs, e.g. pythonfmu ones, can only log the error and return fmi2OK)."""
        logged_before = len(self.messages)
        self._call("fmi2ExitInitializationMode", self._slave.exitInitializationMode)
        if any(m.status in ("error", "fatal") for m in self.messages[logged_before:]):
            raise FmuCallError(self.name, "fmi2ExitInitializationMode", "ok with an error logged", self.messages)

    def do_step(self, time: float, step: float) -> None:
        """fmi2DoStep from ``time`` [s] over ``step`` [s] (called directly: the master's hot path)."""
        status = self._do_step(self._slave.component, time, step, 1)
        if status > 1:
            self._fail("fmi2DoStep", status)

    def get_state(self) -> Any:
        """fmi2GetFMUstate: a copy of the instance's state."""
        return self._call("fmi2GetFMUstate", self._slave.getFMUstate)

    def set_state(self, state: Any) -> None:
        """fmi2SetFMUstate: go back to a copied state."""
        self._call("fmi2SetFMUstate", self._slave.setFMUstate, state)

    def free_state(self, state: Any) -> None:
        """fmi2FreeFMUstate."""
        self._call("fmi2FreeFMUstate", self._slave.freeFMUstate, state)

    def serialize_state(self, state: Any) -> bytes:
        """fmi2SerializeFMUstate: the state as bytes."""
        return bytes(self._call("fmi2SerializeFMUstate", self._slave.serializeFMUstate, state))

    def deserialize_state(self, data: bytes) -> Any:
        """fmi2DeSerializeFMUstate: a state from bytes."""
        return self._call("fmi2DeSerializeFMUstate", self._slave.deSerializeFMUstate, bytes(data))

    def terminate(self) -> None:
        """fmi2Terminate."""
        self._call("fmi2Terminate", self._slave.terminate)

    def reset(self) -> None:
        """fmi2Reset: back to the state right after fmi2Instantiate (every variable at its start value)."""
        self._call("fmi2Reset", self._slave.reset)

    def rebind(self, on_message: Callable[[LogMessage], None] | None) -> None:
        """Start afresh for another run: no messages kept, ``on_message`` told of new ones (InstancePool)."""
        self.detach()
        self._on_message = on_message
        _INSTANCES[self.name] = self

    def detach(self) -> None:
        """Forget the run's messages and its receiver of new ones (an idle instance of an InstancePool)."""
        self.messages = []
        self._on_message = None

    def free(self) -> None:
        """fmi2FreeInstance, then unload the library (once; later calls do nothing)."""
        if not self._freed:
            self._freed = True
            self._slave.fmi2FreeInstance(self._slave.component)
            release_pythonfmu_state(self._slave.dll)
            self._slave.freeLibrary()


class InstancePool:
    """Instances kept from one run to the next in one process (a campaign's worker), so that a run loads and
    instantiates nothing another run of the same FMUs already did.

    Call order: ``fmu(path)`` (the Fmu of a file, read once) -> ``take(fmu, name, on_message)`` (an idle
    instance of that file and name, rebound to the new run, or a new one) -> the run -> ``give_back(instance,
    reusable)`` (after fmi2Terminate: fmi2Reset and kept, or freed if the run failed or the reset did) ->
    ``close()`` (frees every idle instance). An FMU file that changed on disk (size, modification time) is
    read and instantiated anew.
    """

    def __init__(self) -> None:
        self._fmus: dict[tuple[str, int, int], Fmu] = {}
        self._idle: dict[tuple[tuple[str, int, int], str], list[FmuInstance]] = {}
        self._lock = threading.Lock()  # a worker with several threads runs several runs at once

    def fmu(self, path: str | Path) -> Fmu:
        """The Fmu of the file at ``path``, read the first time only (and again once the file changed)."""
        key = file_signature(Path(path))
        with self._lock:
            if key not in self._fmus:
                self._fmus[key] = Fmu(path)
            return self._fmus[key]

    def take(self, fmu: Fmu, name: str, on_message: Callable[[LogMessage], None] | None = None) -> FmuInstance:
        """An instance of ``fmu`` called ``name``, reset at its start values: an idle one or a new one."""
        with self._lock:
            idle = self._idle.get((fmu.signature(), name))
            instance = idle.pop() if idle else None
        if instance is None:
            return fmu.instantiate(name, on_message)
        instance.rebind(on_message)
        return instance

    def give_back(self, instance: FmuInstance, reusable: bool) -> None:
        """Keep a terminated instance for the next run (fmi2Reset), or free it if not ``reusable`` or if the
        reset fails."""
        if reusable:
            try:
                instance.reset()
            except FmuCallError:
                reusable = False
        if not reusable:
            instance.free()
            return
        instance.detach()
        with self._lock:
            self._idle.setdefault((instance.fmu.signature(), instance.name), []).append(instance)

    def idle(self) -> int:
        """How many instances wait for a run."""
        with self._lock:
            return sum(len(instances) for instances in self._idle.values())

    def close(self) -> None:
        """Free every idle instance."""
        with self._lock:
            idle, self._idle = self._idle, {}
        for instances in idle.values():
            for instance in instances:
                instance.free()


class NumberBlock:
    """One fixed list of Real or Integer variables of an instance, read or written through preallocated arrays.

    The same FMI functions as get_typed/set_typed(kind, ...), without building ctypes arrays per call; every
    status is checked by FmuInstance._fail like any other call.
    """

    C_TYPES = {"Real": fmi2Real, "Integer": fmi2Integer}

    def __init__(self, instance: FmuInstance, kind: str, refs: list[int]):
        self._instance = instance
        self._count = len(refs)
        self._refs = (fmi2ValueReference * self._count)(*refs)
        self._values = (self.C_TYPES[kind] * self._count)()
        self._component = instance._slave.component
        self._get = getattr(instance._slave.dll, f"fmi2Get{kind}")
        self._set = getattr(instance._slave.dll, f"fmi2Set{kind}")
        self._get_name, self._set_name = f"fmi2Get{kind}", f"fmi2Set{kind}"

    def get(self) -> list:
        """The current values of the block's references."""
        status = self._get(self._component, self._refs, self._count, self._values)
        if status > 1:
            self._instance._fail(self._get_name, status)
        return self._values[:]

    def set(self, values: list) -> None:
        """Set the block's references to ``values``."""
        self._values[:] = values
        status = self._set(self._component, self._refs, self._count, self._values)
        if status > 1:
            self._instance._fail(self._set_name, status)


# fmpy's native logger proxy keeps one Python logger for the whole process (the last one
# registered wins), so one callback serves every instance and dispatches on the instance name.
_INSTANCES: "weakref.WeakValueDictionary[str, FmuInstance]" = weakref.WeakValueDictionary()
_CALLBACKS: list[fmi2CallbackFunctions] = []


def _dispatch(_env, instance: bytes, status: int, category: bytes, message: bytes) -> None:
    target = _INSTANCES.get((instance or b"").decode("utf-8", "replace"))
    if target is not None:
        target._log(status, category, message)


def _shared_callbacks() -> fmi2CallbackFunctions:
    if not _CALLBACKS:
        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(_dispatch)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
        _CALLBACKS.append(callbacks)
    return _CALLBACKS[0]


def release_pythonfmu_state(dll) -> None:
    """Work around a use-after-free in pythonfmu 0.7 binaries at library finalisation.

    Their library destructor calls ``finalizePythonInterpreter``, which resets a
    global shared_ptr that the C++ static destructors have already destroyed
    (seen with valgrind: glibc then aborts with "corrupted double-linked list"
    in about a quarter of process exits). Calling the exported function
    ourselves once the instance is freed resets the pointer while it is still
    valid; the later call from the destructor is then a no-op. Instances that
    are still alive keep their own reference, and a new instantiation makes a
    new state, so the call is safe at any time. FMUs without the function are
    left alone.
    """
    release = getattr(dll, "finalizePythonInterpreter", None)
    if release is not None:
        release.restype = None
        release()


def _convert(kind: str, value: Any, label: str) -> Any:
    try:
        if kind == "Real":
            return float(value)
        if kind == "Integer":
            if isinstance(value, float) and not value.is_integer():
                raise ValueError
            return int(value)
        if kind == "Boolean":
            if isinstance(value, str):
                if value.lower() not in ("true", "false", "1", "0"):
                    raise ValueError
                return value.lower() in ("true", "1")
            return bool(value)
        return str(value)
    except (TypeError, ValueError):
        raise ScenarioError(f"{label} = {value!r}: not a valid {kind} value") from None
