"""Export the swept-sine controller FMU ``fmus/SweepController.fmu`` from
``modelica/MVP/SweepController.mo``.

The same steps as :mod:`mvp.fmu.controller_export` (Rumoca's ``galec-production`` C, the
block's inputs, outputs and tunable parameters scalarised, one list for both
``modelDescription.xml`` and the runtime's variable table, a byte-reproducible source FMU with
the runtime ``fmus/runtime`` and its own glue ``fmus/sweep_controller``, and the stamp); the
generic pieces are that module's (its :class:`~mvp.fmu.controller_export.Scalar`, the
modelDescription and the variable table), the block-specific ones are here: the model's name,
its Modelica files, its glue and the parameter problems of ``MVP.SweepFunctions``.
``python -m mvp export SweepController`` (or ``python -m mvp.fmu.sweep_export``) runs it.
"""
from __future__ import annotations

import hashlib
import re
import sys
import tempfile
import uuid
import xml.etree.ElementTree as ET
from pathlib import Path

import fmpy

from mvp.fmu import controller_export as ce
from mvp.fmu.packaging import write_fmu
from mvp.fmu.stamps import write_stamp
from mvp.paths import FMUS_DIR, MODELICA_DIR, REPO, source_fmu

MODEL_NAME = "MVP.SweepController"
MODEL_IDENTIFIER = "SweepController"
GLUE_DIR = FMUS_DIR / "sweep_controller"
PACKAGE_DIR = MODELICA_DIR / "MVP"
#: the Modelica files the sweep controller is made from
MODELICA_SOURCES = ("package.mo", "PlatformData.mo", "Functions.mo", "ControlFunctions.mo", "SweepFunctions.mo",
                    "SweepController.mo")
DESCRIPTION = "Closed-loop swept-sine controller of the 6-MVP, one sample per tick"


def sources() -> list[Path]:
    """Every file the FMU is made from (what its stamp records)."""
    files = [PACKAGE_DIR / name for name in MODELICA_SOURCES]
    files += sorted(ce.RUNTIME_DIR.glob("*.[ch]")) + sorted(GLUE_DIR.glob("*.[ch]"))
    return files + [Path(ce.__file__).resolve(), Path(__file__).resolve()]


def _load_model():
    import rumoca
    session = rumoca.Session(roots=[str(MODELICA_DIR)])
    return session.load(str(PACKAGE_DIR / "package.mo"), model=MODEL_NAME)


_STARTUP_ANCHOR = ("void SweepController_startup(SweepControllerState *self) {\n    (void)self;\n"
                   "    self->rumoca_galec_error_signal_status = UINT32_C(0);\n")


def _apply_input_starts(block_c: Path, manifest: Path) -> None:
    """``SweepController_startup`` gives ``enable`` its start value 1 (GALEC's startup leaves
    inputs at zero; see :func:`mvp.fmu.controller_export._apply_input_starts`)."""
    lines = []
    for var in ET.parse(manifest).getroot().find("Variables"):
        if var.get("blockCausality") != "input" or not var.get("start") or list(var.iter("Dimension")):
            continue
        value = float(var.get("start"))
        if value:
            lines.append(f"    self->{var.get('name')} = {value!r}f; /* input start (mvp.fmu.sweep_export) */\n")
    code = block_c.read_text()
    if code.count(_STARTUP_ANCHOR) != 1:
        raise ValueError(f"{block_c.name}: SweepController_startup is not as expected; cannot set the input starts")
    block_c.write_text(code.replace(_STARTUP_ANCHOR, _STARTUP_ANCHOR + "".join(lines)))


def generate_block(out_dir: Path) -> tuple[Path, Path]:
    """Run the galec-production target; returns (C code folder, Algorithm Code manifest)."""
    _load_model().codegen("galec-production").save_all(str(out_dir))
    code_dir, manifest = out_dir / "ProductionCode", out_dir / "AlgorithmCode" / "manifest.xml"
    _apply_input_starts(code_dir / "MVP_SweepController.c", manifest)
    return code_dir, manifest


def fmu_variables(manifest: Path) -> list[ce.Scalar]:
    """The block's inputs, outputs and tunable parameters, scalarised, in manifest order."""
    flat = _load_model().to_dict("flat")["variables"]
    meta = {name: (v.get("unit"), v.get("description")) for name, v in flat.items()}
    scalars: list[ce.Scalar] = []
    for var in ET.parse(manifest).getroot().find("Variables"):
        causality = ce.FMI_CAUSALITY.get(var.get("blockCausality"))
        if causality is None:
            continue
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
            scalars.append(ce.Scalar(var.get("name") + suffix, var.get("name"), k, var.tag.removesuffix("Variable"),
                                     causality, starts[k] if starts else None, unit, description))
    return scalars


def problem_texts() -> list[str]:
    """Texts of SweepFunctions' problem codes 1..N ('name: what is required')."""
    found = {int(code): text for code, text in re.findall(r'constant Integer problem\w+ = (\d+) "([^"]*)";',
                                                          (PACKAGE_DIR / "SweepFunctions.mo").read_text())}
    if sorted(found) != list(range(1, len(found) + 1)):
        raise ValueError(f"SweepFunctions problem codes are not 1..N: {sorted(found)}")
    return [found[k] for k in sorted(found)]


def _retarget(text: str, replacements: tuple[tuple[str, str], ...]) -> str:
    """``text`` (the Controller's generic XML or C) with the sweep controller's names, each found once."""
    for old, new in replacements:
        if text.count(old) != 1:
            raise ValueError(f"mvp.fmu.sweep_export: {old!r} is not in the generated text exactly once")
        text = text.replace(old, new)
    return text


def export_sweep_controller() -> list[Path]:
    """Generate and pack ``fmus/SweepController.fmu``, write its stamp; returns its sources."""
    import rumoca
    with tempfile.TemporaryDirectory() as tmp:
        code_dir, manifest = generate_block(Path(tmp) / "galec")
        scalars = fmu_variables(manifest)
        block_files = {p.name: p.read_bytes() for p in sorted(code_dir.glob("*.[ch]"))}
    sample_period = next(float(s.start) for s in scalars if s.name == "samplePeriod")
    runtime_files = {p.name: p.read_bytes() for p in sorted(ce.RUNTIME_DIR.glob("*.[ch]"))}
    glue_files = {p.name: p.read_bytes() for p in sorted(GLUE_DIR.glob("*.[ch]"))}
    fmi_dir = Path(fmpy.__file__).parent / "c-code"
    header_files = {name: (fmi_dir / name).read_bytes() for name in ce.FMI_HEADERS}
    code = {**block_files, **runtime_files, **glue_files}
    c_sources = sorted(name for name in code if name.endswith(".c")) + ["controller_interface.c"]
    digest = hashlib.sha256()
    for name in sorted(code):
        digest.update(name.encode() + code[name])
    for s in scalars:
        digest.update(repr(s).encode())
    guid = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "mvp-sweep-controller:" + digest.hexdigest())) + "}"
    files = {f"sources/{name}": content for name, content in {**code, **header_files}.items()}
    interface = _retarget(ce.interface_c(scalars, guid, problem_texts()), (
        ('#include "controller_model.h"', '#include "sweep_model.h"'),
        ("The Controller FMU's variables", "The SweepController FMU's variables"),
        ("python/mvp/fmu/controller_export.py", "python/mvp/fmu/sweep_export.py")))
    files["sources/controller_interface.c"] = interface.encode()
    description = _retarget(ce.model_description(scalars, guid, c_sources, sample_period), (
        (f'modelName="{ce.MODEL_NAME}"', f'modelName="{MODEL_NAME}"'),
        (f'modelIdentifier="{ce.MODEL_IDENTIFIER}"', f'modelIdentifier="{MODEL_IDENTIFIER}"'),
        ("Iterative frequency-response controller of the 6-MVP (eq. 12), one sample per tick", DESCRIPTION),
        ("mvp.fmu.controller_export", "mvp.fmu.sweep_export")))
    files["modelDescription.xml"] = description.encode()
    write_fmu(files, source_fmu(MODEL_IDENTIFIER))
    used = sources()
    write_stamp(MODEL_IDENTIFIER, used, f"rumoca {rumoca.version()} galec-production + mvp.fmu.sweep_export")
    return used


def main() -> int:
    used = export_sweep_controller()
    print(f"mvp.fmu.sweep_export: wrote {source_fmu(MODEL_IDENTIFIER).relative_to(REPO)} from {len(used)} source files")
    return 0


if __name__ == "__main__":
    sys.exit(main())
