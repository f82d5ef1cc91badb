"""Build (once) and run the FMI-enabled Rumoca used by ``make export``.

The ``rumoca`` wheel on PyPI parses, checks and simulates Modelica, but its
``fmi2`` target needs the compiler's ``fmu-packaging`` feature, which only a
build from source has. This module follows the recipe measured in
the measurements in fmus/README.md ("Notes for developers"):

1. ``pip download --no-binary :all: rumoca==VERSION`` (pip stops at the
   metadata step because the sdist lacks ``vendor/diffsol`` but leaves the
   unpacked source behind);
2. drop the ``diffsol`` path patch from ``Cargo.toml`` (crates.io's is used);
3. ``maturin build --release --features rumoca/fmu-packaging``;
4. install the wheel into its own virtual environment.

Everything lives under ``$MVP_RUMOCA_CACHE`` (default ``~/.cache/mvp-rumoca``),
outside the checkout, so a machine builds it once (about 15 minutes on two
cores). The project's own venv keeps the plain PyPI wheel (for simulation and
GALEC code generation); the FMI export runs in this separate interpreter.
"""
from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

RUMOCA_VERSION = "0.10.2"
CACHE = Path(os.environ.get("MVP_RUMOCA_CACHE", Path.home() / ".cache" / "mvp-rumoca"))
VENV = CACHE / f"venv-fmi-{RUMOCA_VERSION}"
PYTHON = VENV / "bin" / "python"


def _run(cmd: list[str], **kw) -> None:
    print("rumoca_fmi:", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run(cmd, check=True, **kw)


def _has_fmi_target() -> bool:
    if not PYTHON.exists():
        return False
    probe = ("import rumoca, sys; m = rumoca.Session([]).loads('model P Real x(start=1);"
             " equation der(x) = -x; end P;', model='P'); m.codegen('fmi2')")
    return subprocess.run([str(PYTHON), "-c", probe], capture_output=True).returncode == 0


def _build_wheel(workdir: Path) -> Path:
    """Build the FMI-enabled wheel in ``workdir``; returns its path."""
    tmp = workdir / "tmp"
    tmp.mkdir(parents=True, exist_ok=True)
    tools = workdir / "venv-build"
    _run([sys.executable, "-m", "venv", str(tools)])
    _run([str(tools / "bin" / "pip"), "install", "--quiet", "maturin>=1.4,<2.0"])
    # Expected to fail at the metadata step; the unpacked sources stay in TMPDIR.
    subprocess.run([str(tools / "bin" / "pip"), "download", "--no-deps", "--no-binary", ":all:",
                    "--no-clean", f"rumoca=={RUMOCA_VERSION}", "-d", str(workdir / "dl")],
                   env={**os.environ, "TMPDIR": str(tmp)}, capture_output=True)
    found = glob.glob(str(tmp / "pip-download-*" / "rumoca_*" / "Cargo.toml"))
    if not found:
        raise RuntimeError(f"rumoca {RUMOCA_VERSION} sources not found under {tmp} after pip download")
    src = Path(found[0]).parent
    cargo = src / "Cargo.toml"
    lines = cargo.read_text().splitlines(keepends=True)
    cargo.write_text("".join(l for l in lines if not l.startswith('diffsol = { path = "vendor/diffsol" }')))
    _run([str(tools / "bin" / "maturin"), "build", "--release", "--features", "rumoca/fmu-packaging",
          "-o", str(workdir / "wheels")], cwd=src)
    wheels = sorted((workdir / "wheels").glob("rumoca-*.whl"))
    if not wheels:
        raise RuntimeError("maturin produced no wheel")
    return wheels[-1]


def ensure() -> Path:
    """Path of a Python interpreter whose ``rumoca`` has the ``fmi2`` target."""
    if _has_fmi_target():
        return PYTHON
    CACHE.mkdir(parents=True, exist_ok=True)
    wheels = sorted(CACHE.glob(f"wheels/rumoca-{RUMOCA_VERSION}-*.whl"))
    if wheels:
        wheel = wheels[-1]
    else:
        work = Path(tempfile.mkdtemp(prefix="build-", dir=CACHE))
        wheel = _build_wheel(work)
        (CACHE / "wheels").mkdir(exist_ok=True)
        wheel = Path(shutil.copy2(wheel, CACHE / "wheels" / wheel.name))
        shutil.rmtree(work, ignore_errors=True)
    _run([sys.executable, "-m", "venv", "--clear", str(VENV)])
    _run([str(PYTHON), "-m", "pip", "install", "--quiet", str(wheel)])
    if not _has_fmi_target():
        raise RuntimeError(f"{wheel} was installed but its rumoca has no fmi2 target")
    return PYTHON


if __name__ == "__main__":
    print(ensure())
