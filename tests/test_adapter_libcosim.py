"""The HardwareAdapter FMU in another FMI tool: libcosim (libcosimpy) against the rig emulator.

libcosim loads the compiled adapter FMU, sets its connection parameters as
initial values, overrides its leg-force inputs each step and observes its
outputs. The reference is the plant FMU stepped directly through fmpy: in
lockstep mode the two agree bit for bit (the emulator steps its plant at
j*Ts whatever time libcosim passes, which is within half a sample).
"""
from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from mvp.paths import built_fmu
from mvp.rig import start_emulator

from test_adapter import FORCES, OUTPUTS, PARAMS, PARAMS12, TS, direct, drive

libcosim = pytest.importorskip("libcosimpy")
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimManipulator import CosimManipulator  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402


@pytest.mark.parametrize("params", [PARAMS, PARAMS12], ids=["6 sensors", "12 sensors"])
def test_adapter_runs_in_libcosim_against_the_emulator(simplified_fmu, params):
    adapter = built_fmu("HardwareAdapter")
    vr = {v.name: v.valueReference for v in read_model_description(str(adapter)).modelVariables}
    forces = drive(500)
    with start_emulator(simplified_fmu, params, sample_period=TS) as rig:
        execution = CosimExecution.from_step_size(step_size=round(TS * 1e9))      # ns
        index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(adapter), instance_name="adapter"))
        execution.string_initial_value(index, vr["rigAddress"], rig.host)
        execution.integer_initial_value(index, vr["rigPort"], rig.port)
        execution.integer_initial_value(index, vr["mode"], 0)
        execution.real_initial_value(index, vr["samplePeriod"], TS)
        execution.integer_initial_value(index, vr["nSensors"], rig.n_sensors)
        observer = CosimObserver.create_last_value()
        execution.add_observer(observer)
        override = CosimManipulator.create_override()
        execution.add_manipulator(override)
        force_vr, out_vr = [vr[n] for n in FORCES], [vr[n] for n in OUTPUTS]
        got = np.empty((len(forces), len(OUTPUTS)))
        for k, f in enumerate(forces):
            assert override.slave_real_values(index, force_vr, [float(x) for x in f])
            assert execution.step(1)
            got[k] = observer.last_real_values(index, out_vr)
        frames = observer.last_integer_values(index, [vr["framesReceived"]])[0]
        execution.stop()
        del execution                       # frees the instance: BYE to the rig
    want = direct(simplified_fmu, forces, params=params)
    assert frames >= len(forces)
    assert got.tobytes() == want.tobytes(), f"max |diff| {np.max(np.abs(got - want)):.3g}"
