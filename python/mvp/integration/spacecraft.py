"""Spacecraft-level example: the closed-loop MVP as one FMU carrying an instrument on an isolator.

Two FMUs, coupled one way:

- the composite MVP FMU of :mod:`mvp.integration.composite` (controller + plant + mounting
  loads) built for an MVP scenario (e.g. trial2), which reproduces that
  scenario's micro-vibration environment at the platform;
- ``MVP.InstrumentOnIsolator`` (``modelica/MVP/InstrumentOnIsolator.mo``, exported
  with Rumoca like the plant), driven by the composite's ``platformAccel[1..6]``;
  its ``instrumentAccel[1..6]`` is what the instrument sees.

Both masters run the same system with the same coupling: at every step the
instrument's input is the composite's output at t_k, held over [t_k, t_k+1)
(Jacobi, libcosim's scheme; for this one-way chain it is also the causal,
sample-and-hold reading of the platform's accelerometers):

- ``master="fmpy"``: the project's own FMU machinery (:class:`mvp.cosim.instance.Instance`,
  fmpy underneath, raw FMI calls per step);
- ``master="libcosim"``: a libcosim execution with one connection per DOF,
  stepped in blocks and read through a time-series observer.

Scenario file (``scenarios/spacecraft/*.toml``; not an :mod:`mvp.scenario` file,
which it references)::

    name = "instrument-on-isolator"    # the file's stem
    title = "..."
    mvp_scenario = "trial2"            # the MVP campaign (scenarios/<name>.toml)
    mounting_height_m = 0.02           # interface point above O (the composite's mountingHeight)
    stop_time_s = 11.0                 # simulated time
    assumptions = ["...", ...]
    [instrument]                       # parameters of MVP.InstrumentOnIsolator
    instrumentMass = 8.0               # kg; arrays as TOML arrays
    ...

Results (:func:`write_results`): ``results/spacecraft/<name>/<master>/``
``summary.json`` (per line and DOF over the last measurement window: platform
and instrument amplitudes and their ratio, the transmissibility) and
``instrument.png``.
"""
from __future__ import annotations

import ctypes
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from mvp.integration import composite
from mvp import paths
from mvp.contract import vector
from mvp.cosim.instance import Instance
from mvp.report import line_phasors, targets
from mvp.files import write_json
from mvp.scenario import DOF_NAMES, DOF_UNITS, Scenario, fixed_lines, load as load_mvp_scenario, start_values
from mvp.tables import Table, read_toml
from mvp.cosim import libcosim_master as lm
from mvp.plots import save
from mvp.report import amplitude_spectrum

INSTRUMENT_MODEL = "InstrumentOnIsolator"
#: logged vectors: (key, FMU ("mvp" | "instrument"), variable, size)
LOGGED = (("platformAccel", "mvp", "platformAccel", 6), ("interfaceForce", "mvp", "interfaceForce", 3),
          ("interfaceMoment", "mvp", "interfaceMoment", 3),
          ("instrumentAccel", "instrument", "instrumentAccel", 6), ("baseAccel", "instrument", "baseAccel", 6),
          ("deflection", "instrument", "deflection", 6), ("mountForce", "instrument", "mountForce", 3),
          ("mountMoment", "instrument", "mountMoment", 3))
SPACECRAFT_DIR = paths.SCENARIOS_DIR / "spacecraft"


@dataclass(frozen=True)
class SpacecraftScenario:
    name: str
    path: Path
    title: str
    mvp: Scenario                     # the MVP campaign, noise off
    mounting_height_m: float
    stop_time_s: float
    instrument: dict[str, Any]
    assumptions: tuple[str, ...] = field(default_factory=tuple)


def load(name_or_path: str | Path) -> SpacecraftScenario:
    """Read and check a spacecraft scenario (``ScenarioError`` names the file and field)."""
    path = Path(name_or_path)
    if not path.suffix:
        path = SPACECRAFT_DIR / f"{path.name}.toml"
    top = Table(path, "", read_toml(path, "spacecraft scenario file"))
    name, title = top.string("name"), top.string("title")
    if name != path.stem:
        raise top.error("name", f"the file's stem {path.stem!r}", name)
    mvp = fixed_lines(load_mvp_scenario(top.string("mvp_scenario")), "the spacecraft example").with_overrides(noise=False)
    mounting_height_m = top.number("mounting_height_m", minimum=0.0)
    stop_time_s = top.number("stop_time_s", minimum=0.0, strict_minimum=True)
    steps = stop_time_s / mvp.simulation.step_s
    if abs(steps - round(steps)) > 1e-6 * steps:
        raise top.error("stop_time_s", "a positive whole number of the MVP scenario's step_s", stop_time_s)
    instrument = top.table("instrument", optional=True).parameters()
    assumptions = top.strings("assumptions", default=[])
    top.finish()
    return SpacecraftScenario(name=name, path=path, title=title, mvp=mvp, mounting_height_m=mounting_height_m,
                              stop_time_s=stop_time_s, instrument=instrument, assumptions=assumptions)


def composite_fmu(sc: SpacecraftScenario) -> Path:
    """Build (every time: it takes a fraction of a second) the composite MVP FMU of ``sc``."""
    return composite.build(sc.mvp, paths.BUILD_DIR / f"MVPClosedLoop-{sc.mvp.name}.fmu", sc.mounting_height_m)


@dataclass
class SpacecraftRun:
    """Logged signals, row k at t_k: ``signals[key]`` (n+1, size) for the keys of :data:`LOGGED`."""
    time_s: np.ndarray
    signals: dict[str, np.ndarray]
    master: str
    wall_time_s: float


def _columns() -> dict[str, slice]:
    out, start = {}, 0
    for key, _, _, size in LOGGED:
        out[key] = slice(start, start + size)
        start += size
    return out


# ---------------------------------------------------------------------------
# the two masters


def run_fmpy(sc: SpacecraftScenario) -> SpacecraftRun:
    """Run ``sc`` with the project's FMU machinery (:class:`mvp.cosim.instance.Instance`, fmpy)."""
    wall0 = time.perf_counter()
    h = sc.mvp.simulation.step_s
    n = int(round(sc.stop_time_s / h))
    fmus = {"mvp": Instance("mvp", composite_fmu(sc), {}),
            "instrument": Instance("instrument", paths.built_fmu(INSTRUMENT_MODEL), start_values(sc.instrument))}
    try:
        cols = _columns()
        width = sum(size for *_, size in LOGGED)
        log = np.zeros((n + 1, width))
        row = np.zeros(width)
        reads = []
        for name, inst in fmus.items():
            keys = [(k, var, size) for k, f, var, size in LOGGED if f == name]
            # each FMU's logged vectors are contiguous in LOGGED, so one read per FMU
            vr = inst.refs([x for _, var, size in keys for x in vector(var, size)], "output")
            start = cols[keys[0][0]].start
            reads.append((inst, vr, ctypes.c_size_t(len(vr)),
                          ctypes.cast(row.ctypes.data + 8 * start, ctypes.POINTER(ctypes.c_double))))
        mvp, instr = fmus["mvp"], fmus["instrument"]
        in_vr = instr.refs(vector("platformAccel", 6), "input")
        in_ptr = ctypes.cast(row.ctypes.data + 8 * cols["platformAccel"].start, ctypes.POINTER(ctypes.c_double))
        six, t_c, h_c, no_rollback = ctypes.c_size_t(6), ctypes.c_double(0.0), ctypes.c_double(h), ctypes.c_int(1)
        for inst, vr, nv, ptr in reads:
            inst.check(inst.get_real(inst.c, vr, nv, ptr), "fmi2GetReal", 0.0)
        for k in range(n):
            log[k] = row
            t_c.value = k * h
            instr.check(instr.set_real(instr.c, in_vr, six, in_ptr), "fmi2SetReal", k * h)
            for inst in (mvp, instr):
                inst.check(inst.do_step(inst.c, t_c, h_c, no_rollback), "fmi2DoStep", k * h)
            for inst, vr, nv, ptr in reads:
                inst.check(inst.get_real(inst.c, vr, nv, ptr), "fmi2GetReal", (k + 1) * h)
        log[n] = row
    finally:
        for inst in fmus.values():
            inst.close()
    return SpacecraftRun(np.arange(n + 1) * h, {k: log[:, s] for k, s in cols.items()}, "fmpy",
                         time.perf_counter() - wall0)


def run_libcosim(sc: SpacecraftScenario) -> SpacecraftRun:
    """Run ``sc`` with libcosim: the same two FMUs, six connections, its fixed-step algorithm."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    lm.quiet_libcosim()
    wall0 = time.perf_counter()
    h = sc.mvp.simulation.step_s
    n = int(round(sc.stop_time_s / h))
    execution = CosimExecution.from_step_size(lm.step_size_ns(h))
    try:
        slaves = {"mvp": lm.add_slave(execution, "mvp", composite_fmu(sc), {}),
                  "instrument": lm.add_slave(execution, "instrument", paths.built_fmu(INSTRUMENT_MODEL),
                                             start_values(sc.instrument))}
        lm.connect(execution, slaves["mvp"], "platformAccel", slaves["instrument"], "platformAccel")
        block = lm.BLOCK_STEPS
        observer = CosimObserver.create_time_series(2 * block)
        execution.add_observer(observer)
        refs = {}
        for key, fmu, var, size in LOGGED:
            refs[key] = (slaves[fmu], slaves[fmu].refs(vector(var, size)))
            for vr in refs[key][1]:
                observer.start_time_series(slaves[fmu].index, vr, CosimVariableType.REAL)
        raw = lm._Raw(execution, observer, observer, None)
        samples = lm._Samples(raw, raw.blocks, block + 1)
        cols = _columns()
        log = np.zeros((n + 1, sum(size for *_, size in LOGGED)))
        done = 0
        while done < n:
            count = min(block, n - done)
            if raw.step(raw.execution, count) != 0:
                raise RuntimeError(f"libcosim step failed after {done} steps: {lm._last_error()}")
            first = 0 if done == 0 else done + 1
            for key, (slave, vrs) in refs.items():
                samples.reals(slave.index, vrs, first, done + count - first + 1,
                              log[first:done + count + 1, cols[key]])
            done += count
    finally:
        execution.stop()
        del execution
    return SpacecraftRun(np.arange(n + 1) * h, {k: log[:, s] for k, s in cols.items()}, "libcosim",
                         time.perf_counter() - wall0)


# ---------------------------------------------------------------------------
# what the instrument sees


def line_table(sc: SpacecraftScenario, run: SpacecraftRun) -> list[dict[str, Any]]:
    """Per line and DOF, over the last whole measurement window (``window_s`` of the MVP scenario)
    before the end: platform and instrument amplitudes (m/s2, rad/s2) and their ratio."""
    freq, target_amp, _ = targets(sc.mvp)
    h = sc.mvp.simulation.step_s
    m = int(round(sc.mvp.controller.window_s / h))
    t = run.time_s[-m:]
    plat = np.abs(line_phasors(t, run.signals["platformAccel"][-m:], freq))
    inst = np.abs(line_phasors(t, run.signals["instrumentAccel"][-m:], freq))
    rows = []
    for i, f in enumerate(freq):
        for d, dof in enumerate(DOF_NAMES):
            rows.append({"line": i + 1, "frequency_Hz": float(f), "dof": dof, "unit": DOF_UNITS[d],
                         "target_amplitude": float(target_amp[i, d]), "platform_amplitude": float(plat[i, d]),
                         "instrument_amplitude": float(inst[i, d]),
                         "transmissibility": float(inst[i, d] / plat[i, d]) if plat[i, d] > 0 else None})
    return rows


def figure(sc: SpacecraftScenario, run: SpacecraftRun):
    """Platform vs instrument: the last 50 ms of every DOF, and their amplitude spectra over the
    last window (matplotlib Figure)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    h = sc.mvp.simulation.step_s
    fig, axes = plt.subplots(6, 2, figsize=(13, 13), constrained_layout=True)
    zoom = int(round(0.05 / h))
    m = int(round(sc.mvp.controller.window_s / h))
    fp, sp = amplitude_spectrum(run.signals["platformAccel"][-m:], h)
    fi, si = amplitude_spectrum(run.signals["instrumentAccel"][-m:], h)
    top = 1.5 * max(ln.frequency_Hz for ln in sc.mvp.lines)
    for d, dof in enumerate(DOF_NAMES):
        ax = axes[d, 0]
        ax.plot(run.time_s[-zoom:], run.signals["platformAccel"][-zoom:, d], label="platform (MVP output)")
        ax.plot(run.time_s[-zoom:], run.signals["instrumentAccel"][-zoom:, d], label="instrument (on isolator)")
        ax.set_ylabel(f"{dof} ({DOF_UNITS[d]})")
        ax = axes[d, 1]
        sel = fp <= top
        ax.semilogy(fp[sel], sp[sel, d] + 1e-12, label="platform")
        ax.semilogy(fi[sel], si[sel, d] + 1e-12, label="instrument")
        ax.set_ylim(1e-6, None)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[0, 1].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("time (s)")
    axes[-1, 1].set_xlabel("frequency (Hz)")
    axes[0, 0].set_title("last 50 ms")
    axes[0, 1].set_title(f"amplitude spectrum, last {sc.mvp.controller.window_s:g} s")
    fig.suptitle(f"{sc.name} ({run.master}): {sc.title}", fontsize=10)
    return fig


def write_results(sc: SpacecraftScenario, run: SpacecraftRun, out_dir: Path | None = None,
                  plot: bool = True) -> Path:
    """``results/spacecraft/<name>/<master>/summary.json`` (+ ``instrument.png``); returns the folder."""
    out = Path(out_dir or paths.RESULTS_DIR / "spacecraft" / sc.name / run.master)
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "summary.json", {
        "scenario": sc.name, "title": sc.title, "mvp_scenario": sc.mvp.name, "master": run.master,
        "assumptions": list(sc.assumptions), "mounting_height_m": sc.mounting_height_m,
        "instrument": sc.instrument, "simulated_time_s": float(run.time_s[-1]), "wall_time_s": run.wall_time_s,
        "window_s": sc.mvp.controller.window_s, "lines": line_table(sc, run)})
    if plot:
        save(figure(sc, run), out / "instrument.png")
    return out


def format_table(rows: list[dict[str, Any]]) -> str:
    out = [f"{'line':>4s} {'f (Hz)':>7s} {'dof':>4s} {'target':>9s} {'platform':>10s} {'instrument':>11s} "
           f"{'ratio':>7s}"]
    for r in rows:
        out.append(f"{r['line']:4d} {r['frequency_Hz']:7g} {r['dof']:>4s} {r['target_amplitude']:9.4f} "
                   f"{r['platform_amplitude']:10.5f} {r['instrument_amplitude']:11.6f} "
                   f"{(r['transmissibility'] or 0):7.4f}")
    return "\n".join(out)
