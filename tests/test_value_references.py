"""The one model-description and value-reference lookup (mvp.cosim.instance): read once per
version of an FMU file, shared by the instances, the libcosim master and the tools; a missing
variable named with its FMU."""
import os
import shutil

import pytest

from mvp import contract
from mvp.cosim import libcosim_master
from mvp.cosim.instance import FMUError, Instance, model_description, model_variables, value_references


def test_a_file_is_read_once_per_version(simplified_fmu, tmp_path):
    copy = tmp_path / "Plant.fmu"
    shutil.copy(simplified_fmu, copy)
    first = model_description(copy)
    assert model_description(copy) is first and model_variables(copy) is model_variables(copy)
    with Instance("plant", copy) as inst:                 # an instance shares the cached description
        assert inst.md is first and inst.vars is model_variables(copy)
    later = copy.stat().st_mtime_ns + 10 ** 9              # a new version of the file: read again
    os.utime(copy, ns=(later, later))
    again = model_description(copy)
    assert again is not first and again.guid == first.guid


def test_the_loops_variables_resolve_on_the_plant_and_the_controller(simplified_fmu, controller_fmu):
    plant, ctrl = model_variables(simplified_fmu), model_variables(controller_fmu)
    for variables, inputs, outputs in ((plant, contract.PLANT_INPUTS, contract.PLANT_OUTPUTS),
                                       (ctrl, contract.CONTROLLER_INPUTS, contract.CONTROLLER_OUTPUTS)):
        vrs = value_references(variables, inputs, "input") + value_references(variables, outputs, "output")
        assert len(set(vrs)) == len(inputs) + len(outputs)
    assert len(contract.PLANT_OUTPUTS) == 6 + contract.MAX_SENSORS


def test_a_missing_variable_or_the_wrong_causality_is_named(simplified_fmu):
    variables = model_variables(simplified_fmu)
    model = model_description(simplified_fmu).modelName
    with pytest.raises(FMUError, match=r"plant: \w*SimplifiedPlant has no variable 'legForce\[7\]'"):
        value_references(variables, ["legForce[1]", "legForce[7]"], owner="plant", model=model)
    with pytest.raises(FMUError, match=r"has no output variable 'legForce\[1\]'"):
        value_references(variables, ["legForce[1]"], "output", owner="plant", model=model)
    slave = libcosim_master.Slave("plant", 0, variables, model)          # the libcosim master's lookup
    with pytest.raises(FMUError, match="has no variable 'nope'"):
        slave.refs(["nope"])
    assert slave.refs(["legForce[1]"]) == value_references(variables, ["legForce[1]"])
