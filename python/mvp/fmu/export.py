"""Regenerate the committed source FMUs from their sources (``make export``).

- ``SimplifiedPlant``, ``VirtualPrototype``, ``MountingLoads`` and
  ``InstrumentOnIsolator``: Rumoca's ``fmi2`` target on ``modelica/MVP`` (run in
  the FMI-enabled Rumoca of :mod:`mvp.fmu.rumoca`), post-processed here: units in
  modelDescription.xml, a reproducible GUID and model identifier, and a log
  message for every call the generated C refuses (:func:`_log_refused_calls`), outputs
  settled once per Co-Simulation step instead of once per value read
  (:func:`_settle_outputs_once`), and for the models of ``EXPONENTIAL_STEP_MODELS`` the
  exponential Co-Simulation step of ``fmus/runtime/exponential/exponential_step.c`` instead of
  Rumoca's DOPRI5 (:func:`_use_exponential_step`);
- ``Controller``: :mod:`mvp.fmu.controller_export` (Rumoca's GALEC C and the
  project's FMI runtime in ``fmus/runtime``);
- ``HardwareAdapter``: :mod:`mvp.fmu.adapter_export` (C only, no Modelica).

Each FMU gets a stamp (:mod:`mvp.fmu.stamps`) of the files it was made from;
``python -m mvp.fmu.export --check`` lists the FMUs whose stamp is stale.
"""
from __future__ import annotations

import hashlib
import json
import re
import subprocess
import tempfile
import uuid
from pathlib import Path

from mvp.fmu import stamps
from mvp.fmu.packaging import UNITS, add_unit_definitions, c_string, directory_files, write_fmu
from mvp.paths import FMUS_DIR, MODELICA_DIR

PACKAGE_DIR = MODELICA_DIR / "MVP"
#: files every plant model is made from, besides its own file
PLATFORM_SOURCES = ("package.mo", "Functions.mo", "PlatformData.mo", "PlatformParameters.mo")
#: files a plant model is made from besides the platform's and its own
MODEL_SOURCES = {"VirtualPrototype": ("PrototypeEffects.mo",)}
#: Modelica models exported with Rumoca's fmi2 target, each to fmus/<name>.fmu
MODELICA_MODELS = ("SimplifiedPlant", "VirtualPrototype", "InstrumentOnIsolator", "MountingLoads")
#: models whose Co-Simulation step is the exponential step (stiff linear parts: one derivative
#: evaluation per step instead of DOPRI5's substeps); the others keep Rumoca's DOPRI5
EXPONENTIAL_STEP_MODELS = ("VirtualPrototype",)
#: the exponential step's C, inserted into those models' model.c (not in fmus/runtime itself, whose
#: C files are compiled into every fixed-sample FMU)
EXPONENTIAL_STEP_C = FMUS_DIR / "runtime" / "exponential" / "exponential_step.c"

# Runs inside the FMI-enabled Rumoca's interpreter: argv = roots, file, model, out.
# Prints the version, then the declared unit of every variable (JSON).
_CODEGEN = """
import json, sys, rumoca
root, path, model, out = sys.argv[1:5]
m = rumoca.Session([root]).load(path, model=model)
m.codegen("fmi2").save_all(out)
print(rumoca.version())
print(json.dumps({n: v.get("unit") for n, v in m.to_dict("flat")["variables"].items() if v.get("unit")}))
"""


def modelica_sources(model: str) -> list[Path]:
    """The Modelica files ``model`` is generated from."""
    own = (*MODEL_SOURCES.get(model, ()), f"{model}.mo")
    return [PACKAGE_DIR / f for f in (*PLATFORM_SOURCES, *own)]


def plant_sources(model: str) -> list[Path]:
    """Every file ``fmus/<model>.fmu`` is made from (what its stamp records): the Modelica
    files and this module, whose post-processing is part of the FMU's C code (and the
    exponential step's C for the models that use it)."""
    extra = [EXPONENTIAL_STEP_C] if model in EXPONENTIAL_STEP_MODELS else []
    return modelica_sources(model) + extra + [Path(__file__).resolve()]


def export_plant(model: str) -> Path:
    """Generate ``fmus/<model>.fmu`` from ``modelica/MVP/<model>.mo``."""
    from mvp.fmu import rumoca as rumoca_fmi
    python = rumoca_fmi.ensure()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        done = subprocess.run(
            [str(python), "-c", _CODEGEN, str(MODELICA_DIR), str(PACKAGE_DIR / f"{model}.mo"),
             f"MVP.{model}", str(out)], capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"rumoca's fmi2 export of MVP.{model} failed:\n{done.stderr}")
        version, units = done.stdout.strip().splitlines()[-2:]
        fmu_root = _fmu_root(out)
        _name_identity(fmu_root, model, plant_sources(model))
        _add_units(fmu_root / "modelDescription.xml", {**json.loads(units), **_array_units(modelica_sources(model))})
        _log_refused_calls(fmu_root)
        _settle_outputs_once(fmu_root)
        if model in EXPONENTIAL_STEP_MODELS:
            _use_exponential_step(fmu_root)
        target = FMUS_DIR / f"{model}.fmu"
        write_fmu(directory_files(fmu_root), target)
    stamps.write_stamp(model, plant_sources(model), f"rumoca {version} fmi2 target (fmu-packaging)")
    return target


def _name_identity(fmu_root: Path, model: str, sources: list[Path]) -> None:
    """Give the generated FMU a readable model identifier and a reproducible GUID.

    Rumoca draws a random GUID at every export and derives the model
    identifier (the shared library's name and the C function prefix) from it.
    Replacing both with ``model`` and a GUID derived from the sources makes an
    export of unchanged sources byte-identical, so a stamp check is meaningful.
    """
    md = (fmu_root / "modelDescription.xml").read_text()
    old_guid = re.search(r'guid="\{([0-9a-f-]+)\}"', md).group(1)
    old_identifier = re.search(r'modelIdentifier="([^"]+)"', md).group(1)
    digest = hashlib.sha256(b"".join(Path(s).read_bytes() for s in sources)).hexdigest()
    new_guid = str(uuid.uuid5(uuid.NAMESPACE_URL, f"mvp:{model}:{digest}"))
    for path in fmu_root.rglob("*"):
        if path.is_file() and path.suffix in (".xml", ".c", ".h"):
            text = path.read_text()
            path.write_text(text.replace(old_identifier, model).replace(old_guid, new_guid))


def _array_units(sources: list[Path]) -> dict[str, list[str]]:
    """Per-element units of arrays declared ``x[n](unit = {"a", "b", ...})`` in ``sources``.

    Rumoca's flat model keeps scalar and ``each`` units but not an array of
    units (platformAccel mixes m/s2 and rad/s2), so those are read here.
    """
    found = {}
    for path in sources:
        for name, units in re.findall(r'(\w+)\[\d+\]\(unit = \{([^}]*)\}\)', Path(path).read_text()):
            found[name] = [u.strip().strip('"') for u in units.split(",")]
    return found


def _add_units(md_path: Path, units: dict[str, str | list[str]]) -> None:
    """Write the declared units into modelDescription.xml (Rumoca omits them)."""
    import xml.etree.ElementTree as ET
    tree = ET.parse(md_path)
    root = tree.getroot()
    used = set()
    for sv in root.iter("ScalarVariable"):
        real = sv.find("Real")
        name = sv.get("name")
        base = name.split("[")[0]
        unit = units.get(base)
        if real is None or unit is None or name.startswith("der("):
            continue
        if isinstance(unit, list):
            unit = unit[int(name.split("[")[1].rstrip("]").split(",")[0]) - 1]
        if unit not in UNITS:
            raise ValueError(f"{md_path}: unit {unit!r} of {name} has no entry in mvp.fmu.packaging.UNITS")
        real.set("unit", unit)
        used.add(unit)
    definitions = root.find("UnitDefinitions")
    if definitions is None:
        definitions = ET.Element("UnitDefinitions")
        root.insert(list(root).index(root.find("ModelVariables")), definitions)
    used |= {u.get("name") for u in definitions.findall("Unit")}
    for u in list(definitions):
        definitions.remove(u)
    add_unit_definitions(definitions, used)
    ET.indent(tree, "  ")
    tree.write(md_path, encoding="UTF-8", xml_declaration=True)


# ---- log messages for the calls Rumoca's fmi2 C refuses silently -----------------------
#
# Rumoca's model.c returns fmi2Error without a word when a master calls fmi2DoStep
# outside step mode, with a step size <= 0, or at a communication point that is not the
# FMU's time (a gap or a step back), and when a getter or setter gets a value reference
# that is not a variable of its type, or a setter a value it refuses. Each patch below
# replaces one exact piece of Rumoca's code with the same checks plus one message through
# the logger callback (category "error", naming the call, the value and what was
# expected). A piece that is not found exactly once stops the export: Rumoca's code has
# changed shape and the patch must be redone for it.

#: declarations the helpers rely on, unchanged (model.h, model.c)
_STATE_ENUM = ("enum ModelState { MODEL_INSTANTIATED, MODEL_INITIALIZATION, MODEL_EVENT, MODEL_CONTINUOUS, "
               "MODEL_STEP, MODEL_TERMINATED };")
_MODEL_C_DECLARATIONS = (
    "enum RmcKind { RMC_KIND_FLOAT64, RMC_KIND_INT32, RMC_KIND_BOOLEAN, RMC_KIND_STRING };",
    "enum RmcAccess { RMC_ACCESS_FIXED, RMC_ACCESS_STATE, RMC_ACCESS_INPUT, RMC_ACCESS_PARAMETER, "
    "RMC_ACCESS_TUNABLE_PARAMETER };",
    "#define RMC_VALUE_REFERENCES (sizeof(rmc_value_references) / sizeof(rmc_value_references[0]))",
)
#: the helpers go right before the getters' macro (after the value-reference table)
_HELPERS_ANCHOR = "#define RMC_GET_NUMERIC("

_HELPERS_C = r"""/* Added by mvp.fmu.export: a log message for every call this file refuses (Rumoca's code
   returns fmi2Error without one). Variable names by value reference, from modelDescription.xml. */
#define MVP_N_NAMES @N@u
static const char* const mvp_variable_names[MVP_N_NAMES] = {
@NAMES@
};
#define MVP_LOG_ERROR(m, ...) do { if ((m)->callbacks.logger) (m)->callbacks.logger( \
    (m)->callbacks.componentEnvironment, "Rumoca", fmi2Error, "error", __VA_ARGS__); } while (0)
static const char* mvp_name(fmi2ValueReference vr) { return vr < MVP_N_NAMES ? mvp_variable_names[vr] : "?"; }
static const char* mvp_kind(unsigned char kind) {
    switch (kind) {
    case RMC_KIND_FLOAT64: return "Real";
    case RMC_KIND_INT32: return "Integer";
    case RMC_KIND_BOOLEAN: return "Boolean";
    default: return "String";
    }
}
static const char* mvp_state(const ModelInstance* m) {
    switch (m->state) {
    case MODEL_INSTANTIATED: return "before initialization (fmi2EnterInitializationMode not called yet)";
    case MODEL_INITIALIZATION: return "in initialization mode (fmi2ExitInitializationMode not called yet)";
    case MODEL_EVENT: return "in Model Exchange event mode";
    case MODEL_CONTINUOUS: return "in Model Exchange continuous-time mode";
    case MODEL_STEP: return "in step mode (after fmi2ExitInitializationMode)";
    case MODEL_TERMINATED: return "after fmi2Terminate";
    default: return "in an unknown state";
    }
}
static const char* mvp_access(unsigned char access) {
    switch (access) {
    case RMC_ACCESS_STATE: return "a state, settable only before fmi2ExitInitializationMode";
    case RMC_ACCESS_INPUT: return "an input";
    case RMC_ACCESS_PARAMETER: return "a fixed parameter, settable only before fmi2ExitInitializationMode";
    case RMC_ACCESS_TUNABLE_PARAMETER: return "a tunable parameter";
    default: return "calculated by the FMU, never settable";
    }
}
static void mvp_log_unknown_reference(ModelInstance* m, const char* call, fmi2ValueReference vr, unsigned char kind) {
    if (vr < RMC_VALUE_REFERENCES)
        MVP_LOG_ERROR(m, "%s: value reference %u (%s) has type %s, not %s", call, (unsigned) vr,
                      mvp_name(vr), mvp_kind(rmc_value_references[vr].kind), mvp_kind(kind));
    else
        MVP_LOG_ERROR(m, "%s: unknown value reference %u (this FMU's are 0 to %u)", call, (unsigned) vr,
                      (unsigned) (RMC_VALUE_REFERENCES - 1));
}
static void mvp_log_not_settable(ModelInstance* m, const char* call, fmi2ValueReference vr, unsigned char access) {
    MVP_LOG_ERROR(m, "%s: cannot set %s (value reference %u) %s: it is %s", call, mvp_name(vr), (unsigned) vr,
                  mvp_state(m), mvp_access(access));
}
static void mvp_log_refused_value(ModelInstance* m, const char* call, fmi2ValueReference vr, double value) {
    MVP_LOG_ERROR(m, "%s: refused the value %g for %s (value reference %u): not finite", call, value,
                  mvp_name(vr), (unsigned) vr);
}
"""

#: (what, Rumoca's code, its replacement) in model.c
_PATCHES = (
    ("the getters' state check",
     "    if (!m || (!vr && n) || (!values && n) || m->state == MODEL_INSTANTIATED) return fmi2Error; \\\n",
     "    if (!m || (!vr && n) || (!values && n)) return fmi2Error; \\\n"
     "    if (m->state == MODEL_INSTANTIATED) { MVP_LOG_ERROR(m, \"fmi2Get\" #Name \": called %s; values can be"
     " read from fmi2EnterInitializationMode on\", mvp_state(m)); return fmi2Error; } \\\n"),
    ("the getters' value-reference check",
     "if (!ref || rmc_get_numeric(m, ref, &value) != fmi2OK) return fmi2Error; \\\n",
     "if (!ref) { mvp_log_unknown_reference(m, \"fmi2Get\" #Name, vr[i], KIND); return fmi2Error; } \\\n"
     "        if (rmc_get_numeric(m, ref, &value) != fmi2OK) return fmi2Error; \\\n"),
    ("the setters' check",
     "if (!ref || !rmc_can_set(m, ref) || !(VALID)) return fmi2Error; } \\\n",
     "if (!ref) { mvp_log_unknown_reference(m, \"fmi2Set\" #Name, vr[i], KIND); return fmi2Error; } "
     "if (!rmc_can_set(m, ref)) { mvp_log_not_settable(m, \"fmi2Set\" #Name, vr[i], ref->access); return fmi2Error; } "
     "if (!(VALID)) { mvp_log_refused_value(m, \"fmi2Set\" #Name, vr[i], (double) value); return fmi2Error; } } \\\n"),
    ("fmi2GetString's value-reference check",
     "if (!ref) return fmi2Error; values[i] = rmc_text(m, ref->index); }",
     "if (!ref) { mvp_log_unknown_reference(m, \"fmi2GetString\", vr[i], RMC_KIND_STRING); return fmi2Error; } "
     "values[i] = rmc_text(m, ref->index); }"),
    ("fmi2SetString's check",
     "if (!ref || !rmc_can_set(m, ref) || !values[i]) return fmi2Error; }",
     "if (!ref) { mvp_log_unknown_reference(m, \"fmi2SetString\", vr[i], RMC_KIND_STRING); return fmi2Error; } "
     "if (!rmc_can_set(m, ref)) { mvp_log_not_settable(m, \"fmi2SetString\", vr[i], ref->access); return fmi2Error; } "
     "if (!values[i]) { MVP_LOG_ERROR(m, \"fmi2SetString: refused a NULL string for %s (value reference %u)\", "
     "mvp_name(vr[i]), (unsigned) vr[i]); return fmi2Error; } }"),
    ("fmi2DoStep's checks",
     "    if (!m || m->type != fmi2CoSimulation || m->state != MODEL_STEP || !isfinite(current) || !isfinite(step)"
     " || step <= 0.0) return fmi2Error;\n"
     "    if (fabs(current - m->time) > 1e-12 * fmax(1.0, fmax(fabs(current), fabs(m->time)))) return fmi2Error;\n",
     "    if (!m) return fmi2Error;\n"
     "    if (m->type != fmi2CoSimulation) { MVP_LOG_ERROR(m, \"fmi2DoStep: this instance was created for Model"
     " Exchange, not Co-Simulation\"); return fmi2Error; }\n"
     "    if (m->state != MODEL_STEP) { MVP_LOG_ERROR(m, \"fmi2DoStep: called %s; expected after"
     " fmi2ExitInitializationMode and before fmi2Terminate\", mvp_state(m)); return fmi2Error; }\n"
     "    if (!isfinite(current)) { MVP_LOG_ERROR(m, \"fmi2DoStep: communication point %g s is not finite\","
     " current); return fmi2Error; }\n"
     "    if (!isfinite(step) || step <= 0.0) { MVP_LOG_ERROR(m, \"fmi2DoStep: communication step size %g s is not"
     " positive (expected a finite step > 0 s)\", step); return fmi2Error; }\n"
     "    if (fabs(current - m->time) > 1e-12 * fmax(1.0, fmax(fabs(current), fabs(m->time)))) {"
     " MVP_LOG_ERROR(m, \"fmi2DoStep: communication point %.15g s is not the FMU's time %.15g s (no gaps or"
     " steps back)\", current, m->time); return fmi2Error; }\n"),
)


def _require_once(code: str, piece: str, where: Path, what: str) -> None:
    if code.count(piece) != 1:
        raise RuntimeError(f"{where}: {what} of Rumoca's code not found exactly once "
                           f"({code.count(piece)} times); update mvp.fmu.export for this Rumoca")


def _log_refused_calls(fmu_root: Path) -> None:
    """Give every call the generated model.c refuses a log message (see the comment above)."""
    import xml.etree.ElementTree as ET
    source = fmu_root / "sources" / "model.c"
    code = source.read_text()
    _require_once((fmu_root / "sources" / "model.h").read_text(), _STATE_ENUM, fmu_root / "sources" / "model.h",
                  "the ModelState enumeration")
    for piece in _MODEL_C_DECLARATIONS:
        _require_once(code, piece, source, f"the declaration {piece.split('{')[0].strip()!r}")
    _require_once(code, _HELPERS_ANCHOR, source, "the getters' macro")
    for what, old, _ in _PATCHES:
        _require_once(code, old, source, what)
    names = {int(sv.get("valueReference")): sv.get("name")
             for sv in ET.parse(fmu_root / "modelDescription.xml").getroot().iter("ScalarVariable")}
    count = max(names) + 1
    table = ",\n".join(f"    {c_string(names.get(i, '?'))}" for i in range(count))
    helpers = _HELPERS_C.replace("@N@", str(count)).replace("@NAMES@", table)
    code = code.replace(_HELPERS_ANCHOR, helpers + _HELPERS_ANCHOR)
    for _, old, new in _PATCHES:
        code = code.replace(old, new)
    source.write_text(code)


# ---- outputs settled once per step (every Rumoca plant) ---------------------------------
#
# Rumoca's getters settle the algebraic variables for every value they return: 8 us per value in
# the prototype (its 18 outputs cost more than its step), 0.2 us in the simplified plant (the
# largest part of a trial2 step's get/set). After a completed Co-Simulation step the values are
# settled already (the step ends with settle_assertion_event): they stand until a setter, a
# reset or the next step, which clears the flag before its stages run (a failed step, its state
# restored, is settled again on the next read). Model Exchange never sets the flag, so its
# getters settle as before.

#: (what, Rumoca's code, its replacement) in model.h
_SETTLED_MODEL_H = (
    ("the instance's callbacks member",
     "    fmi2CallbackFunctions callbacks;\n",
     "    fmi2CallbackFunctions callbacks;\n"
     "    bool outputs_settled; /* mvp.fmu.export: the step's settled values stand until a set */\n"),
)
#: (what, Rumoca's code, its replacement) in model.c
_SETTLED_MODEL_C = (
    ("the getters' settle",
     "static fmi2Status rmc_get_numeric(ModelInstance* m, const RmcValueReference* ref, double* value) {\n"
     "    if (settle_values(m) != fmi2OK) return fmi2Error;\n",
     "static fmi2Status rmc_get_numeric(ModelInstance* m, const RmcValueReference* ref, double* value) {\n"
     "    if (!m->outputs_settled && settle_values(m) != fmi2OK) return fmi2Error;\n"),
    ("the numeric setters' store",
     "        if (ref->marks_parameters) m->parameters_dirty = true; \\\n",
     "        if (ref->marks_parameters) m->parameters_dirty = true; \\\n"
     "        m->outputs_settled = false; \\\n"),
    ("fmi2SetString's store",
     "    for (size_t i = 0; i < n; ++i) if (!rmc_set_text(",
     "    m->outputs_settled = false;\n    for (size_t i = 0; i < n; ++i) if (!rmc_set_text("),
    ("initialize_values' flags",
     "m->assertions_initialized=false; m->assertion_failed=false; m->parameters_dirty=true;",
     "m->assertions_initialized=false; m->assertion_failed=false; m->parameters_dirty=true; m->outputs_settled=false;"),
    ("fmi2DoStep's integration",
     "    fmi2Status advanced = integrate_dopri5(m, current, step);\n",
     "    m->outputs_settled = false; /* mvp.fmu.export: the step's stages overwrite the settled values */\n"
     "    fmi2Status advanced = integrate_dopri5(m, current, step);\n"),
    ("fmi2DoStep's success",
     "        return advanced == fmi2Discard ? fmi2Discard : fmi2Error;\n    }\n    return fmi2OK;\n}\n",
     "        return advanced == fmi2Discard ? fmi2Discard : fmi2Error;\n    }\n"
     "    m->outputs_settled = true; /* mvp.fmu.export: the step ended settled */\n    return fmi2OK;\n}\n"),
)


def _patch(fmu_root: Path, patches_h: tuple, patches_c: tuple, insert_c: str = "") -> None:
    """Apply (what, old, new) patches to model.h and model.c, each ``old`` found exactly once
    first; ``insert_c`` goes before the getters' macro of model.c."""
    header, source = fmu_root / "sources" / "model.h", fmu_root / "sources" / "model.c"
    for path, patches in ((header, patches_h), (source, patches_c)):
        code = path.read_text()
        for what, old, _ in patches:
            _require_once(code, old, path, what)
        if path == source and insert_c:
            _require_once(code, _HELPERS_ANCHOR, path, "the getters' macro")
            code = code.replace(_HELPERS_ANCHOR, insert_c + _HELPERS_ANCHOR)
        for _, old, new in patches:
            code = code.replace(old, new)
        path.write_text(code)


def _settle_outputs_once(fmu_root: Path) -> None:
    """Let a completed Co-Simulation step's settled values stand (see the comment above)."""
    _patch(fmu_root, _SETTLED_MODEL_H, _SETTLED_MODEL_C)


# ---- the exponential Co-Simulation step (fmus/runtime/README.md) ------------------------
#
# For EXPONENTIAL_STEP_MODELS: the instance gets a pointer to the step's data, model.c gets
# exponential_step.c (after the log helpers, whose MVP_LOG_ERROR it uses), fmi2DoStep calls it
# instead of integrate_dopri5, a Co-Simulation instance linearises at the end of
# fmi2ExitInitializationMode, and fmi2FreeInstance frees the data. Model Exchange is untouched.

#: (what, Rumoca's code, its replacement) in model.h
_EXPONENTIAL_MODEL_H = (
    ("the instance's callbacks member",
     "    fmi2CallbackFunctions callbacks;\n",
     "    fmi2CallbackFunctions callbacks;\n"
     "    struct MvpExponentialStep* exponential_step; /* mvp.fmu.export: the exponential CS step */\n"),
)
#: (what, Rumoca's code, its replacement) in model.c
_EXPONENTIAL_MODEL_C = (
    ("fmi2DoStep's call of integrate_dopri5",
     "    fmi2Status advanced = integrate_dopri5(m, current, step);\n",
     "    fmi2Status advanced = mvp_exponential_step(m, current, step);\n"),
    ("fmi2ExitInitializationMode's end",
     "m->state = m->type == fmi2ModelExchange ? MODEL_EVENT : MODEL_STEP; return fmi2OK; }",
     "if (m->type == fmi2CoSimulation && (mvp_etd_allocate(m) != fmi2OK || mvp_etd_linearise(m) != fmi2OK))"
     " return fmi2Error; m->state = m->type == fmi2ModelExchange ? MODEL_EVENT : MODEL_STEP; return fmi2OK; }"),
    ("fmi2FreeInstance's release",
     "rmc_release_text(m); m->callbacks.freeMemory(m); } }",
     "rmc_release_text(m); mvp_etd_free(m); m->callbacks.freeMemory(m); } }"),
)


def _use_exponential_step(fmu_root: Path) -> None:
    """Replace the generated Co-Simulation step with the exponential step (see the comment above)."""
    _patch(fmu_root, _EXPONENTIAL_MODEL_H, _EXPONENTIAL_MODEL_C,
           f"/* {EXPONENTIAL_STEP_C.name}, inserted by mvp.fmu.export */\n" + EXPONENTIAL_STEP_C.read_text() + "\n")


def _fmu_root(out: Path) -> Path:
    """The folder holding modelDescription.xml in Rumoca's output."""
    found = sorted(out.rglob("modelDescription.xml"))
    if not found:
        raise RuntimeError(f"rumoca wrote no modelDescription.xml under {out}")
    return found[0].parent


def all_sources() -> dict[str, list[Path]]:
    """Every exported FMU and the files it is made from."""
    from mvp.fmu import adapter_export, controller_export, sweep_export
    sources = {m: plant_sources(m) for m in MODELICA_MODELS}
    sources["Controller"] = controller_export.sources()
    sources[sweep_export.MODEL_IDENTIFIER] = sweep_export.sources()
    sources["HardwareAdapter"] = adapter_export.sources()
    return sources


def check() -> list[str]:
    """Problems with the stamps of every exported FMU (empty: all in step)."""
    return [p for model, srcs in all_sources().items() for p in stamps.check(model, srcs)]
