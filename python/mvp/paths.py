"""Where things are in the repository (absolute paths)."""
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
MODELICA_DIR = REPO / "modelica"
FMUS_DIR = REPO / "fmus"            # committed source FMUs and the C runtime
BUILD_DIR = FMUS_DIR / "build"      # compiled binary FMUs (not committed)
SCENARIOS_DIR = REPO / "scenarios"
RESULTS_DIR = REPO / "results"


def source_fmu(model: str) -> Path:
    """Committed source FMU of ``model`` (e.g. ``"SimplifiedPlant"``)."""
    return FMUS_DIR / f"{model}.fmu"


def built_fmu(model: str) -> Path:
    """Compiled FMU of ``model`` produced by ``make fmus``."""
    return BUILD_DIR / f"{model}.fmu"
