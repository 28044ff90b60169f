"""Run a scenario's FMUs in master.c, a co-simulation master in C, with an empty environment (no Python in the
host): write its plan from the .ssp, compile it, run it, and write the probed variables to a CSV file.

    python examples/c_master/run.py SCENARIO.ssp --out DIR [--probe COMPONENT.VARIABLE ...]

DIR gets plan.txt (what master.c reads: master.c's header), fmus/ (each component's FMU unpacked), master (the
compiled program) and results.csv (time, then each probe, at every base step; default probes: the plant's
payload position). The plan holds what the scenario says: each component's FMU and communication step, its
parameter values, the connections by value reference, the start, stop and base step.
Exit codes: master.c's (0 every call returned fmi2OK, 1 an FMU call failed, 2 a bad plan), 2 for a bad
argument. Needs a C compiler (`cc`, or $CC) and fmpy's FMI headers.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
MASTER_SOURCE = HERE / "master.c"
DEFAULT_PROBES = ("plant.payload.x", "plant.payload.y", "plant.payload.z")
TYPE_CODES = {"Real": "r", "Integer": "i", "Boolean": "b", "String": "s", "Enumeration": "i"}


def compile_master(out: Path) -> Path:
    """master.c compiled to ``out`` against fmpy's FMI 2.0 headers."""
    import fmpy

    headers = Path(fmpy.__file__).parent / "c-code"
    compiler = shlex.split(os.environ.get("CC", "cc"))
    subprocess.run([*compiler, "-std=c99", "-Wall", "-Werror", "-I", str(headers), "-o", str(out), str(MASTER_SOURCE),
                    "-ldl"], check=True, capture_output=True, text=True)
    return out


def write_plan(archive: Path, folder: Path, probes: list[tuple[str, str]]) -> Path:
    """``folder``/plan.txt for the scenario ``archive``: its components (unpacked under ``folder``/fmus), their
    start values and steps, its connections by value reference, and the Real ``probes`` (component, variable)."""
    from fmpy import read_model_description

    from orchestrator.run import load_scenario

    scenario = load_scenario(archive)
    lines, variables = [], {}
    for component in scenario.components:
        unpacked = folder / "fmus" / component.name
        with zipfile.ZipFile(component.fmu) as fmu:
            fmu.extractall(unpacked)
        md = read_model_description(str(unpacked))
        variables[component.name] = {v.name: v for v in md.modelVariables}
        library = unpacked / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        lines.append(f"fmu {component.name} {library} {md.guid} {(unpacked / 'resources').as_uri()} "
                     f"{scenario.step_of(component.name)}")
    for component in scenario.components:
        for name, value in component.parameters.items():
            v = variables[component.name][name]
            text = str(int(value)) if v.type == "Boolean" else (repr(float(value)) if v.type == "Real" else str(value))
            lines.append(f"set {component.name} {TYPE_CODES[v.type]} {v.valueReference} {text}")
    for c in scenario.connections:
        source = variables[c.source.component][c.source.variable]
        target = variables[c.target.component][c.target.variable]
        lines.append(f"connect {c.source.component} {TYPE_CODES[source.type]} {source.valueReference} "
                     f"{c.target.component} {target.valueReference}")
    for component, name in probes:
        v = variables.get(component, {}).get(name)
        if v is None or v.type != "Real":
            raise SystemExit(f"--probe {component}.{name}: not a Real variable of the scenario's components")
        lines.append(f"probe {component} {v.valueReference}")
    lines.append(f"run {scenario.start_ns} {scenario.stop_ns} {scenario.base_step_ns}")
    plan = folder / "plan.txt"
    plan.write_text("\n".join(lines) + "\n")
    return plan


def run_master(master: Path, plan: Path) -> subprocess.CompletedProcess:
    """master.c on ``plan`` under `env -i`: nothing of this environment reaches the host."""
    return subprocess.run(["env", "-i", str(master), str(plan)], capture_output=True, text=True, check=False)


def main() -> int:
    """The command line of the module docstring; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", type=Path, help="an .ssp archive (cosim build makes build/scenarios/NAME.ssp)")
    parser.add_argument("--out", type=Path, required=True, help="folder for the plan, the FMUs and results.csv")
    parser.add_argument("--probe", nargs="+", default=list(DEFAULT_PROBES), metavar="COMPONENT.VARIABLE")
    args = parser.parse_args()
    if args.scenario.suffix != ".ssp" or not args.scenario.is_file():
        print(f"run.py: error: {args.scenario}: not an .ssp file", file=sys.stderr)
        return 2
    probes = [tuple(p.split(".", 1)) for p in args.probe]
    if any(len(p) != 2 for p in probes):
        print("run.py: error: --probe takes COMPONENT.VARIABLE", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    plan = write_plan(args.scenario, args.out, probes)
    done = run_master(compile_master(args.out / "master"), plan)
    sys.stderr.write(done.stderr)
    rows = [",".join(line.split()) for line in done.stdout.splitlines()]
    (args.out / "results.csv").write_text("\n".join([",".join(["time", *args.probe]), *rows]) + "\n")
    print(f"master.c exited {done.returncode} after {len(rows)} rows; results in {args.out / 'results.csv'}")
    return done.returncode


if __name__ == "__main__":
    raise SystemExit(main())
