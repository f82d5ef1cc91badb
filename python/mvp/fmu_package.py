"""What every exporter of the project's source FMUs shares.

- :func:`write_fmu`: pack files into an FMU reproducibly (sorted entries, fixed
  dates), atomically, so that an unchanged export is byte-identical;
- :func:`c_string`, :data:`RUNTIME_CAUSALITY`, :func:`variable_table_c`: the C
  text of the variable table that the project's FMI runtime reads
  (``fmus/runtime/model.h``), for the FMUs built on it (Controller,
  HardwareAdapter).
"""
from __future__ import annotations

import zipfile
from pathlib import Path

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
