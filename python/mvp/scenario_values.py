"""A scenario's start values for the FMUs: the controller's parameters (its lines, targets, timing,
guards, model of the plant, sensors and acquisition chain) and the plant's (its parameters and
accelerometers, with any injected sensor faults), and the check that a scenario's parameter
names exist in an FMU. The scenario file itself is :mod:`mvp.scenario`'s."""
from __future__ import annotations

import math

from mvp import contract, model
from mvp.contract import MAX_LINES, start_values
from mvp.scenario import SENSOR_ACTIONS, UPDATE_LAWS, Scenario, ScenarioError, SensorSpec

__all__ = ["check_parameter_names", "controller_start_values", "plant_start_values"]


def check_parameter_names(scenario: Scenario, section: str, model_description) -> None:
    """Raise :class:`ScenarioError` unless every parameter in ``section`` (``"plant.parameters"`` or
    ``"controller.model"``) is a settable variable of the FMU described by ``model_description``
    (an ``fmpy.model_description.ModelDescription``), with the right number of elements."""
    params = scenario.plant.parameters if section == "plant.parameters" else scenario.controller.model
    names = {v.name for v in model_description.modelVariables
             if v.causality in ("parameter", "input") and v.variability in ("fixed", "tunable")}
    for key, value in params.items():
        if isinstance(value, list):
            wanted = [f"{key}[{i + 1}]" for i in range(len(value))]
            missing = [w for w in wanted if w not in names]
            if missing or f"{key}[{len(value) + 1}]" in names:
                size = sum(1 for n in names if n.startswith(key + "["))
                raise ScenarioError(scenario.path, f"{section}.{key}",
                                    f"an array of {size} numbers (parameter {key} of "
                                    f"{model_description.modelName})" if size else
                                    f"a parameter of {model_description.modelName}", value)
        elif key not in names:
            near = sorted(n for n in names if not n.startswith("_"))
            raise ScenarioError(scenario.path, f"{section}.{key}",
                                f"a parameter of {model_description.modelName} (one of: {', '.join(near)})", value)


# The controller FMU's parameter names for the scenario's fields (one place, shared by every master).
CONTROLLER_PARAMETER_NAMES = {
    "gain": "gain",
    "max_iterations": "maxIterations",
    "amplitude_tolerance_pct": "ampTolPct",
    "phase_tolerance_deg": "phaseTolDeg",
    "force_limit_N": "forceLimit",
    "initial_ramp_s": "initialRampTime",
    "ramp_s": "rampTime",
    "settle_s": "settleTime",
    "window_s": "windowTime",
    "secant_min_step": "secantMinStep",
    # optional (None: the FMU's default)
    "noise_windows": "noiseWindows",
    "identification": "identification",
    "ident_level": "identLevel",
    "ident_min_snr": "identMinSnr",
    "ident_max_cond": "identMaxCond",
    "warn_error_pct": "warnErrPct",
    "abort_error_pct": "abortErrPct",
    "growth_tolerance_pct": "growthTolPct",
    "stall_iterations": "stallIterations",
    "window_max_factor": "windowMaxFactor",
}


def controller_start_values(scenario: Scenario, capacity: int = MAX_LINES) -> dict[str, float | int]:
    """Start values of the controller FMU for ``scenario``: timing, stopping rules, the lines and
    targets (stacked ``k = (line - 1)*6 + dof``, padded with zeros to ``capacity`` lines) and the
    controller's own plant model (``[controller.model]``)."""
    c = scenario.controller
    values: dict[str, float | int] = {"samplePeriod": scenario.simulation.step_s, "nLines": scenario.n_lines}
    for key, fmu_name in CONTROLLER_PARAMETER_NAMES.items():
        value = getattr(c, key)
        if value is not None:
            values[fmu_name] = int(value) if isinstance(value, bool) else value
    values["maxIterations"] = int(c.max_iterations)
    values["modelUpdate"] = UPDATE_LAWS[c.update_law]
    for i in range(capacity):
        line = scenario.lines[i] if i < scenario.n_lines else None
        values[f"lineFreq[{i + 1}]"] = line.frequency_Hz if line else 0.0
        for d in range(6):
            k = i * 6 + d + 1
            values[f"targetAmp[{k}]"] = line.amplitude[d] if line else 0.0
            values[f"targetPhase[{k}]"] = line.phase_deg[d] if line else 0.0
    values.update(start_values(c.model))
    values.update(_sensor_start_values(scenario.sensors, faults=False))
    sn = scenario.sensors
    if sn != SensorSpec():
        values.update({f"sensorEnabled[{k}]": 0.0 if k in sn.excluded else 1.0
                       for k in range(1, contract.MAX_SENSORS + 1)})
        if sn.weight is not None:
            values.update({f"sensorWeight[{k + 1}]": w for k, w in enumerate(sn.weight)})
        for key, name in (("range_m_s2", "sensorRange"), ("residual_limit", "residualLimit"),
                          ("tolerance_pct", "sensorTolPct")):
            if getattr(sn, key) is not None:
                values[name] = getattr(sn, key)
        if sn.action is not None:
            values["sensorAction"] = SENSOR_ACTIONS[sn.action]
    a = scenario.acquisition
    if a is not None:
        values.update({"acquisitionDelaySamples": a.delay_samples, "acquisitionCutoff": a.anti_alias_hz,
                       "acquisitionFilterOrder": a.anti_alias_order})
    return values


def plant_start_values(scenario: Scenario) -> dict[str, float]:
    """Start values of the plant FMU for ``scenario`` (``[plant.parameters]``, and the
    accelerometers of ``[sensors]`` with their faults)."""
    values = start_values(scenario.plant.parameters)
    values.update(_sensor_start_values(scenario.sensors, faults=True))
    return values


def _sensor_start_values(sn: SensorSpec, faults: bool) -> dict[str, float]:
    """nSensors, sensorPosition[k,j], sensorDirection[k,j] of ``[sensors]`` (nothing for the
    default table); with ``faults``, the directions as mounted: times the gain, tilted about the
    channel's radial line. The defaults of positions and directions are the Modelica ones
    (read from the plant FMU's model description)."""
    if sn == SensorSpec():
        return {}
    values: dict[str, float] = {"nSensors": sn.channels}
    if sn.position_m is not None:
        values.update({f"sensorPosition[{k + 1},{j + 1}]": v for k, row in enumerate(sn.position_m)
                       for j, v in enumerate(row)})
    if sn.direction is not None:
        values.update({f"sensorDirection[{k + 1},{j + 1}]": v for k, row in enumerate(sn.direction)
                       for j, v in enumerate(row)})
    if faults and sn.fault:
        defaults = model.parameter_defaults()
        position = [list(r) for r in (sn.position_m or defaults["sensorPosition"])]
        direction = [list(r) for r in (sn.direction or defaults["sensorDirection"])]
        for f in sn.fault:
            k = f.channel - 1
            axis = _tilted(direction[k], position[k], f.tilt_deg)
            values.update({f"sensorDirection[{k + 1},{j + 1}]": f.gain * axis[j] for j in range(3)})
    return values


def _tilted(axis: list[float], position: list[float], tilt_deg: float) -> list[float]:
    """``axis`` rotated by ``tilt_deg`` about the radial line through ``position`` (x for a channel
    on the z axis): Rodrigues' formula."""
    r = [position[0], position[1], 0.0]
    norm = math.hypot(r[0], r[1])
    u = [r[0] / norm, r[1] / norm, 0.0] if norm > 1e-12 else [1.0, 0.0, 0.0]
    a = math.radians(tilt_deg)
    cross = [u[1] * axis[2] - u[2] * axis[1], u[2] * axis[0] - u[0] * axis[2], u[0] * axis[1] - u[1] * axis[0]]
    dot = sum(ui * vi for ui, vi in zip(u, axis))
    return [axis[j] * math.cos(a) + cross[j] * math.sin(a) + u[j] * dot * (1 - math.cos(a)) for j in range(3)]
