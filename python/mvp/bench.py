"""Benchmark (``make bench``): the trial2 campaign, timed, through the stepping core. Not a test.

Runs the scenario's whole campaign through the fmpy master (results are not
written; the campaign is the same as ``make simulate``'s, whose plan is made
before the master starts, so the timings start with loading the FMUs), in one
process:

1. plain runs through the compiled stepping core (the master's one loop, what
   ``make simulate`` uses), ``--repeat`` times; the fastest is reported (the
   machine is shared: timings are noisy); wall time split into setup (loading
   and initialising the FMUs), the time inside the core's C calls
   (``SteppingCore.in_core_s``: the FMUs and the C loop) and the rest, the
   master's Python (between the core's blocks, at each acquisition: the noise's
   draws, the records and their phasors; the end of the run);
2. the core alone: the same number of steps with FMI functions that do nothing
   (``mvp_core_null_*``), the noise and ADC included, writing a log as large:
   the C loop's own cost. The master's overhead is (1)'s Python plus this,
   both measured without a clock inside the loop;
3. profiled runs of the core (``profile=True``), in the same rounds: the
   core's own clock around every FMI call, less the clock read each interval
   holds, gives each ``fmi2DoStep`` and the data exchange (``fmi2SetReal``,
   ``fmi2GetReal``, ``fmi2GetInteger``); the FMUs' work in the plain run (its
   time inside the core less the C loop) is split in these proportions. The
   profiled run's own residual (its stepping time less the timed calls and the
   two clock reads each timed call adds) is printed as a cross-check of the
   master's overhead, with the clock reads profiling measurably added;
4. the FMUs' work behind the data exchange measured from outside: each call as
   the loop makes it (setters before a step, getters after it) minus the same
   call with no variables (the bare ctypes call), on fresh instances.

The Python loop earlier benchmarks timed beside the core is no longer product:
it is the tests' reference (``tests/oracles/python_loop.py``), not timed here.

``--realtime F`` also runs the campaign paced at F simulated seconds per wall
second (F = 1: true real time, 11 s for trial2) and prints the core's timing
log (lateness histogram, late steps, missed deadlines, the worst stall).
``--rig-runs N [--lead L] [--factor F]`` instead runs trial2-rig-realtime (the
C rig emulator in real time) N times and prints, for each, whether it met the
paper's 3 % / 1 deg, the late commands and the master's worst lateness.

A row times the live view (``simulate --live``, :mod:`mvp.live.bench`): the same campaign
without it, with it and no page open, and with one page reading its events (goal: < 5 % of the
wall time).

Prints wall time, simulated seconds per wall second and the split, and checks
the goals (campaign < 10 s wall, master overhead <= 10 % of the wall time with
the core, at least 15 simulated seconds per wall second).
"""
from __future__ import annotations

import ctypes
import dataclasses
import json
import os
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

from mvp import scenario_values
from mvp import contract, report
from mvp import scenario as scen
from mvp.cosim import core as stepping_core
from mvp.cosim import fmpy_master as master
from mvp.cosim import campaign
from mvp.cosim.campaign import controller_fmu, resolve_plant
from mvp.cosim.instance import Instance
from mvp.cosim.libcosim_master import benchmark, format_benchmark
from mvp.integration import composite

GOAL_WALL_S = 10.0
GOAL_OVERHEAD = 0.10
GOAL_SPEED = 15.0
#: timed FMI calls per step when profiling: 2 doStep, 5 exchange (2 set, 2 get, 1 get integer)
_EXCHANGE_CALLS_PER_STEP = 5


def exchange_work_s(p, calls: int = 20000) -> float:
    """The FMUs' own work, per step (s), in serving one step's exchange calls: each call as the
    loop makes it minus the same call with zero variables (the bare ctypes call). In the loop's
    order: the setters before a step, the getters after a completed one (a plant's outputs stand
    settled from its step until a setter). ``p``: the campaign's plan."""
    scenario = p.scenario
    plant = Instance("plant", p.plant.fmu, scenario_values.plant_start_values(scenario))
    ctrl = Instance("controller", controller_fmu(scenario), scenario_values.controller_start_values(scenario))
    try:
        buf = (ctypes.c_double * len(contract.PLANT_OUTPUTS))()
        ibuf = (ctypes.c_int * len(contract.CONTROLLER_STATUS))()
        setters = [(plant.set_real, plant, contract.PLANT_INPUTS, buf),
                   (ctrl.set_real, ctrl, contract.CONTROLLER_INPUTS, buf)]
        getters = [(plant.get_real, plant, contract.plant_outputs_read(p.n_sensors), buf),
                   (ctrl.get_real, ctrl, contract.CONTROLLER_OUTPUTS, buf),
                   (ctrl.get_integer, ctrl, contract.CONTROLLER_STATUS, ibuf)]

        def work(f, inst, names, b) -> float:
            c, vr, n = inst.c, inst.refs(names), len(names)
            times = []
            for size in (ctypes.c_size_t(n), ctypes.c_size_t(0)):
                best = float("inf")
                for _ in range(3):
                    t0 = time.perf_counter()
                    for _ in range(calls):
                        f(c, vr, size, b)
                    best = min(best, (time.perf_counter() - t0) / calls)
                times.append(best)
            return max(0.0, times[0] - times[1])

        total = sum(work(*call) for call in setters)
        for inst in (plant, ctrl):
            inst.do_step(inst.c, ctypes.c_double(0.0), ctypes.c_double(scenario.simulation.step_s), ctypes.c_int(1))
        return total + sum(work(*call) for call in getters)
    finally:
        plant.close()
        ctrl.close()


def _fastest(repeat: int, cases: dict[str, Callable[[], tuple[float, object]]]) -> dict[str, tuple[float, object]]:
    """Every case ``repeat`` times, the cases alternating (the runs of a round see about the same
    load: the machine is shared): the fastest (wall time, result) of each."""
    best: dict[str, tuple[float, object]] = {}
    for _ in range(max(1, repeat)):
        for label, timed in cases.items():
            wall, r = timed()
            if label not in best or wall < best[label][0]:
                best[label] = (wall, r)
    return best


def _timed_run(sc, choice, **kw) -> tuple[float, object]:
    """One campaign as ``make simulate`` runs it: the plan made (and the FMUs checked) before, then
    ``run_closed_loop`` timed from its call to its return (setup, stepping, the end of the run)."""
    p = campaign.plan(sc, choice)
    t0 = time.perf_counter()
    r = master.run_closed_loop(sc, choice, plan=p, **kw)
    return time.perf_counter() - t0, r


def run(name: str = "trial2", plant: str | None = None, repeat: int = 3, realtime: float | None = None) -> dict:
    """Time the campaign of scenario ``name``; returns the figures as a dict (times in s)."""
    sc = scen.load(name).with_overrides(plant=plant)
    choice = resolve_plant(sc.plant.fmu)
    repeat = max(1, repeat)
    clock = stepping_core.clock_cost_s()
    best = _fastest(repeat, {"core": lambda: _timed_run(sc, choice, profile=False),
                             "core-profiled": lambda: _timed_run(sc, choice, profile=True)})
    p = campaign.plan(sc, choice)
    # The master's overhead, measured directly in the plain run (no clock inside its loop): the Python
    # between the core's blocks and at the end (its stepping time outside the core's C calls), plus the
    # C loop's own cost (the same steps with FMI functions that do nothing, writing a log as large).
    # The rest of the time inside the core is the FMUs' work, split in the profiled run's proportions.
    ref = best["core"][1]
    steps = max(1, ref.outcome.steps)
    loop_alone = min(stepping_core.loop_alone_s(steps, p.noise(), jacobi=p.jacobi) for _ in range(3))
    # profiled: each timed call's interval holds about one clock read (the end of the first, the start
    # of the second), the other read of its pair lies outside it: 2 reads a timed call added to the run
    wall_p, prof = best.pop("core-profiled")
    steps_p = max(1, prof.outcome.steps)
    timed_calls = (_EXCHANGE_CALLS_PER_STEP + 2) * steps_p
    fmu_p = {k: max(0.0, v - clock * steps_p) for k, v in prof.outcome.fmu_time_s.items()}
    exchange_p = max(0.0, prof.outcome.exchange_time_s - _EXCHANGE_CALLS_PER_STEP * clock * steps_p)
    stepping_p = max(1e-9, wall_p - prof.outcome.setup_time_s - 2 * clock * timed_calls)
    residual_p = max(0.0, stepping_p - sum(fmu_p.values()) - exchange_p)     # the cross-check
    differential = exchange_work_s(p) * steps_p if not choice.rig else 0.0

    in_fmus = max(0.0, ref.outcome.core_time_s - loop_alone)        # the plain run's FMU work
    share = in_fmus / max(1e-9, sum(fmu_p.values()) + exchange_p)
    fmu = {k: v * share for k, v in fmu_p.items()}
    exchange = exchange_p * share
    loops = {}
    for loop, (wall, r) in best.items():
        setup = r.outcome.setup_time_s
        stepping = wall - setup
        python = max(0.0, stepping - r.outcome.core_time_s)
        overhead = python + loop_alone * r.outcome.steps / steps
        loops[loop] = {"status": r.outcome.status, "iterations": len(r.records), "steps": r.outcome.steps,
                       "simulated_s": r.outcome.simulated_time_s, "wall_s": wall, "setup_s": setup,
                       "stepping_s": stepping, "sim_s_per_wall_s": r.outcome.simulated_time_s / wall,
                       "in_core_s": r.outcome.core_time_s, "master_python_s": python,
                       "master_overhead_s": overhead, "master_overhead_fraction": overhead / wall}
    loops["core"]["profiled"] = {"wall_s": wall_p, "clock_cost_s": 2 * clock * timed_calls, "stepping_s": stepping_p,
                                 "fmu_dostep_s": fmu_p, "fmu_exchange_s": exchange_p, "master_residual_s": residual_p,
                                 "master_residual_fraction_of_stepping": residual_p / stepping_p,
                                 # what profiling added, in clock reads a step (2 a timed call: 14 expected)
                                 "added_clock_reads_per_step": (wall_p - prof.outcome.setup_time_s
                                                                - loops["core"]["stepping_s"] * steps_p / steps)
                                 / (clock * steps_p)}
    out = {
        "scenario": sc.name, "plant": choice.fmu.name, "coupling": sc.simulation.coupling,
        "step_s": sc.simulation.step_s, "noise": sc.noise.enabled, "repeat": repeat,
        "status": ref.outcome.status, "iterations": len(ref.records), "steps": ref.outcome.steps,
        "simulated_s": ref.outcome.simulated_time_s,
        "fmu_dostep_s": fmu, "fmu_exchange_work_s": exchange,
        "fmu_exchange_work_differential_s": differential * steps / steps_p,
        "clock_read_s": clock,
        "core_loop_alone_s": loop_alone,
        "loops": loops,
        "machine": f"{platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}",
    }
    # the fields earlier benchmarks had, for the loop make simulate uses (the core)
    out.update({k: loops["core"][k] for k in ("wall_s", "setup_s", "stepping_s", "sim_s_per_wall_s",
                                              "master_overhead_s", "master_overhead_fraction")})
    if realtime:
        wall, r = _timed_run(sc, choice, realtime=realtime)
        out["realtime"] = {"factor": realtime, "wall_s": wall, "status": r.outcome.status,
                           "simulated_s": r.outcome.simulated_time_s, "timing": r.run.get("timing")}
    return out


def rig_runs(runs: int, lead: int | None = None, factor: float | None = None,
             name: str = "trial2-rig-realtime") -> list[dict]:
    """``runs`` campaigns of the real-time rig scenario ``name`` (its ``[rig]`` command lead and
    clock factor replaced when given), one after the other: whether each met the paper's 3 % /
    1 deg, the rig's samples with a late command, the master's lateness behind the rig's clock."""
    sc = scen.load(name)
    rig = dict(sc.rig)
    if lead is not None:
        rig["command_lead_samples"] = int(lead)
    if factor is not None:
        rig["realtime_factor"] = float(factor)
    sc = dataclasses.replace(sc, rig=rig)
    out = []
    for _ in range(runs):
        t0 = time.perf_counter()
        r = master.run_closed_loop(sc, resolve_plant(sc.plant.fmu))
        wall = time.perf_counter() - t0
        e = report.iteration_entry(r.records[-1], sc) if r.records else {}
        t = r.run.get("timing", {})
        rows = {"factor": rig["realtime_factor"], "lead": rig["command_lead_samples"], "status": r.outcome.status,
                "wall_s": wall, "load": os.getloadavg()[0],
                "late_samples": r.run.get("rig", {}).get("rig", {}).get("samples_command_late", 0),
                "worst_lateness_s": t.get("worst_lateness_s"), "missed_deadlines": t.get("missed_deadlines"),
                "achieved_pct_deg": (e.get("true_max_amplitude_error_pct"), e.get("true_max_phase_error_deg")),
                "measured_pct_deg": (e.get("max_amplitude_error_pct"), e.get("max_phase_error_deg"))}
        a, ph = rows["achieved_pct_deg"]
        rows["within"] = a is not None and a < 3.0 and ph < 1.0
        out.append(rows)
        print(f"  rig {rows['factor']:g}x, lead {rows['lead']}: {'within' if rows['within'] else 'OUTSIDE'} 3 % / 1 deg "
              f"(achieved {a:.3f} % / {ph:.3f} deg), {rows['late_samples']} samples with a late command, worst "
              f"master lateness {1e3 * (rows['worst_lateness_s'] or 0):.1f} ms, {wall:.1f} s wall, load "
              f"{rows['load']:.1f}", flush=True)
    return out


def _per_step(r: dict, loop: str, label: str) -> str:
    lp = r["loops"][loop]
    us = 1e6 / max(1, lp["steps"])
    scale = lp["steps"] / max(1, r["steps"])
    split = ", ".join(f"{k} doStep {v * scale * us:.1f} us" for k, v in r["fmu_dostep_s"].items())
    fmus = (sum(r["fmu_dostep_s"].values()) + r["fmu_exchange_work_s"]) * scale * us
    python, c_loop = lp["master_python_s"] * us, r["core_loop_alone_s"] * scale * us
    return (f"  {label:<18s}{lp['wall_s'] * us:.1f} us = FMUs {fmus:.1f} us ({split}, serving get/set "
            f"{r['fmu_exchange_work_s'] * scale * us:.1f} us) + master {lp['master_overhead_s'] * us:.2f} us "
            f"({100 * lp['master_overhead_fraction']:.1f} % of the wall time: the Python between the core's blocks "
            f"and at the end {python:.2f} us, the C loop {c_loop:.2f} us) + setup "
            f"{lp['setup_s'] * us:.2f} us")


def format_figures(r: dict) -> str:
    core = r["loops"]["core"]
    prof = core["profiled"]
    us = 1e6 / max(1, r["steps"])
    ok_wall = "yes" if core["wall_s"] < GOAL_WALL_S else "NO"
    ok_over = "yes" if core["master_overhead_fraction"] <= GOAL_OVERHEAD else "NO"
    ok_speed = "yes" if core["sim_s_per_wall_s"] >= GOAL_SPEED else "NO"
    lines = [
        f"mvp.bench: {r['scenario']} campaign ({r['plant']} + Controller, {r['coupling']}, "
        f"h = {r['step_s']:g} s, noise {'on' if r['noise'] else 'off'}; {r['machine']})",
        f"  simulated         {r['simulated_s']:.3f} s in {r['steps']} steps, {r['iterations']} acquisitions, "
        f"ended: {r['status']}",
        f"  wall time         {core['wall_s']:.2f} s (setup {core['setup_s']:.2f} s, "
        f"stepping {core['stepping_s']:.2f} s) "
        f"with the stepping core (fastest of {r['repeat']})",
        f"  speed             {core['sim_s_per_wall_s']:.2f} simulated s per wall s",
        _per_step(r, "core", "per step"),
        f"  FMUs, outside     serving get/set as call(n) - call(0): "
        f"{r['fmu_exchange_work_differential_s'] * us:.1f} us (inside the core: "
        f"{r['fmu_exchange_work_s'] * us:.1f} us, clock read {r['clock_read_s'] * 1e9:.0f} ns taken off)",
        f"  the core alone    {r['core_loop_alone_s'] * us * 1e3:.0f} ns per step in C with FMUs that do nothing (row "
        f"copy into a fresh log, noise and ADC, 7 calls through pointers, status check): the master's C loop",
        f"  cross-check       the profiled run's residual (its stepping time less the timed FMI calls and 2 clock "
        f"reads a timed call): {100 * prof['master_residual_fraction_of_stepping']:.1f} % of its stepping time; "
        f"profiling added {prof['added_clock_reads_per_step']:.0f} clock reads a step",
        f"  goals             wall < {GOAL_WALL_S:g} s: {ok_wall}; master overhead <= {100 * GOAL_OVERHEAD:.0f} %: "
        f"{ok_over}; speed >= {GOAL_SPEED:g}x: {ok_speed}",
    ]
    if "realtime" in r:
        rt = r["realtime"]
        t = rt["timing"]
        lines.append(f"  real time         {rt['simulated_s']:.3f} s simulated in {rt['wall_s']:.2f} s wall at "
                     f"{rt['factor']:g}x ({rt['status']}); "
                     + (stepping_core.format_timing(t) if t else "no timing log"))
    return "\n".join(lines)


def composite_host_row(name: str = "trial2", steps: int = 5000) -> str:
    """The closed-loop composite FMU alone, per step in libcosim and in fmpy (best of three each,
    alternating): what the composite costs a host (issue: within 2x)."""
    with tempfile.TemporaryDirectory(prefix="mvp-bench-") as d:
        fmu = composite.build(scen.load(name).with_overrides(noise=False), Path(d) / "MVPClosedLoop.fmu")
        costs = {"fmpy": [], "libcosim": []}
        for _ in range(3):
            for host in costs:
                costs[host].append(composite.host_step_cost_s(fmu, host, steps))
    a, b = min(costs["fmpy"]), min(costs["libcosim"])
    return (f"{name} composite FMU alone, {steps} steps: fmpy {1e6 * a:.1f} us, libcosim {1e6 * b:.1f} us per "
            f"step; libcosim / fmpy = {b / a:.2f} (goal <= 2)")


def prototype_row(name: str = "trial2", prototype: str = "trial2-prototype", repeat: int = 2) -> str:
    """The trial2 campaign on the virtual prototype (its default effects: scenarios/trial2-prototype.toml)
    beside the same campaign on the simplified plant through the stepping core, alternating, the
    fastest of ``repeat`` runs each, in this process, with the load average (issue 24's goal:
    prototype / simplified <= 3 per step; the prototype's exponential Co-Simulation step evaluates
    the model once per step)."""
    scenarios = {"simplified": scen.load(name), "prototype": scen.load(prototype)}
    best = _fastest(repeat, {label: (lambda sc=sc: _timed_run(sc, resolve_plant(sc.plant.fmu)))
                             for label, sc in scenarios.items()})
    walls = {label: (wall, r.outcome.simulated_time_s, r.outcome.steps) for label, (wall, r) in best.items()}
    (ws, ss, ns), (wp, sp, npr) = walls["simplified"], walls["prototype"]
    return (f"{name} campaign (fastest of {max(1, repeat)} each): SimplifiedPlant {ws:.2f} s wall for {ss:.2f} s "
            f"simulated ({1e6 * ws / max(1, ns):.1f} us per step), VirtualPrototype ({prototype}, every effect on) "
            f"{wp:.2f} s wall for {sp:.2f} s simulated ({1e6 * wp / max(1, npr):.1f} us per step); prototype / "
            f"simplified = {wp / ws:.1f} in wall time, {(wp / max(1, npr)) / (ws / max(1, ns)):.1f} per step "
            f"(goal <= 3); load {os.getloadavg()[0]:.1f}")


def command(scenario="trial2", plant=None, repeat=3, realtime=None, rig_runs=0, lead=None, factor=None, json_path=None, no_libcosim=False, no_live=False, no_prototype=False) -> int:
    """``python -m mvp bench``'s work (:mod:`mvp.cli.tools` parses its options); returns the exit code."""
    if rig_runs:
        runs = rig_runs(rig_runs, lead, factor)
        print(f"  {sum(r['within'] for r in runs)} of {len(runs)} within 3 % / 1 deg")
        if json_path:
            with open(json_path, "w") as fh:
                json.dump(runs, fh, indent=2)
        return 0
    try:
        r = run(scenario, plant, repeat, realtime)
    except scen.ScenarioError as exc:
        print(f"mvp.bench: {exc}", file=sys.stderr)
        return 2
    except stepping_core.CoreUnavailable as exc:
        print(f"mvp.bench: the stepping core is not available: {exc}", file=sys.stderr)
        return 2
    print(format_figures(r))
    if not no_libcosim:
        print("  other master      " + format_benchmark(benchmark(scenario)))
        print("  composite guest   " + composite_host_row(scenario))
    if not no_live and not plant:
        from mvp.live.bench import live_view_row
        print("  live view         " + live_view_row(scenario, repeat), flush=True)
    if not no_prototype and scenario == "trial2" and not plant:
        print("  virtual prototype " + prototype_row(scenario), flush=True)
    if json_path:
        with open(json_path, "w") as fh:
            json.dump(r, fh, indent=2)
    return 0
