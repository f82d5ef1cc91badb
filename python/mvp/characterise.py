"""The virtual prototype against the simplified plant, as the paper's Table 3 does, effect by effect.

Both plant FMUs are driven open loop with the initial forces of the control
law, F0 = H(w) A (eq. 11, from the simplified model with the plant's own
parameters), for the lines of a scenario (default: ``sim-table4``, 50 and
80 Hz), switched on with a raised-cosine ramp so the lightly damped
rigid-body modes stay quiet. After settling, each line's phasor is measured
over a whole number of periods and reported per axis as amplitude and phase
(the paper's relative phase: the phase of Ax at the first line is set to its
target).

``scale`` multiplies every target: at 1 the accelerations are micro-vibrations
(0.01-0.06 m/s^2, displacements below a micrometre) and the two plants agree;
at a few thousand the platform moves by tenths of a millimetre and the virtual
prototype's finite kinematics show, as amplitude and phase differences that
grow in proportion to the amplitude and as harmonics of the lines.

The virtual prototype carries the rig's own dynamics (``modelica/MVP/PrototypeEffects.mo``:
actuators and amplifiers, compliant legs, flexure bending, sensors, acquisition, manufacturing
scatter), each with one switch. :func:`effect_table` shows what each contributes at the
sim-table4 lines: every effect on, each effect alone and every effect off, for the true
platform acceleration and for what the controller measures (the accelerometers through the
nominal sensor map), each against the simplified plant. It uses the FMU linearised at rest
(:mod:`mvp.cosim.linear`, exact at these amplitudes and free of the co-simulation hold); the
co-simulated rows (``--cosim``) add the hold, which acts on both plants alike. The finite-motion
tables (``--scale``) run with every effect off, so that they show the kinematics alone.

    python -m mvp characterise [--scenario sim-table4] [--effects] [--cosim] [--scale 1 1000 3000]
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mvp import model
from mvp.cosim.openloop import DOF_NAMES, Plant, initial_forces, line_drive, line_phasors
from mvp.cosim.linear import linearise
from mvp.paths import built_fmu
from mvp.report import targets
from mvp.scenario import load

#: the virtual prototype's effects, each with its switch (1: on as built, 0: off); FMU parameters
EFFECTS = {
    "actuators and amplifiers": "actuatorDynamics",
    "compliant legs (axial mode)": "legCompliance",
    "flexure bending": "jointBending",
    "accelerometers": "sensorEffects",
    "acquisition (anti-alias, delay)": "acquisitionDynamics",
    "manufacturing scatter": "manufacturingScatter",
}
EFFECTS_OFF = {switch: 0 for switch in EFFECTS.values()}
#: the paper's ADAMS prototype against its simplified model, no parameter error (Sec. 4.3, Table 3)
PAPER_TABLE3 = (6.0, 4.49)

ONSET_S = 1.0      # raised-cosine ramp of the drive
SETTLE_S = 2.0     # after the ramp: > 1 time constant of the slowest mode
WINDOW_S = 0.5     # measurement: whole periods of 40-100 Hz lines at 0.5 s
STEP_S = 1e-4


def scenario_lines(name: str = "sim-table4") -> tuple[np.ndarray, np.ndarray]:
    """Line frequencies (nL,) in Hz and complex 6-DOF targets (nL, 6) of a scenario."""
    freqs, amplitude, phase_deg = targets(load(name))
    return freqs, amplitude * np.exp(1j * np.radians(phase_deg))


@dataclass
class Response:
    """Steady-state line phasors of a plant's platform accelerations (nL, 6), and the harmonics."""
    phasors: np.ndarray
    harmonic_ratio: float     # largest |2nd harmonic| / |line| over lines and DOF


def respond(plant_fmu: str, freqs_hz: np.ndarray, force_phasors: np.ndarray, **params) -> Response:
    """Drive ``plant_fmu`` and measure its steady-state lines over the last window."""
    n_run = int(round((ONSET_S + SETTLE_S) / STEP_S))
    n_win = int(round(WINDOW_S / STEP_S))
    forces = line_drive(freqs_hz, force_phasors, STEP_S * np.arange(n_run + n_win), ONSET_S)
    with Plant(plant_fmu, **params) as plant:
        run = plant.run(forces, STEP_S)
    accel, t = run.platform_accel[n_run:], run.time_s[n_run:]
    phasors = np.array([line_phasors(accel, t, f) for f in freqs_hz])
    # harmonics fall on whole periods too for the 50/80 Hz and 40/60/100 Hz lines
    second = np.array([line_phasors(accel, t, 2 * f) for f in freqs_hz])
    return Response(phasors, float(np.max(np.abs(second) / np.abs(phasors))))


def relative_phase_deg(phasors: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """The paper's relative phase (deg): Ax at the first line carries its target phase."""
    ref = np.angle(phasors[0, 0]) - np.angle(targets[0, 0])
    return np.degrees(np.angle(phasors * np.exp(-1j * ref)))


def compare(scale: float = 1.0, scenario: str = "sim-table4", **prototype_params) -> dict:
    """Table 3 for both plants at ``scale`` times the scenario's targets (co-simulated);
    ``prototype_params`` go to the virtual prototype only (e.g. ``**EFFECTS_OFF``)."""
    freqs, targets = scenario_lines(scenario)
    targets = scale * targets
    p = model.load_platform()
    F0 = initial_forces(p, freqs, targets)
    out = {"scale": scale, "frequency_Hz": freqs, "target": targets, "prototype_params": prototype_params}
    out["SimplifiedPlant"] = respond("SimplifiedPlant", freqs, F0)
    out["VirtualPrototype"] = respond("VirtualPrototype", freqs, F0, **prototype_params)
    simp, vp = out["SimplifiedPlant"].phasors, out["VirtualPrototype"].phasors
    out["amplitude_difference_pct"] = 100 * (np.abs(vp) / np.abs(simp) - 1)
    out["phase_difference_deg"] = np.degrees(np.angle(vp / simp))
    return out


def _differences(phasors: np.ndarray, reference: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude (%) and phase (deg) of ``phasors`` against ``reference``, (nL, 6) each."""
    return 100 * (np.abs(phasors) / np.abs(reference) - 1), np.degrees(np.angle(phasors / reference))


def effect_table(scenario: str = "sim-table4", cosim: bool = False) -> dict:
    """Each effect's share of the prototype-vs-simplified difference at the scenario's lines.

    Rows: every effect on (the prototype's defaults), each effect alone, every effect off.
    For each row, the amplitude (%) and phase (deg) differences per line and DOF against the
    simplified plant, for the true platform acceleration ("true") and for the six
    accelerations the controller reconstructs from the accelerometers in use with the nominal
    sensor map, least squares ("measured"). Linearised FRFs; with ``cosim`` the "every effect on" and "every effect
    off" rows are also co-simulated at 100 us (true accelerations, as :func:`compare`)."""
    freqs, targets = scenario_lines(scenario)
    F0 = initial_forces(model.load_platform(), freqs, targets)
    simplified = linearise("SimplifiedPlant")
    prototype = model.load_platform(built_fmu("VirtualPrototype"))
    n_sensors, sensor_to_dof = prototype.n_sensors, model.sensor_to_dof(prototype)   # nominal layout, channels in use
    reference = np.array([simplified.platform_frf(f) @ F for f, F in zip(freqs, F0)])
    rows = {"every effect on": {}, **{f"{name} alone": {switch: 1} for name, switch in EFFECTS.items()},
            "every effect off": EFFECTS_OFF}
    # the actuators' dynamics without their force-constant spread, to tell the two apart, and the
    # optional seismic base (off in the prototype's defaults: a rigid base)
    rows = {**{k: v for k, v in rows.items() if k != "every effect off"},
            "actuators, nominal force constants": {"actuatorDynamics": 1, "forceConstantTolerance": 0},
            "seismic base alone (optional)": {"baseCompliance": 1},
            "every effect off": EFFECTS_OFF}
    table = {}
    for label, switches in rows.items():
        lin = linearise("VirtualPrototype", **{**EFFECTS_OFF, **switches} if switches else {})
        true = np.array([lin.platform_frf(f) @ F for f, F in zip(freqs, F0)])
        measured = np.array([sensor_to_dof @ lin.sensor_frf(f)[:n_sensors] @ F for f, F in zip(freqs, F0)])
        table[label] = {"true": _differences(true, reference), "measured": _differences(measured, reference)}
    out = {"scenario": scenario, "frequency_Hz": freqs, "rows": table}
    if cosim:
        out["cosim"] = {"every effect on": compare(1.0, scenario), "every effect off": compare(1.0, scenario, **EFFECTS_OFF)}
    return out


def format_effect_table(result: dict) -> str:
    """The per-effect Table 3: largest |difference| over DOF per line, then the per-DOF rows of
    the prototype as built, with the paper's ADAMS figure beside it."""
    freqs = result["frequency_Hz"]
    line_heads = "".join(f"{f'{f:.0f} Hz %':>10}{f'{f:.0f} Hz deg':>11}" for f in freqs)
    width = max(len(k) for k in result["rows"]) + 2
    rows = [f"Table 3 by effect ({result['scenario']} lines, F0 = H A, no parameter error): max |VP - simplified| "
            "over the six DOF", f"{'':<{width}}{'':<10}" + line_heads]
    for label, r in result["rows"].items():
        for kind in ("true", "measured"):
            amp, ph = r[kind]
            cells = "".join(f"{np.max(np.abs(amp[j])):10.3g}{np.max(np.abs(ph[j])):11.3g}" for j in range(len(freqs)))
            rows.append(f"{label if kind == 'true' else '':<{width}}{kind:<10}" + cells)
    rows.append(f"{'paper: ADAMS vs simplified model':<{width}}{'':<10}up to {PAPER_TABLE3[0]:g} % and {PAPER_TABLE3[1]:g} deg")
    rows.append("")
    rows.append("every effect on, per DOF:" + " " * 20 + "".join(f"{d:>9}" for d in ("Ax", "Ay", "Az", "Arx", "Ary", "Arz")))
    for kind in ("true", "measured"):
        amp, ph = result["rows"]["every effect on"][kind]
        for j, f in enumerate(freqs):
            rows.append(f"  {f:>4.0f} Hz {kind:<9} amplitude (%)".ljust(45) + "".join(f"{a:9.2f}" for a in amp[j]))
            rows.append(f"  {f:>4.0f} Hz {kind:<9} phase (deg)".ljust(45) + "".join(f"{a:9.2f}" for a in ph[j]))
    for label, res in result.get("cosim", {}).items():
        amp, ph = res["amplitude_difference_pct"], res["phase_difference_deg"]
        rows.append(f"co-simulated at 100 us, {label}: max |VP - simplified| "
                    + ", ".join(f"{f:.0f} Hz {np.max(np.abs(amp[j])):.3g} % / {np.max(np.abs(ph[j])):.3g} deg"
                                for j, f in enumerate(freqs)))
    return "\n".join(rows)


def format_table(result: dict) -> str:
    """Text table like the paper's Table 3, with the simplified plant beside the virtual prototype."""
    head = f"{'':>8} {'':<22}" + "".join(f"{d:>10}" for d in ("Ax", "Ay", "Az", "Arx", "Ary", "Arz"))
    rows = [f"targets x {result['scale']:g}", head]
    vp, simp = result["VirtualPrototype"].phasors, result["SimplifiedPlant"].phasors
    for j, f in enumerate(result["frequency_Hz"]):
        rows.append(f"{f:>6.0f}Hz " + "target amplitude".ljust(22) + "".join(f"{a:10.4g}" for a in np.abs(result["target"][j])))
        for label, ph in (("simplified", simp), ("virtual prototype", vp)):
            rows.append(" " * 9 + f"{label} amplitude".ljust(22) + "".join(f"{a:10.4g}" for a in np.abs(ph[j])))
            rows.append(" " * 9 + f"{label} phase (deg)".ljust(22)
                        + "".join(f"{a:10.4f}" for a in relative_phase_deg(ph, result["target"])[j]))
        rows.append(" " * 9 + "VP - simplified (%)".ljust(22) + "".join(f"{a:10.2e}" for a in result["amplitude_difference_pct"][j]))
        rows.append(" " * 9 + "VP - simplified (deg)".ljust(22) + "".join(f"{a:10.2e}" for a in result["phase_difference_deg"][j]))
    rows.append(" " * 9 + "2nd harmonic / line: simplified {:.1e}, virtual prototype {:.1e}".format(
        result["SimplifiedPlant"].harmonic_ratio, result["VirtualPrototype"].harmonic_ratio))
    return "\n".join(rows)


def command(scenario="sim-table4", effects=False, cosim=False, scale=None) -> int:
    """``python -m mvp characterise``'s work (:mod:`mvp.cli.tools` parses its options); returns the exit code."""
    print(format_effect_table(effect_table(scenario, cosim=cosim)))
    print()
    scales = scale if scale is not None else ([] if effects else [1.0, 1000.0, 3000.0])
    for scale in scales:
        print("finite motion alone (every effect of the prototype off):")
        print(format_table(compare(scale, scenario, **EFFECTS_OFF)))
        print()
    return 0
