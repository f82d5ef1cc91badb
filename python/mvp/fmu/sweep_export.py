"""Export the swept-sine controller FMU ``fmus/SweepController.fmu`` from
``modelica/MVP/SweepController.mo``.

The same steps as :mod:`mvp.fmu.controller_export` (Rumoca's ``galec-production`` C, the
block's inputs, outputs and tunable parameters scalarised, one list for both
``modelDescription.xml`` and the runtime's variable table, a byte-reproducible source FMU with
the runtime ``fmus/runtime`` and its own glue ``fmus/sweep_controller``, and the stamp); the
generic pieces are that module's (its :class:`~mvp.fmu.controller_export.Scalar`, the input
starts, the manifest's variables scalarised, the problem texts, the packed sources and GUID, the
modelDescription and the variable table), the block-specific ones are here: the model's name,
its Modelica files, its glue and which package's parameter problems (``MVP.SweepFunctions``).
``python -m mvp export SweepController`` (or ``python -m mvp.fmu.sweep_export``) runs it.
"""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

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


def generate_block(out_dir: Path) -> tuple[Path, Path]:
    """Run the galec-production target; returns (C code folder, Algorithm Code manifest)."""
    _load_model().codegen("galec-production").save_all(str(out_dir))
    code_dir, manifest = out_dir / "ProductionCode", out_dir / "AlgorithmCode" / "manifest.xml"
    ce.apply_input_starts(code_dir / "MVP_SweepController.c", manifest, MODEL_IDENTIFIER, "mvp.fmu.sweep_export")
    return code_dir, manifest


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
        scalars = ce.fmu_variables(manifest, _load_model())
        block_files = {p.name: p.read_bytes() for p in sorted(code_dir.glob("*.[ch]"))}
    sample_period = next(float(s.start) for s in scalars if s.name == "samplePeriod")
    files, guid, c_sources = ce.packed_sources(block_files, scalars, GLUE_DIR, "mvp-sweep-controller")
    interface = _retarget(ce.interface_c(scalars, guid, ce.problem_texts("SweepFunctions")), (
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
