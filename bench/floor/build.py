"""Build the native floor for a scenario: generate floor_plan.h and link the FMU sources into floor.c.

Each FMU's sources (its sources/ folder, listed in its modelDescription.xml) are compiled with
build_fmu.py's release flags, partially linked into one object, and their symbols made unique with
objcopy: the fmi2* entry points become <Name>_fmi2*, everything else (hidden visibility) local.
fmpy's fmi2Functions.h ignores FMI2_FUNCTION_PREFIX (it is patched to "add no prefix"), which is
why the renaming is done on the objects rather than with -DFMI2_FUNCTION_PREFIX.
"""
from __future__ import annotations

import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree

from vsj_cosim.fmi.types import TYPE_CODES
from vsj_cosim.master.plan import compile_plan
from vsj_cosim.master.run import plan_order
from vsj_cosim.system.scenario import Scenario

from vsj_cosim import fmubuild

HERE = Path(__file__).resolve().parent
FMI_FUNCTIONS = {
    "instantiate": "fmi2Instantiate", "free_instance": "fmi2FreeInstance", "setup_experiment": "fmi2SetupExperiment",
    "enter_init": "fmi2EnterInitializationMode", "exit_init": "fmi2ExitInitializationMode",
    "terminate": "fmi2Terminate", "do_step": "fmi2DoStep", "get_real": "fmi2GetReal", "set_real": "fmi2SetReal",
    "get_integer": "fmi2GetInteger", "set_integer": "fmi2SetInteger", "get_boolean": "fmi2GetBoolean",
    "set_boolean": "fmi2SetBoolean",
}
MAX_BATCH = 64


def _run(cmd: list[str], cwd: Path | None = None) -> str:
    result = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True)
    if result.returncode != 0:
        raise RuntimeError(f"$ {' '.join(cmd)}\n{result.stdout}{result.stderr}")
    return result.stdout


def model_object(name: str, fmu: Path, work: Path) -> Path:
    """<work>/<name>.o: the FMU's own sources/ as one object whose only globals are <name>_fmi2*.

    The sources come out of the .fmu file itself, so the floor runs exactly the code that the
    other contenders load from that file."""
    sources = work.resolve() / name / "src"
    if sources.exists():
        shutil.rmtree(sources)
    sources.mkdir(parents=True)
    with zipfile.ZipFile(fmu) as z:
        for entry in z.namelist():
            if entry.startswith("sources/") and not entry.endswith("/"):
                (sources / Path(entry).name).write_bytes(z.read(entry))
        root = ElementTree.fromstring(z.read("modelDescription.xml"))
    source_files = [f.get("name") for f in root.findall("./CoSimulation/SourceFiles/File")]
    if not source_files:
        raise RuntimeError(f"{fmu} lists no source files: the floor needs a source FMU")
    obj_dir = work.resolve() / name
    obj_dir.mkdir(parents=True, exist_ok=True)
    cc, include = fmubuild.find_compiler(), fmubuild.fmpy_include_dir()
    flags = fmubuild.WARN_FLAGS + [f for f in fmubuild.RELEASE_FLAGS if f != "-shared"]
    objects = []
    for src in source_files:
        obj = obj_dir / (Path(src).stem + ".o")
        _run([cc, *flags, "-I.", f"-I{include}", "-c", src, "-o", str(obj)], cwd=sources)
        objects.append(str(obj))
    combined = obj_dir / "combined.o"
    _run(["ld", "-r", "-o", str(combined), *objects])
    symbols = [line.split()[-1] for line in _run(["nm", "--defined-only", "-g", str(combined)]).splitlines()
               if line.split() and line.split()[-1].startswith("fmi2")]
    out = work / f"{name}.o"
    renames = [arg for s in symbols for arg in ("--redefine-sym", f"{s}={name}_{s}")]
    _run(["objcopy", "--localize-hidden", *renames, str(combined), str(out)])
    leftover = [line for line in _run(["nm", "--defined-only", "-g", str(out)]).splitlines()
                if not line.split()[-1].startswith(f"{name}_fmi2")]
    if leftover:
        raise RuntimeError(f"{name}: symbols still global after renaming: {leftover}")
    return out


def plan_header(scenario: Scenario) -> tuple[str, list[str]]:
    """floor_plan.h for the scenario (instances indexed by stepping order) and the model names."""
    order, _reason = plan_order(scenario)
    index = {name: i for i, name in enumerate(order)}
    var = scenario.system.variables
    models = []
    for name in order:
        from vsj_cosim.fmi.fmus import model_description  # noqa: PLC0415

        md = model_description(scenario.system.instances[name].fmu)
        models.append((name, md.coSimulation.modelIdentifier, md.guid))
    conns = [(index[c.src_instance], var[c.src_instance][c.src_variable].vr, index[c.dst_instance],
              var[c.dst_instance][c.dst_variable].vr, TYPE_CODES[var[c.dst_instance][c.dst_variable].type],
              TYPE_CODES[var[c.dst_instance][c.dst_variable].type])  # (source kind, destination kind)
             for c in scenario.system.connections]
    record = []
    for ref in scenario.experiment.record:
        inst, v = ref.split(".", 1)
        record.append((index[inst], var[inst][v].vr, TYPE_CODES[var[inst][v].type]))
    plan = compile_plan(conns, list(range(len(order))), record)
    lines = ["/* Generated by bench/floor/build.py from " + str(scenario.path) + ": do not edit. */"]
    for ident in sorted({m[1] for m in models}):
        for fn in FMI_FUNCTIONS.values():
            lines.append(f"{fn}TYPE {ident}_{fn};")
    lines += [f"#define N_INSTANCES {len(order)}", f"#define N_RECORD {len(record)}",
              f"#define STORE_REAL {plan.sizes[0]}", f"#define STORE_INTEGER {plan.sizes[1]}",
              f"#define STORE_BOOLEAN {plan.sizes[2]}",
              f"#define ALGORITHM {0 if scenario.experiment.algorithm == 'gauss-seidel' else 1}",
              f"#define START_TIME {scenario.experiment.start_time!r}",
              f"#define TOLERANCE_DEFINED {0 if scenario.experiment.tolerance is None else 1}",
              f"#define TOLERANCE {0.0 if scenario.experiment.tolerance is None else scenario.experiment.tolerance!r}",
              "static const int ORDER[N_INSTANCES] = {" + ", ".join(map(str, range(len(order)))) + "};",
              "static const FloorModel MODELS[N_INSTANCES] = {"]
    for name, ident, guid in models:
        fns = ", ".join(f"{ident}_{fn}" for fn in FMI_FUNCTIONS.values())
        lines.append(f'    {{"{name}", "{guid}", {fns}}},')
    lines.append("};")
    for label, batches in (("FETCH", plan.fetch), ("PUSH", plan.push)):
        flat, first = [], [0]
        for per in batches:
            flat += per
            first.append(len(flat))
        for k, b in enumerate(flat):
            if len(b.vrs) > MAX_BATCH:
                raise RuntimeError(f"floor: a batch of {len(b.vrs)} values exceeds MAX_BATCH = {MAX_BATCH}")
            lines.append(f"static const fmi2ValueReference {label}_VR{k}[] = {{{', '.join(map(str, b.vrs))}}};")
            lines.append(f"static const int {label}_SRC{k}[] = {{{', '.join(map(str, b.src or [0]))}}};")
        lines.append(f"static const int {label}_FIRST[N_INSTANCES + 1] = {{{', '.join(map(str, first))}}};")
        lines.append(f"static const FloorBatch {label}[{max(1, len(flat))}] = {{")
        lines += [f"    {{{b.inst}, {b.type}, {len(b.vrs)}, {b.offset}, {label}_VR{k}, {label}_SRC{k}}},"
                  for k, b in enumerate(flat)] or ["    {0, 0, 0, 0, NULL, NULL},"]
        lines.append("};")
    params = []
    for name in order:
        for key, value in scenario.system.instances[name].parameters.items():
            info = var[name][key]
            typ = TYPE_CODES[info.type]
            real = float(value) if typ == 0 else 0.0
            integer = int(value) if typ != 0 else 0
            params.append(f"    {{{index[name]}, {typ}, {info.vr}, {real!r}, {integer}}},")
    lines.append(f"#define N_PARAMETERS {len(params)}")
    lines.append(f"static const FloorParameter PARAMETERS[{max(1, len(params))}] = {{")
    lines += params or ["    {0, 0, 0, 0.0, 0},"]
    lines.append("};")
    lines.append("static const int COLUMN_TYPE[N_RECORD] = {" + ", ".join(str(t) for t, _ in plan.columns) + "};")
    lines.append("static const int COLUMN_INDEX[N_RECORD] = {" + ", ".join(str(i) for _, i in plan.columns) + "};")
    return "\n".join(lines) + "\n", sorted({m[1] for m in models})


def build_floor(scenario: Scenario, work: Path) -> Path:
    """Compile the floor program for `scenario` into `work` and return its path."""
    work = work.resolve()
    work.mkdir(parents=True, exist_ok=True)
    header, model_names = plan_header(scenario)
    (work / "floor_plan.h").write_text(header)
    fmu_of = {}
    for spec in scenario.system.instances.values():
        from vsj_cosim.fmi.fmus import model_description  # noqa: PLC0415

        fmu_of[model_description(spec.fmu).coSimulation.modelIdentifier] = spec.fmu
    objects = [str(model_object(name, fmu_of[name], work)) for name in model_names]
    exe = work / "floor"
    cc, include = fmubuild.find_compiler(), fmubuild.fmpy_include_dir()
    _run([cc, *fmubuild.WARN_FLAGS, "-O2", f"-I{work}", f"-I{include}", str(HERE / "floor.c"), *objects, "-lm",
          "-o", str(exe)])
    return exe
