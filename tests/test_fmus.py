"""Every FMU the project ships: the committed source FMU passes fmpy's validation, and its compiled
build is that FMU with this platform's binary added."""
import zipfile

import pytest
from fmpy import platform, supported_platforms
from fmpy.validation import validate_fmu

from mvp.fmu.build import source_fmus
from mvp.paths import built_fmu


@pytest.mark.parametrize("source", source_fmus(), ids=lambda p: p.stem)
def test_source_and_built_fmu_validate(source):
    assert validate_fmu(str(source)) == []
    built = built_fmu(source.stem)
    assert built.exists(), f"{built} is missing: run `make fmus`"
    # fmpy's validation parses every variable name (2.6 ms each: 13 s for the SweepController's
    # 5130); the build adds binaries and leaves modelDescription.xml as it was, so the source's
    # validation holds for it once the two descriptions are the same bytes
    with zipfile.ZipFile(source) as s, zipfile.ZipFile(built) as b:
        assert b.read("modelDescription.xml") == s.read("modelDescription.xml")
        assert set(s.namelist()) <= set(b.namelist())
    assert platform in supported_platforms(str(built))
