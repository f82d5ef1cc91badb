"""Committed source FMUs are in step with the sources they were exported from."""
from mvp import export


def test_every_source_fmu_matches_its_stamp():
    # A change under modelica/ (or to an FMU's C sources) without `make export`
    # leaves a committed FMU that no longer says what the sources say.
    assert export.check() == []
