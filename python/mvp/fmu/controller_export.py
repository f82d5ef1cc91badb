"""Export the controller FMU ``fmus/Controller.fmu`` from ``modelica/MVP/Controller.mo``.

The steps, top-down (``export_controller`` runs them):

1. Rumoca's ``galec-production`` target turns the Modelica block
   ``MVP.Controller`` into C99 (``MVP_Controller.c/.h`` and the shared
   ``rumoca_galec_kernels.c/.h``) plus a manifest of the block's variables
   (``AlgorithmCode/manifest.xml``: name, block causality, type, dimensions,
   start values).
2. Units and descriptions come from the same model flattened by Rumoca.
3. The FMU's variables are the block's inputs, outputs and tunable parameters,
   scalarised as ``name[i]`` (``name[i,j]`` for matrices, row-major). The value
   reference of a variable is its position in that list.
4. From that one list this module writes both ``modelDescription.xml`` and the
   runtime's variable table (``controller_interface.c``, with the texts of the
   parameter problems taken from the ``problem*`` constants of
   ``MVP.ControlFunctions``), so the two cannot disagree.
5. It zips a source FMU (FMI 2.0 Co-Simulation, ``<SourceFiles>`` listed for
   ``fmpy.build``) with the runtime (``fmus/runtime``) and the glue
   (``fmus/controller``), byte-reproducibly, and writes ``fmus/Controller.stamp``.

Variable names and state codes are those of ``modelica/MVP/Controller.mo``
(see its header); ``python -m mvp.fmu.controller_export`` runs the export.

Parameters of the law worth knowing (all documented in the modelDescription.xml):

- ``modelUpdate`` (Integer, default 1): 0 is the paper's law, eq. (12) with the
  fixed model H(w) computed from the controller's model parameters; 1 corrects
  each line's H before every update by a secant (Broyden) step from the last
  two drive levels and their measured phasors,
  ``H_i <- H_i + (dF - H_i dA) dA^H / (dA^H dA)``. ``secantMinStep`` (default
  0.01) skips a line whose step ``|dA|`` is below that fraction of its target
  norm (noise-sized corrections); output ``secantUpdates[i]`` counts the
  updates of line i. ``tests/oracles/control_law.py`` is the float64 mirror of both laws (a test oracle).
- ``ioDelay`` (Real, s, default 0): the loop's known transport delay from drive to
  measurement (a rig's I/O latency; the master sets it to commandLeadSamples x
  samplePeriod for the hardware adapter in real-time mode). At the configuration
  tick every line's model is rotated, ``H_i <- H_i e^{+j w_i ioDelay}``, since a
  delayed plant answers ``G e^{-j w ioDelay}``. Must be >= 0 and below settleTime
  (``problemIoDelay``, "ioDelay: ..." in the log); settleTime itself must be > 0
  (``problemSettleTime``, "settleTime: ...").
- Parameter checks: ``parameterProblem`` is 0 or the code of the first invalid
  parameter. Codes and messages are one table, the ``problem*`` constants of
  ``MVP.ControlFunctions`` (``constant Integer problemX = code "name: what is
  required";``): :func:`problem_texts` reads them in code order into
  ``CONTROLLER_PROBLEMS`` of ``controller_interface.c``, from which the runtime
  logs "invalid parameter <text>" when fmi2ExitInitializationMode fails.
- A window with a non-finite sample stops the controller (state 7) and reports
  ``maxAmpErrPct`` and ``maxPhaseErrDeg`` as NaN (``ControlFunctions.maxAbs`` and
  ``nonFiniteMark``; GALEC's own ``max`` would drop the NaN).
- ``enable`` (Real input, start 1): while >= 0.5 the law runs as described (bit for
  bit as without the input). Below 0.5 (or NaN) the drive ramps from its present
  value down to zero over ``rampTime`` (raised cosine) and is held at zero in state
  8 "disabled" (not terminal: monitoring masters keep stepping); a window being
  measured is discarded. Back at >= 0.5 the drive ramps up to the current level F_j
  (as state 1, over ``rampTime``, ``initialRampTime`` for F_0), then settles and
  measures F_j again, and the iteration goes on from there. The input is read at
  every tick and acted on from the next one (one sample of latency). A stop (states
  6, 7) is not left by enabling again. GALEC's startup leaves inputs at zero, so the
  export adds the inputs' non-zero start values to ``Controller_startup``
  (:func:`apply_input_starts`).
- ``noiseWindows`` (default 0), ``identification`` (default 0) and the guards and finishing
  (``warnErrPct``, ``abortErrPct``, ``growthTolPct``, ``stallIterations``, ``windowMaxFactor``):
  the noise check with the drive off, the identification of H at the lines before F_0, the
  warning/abort limits and step control, and the noise-aware finishing, as the header of
  ``Controller.mo`` describes them (states 9-11, outputs ``identSnr``, ``ampCiPct`` ...).
  The FMU logs why an identification failed or a guard aborted (line, DOF, numbers). Rumoca
  folds an if-expression whose condition is a parameter alone (``if identification == 1
  then A else B`` on arrays) with the parameter's default: write such a choice as a blend.
- The controller's model of the plant extends ``MVP.PlatformData`` (the plant's
  parameter names and defaults), its accelerometer layout too (``nSensors``,
  ``sensorPosition``, ``sensorDirection``: its calibration). The 6-DOF acceleration is the
  least squares of the channels in use; with more than six, every window checks each
  channel against the others and names (and by default excludes) one that disagrees
  (outputs ``sensorStatus``, ``sensorErrPct``, ``sensorScore``, ``suspectChannel``; the FMU
  logs the channel, its place and the numbers). The decisions this check feeds read only
  pre() values or Reals computed from them, so a channel excluded at an evaluation tick
  leaves that same window's fit through a Real-only chain (GALEC rule 1).
"""
from __future__ import annotations

import hashlib
import re
import shutil
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import fmpy

from mvp.fmu.packaging import RUNTIME_CAUSALITY, add_unit_definitions, c_string, variable_table_c, write_fmu
from mvp.paths import FMUS_DIR, MODELICA_DIR, REPO, source_fmu
from mvp.fmu.stamps import write_stamp

MODEL_NAME = "MVP.Controller"
MODEL_IDENTIFIER = "Controller"
RUNTIME_DIR = FMUS_DIR / "runtime"
GLUE_DIR = FMUS_DIR / "controller"
PACKAGE_DIR = MODELICA_DIR / "MVP"
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
#: the Modelica files the controller is made from (the plant's files are not)
MODELICA_SOURCES = ("package.mo", "PlatformData.mo", "Functions.mo", "ControlFunctions.mo", "Controller.mo")

FMI_CAUSALITY = {"input": "input", "output": "output", "tunableParameter": "parameter"}
C_TYPES = {"Real": ("VAR_REAL", "STORE_FLOAT32", "float"),
           "Integer": ("VAR_INTEGER", "STORE_INT32", "int32_t"),
           "Boolean": ("VAR_BOOLEAN", "STORE_BOOL", "bool")}


@dataclass(frozen=True)
class Scalar:
    """One FMU variable: a scalar element of a block variable."""
    name: str            # FMI name, e.g. "targetAmp[7]"
    block_name: str      # field of ControllerState, e.g. "targetAmp"
    flat_index: int      # element index in the field (row-major), 0 for scalars
    type: str            # "Real", "Integer", "Boolean"
    causality: str       # FMI: "input", "output", "parameter"
    start: str | None    # start value as text
    unit: str | None
    description: str | None


# ---- 1. GALEC code generation ------------------------------------------------------

def sources() -> list[Path]:
    """Every file the controller FMU is made from (what its stamp records)."""
    files = [PACKAGE_DIR / name for name in MODELICA_SOURCES]
    files += sorted(RUNTIME_DIR.glob("*.[ch]")) + sorted(GLUE_DIR.glob("*.[ch]"))
    return files + [Path(__file__).resolve()]


def _load_model():
    import rumoca
    session = rumoca.Session(roots=[str(MODELICA_DIR)])
    return rumoca, session.load(str(PACKAGE_DIR / "package.mo"), model=MODEL_NAME)


def generate_block(out_dir: Path) -> tuple[Path, Path]:
    """Run the galec-production target; returns (C code folder, Algorithm Code manifest)."""
    _, model = _load_model()
    model.codegen("galec-production").save_all(str(out_dir))
    code_dir, manifest = out_dir / "ProductionCode", out_dir / "AlgorithmCode" / "manifest.xml"
    apply_input_starts(code_dir / "MVP_Controller.c", manifest)
    _inline_copies(code_dir / "MVP_Controller.c")
    return code_dir, manifest


#: the kernels' include in the generated block (the inline copies go after it)
_KERNELS_ANCHOR = '#include "rumoca_galec_kernels.h"\n'
#: the copy kernels of rumoca_galec_kernels.c, as element types
_COPY_KERNELS = {"real": "float", "integer": "int32_t", "boolean": "bool"}


def _inline_copies(block_c: Path) -> None:
    """Make GALEC's whole-array copies in ``Controller_dostep`` inline ``memmove`` calls.

    GALEC copies every held variable into its pre() value at the end of a tick, and many
    function results into scratch, through ``rumoca_galec_copy_real`` (an element loop in another
    translation unit, called once per matrix row): about a third of a tick's instructions
    (callgrind, trial2). A ``memmove`` of the same bytes, which the compiler inlines, moves the same
    values (bit for bit), in a fifth of the time; a held matrix, copied row by row, is copied as
    one block of its contiguous rows."""
    code = block_c.read_text()
    if code.count(_KERNELS_ANCHOR) != 1 or "rumoca_galec_copy_real(" not in code:
        raise ValueError(f"{block_c.name}: the kernels' include or the copy calls are not as expected")
    defs = ["#include <string.h>\n",
            "/* mvp.fmu.controller_export: the copy kernels inline (same bytes moved, no call per row) */\n"]
    defs += [f"#define rumoca_galec_copy_{kind}(count, target, source) "
             f"((void)memmove((target), (source), (size_t)(count) * sizeof({c_type})))\n"
             for kind, c_type in _COPY_KERNELS.items()]
    code, held = _ROW_COPY.subn(lambda m: f"{m['indent']}rumoca_galec_copy_real(INT32_C({int(m['rows']) * int(m['cols'])}), "
                                f"&self->previous_{m['name']}[0][0], &self->{m['name']}[0][0]);", code)
    if held == 0:
        raise ValueError(f"{block_c.name}: no row-by-row pre() copy of a matrix found (the generated code changed)")
    block_c.write_text(code.replace(_KERNELS_ANCHOR, _KERNELS_ANCHOR + "".join(defs)))


#: a held matrix copied into its pre() value row by row (one copy of the contiguous rows instead)
_ROW_COPY = re.compile(
    r"(?P<indent>[ ]*)for \(int32_t rumoca_galec_copy_0 = INT32_C\(0\);\s*rumoca_galec_copy_0 < INT32_C\((?P<rows>\d+)\);"
    r"\s*\+\+rumoca_galec_copy_0\) \{\s*rumoca_galec_copy_real\(INT32_C\((?P<cols>\d+)\), "
    r"self->previous_(?P<name>\w+)\[rumoca_galec_copy_0\], self->(?P=name)\[rumoca_galec_copy_0\]\);\s*\}")


def _startup_anchor(block: str) -> str:
    """The first statement of the generated ``<block>_startup`` (the input starts go after it)."""
    return (f"void {block}_startup({block}State *self) {{\n    (void)self;\n"
            "    self->rumoca_galec_error_signal_status = UINT32_C(0);\n")


def apply_input_starts(block_c: Path, manifest: Path, block: str = MODEL_IDENTIFIER,
                       exporter: str = "mvp.fmu.controller_export") -> None:
    """Make ``<block>_startup`` (the Controller's, or another block's of the same export) give every
    input with a non-zero start value that value; ``exporter`` is named in the added lines' comment.

    GALEC's startup sets parameters and states but leaves the inputs as they are (zero in a
    fresh instance), while modelDescription.xml declares the inputs' start values, which a
    master that never sets an input relies on (``enable``, start 1: the controller runs)."""
    lines = []
    for var in ET.parse(manifest).getroot().find("Variables"):
        if var.get("blockCausality") != "input" or not var.get("start"):
            continue
        starts = [float(x) for x in var.get("start").split()]
        if not any(starts):
            continue
        if var.tag != "RealVariable" or len(list(var.iter("Dimension"))) > 1:
            raise ValueError(f"input {var.get('name')}: only Real scalars and vectors get start values")
        name = var.get("name")
        targets = [f"self->{name}"] if not list(var.iter("Dimension")) else \
            [f"self->{name}[{k}]" for k in range(len(starts))]
        lines += [f"    {t} = {x!r}f; /* input start ({exporter}) */\n" for t, x in zip(targets, starts)]
    if not lines:
        return
    code, anchor = block_c.read_text(), _startup_anchor(block)
    if code.count(anchor) != 1:
        raise ValueError(f"{block_c.name}: {block}_startup is not as expected; cannot set the input starts")
    block_c.write_text(code.replace(anchor, anchor + "".join(lines)))


# ---- 2.-3. the FMU's variables --------------------------------------------------------

def fmu_variables(manifest: Path, model=None) -> list[Scalar]:
    """The block's inputs, outputs and tunable parameters, scalarised, in manifest order, with the
    units and descriptions of ``model`` (the loaded Rumoca model; the Controller's by default)."""
    flat = (model if model is not None else _load_model()[1]).to_dict("flat")["variables"]
    meta = {name: (v.get("unit"), v.get("description")) for name, v in flat.items()}
    scalars: list[Scalar] = []
    for var in ET.parse(manifest).getroot().find("Variables"):
        causality = FMI_CAUSALITY.get(var.get("blockCausality"))
        if causality is None:
            continue
        vtype = var.tag.removesuffix("Variable")
        dims = [int(d.get("size")) for d in var.iter("Dimension")]
        starts = var.get("start", "").split()
        unit, description = meta.get(var.get("name"), (None, None))
        count = 1
        for d in dims:
            count *= d
        if starts and len(starts) != count:
            raise ValueError(f"{var.get('name')}: {len(starts)} start values for {count} elements")
        for k in range(count):
            index, rest = [], k
            for d in reversed(dims):
                index.append(rest % d + 1)
                rest //= d
            suffix = "[" + ",".join(str(i) for i in reversed(index)) + "]" if dims else ""
            scalars.append(Scalar(var.get("name") + suffix, var.get("name"), k, vtype, causality,
                                  starts[k] if starts else None, unit, description))
    return scalars


def problem_texts(functions: str = "ControlFunctions") -> list[str]:
    """Texts of the problem codes 1..N ('name: what is required') of the package ``functions``
    (MVP.ControlFunctions for the Controller, MVP.SweepFunctions for the SweepController)."""
    source = (PACKAGE_DIR / f"{functions}.mo").read_text()
    found = {int(code): text for code, text in
             re.findall(r'constant Integer problem\w+ = (\d+) "([^"]*)";', source)}
    if sorted(found) != list(range(1, len(found) + 1)):
        raise ValueError(f"{functions} problem codes are not 1..N: {sorted(found)}")
    return [found[k] for k in sorted(found)]


# ---- 4. modelDescription.xml and the C variable table -----------------------------------

def _start_text(s: Scalar) -> str:
    if s.type == "Real":
        return repr(float(s.start))
    if s.type == "Integer":
        return str(int(float(s.start)))
    return "true" if s.start in ("true", "1") else "false"


def model_description(scalars: list[Scalar], guid: str, sources: list[str], sample_period_s: float) -> str:
    """The FMI 2.0 modelDescription.xml of the controller FMU."""
    root = ET.Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": MODEL_NAME, "guid": guid,
        "description": "Iterative frequency-response controller of the 6-MVP (eq. 12), one sample per tick",
        "generationTool": "rumoca galec-production + mvp.fmu.controller_export",
        "variableNamingConvention": "structured", "numberOfEventIndicators": "0"})
    cs = ET.SubElement(root, "CoSimulation", {
        "modelIdentifier": MODEL_IDENTIFIER, "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "false", "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false"})
    files = ET.SubElement(cs, "SourceFiles")
    for name in sources:
        ET.SubElement(files, "File", {"name": name})
    units = ET.SubElement(root, "UnitDefinitions")
    add_unit_definitions(units, {s.unit for s in scalars if s.unit})
    categories = ET.SubElement(root, "LogCategories")
    for name, text in (("logStatusError", "errors, e.g. an invalid parameter at initialization"),
                       ("logStatusWarning", "warnings, e.g. a stop on the force limit"),
                       ("logEvents", "state changes of the controller")):
        ET.SubElement(categories, "Category", {"name": name, "description": text})
    ET.SubElement(root, "DefaultExperiment", {"startTime": "0.0", "stepSize": repr(sample_period_s)})
    variables = ET.SubElement(root, "ModelVariables")
    for vr, s in enumerate(scalars):
        attrs = {"name": s.name, "valueReference": str(vr), "causality": s.causality,
                 "variability": "fixed" if s.causality == "parameter" else "discrete"}
        if s.description:
            attrs["description"] = s.description
        if s.causality == "output":
            attrs["initial"] = "calculated"
        elif s.causality == "parameter":
            attrs["initial"] = "exact"
        sv = ET.SubElement(variables, "ScalarVariable", attrs)
        type_attrs = {}
        if s.type == "Real" and s.unit:
            type_attrs["unit"] = s.unit
        if s.causality != "output":
            type_attrs["start"] = _start_text(s)
        ET.SubElement(sv, s.type, type_attrs)
    structure = ET.SubElement(root, "ModelStructure")
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for index, s in enumerate(scalars, start=1):
        if s.causality == "output":
            ET.SubElement(outputs, "Unknown", {"index": str(index)})
            ET.SubElement(initial, "Unknown", {"index": str(index)})
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"


def interface_c(scalars: list[Scalar], guid: str, problems: list[str]) -> str:
    """controller_interface.c: GUID, variable table and problem texts for the runtime."""
    causality = RUNTIME_CAUSALITY
    rows = []
    for vr, s in enumerate(scalars):
        vtype, storage, ctype = C_TYPES[s.type]
        offset = f"offsetof(struct ModelData, block.{s.block_name})"
        if s.flat_index:
            offset += f" + {s.flat_index} * sizeof({ctype})"
        rows.append(f"    /* {vr:3d} */ {{{c_string(s.name)}, {vtype}, {storage}, {causality[s.causality]}, {offset}, 0}},")
    texts = "\n".join(f"    {c_string(t)}," for t in problems)
    return f"""/* controller_interface.c - GENERATED by python/mvp/fmu/controller_export.py; do not edit.
 *
 * The Controller FMU's variables for the runtime (value reference = index),
 * the same list as modelDescription.xml, and the texts of the parameter problems.
 */
#include "controller_model.h"

{variable_table_c(guid, rows)}

const char *const CONTROLLER_PROBLEMS[] = {{
{texts}
}};
const size_t CONTROLLER_N_PROBLEMS = sizeof(CONTROLLER_PROBLEMS) / sizeof(CONTROLLER_PROBLEMS[0]);
"""


# ---- 5. packing -------------------------------------------------------------------------

def packed_sources(block_files: dict[str, bytes], scalars: list[Scalar], glue_dir: Path,
                   guid_name: str) -> tuple[dict[str, bytes], str, list[str]]:
    """What a block's source FMU holds besides its interface and modelDescription (the Controller's,
    the SweepController's): ``sources/`` with the block's C code, the runtime, the block's glue
    (``glue_dir``) and the FMI headers; a GUID (named ``guid_name``) that changes exactly when the
    FMU's content does; the C sources the modelDescription lists (controller_interface.c last)."""
    runtime_files = {p.name: p.read_bytes() for p in sorted(RUNTIME_DIR.glob("*.[ch]"))}
    glue_files = {p.name: p.read_bytes() for p in sorted(glue_dir.glob("*.[ch]"))}
    fmi_dir = Path(fmpy.__file__).parent / "c-code"
    header_files = {name: (fmi_dir / name).read_bytes() for name in FMI_HEADERS}
    code = {**block_files, **runtime_files, **glue_files}
    c_sources = sorted(name for name in code if name.endswith(".c")) + ["controller_interface.c"]
    digest = hashlib.sha256()
    for name in sorted(code):
        digest.update(name.encode() + code[name])
    for s in scalars:
        digest.update(repr(s).encode())
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, f"{guid_name}:" + digest.hexdigest())) + "}"
    return {f"sources/{name}": content for name, content in {**code, **header_files}.items()}, guid, c_sources


def export_controller() -> list[Path]:
    """Generate and pack ``fmus/Controller.fmu``, write its stamp; returns the sources it was made from."""
    import rumoca
    with tempfile.TemporaryDirectory() as tmp:
        code_dir, manifest = generate_block(Path(tmp) / "galec")
        scalars = fmu_variables(manifest)
        block_files = {p.name: p.read_bytes() for p in sorted(code_dir.glob("*.[ch]"))}
    sample_period = next(float(s.start) for s in scalars if s.name == "samplePeriod")
    files, guid, c_sources = packed_sources(block_files, scalars, GLUE_DIR, "mvp-controller")
    files["sources/controller_interface.c"] = interface_c(scalars, guid, problem_texts()).encode()
    files["modelDescription.xml"] = model_description(scalars, guid, c_sources, sample_period).encode()
    target = source_fmu(MODEL_IDENTIFIER)
    write_fmu(files, target)
    used = sources()
    write_stamp(MODEL_IDENTIFIER, used, f"rumoca {rumoca.version()} galec-production + mvp.fmu.controller_export")
    return used


def main() -> int:
    used = export_controller()
    print(f"mvp.fmu.controller_export: wrote {source_fmu(MODEL_IDENTIFIER).relative_to(REPO)} "
          f"from {len(used)} source files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
