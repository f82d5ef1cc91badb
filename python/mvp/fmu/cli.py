"""The command lines of the build-time tools: ``python -m mvp export`` (the source FMUs from
``modelica/``: :mod:`mvp.fmu.export`) and ``python -m mvp build`` (compile them:
:mod:`mvp.fmu.build`)."""
from __future__ import annotations

import argparse
import sys

from mvp.fmu import adapter_export, build, controller_export, export, sweep_export
from mvp.paths import BUILD_DIR, FMUS_DIR


def export_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mvp export", description=export.__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", help="FMUs to export (default: all)")
    parser.add_argument("--check", action="store_true", help="only check the stamps")
    args = parser.parse_args(argv)
    if args.check:
        problems = export.check()
        print("\n".join(problems) or "all source FMUs are in step with their sources")
        return 1 if problems else 0
    wanted = args.models or [*export.MODELICA_MODELS, "Controller", "SweepController", "HardwareAdapter"]
    for model in wanted:
        print(f"mvp.fmu.export: {model}", flush=True)
        if model in export.MODELICA_MODELS:
            export.export_plant(model)
        elif model == "Controller":
            controller_export.export_controller()
        elif model == "SweepController":
            sweep_export.export_sweep_controller()
        elif model == "HardwareAdapter":
            adapter_export.export_adapter()
        else:
            print(f"mvp.fmu.export: unknown model {model!r}", file=sys.stderr)
            return 2
    return 0


def build_main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m mvp build", description=build.__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", help="model names (default: every fmus/*.fmu)")
    parser.add_argument("--force", action="store_true", help="rebuild even if up to date")
    parser.add_argument("--no-core", action="store_true", help="do not build the stepping core (fmus/core)")
    args = parser.parse_args(argv)
    sources = [FMUS_DIR / f"{m}.fmu" for m in args.models] or build.source_fmus()
    for src in sources:
        if not src.exists():
            print(f"mvp.fmu.build: no source FMU {src}", file=sys.stderr)
            return 2
        dst = BUILD_DIR / src.name
        if not args.force and dst.exists() and dst.stat().st_mtime >= src.stat().st_mtime:
            continue
        print(f"mvp.fmu.build: compiling {src.relative_to(FMUS_DIR.parent)} -> {dst.relative_to(FMUS_DIR.parent)}")
        build.build_fmu(src, dst)
    if not args.no_core and not args.models and (args.force or not build.core_up_to_date()):
        print(f"mvp.fmu.build: compiling {build.CORE_DIR.relative_to(FMUS_DIR.parent)} -> "
              f"{build.CORE_LIBRARY.relative_to(FMUS_DIR.parent)}, {build.RIG_EMULATOR.relative_to(FMUS_DIR.parent)}")
        build.build_core()
    return 0
