"""A scenario as an SSP 1.0 package (``.ssp``) that any SSP-reading tool can run.

``export(scenario, path)`` writes a zip with

- ``SystemStructure.ssd``: one system, two components (``controller``,
  ``plant``) whose sources are the FMUs in ``resources/``, their connectors,
  the 6 + MAX_SENSORS (18) connections of the closed loop (controller
  ``legForce[1..6]`` -> plant ``legForce[1..6]``, plant ``sensorAccel[1..12]``
  -> controller ``sensorAccel[1..12]``, every channel: those beyond the plant's
  ``nSensors`` read 0), and, as inline parameter bindings, every value the
  masters set: the plant's parameters (``[plant.parameters]``) and the
  controller's lines, targets, timing, stopping rules and its own model of the
  plant (``[controller.model]``), exactly the start values of
  :func:`mvp.cosim.campaign.plan` (the start values every master gives);
- ``resources/<Model>.fmu``: the compiled FMUs of ``fmus/build`` (source and
  linux64 binary), so a tool needs nothing of this project's Python;
- a ``DefaultExperiment`` from 0 to the scenario's campaign time with the
  communication step as an Open Simulation Platform annotation
  (``osp:FixedStepAlgorithm baseStepSize``), which libcosim reads.

What the package cannot carry: the accelerometer noise and ADC model of
:mod:`mvp.noise` is Python in the masters, not an FMU, so the exported system
is the noise-free loop (the scenario's ``[noise]`` is written into the system's
description, not simulated). The coupling is the tool's: libcosim steps it
Jacobi, as :mod:`mvp.cosim.libcosim_master` does.

``validate(path)`` checks the ``.ssd`` against the SSP 1.0 schemas that fmpy
ships (``fmpy/ssp/schema``) and reads it with fmpy's SSP reader;
``simulate_with_libcosim(path, stop_time_s)`` runs it with libcosim's own SSP
loader (``CosimExecution.from_ssp_file``) and returns the controller's
measurement at the end.
"""
from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
from mvp.contract import MAX_SENSORS, vector
from mvp.cosim.campaign import Plan
from mvp.cosim.campaign import calibrated, plan as make_plan
from mvp.cosim.instance import model_description, model_variables, value_references
from mvp.scenario import Scenario
from mvp.cosim import libcosim_master as lm

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
FMU_MIME = "application/x-fmu-sharedlibrary"
#: the closed loop: (source component, output vector, destination component, input vector, size)
CONNECTIONS = (("controller", "legForce", "plant", "legForce", 6),
               ("plant", "sensorAccel", "controller", "sensorAccel", MAX_SENSORS))
#: outputs declared as connectors so that a tool can observe them without the FMU's description
OBSERVABLE = {"plant": ("platformAccel",), "controller": ()}

for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def _type_element(variable) -> str:
    return {"Real": "Real", "Integer": "Integer", "Boolean": "Boolean", "String": "String",
            "Enumeration": "Integer"}[variable.type]


def _format(value: Any, kind: str) -> str:
    if kind == "Integer":
        return str(int(value))
    if kind == "Boolean":
        return "true" if value else "false"
    return repr(float(value))


def _component(elements: ET.Element, name: str, fmu: Path, values: dict[str, Any]) -> None:
    """One ``ssd:Component`` of the FMU file ``fmu``: connectors (connected inputs/outputs,
    observable outputs and the bound parameters) and an inline parameter set with ``values``."""
    md, variables, fmu_name = model_description(fmu), model_variables(fmu), Path(fmu).name
    comp = ET.SubElement(elements, _q("ssd", "Component"),
                         {"name": name, "type": FMU_MIME, "source": f"resources/{fmu_name}"})
    connectors = ET.SubElement(comp, _q("ssd", "Connectors"))
    declared = []
    for src, out, dst, inp, size in CONNECTIONS:
        if src == name:
            declared += [(n, "output") for n in vector(out, size)]
        if dst == name:
            declared += [(n, "input") for n in vector(inp, size)]
    for vec in OBSERVABLE.get(name, ()):
        declared += [(n, "output") for n in vector(vec, 6)]
    declared += [(n, "parameter") for n in values]
    for n, kind in declared:
        v = variables.get(n)
        if v is None:
            raise KeyError(f"{md.modelName} has no variable {n!r}")
        c = ET.SubElement(connectors, _q("ssd", "Connector"), {"name": n, "kind": kind})
        el = ET.SubElement(c, _q("ssc", _type_element(v)))
        if v.type == "Real" and getattr(v, "unit", None):
            el.set("unit", v.unit)
    bindings = ET.SubElement(comp, _q("ssd", "ParameterBindings"))
    binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
    pvalues = ET.SubElement(binding, _q("ssd", "ParameterValues"))
    pset = ET.SubElement(pvalues, _q("ssv", "ParameterSet"), {"version": "1.0", "name": f"{name}-scenario"})
    params = ET.SubElement(pset, _q("ssv", "Parameters"))
    for n, value in values.items():
        kind = _type_element(variables[n])
        p = ET.SubElement(params, _q("ssv", "Parameter"), {"name": n})
        ET.SubElement(p, _q("ssv", kind), {"value": _format(value, kind)})


def system_structure(p: Plan) -> ET.ElementTree:
    """The ``SystemStructure.ssd`` of a campaign plan (an ElementTree): the plan's FMUs with
    the start values the masters give them."""
    scenario, plant_fmu, controller_fmu = p.scenario, p.plant.fmu, p.controller_fmu
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": scenario.name, "generationTool": "mvp.integration.ssp"})
    noise = scenario.noise
    description = (f"{scenario.title}. Source: {scenario.source}. Assumptions: " + " ".join(scenario.assumptions)
                   + (f" Not in this package: the accelerometer noise ({noise.density:g} (m/s2)/sqrt(Hz), "
                      f"{noise.adc_bits}-bit ADC over +-{noise.adc_full_scale:g} m/s2, seed {noise.seed}) that "
                      "the project's masters apply between plant and controller." if noise.enabled else ""))
    system = ET.SubElement(root, _q("ssd", "System"), {"name": scenario.name, "description": description})
    elements = ET.SubElement(system, _q("ssd", "Elements"))
    _component(elements, "controller", controller_fmu, p.controller_values)
    _component(elements, "plant", plant_fmu, p.plant_values)
    connections = ET.SubElement(system, _q("ssd", "Connections"))
    for src, out, dst, inp, size in CONNECTIONS:
        for a, b in zip(vector(out, size), vector(inp, size)):
            ET.SubElement(connections, _q("ssd", "Connection"),
                          {"startElement": src, "startConnector": a, "endElement": dst, "endConnector": b})
    experiment = ET.SubElement(root, _q("ssd", "DefaultExperiment"),
                               {"startTime": "0.0", "stopTime": repr(scenario.campaign_time_s())})
    annotations = ET.SubElement(experiment, _q("ssd", "Annotations"))
    annotation = ET.SubElement(annotations, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    algorithm = ET.SubElement(annotation, _q("osp", "Algorithm"))
    ET.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": repr(scenario.simulation.step_s)})
    tree = ET.ElementTree(root)
    ET.indent(tree, "  ")
    return tree


def export(scenario: Scenario, path: Path | str) -> Path:
    """Write ``scenario`` as the SSP package ``path`` (``.ssp``), atomically; returns the path."""
    path = Path(path)
    p = calibrated(make_plan(scenario))   # the FMUs and start values of the campaign core (checked)
    if p.plant.rig:
        raise ValueError("a scenario whose plant is the rig cannot be packaged: the rig is not an FMU")
    tree = system_structure(p)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".ssp.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("SystemStructure.ssd", ET.tostring(tree.getroot(), encoding="UTF-8", xml_declaration=True))
        for fmu in (p.controller_fmu, p.plant.fmu):
            zf.write(fmu, f"resources/{fmu.name}")
    tmp.replace(path)
    return path


# ---------------------------------------------------------------------------
# checking and running a package


def validate(path: Path | str) -> list[str]:
    """Problems with the package ``path`` (empty: none): the ``.ssd`` against fmpy's SSP 1.0
    schema, fmpy's SSP reader, and every component's FMU present in the package."""
    from lxml import etree
    import fmpy.ssp
    from fmpy.ssp.ssd import read_ssd
    problems = []
    schema_dir = Path(fmpy.ssp.__file__).parent / "schema"
    schema = etree.XMLSchema(file=str(schema_dir / "SystemStructureDescription.xsd"))
    with zipfile.ZipFile(path) as zf:
        names = set(zf.namelist())
        root = etree.fromstring(zf.read("SystemStructure.ssd"))
    if not schema.validate(root):
        problems += [f"SystemStructure.ssd:{e.line}: {e.message}" for e in schema.error_log]
    try:
        ssd = read_ssd(str(path), validate=True)
        for c in ssd.system.elements:
            if c.source not in names:
                problems.append(f"component {c.name}: {c.source} is not in the package")
    except Exception as exc:          # fmpy's reader raises on schema errors and bad references
        problems.append(f"fmpy.ssp.read_ssd: {exc}")
    return problems


def simulate_with_libcosim(path: Path | str, stop_time_s: float, step_s: float | None = None,
                           n_lines: int | None = None) -> dict[str, np.ndarray]:
    """Run the package with libcosim's SSP loader from 0 to ``stop_time_s`` (s) and return the
    controller's outputs at that time: ``measAmp`` and ``measPhase`` (n_lines, 6), ``state``,
    ``iteration``, ``acquisitions``. ``step_s`` overrides the package's step (libcosim then
    ignores the annotation); ``n_lines`` defaults to the controller's ``nLines`` binding."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    lm.quiet_libcosim()
    path = Path(path).resolve()
    with tempfile.TemporaryDirectory(prefix="mvp-ssp-") as tmp:
        with zipfile.ZipFile(path) as zf:
            ssd = ET.fromstring(zf.read("SystemStructure.ssd"))
            controller_source = next(c.get("source") for c in ssd.iter(_q("ssd", "Component"))
                                     if c.get("name") == "controller")
            zf.extract(controller_source, tmp)
        if n_lines is None:
            n_lines = int(next(p.find(_q("ssv", "Integer")).get("value") for p in ssd.iter(_q("ssv", "Parameter"))
                               if p.get("name") == "nLines"))
        variables = model_variables(Path(tmp) / controller_source)
    if step_s is None:
        execution = CosimExecution.from_ssp_file(str(path))
        step_ns = None
    else:
        step_ns = lm.step_size_ns(step_s)
        execution = CosimExecution.from_ssp_file(str(path), step_size=step_ns)
    try:
        index = execution.slave_index_from_instance_name("controller")
        if index is None:
            raise RuntimeError(f"libcosim found no component 'controller' in {path}")
        observer = CosimObserver.create_time_series(4)
        execution.add_observer(observer)
        reals = vector("measAmp", 6 * n_lines) + vector("measPhase", 6 * n_lines)
        integers = ["state", "iteration", "acquisitions"]
        real_vrs = value_references(variables, reals, owner="controller")
        integer_vrs = value_references(variables, integers, owner="controller")
        for vr in real_vrs:
            observer.start_time_series(index, vr, CosimVariableType.REAL)
        for vr in integer_vrs:
            observer.start_time_series(index, vr, CosimVariableType.INTEGER)
        stop_ns = round(stop_time_s * lm.NS_PER_S)
        if not execution.simulate_until(stop_ns):
            raise RuntimeError(f"libcosim stopped before {stop_time_s} s: {lm._last_error()}")
        status = execution.status()
        if status.current_time != stop_ns:
            raise RuntimeError(f"libcosim reached {status.current_time} ns, not {stop_ns} ns")
        step_ns = step_ns or _annotated_step_ns(ssd)
        n = stop_ns // step_ns
        raw = lm._Raw(execution, observer, observer, None)
        samples = lm._Samples(raw, raw.every_step, 1)
        values = np.zeros((1, len(reals)))
        samples.reals(index, real_vrs, n, 1, values)
        ints = (lm.ctypes.c_int * 3)()
        samples.latest_integers(index, integer_vrs, n, ints)
        k = 6 * n_lines
        return {"measAmp": values[0, :k].reshape(n_lines, 6), "measPhase": values[0, k:].reshape(n_lines, 6),
                "state": ints[0], "iteration": ints[1], "acquisitions": ints[2], "time_s": n * step_ns / lm.NS_PER_S}
    finally:
        execution.stop()
        del execution


def _annotated_step_ns(ssd: ET.Element) -> int:
    step = next(ssd.iter(_q("osp", "FixedStepAlgorithm"))).get("baseStepSize")
    return lm.step_size_ns(float(step))
