"""A scenario exported as an SSP package, validated, and run by libcosim's own SSP loader.

The package holds no noise model (it is Python in the masters), so the
reference is the fmpy master on the same scenario without noise and with
Jacobi coupling (libcosim's). libcosim reads the components, connections,
parameter bindings and step size from the .ssd alone; it must reproduce the
controller's final amplitudes within 0.01 % and phases within 0.01 deg (the
issue's bound; the two are the same computation, so they agree far closer).
Shortened trial2 (F0 and one iteration) to keep the test fast.
"""
from __future__ import annotations

import zipfile

import numpy as np
import pytest

pytest.importorskip("libcosimpy")

from mvp import scenario_values
from mvp.contract import MAX_SENSORS  # noqa: E402
from mvp.cosim import libcosim_master as lm  # noqa: E402
from mvp import scenario  # noqa: E402
from mvp.integration import ssp  # noqa: E402
from mvp.cosim import fmpy_master as master


@pytest.fixture(scope="module")
def short_trial2():
    return scenario.load("trial2").with_overrides(max_iterations=1, noise=False)


@pytest.fixture(scope="module")
def package(tmp_path_factory, short_trial2):
    return ssp.export(short_trial2, tmp_path_factory.mktemp("ssp") / "trial2.ssp")


def test_package_validates_against_the_ssp_schema(package):
    assert ssp.validate(package) == []
    with zipfile.ZipFile(package) as zf:
        names = set(zf.namelist())
    assert {"SystemStructure.ssd", "resources/Controller.fmu", "resources/SimplifiedPlant.fmu"} <= names


def test_package_carries_every_start_value(package, short_trial2):
    from fmpy.ssp.ssd import read_ssd
    system = read_ssd(str(package)).system
    bound = {c.name: {p.name: p.value for b in c.parameterBindings for s in b.parameterValues for p in s.parameters}
             for c in system.elements}
    want = scenario_values.controller_start_values(short_trial2)
    assert set(bound["controller"]) == set(want)
    assert float(bound["controller"]["targetPhase[8]"]) == want["targetPhase[8]"]
    assert float(bound["plant"]["payloadMass"]) == 10.0
    assert len(system.connections) == 6 + MAX_SENSORS         # legForce[1..6], sensorAccel[1..MAX_SENSORS]


def test_a_broken_package_fails_validation(tmp_path, package):
    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(package) as src, zipfile.ZipFile(broken, "w") as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "SystemStructure.ssd":
                data = data.replace(b'kind="input"', b'kind="sideways"', 1)
            dst.writestr(name, data)
    assert ssp.validate(broken)


def test_libcosim_runs_the_package_to_the_same_final_amplitudes_and_phases(package, short_trial2):
    ref = master.run_closed_loop(lm.with_coupling(short_trial2, "jacobi"))
    last = ref.records[-1]
    got = ssp.simulate_with_libcosim(package, last.time_s)
    assert got["acquisitions"] == len(ref.records)
    rel = np.max(np.abs(got["measAmp"] / last.measured_amplitude - 1.0))
    dphi = np.max(np.abs(got["measPhase"] - last.measured_phase_deg))
    assert rel < 1e-4 and dphi < 0.01, (rel, dphi)
