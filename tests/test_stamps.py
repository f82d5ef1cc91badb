"""Committed source FMUs are in step with the sources they were exported from."""
from mvp.fmu import export


def test_every_source_fmu_matches_its_stamp():
    # A change under modelica/ (or to an FMU's C sources) without `make export`
    # leaves a committed FMU that no longer says what the sources say.
    assert export.check() == []


def test_every_committed_fmu_is_checked():
    # an FMU left out of export.all_sources() would have a stamp that nothing checks
    from mvp.paths import FMUS_DIR
    assert {p.stem for p in FMUS_DIR.glob("*.fmu")} == set(export.all_sources())


def test_plant_stamps_record_the_post_processing():
    # export.py's post-processing (units, identity, log messages) is part of every plant
    # FMU's C code, so a change to it must make the plant FMUs stale like a Modelica change
    for model in export.MODELICA_MODELS:
        names = {p.name for p in export.plant_sources(model)}
        assert {"export.py", f"{model}.mo", "package.mo"} <= names, model
