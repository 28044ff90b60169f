"""Generate, compile and pack a native FMI 2.0 co-simulation FMU from the model library.

A ``NativeModel`` names its variables (the same Variable list the Python FMU
registers), the CasADi Functions its C model file calls, and that C file. This
module writes:

- ``<model>_generated.c/.h`` (named after the C model file): the Functions as C (CasADi's CodeGenerator), each
  with a wrapper ``call_<name>(arg, res)`` whose work arrays are sized here;
- ``model_variables.h``: the variable table and ``R_``/``I_``/``B_``/``S_``
  index macros (``ugv1.x`` -> ``R_UGV1_X``) the C model uses;
- ``modelDescription.xml`` and ``sources/buildDescription.xml``;

compiles everything with the machine's C compiler into
``binaries/linux64/<id>.so`` and zips the FMU. The FMI headers come from fmpy.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree.ElementTree import Element, ElementTree, SubElement, indent

import casadi as ca

from orchestrator.archives import folder_entries, write_reproducible_zip

from cosim.clib import c_compiler, no_compiler_reason
from cosim.fmi.description import (declare_range, write_build_parameters, write_model_structure,
                                  write_unit_definitions)
from cosim.fmi.variables import Variable

HERE = Path(__file__).resolve().parent
C_SOURCES = HERE / "c"
COMMON_SOURCES = ("fmi2_cs.c", "cosim_fmu.h")
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: Compiler flags: no fused multiply-add, so the C evaluates as CasADi's virtual machine does; math functions
#: need not set errno (sqrt is then one instruction; values unchanged: IEEE 754 rounds sqrt correctly); calls
#: within the library go straight to its own functions, which may be inlined (-fno-semantic-interposition:
#: with -fPIC alone every call of a global function, down to CasADi's casadi_sq, went through the PLT).
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fno-math-errno", "-fno-semantic-interposition",
          "-Wall", "-Werror", "-Wno-unused-function", "-Wno-unused-variable")  # generated code: unused helpers, sizes
TYPE_PREFIX = {"Real": "R", "Integer": "I", "Boolean": "B", "String": "S"}
TYPE_CODE = {"Real": "TYPE_REAL", "Integer": "TYPE_INTEGER", "Boolean": "TYPE_BOOLEAN", "String": "TYPE_STRING"}
CAUSALITY_CODE = {"parameter": "CAUSALITY_PARAMETER", "input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT"}


class NativeBuildError(RuntimeError):
    """The C compiler or the packing failed; the message holds its output."""


@dataclass(frozen=True)
class NativeModel:
    """What a native FMU is made of (see the module docstring)."""

    identifier: str
    description: str
    variables: tuple[Variable, ...]
    functions: tuple[ca.Function, ...]
    c_file: str  # in fmus/native/c/
    state_size: int  # doubles of the model's own state in the FMU state
    constants: dict[str, float | int] = field(default_factory=dict)  # extra #defines for the C model
    #: Named vectors of Real variables, in the order a generated Function takes or returns them:
    #: model_variables.h defines N_<NAME> and <NAME>_INDEX[] (their indices in the reals array).
    vectors: dict[str, tuple[str, ...]] = field(default_factory=dict)
    #: C files of the model library (src/cosim/csrc) the model's C calls: copied into sources/ and compiled
    #: with it, so that the FMU runs the very code cosim's Python runs (e.g. the rest-state search).
    library_sources: tuple[Path, ...] = ()
    #: The parameters this build was made with (e.g. robots = 6), recorded in modelDescription.xml
    #: (cosim.fmi.description.write_build_parameters).
    build_parameters: dict[str, int] = field(default_factory=dict)
    #: C files written into sources/ and compiled, by name (e.g. one translation unit that includes library
    #: sources which must be compiled together: the MPC's arena before DAQP).
    generated_sources: dict[str, str] = field(default_factory=dict)
    #: Library sources copied into sources/ but compiled only through a generated source that includes them.
    included_only: tuple[str, ...] = ()


def c_identifier(name: str) -> str:
    """'ugv1.x' -> 'UGV1_X' (letters, digits and underscores, upper case)."""
    return re.sub(r"[^0-9A-Za-z]+", "_", name).strip("_").upper()


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _c_constant(value: object) -> str:
    """A #define's text: a tuple as an initialiser {a, b, ...}, a str as a C string, a number as itself."""
    if isinstance(value, tuple):
        return "{" + ", ".join(_c_constant(v) for v in value) + "}"
    if isinstance(value, str):
        return _c_string(value)
    return repr(value)


def _c_number(value: float) -> str:
    return repr(float(value)) if value == value and abs(value) != float("inf") else "0.0"


def variables_header(model: NativeModel, guid: str) -> str:
    """model_variables.h: the table VARIABLES (value reference = position) and the index macros."""
    counts = {kind: 0 for kind in TYPE_PREFIX}
    rows, macros = [], []
    for vr, v in enumerate(model.variables):
        index = counts[v.type]
        counts[v.type] += 1
        macros.append(f"#define {TYPE_PREFIX[v.type]}_{c_identifier(v.name)} {index}")
        macros.append(f"#define VR_{c_identifier(v.name)} {vr}")
        start = v.start if v.start is not None and v.type != "String" else 0.0
        text = str(v.start) if v.type == "String" and v.start is not None else ""
        bounds = v.bounds
        rows.append(
            "    {" + ", ".join([
                _c_string(v.name), TYPE_CODE[v.type], CAUSALITY_CODE[v.causality], str(index),
                _c_number(float(start)), _c_string(text),
                str(int(bounds is not None and bounds.low is not None)), str(int(bounds is not None and bounds.low_open)),
                _c_number(bounds.low if bounds is not None and bounds.low is not None else 0.0),
                str(int(bounds is not None and bounds.high is not None)),
                str(int(bounds is not None and bounds.high_open)),
                _c_number(bounds.high if bounds is not None and bounds.high is not None else 0.0),
                _c_string(v.unit or ""),
            ]) + "},"
        )
    constants = [f"#define {name} {_c_constant(value)}" for name, value in model.constants.items()]
    reals = {v.name: k for k, v in enumerate(v for v in model.variables if v.type == "Real")}
    vectors = []
    for name, members in model.vectors.items():
        unknown = [m for m in members if m not in reals]
        if unknown:
            raise NativeBuildError(f"{model.identifier}: vector {name} names {unknown[0]!r}, not a Real variable")
        vectors += [f"#define N_{name} {len(members)}",
                    f"static const unsigned int {name}_INDEX[N_{name}] = {{{', '.join(str(reals[m]) for m in members)}}};"]
    return "\n".join([
        "/* Generated by fmus/native/generate.py from the model library's Variable list: do not edit. */",
        "#ifndef MODEL_VARIABLES_H", "#define MODEL_VARIABLES_H", "",
        f"#define MODEL_IDENTIFIER {_c_string(model.identifier)}", f"#define MODEL_GUID {_c_string(guid)}",
        f"#define N_VARIABLES {len(model.variables)}",
        *(f"#define N_{kind.upper()}S {counts[kind]}" for kind in TYPE_PREFIX),
        f"#define N_STATE {model.state_size}", *constants, "", *macros, "",
        "static const VariableInfo VARIABLES[N_VARIABLES] = {", *rows, "};", "", *vectors, "", "#endif", "",
    ])


def densified(function: ca.Function) -> ca.Function:
    """The Function with dense outputs (column-major, every entry), as the C model reads them, each subexpression
    computed once (CasADi's cse merges the nodes that apply the same operation to the same operands, so the values
    keep their bits: the plant's elastic sub-step 5152 -> 3770 operations, the MPC's RK4 step 10975 -> 10051)."""
    inputs = function.sx_in()
    outputs = ca.cse([ca.densify(o) for o in function.call(inputs)])
    return ca.Function(function.name(), inputs, outputs, function.name_in(), function.name_out())


def generated_functions(model: NativeModel, folder: Path) -> tuple[str, str]:
    """Write <model>_generated.c/.h (<model>.c the C model file, which includes the header) with every Function
    and its call_<name> wrapper; returns the file names."""
    base = f"{Path(model.c_file).stem}_generated"
    generator = ca.CodeGenerator(f"{base}.c", {"with_header": True, "casadi_int": "int"})
    for function in model.functions:
        generator.add(densified(function))
    previous = os.getcwd()
    os.chdir(folder)
    try:
        generator.generate()
    finally:
        os.chdir(previous)
    wrappers, declarations = [], []
    for f in model.functions:
        name = f.name()
        signature = f"int call_{name}(const double **arg, double **res)"
        declarations.append(f"{signature};")
        wrappers.append(
            f"{signature} {{\n"
            f"    const double *args[{max(f.sz_arg(), 1)}];\n    double *results[{max(f.sz_res(), 1)}];\n"
            f"    int iw[{max(f.sz_iw(), 1)}];\n    double w[{max(f.sz_w(), 1)}];\n    int k;\n"
            f"    for (k = 0; k < {f.n_in()}; k++) args[k] = arg[k];\n"
            f"    for (k = 0; k < {f.n_out()}; k++) results[k] = res[k];\n"
            f"    return {name}(args, results, iw, w, 0);\n}}\n"
        )
    with open(folder / f"{base}.c", "a") as source:
        source.write("\n/* Wrappers with work arrays sized by fmus/native/generate.py */\n" + "\n".join(wrappers))
    with open(folder / f"{base}.h", "a") as header:
        header.write("\n" + "\n".join(declarations) + "\n")
    return f"{base}.c", f"{base}.h"


def model_description(model: NativeModel, guid: str, sources: list[str]) -> Element:
    """modelDescription.xml (FMI 2.0 co-simulation) of the model; ``sources``: the C files in sources/."""
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": model.identifier, "guid": guid, "description": model.description,
        "generationTool": "balloon-cosim native (fmus/native/generate.py, CasADi " + ca.__version__ + ")",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0",
    })
    co_simulation = SubElement(root, "CoSimulation", {
        "modelIdentifier": model.identifier, "canHandleVariableCommunicationStepSize": "true",
        "canGetAndSetFMUstate": "true", "canSerializeFMUstate": "true", "canBeInstantiatedOnlyOncePerProcess": "false",
    })
    files = SubElement(co_simulation, "SourceFiles")  # FMI 2.0's list of the sources (fmpy's builder reads it)
    for name in sources:
        SubElement(files, "File", {"name": name})
    write_unit_definitions(root, sorted({v.unit for v in model.variables if v.type == "Real" and v.unit}))
    variables = SubElement(root, "ModelVariables")
    index = {}
    for vr, v in enumerate(model.variables):
        attributes = {"name": v.name, "valueReference": str(vr), "causality": v.causality,
                      "variability": v.variability, "description": v.description}
        if v.causality == "parameter":
            attributes["initial"] = "exact"
        scalar = SubElement(variables, "ScalarVariable", attributes)
        typed = SubElement(scalar, v.type)
        if v.causality != "output" and v.start is not None:
            typed.set("start", _xml_start(v))
        if v.type == "Real" and v.unit:
            typed.set("unit", v.unit)
        declare_range(typed, v)
        index[v.name] = vr + 1
    write_model_structure(SubElement(root, "ModelStructure"), model.variables, index)
    write_build_parameters(root, model.build_parameters)
    indent(root, space="  ")
    return root


def _xml_start(v: Variable) -> str:
    if v.type == "Boolean":
        return "true" if v.start else "false"
    if v.type == "Real":
        return repr(float(v.start))
    return str(v.start)


def build_description(model: NativeModel, sources: list[str]) -> Element:
    """sources/buildDescription.xml, which fmpy.build.build_platform_binary (CMake) reads."""
    root = Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    configuration = SubElement(root, "BuildConfiguration", {"modelIdentifier": model.identifier})
    files = SubElement(configuration, "SourceFileSet", {"language": "C99"})
    for name in sources:
        SubElement(files, "SourceFile", {"name": name})
    indent(root, space="  ")
    return root


def fmi_headers_folder() -> Path:
    """The FMI 2.0 headers that fmpy ships."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_library(source_dir: Path, sources: list[str], library: Path) -> None:
    """cc CFLAGS -o library sources -lm; NativeBuildError with the compiler's output."""
    compiler = c_compiler()
    if compiler is None:
        raise NativeBuildError(no_compiler_reason())
    library.parent.mkdir(parents=True, exist_ok=True)
    # Compiled in the sources' folder with relative names: the binary holds no build path (reproducible builds).
    command = [*compiler, *CFLAGS, "-I", ".", "-o", str(Path(library).resolve()), *sources, "-lm"]
    done = subprocess.run(command, capture_output=True, text=True, check=False, cwd=source_dir)
    if done.returncode != 0:
        raise NativeBuildError(f"{' '.join(command)}\n{done.stderr.strip()[-4000:]}")


def build_native(model: NativeModel, out: Path) -> Path:
    """Generate, compile and pack ``model`` into ``out/<id>.fmu``; returns its path."""
    digest = hashlib.sha256(repr([(v.name, v.type, v.causality) for v in model.variables]).encode()).hexdigest()
    guid = str(uuid.UUID(digest[:32]))
    with tempfile.TemporaryDirectory(prefix="cosim-native-") as scratch:
        root = Path(scratch)
        sources_dir = root / "sources"
        sources_dir.mkdir()
        for name in (*COMMON_SOURCES, model.c_file):
            shutil.copy(C_SOURCES / name, sources_dir / name)
        for path in model.library_sources:
            shutil.copy(path, sources_dir / path.name)
        for name in FMI_HEADERS:
            shutil.copy(fmi_headers_folder() / name, sources_dir / name)
        (sources_dir / "model_variables.h").write_text(variables_header(model, guid))
        for name, text in model.generated_sources.items():
            (sources_dir / name).write_text(text)
        generated_c, _generated_h = generated_functions(model, sources_dir)
        c_sources = ["fmi2_cs.c", model.c_file, generated_c, *model.generated_sources,
                     *(p.name for p in model.library_sources if p.suffix == ".c" and p.name not in model.included_only)]
        ElementTree(build_description(model, c_sources)).write(sources_dir / "buildDescription.xml",
                                                               encoding="UTF-8", xml_declaration=True)
        ElementTree(model_description(model, guid, c_sources)).write(root / "modelDescription.xml",
                                                                     encoding="UTF-8", xml_declaration=True)
        compile_library(sources_dir, c_sources, root / "binaries" / "linux64" / f"{model.identifier}.so")
        out.mkdir(parents=True, exist_ok=True)
        target = out / f"{model.identifier}.fmu"
        write_reproducible_zip(target, folder_entries(root))
    return target


if __name__ == "__main__":  # pragma: no cover - a debugging aid: python fmus/native/generate.py Ugv OUT
    sys.path.insert(0, str(HERE))
    from models import NATIVE_MODELS

    print(build_native(NATIVE_MODELS[sys.argv[1]](), Path(sys.argv[2])))
