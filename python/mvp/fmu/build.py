"""Compile the committed source FMUs into binary FMUs (``make fmus``).

Every ``fmus/<Model>.fmu`` is a standards-valid FMI 2.0 *source* FMU. This
module unpacks each one, compiles its sources with fmpy's CMake build
(``fmpy.build.build_platform_binary``) and writes ``fmus/build/<Model>.fmu``
with the binary for this platform added. A built FMU newer than its source
FMU is left alone.

It also builds the compiled parts of the master and of the rig emulator
(``fmus/core/CMakeLists.txt``) with the same toolchain (CMake and the default
C compiler; ``cc`` directly when CMake is missing), again only when a source
is newer: ``fmus/build/libmvpcore.so``, the master's stepping core
(``fmus/core``, loaded by :mod:`mvp.cosim.core`), and
``fmus/build/mvp-rig-emulator``, the rig emulator in C (``fmus/rig``, run by
``python -m mvp rig``).
"""
from __future__ import annotations

import contextlib
import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from fmpy.build import build_platform_binary

from mvp.paths import BUILD_DIR, FMUS_DIR


def _zip_dir(directory: Path, target: Path) -> None:
    """Write ``directory``'s tree to the zip ``target`` atomically."""
    tmp = target.with_suffix(".fmu.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for path in sorted(directory.rglob("*")):
            if path.is_file():
                zf.write(path, path.relative_to(directory).as_posix())
    tmp.replace(target)


@contextlib.contextmanager
def _compiler_output_to(log_path: Path):
    """Send this process's stdout/stderr (and CMake's, a child) to ``log_path``."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(log_path, "w") as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def build_fmu(source_fmu: Path, target: Path) -> Path:
    """Compile ``source_fmu`` into the binary FMU ``target``; returns ``target``.

    The compiler's output is shown only when the build fails.
    """
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        unzipdir = Path(tmp) / "fmu"
        with zipfile.ZipFile(source_fmu) as zf:
            zf.extractall(unzipdir)
        build_dir = Path(tmp) / "cmake"
        build_dir.mkdir()
        log = Path(tmp) / "build.log"
        try:
            with _compiler_output_to(log):
                build_platform_binary(unzipdir.resolve(), build_dir.resolve())
        except Exception:
            sys.stderr.write(log.read_text())
            raise
        _zip_dir(unzipdir, target)
    return target


CORE_DIR = FMUS_DIR / "core"
#: the stepping core's library (mvp.cosim.core loads it from here)
CORE_LIBRARY = BUILD_DIR / "libmvpcore.so"
#: the rig emulator (``python -m mvp rig`` runs it)
RIG_EMULATOR = BUILD_DIR / "mvp-rig-emulator"
#: what they are compiled from (the emulator reuses the adapter's frame codec)
CORE_SOURCES = ("stepping_core.c", "stepping_core.h", "lateness.h", "CMakeLists.txt", "../rig/rig_emulator.c",
                "../adapter/frame.c", "../adapter/frame.h")
#: flags of the fallback without CMake (those of CMakeLists.txt)
_CC_FLAGS = ["-O3", "-DNDEBUG", "-std=c99", "-ffp-contract=off", "-fno-fast-math"]


def core_sources() -> list[Path]:
    return [(CORE_DIR / name).resolve() for name in CORE_SOURCES]


def core_up_to_date(targets: tuple[Path, ...] = (CORE_LIBRARY, RIG_EMULATOR)) -> bool:
    """Whether every output of ``fmus/core`` is newer than every one of its sources."""
    if not all(t.exists() for t in targets):
        return False
    built = min(t.stat().st_mtime for t in targets)
    return all(not src.exists() or src.stat().st_mtime <= built for src in core_sources())


def build_core(build_dir: Path = BUILD_DIR) -> list[Path]:
    """Compile ``fmus/core`` (CMake, else ``cc``): ``libmvpcore.so`` and ``mvp-rig-emulator`` into
    ``build_dir``; returns them. The compiler's output is shown only when the build fails."""
    build_dir.mkdir(parents=True, exist_ok=True)
    names = (CORE_LIBRARY.name, RIG_EMULATOR.name)
    with tempfile.TemporaryDirectory() as tmp:
        cmake_dir, out_dir, log = Path(tmp) / "cmake", Path(tmp) / "out", Path(tmp) / "build.log"
        try:
            with _compiler_output_to(log):
                if shutil.which("cmake"):
                    subprocess.check_call(["cmake", "-S", str(CORE_DIR), "-B", str(cmake_dir),
                                           "-DCMAKE_BUILD_TYPE=Release", f"-DCMAKE_INSTALL_PREFIX={out_dir}"])
                    subprocess.check_call(["cmake", "--build", str(cmake_dir), "--target", "install"])
                else:
                    out_dir.mkdir()
                    cc = os.environ.get("CC", "cc")
                    adapter = FMUS_DIR / "adapter"
                    subprocess.check_call([cc, *_CC_FLAGS, "-fPIC", "-shared", "-o", str(out_dir / names[0]),
                                           str(CORE_DIR / "stepping_core.c"), "-lm"])
                    subprocess.check_call([cc, *_CC_FLAGS, f"-I{adapter}", f"-I{CORE_DIR}", "-o", str(out_dir / names[1]),
                                           str(FMUS_DIR / "rig" / "rig_emulator.c"), str(adapter / "frame.c"),
                                           "-lm", "-ldl"])
        except Exception:
            sys.stderr.write(log.read_text())
            raise
        outputs = []
        for name in names:
            target = build_dir / name
            tmp_target = target.with_name(target.name + ".tmp")
            shutil.copy2(out_dir / name, tmp_target)
            tmp_target.replace(target)     # atomic: a running master keeps the library it loaded
            outputs.append(target)
    return outputs


def source_fmus() -> list[Path]:
    """The committed source FMUs, sorted by name."""
    return sorted(FMUS_DIR.glob("*.fmu"))
