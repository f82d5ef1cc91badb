"""What every exporter of the project's source FMUs shares.

- :func:`write_fmu`: pack files into an FMU reproducibly (sorted entries, fixed
  dates), atomically, so that an unchanged export is byte-identical;
- :data:`UNITS`, :func:`add_unit_definitions`: the one table of the units the
  project's FMUs declare, and the modelDescription ``UnitDefinitions`` from it;
- :func:`c_string`, :data:`RUNTIME_CAUSALITY`, :func:`variable_table_c`: the C
  text of the variable table that the project's FMI runtime reads
  (``fmus/runtime/model.h``), for the FMUs built on it (Controller,
  HardwareAdapter).
"""
from __future__ import annotations

import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

#: every unit a project FMU declares: SI base-unit exponents (kg, m, s, rad) and factor
UNITS = {
    "s": ({"s": 1}, 1.0), "Hz": ({"s": -1}, 1.0), "m": ({"m": 1}, 1.0), "kg": ({"kg": 1}, 1.0),
    "kg.m2": ({"kg": 1, "m": 2}, 1.0), "m/s": ({"m": 1, "s": -1}, 1.0), "m/s2": ({"m": 1, "s": -2}, 1.0),
    "rad": ({"rad": 1}, 1.0), "rad/s": ({"rad": 1, "s": -1}, 1.0), "rad/s2": ({"rad": 1, "s": -2}, 1.0),
    "deg": ({"rad": 1}, 3.141592653589793 / 180), "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "N/m": ({"kg": 1, "s": -2}, 1.0), "N.s/m": ({"kg": 1, "s": -1}, 1.0), "N.m": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "%": ({}, 0.01),
    # the virtual prototype's actuators, legs and sensors
    "A": ({"A": 1}, 1.0), "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, 1.0), "H": ({"kg": 1, "m": 2, "s": -2, "A": -2}, 1.0),
    "N/A": ({"kg": 1, "m": 1, "s": -2, "A": -1}, 1.0), "N.m/rad": ({"kg": 1, "m": 2, "s": -2, "rad": -1}, 1.0),
    "um": ({"m": 1}, 1e-6), "um/s": ({"m": 1, "s": -1}, 1e-6), "m/s3": ({"m": 1, "s": -3}, 1.0),
    "s2": ({"s": 2}, 1.0),
}


def add_unit_definitions(definitions: ET.Element, names) -> None:
    """Append a ``<Unit>`` with its ``<BaseUnit>`` to ``definitions`` for each of ``names``, sorted."""
    for name in sorted(set(names)):
        if name not in UNITS:
            raise ValueError(f"unit {name!r} has no entry in mvp.fmu.packaging.UNITS")
        exponents, factor = UNITS[name]
        base = ET.SubElement(ET.SubElement(definitions, "Unit", {"name": name}), "BaseUnit",
                             {k: str(v) for k, v in exponents.items()})
        if factor != 1.0:
            base.set("factor", repr(factor))

#: modelDescription causality -> the runtime's Causality enumerator
RUNTIME_CAUSALITY = {"input": "CAUSALITY_INPUT", "output": "CAUSALITY_OUTPUT", "parameter": "CAUSALITY_PARAMETER"}


def write_fmu(files: dict[str, bytes], target: Path) -> None:
    """Zip ``files`` (archive name -> content) into ``target`` with fixed dates, atomically."""
    tmp = target.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
            info.external_attr = 0o644 << 16
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, files[name])
    tmp.replace(target)


def directory_files(directory: Path) -> dict[str, bytes]:
    """Every file under ``directory`` by its relative POSIX path (for :func:`write_fmu`)."""
    return {p.relative_to(directory).as_posix(): p.read_bytes() for p in directory.rglob("*") if p.is_file()}


def c_string(text: str) -> str:
    """``text`` as a C string literal."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def variable_table_c(guid: str, rows: list[str]) -> str:
    """The GUID, data size and variable table definitions of ``model.h`` (rows: C initialisers)."""
    body = "\n".join(rows)
    return f"""const char MODEL_GUID[] = "{guid}";
const size_t MODEL_DATA_SIZE = sizeof(struct ModelData);

const ModelVariable MODEL_VARIABLES[] = {{
{body}
}};
const size_t MODEL_N_VARIABLES = sizeof(MODEL_VARIABLES) / sizeof(MODEL_VARIABLES[0]);"""
