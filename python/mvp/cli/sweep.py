"""``simulate`` of a closed-loop swept sine (a scenario with ``[sweep]``): :func:`simulate_sweep`,
called by :func:`mvp.cli.simulate` once the scenario is checked; the sweep itself is
:mod:`mvp.cosim.swept` and the SweepController FMU."""
from __future__ import annotations

import argparse
from typing import Any

from mvp import swept_report
from mvp.cli import end_of_run, record_failure, start_live_view
from mvp.cosim.campaign import Plan
from mvp.cosim.swept import SweepWriter, analyse, prepare

__all__ = ["simulate_sweep"]


def simulate_sweep(args: argparse.Namespace, p: Plan, master, interrupts, run: dict[str, Any]) -> int:
    """``simulate`` of a scenario with ``[sweep]`` (the checked plan, the master module, the installed
    interrupt handlers and the run's identity): the exit codes of ``simulate`` (1 for a sweep that
    aborted or stopped, as for a campaign a guard stopped)."""
    live = None
    if getattr(args, "live", False):   # its port and the controller's enable input, refused before anything is written
        from mvp.live import LiveView
        live = LiveView(p, run, port=args.port)
    try:
        return _sweep(args, p, master, interrupts, run, live)
    finally:
        if live is not None:
            live.close()


def _sweep(args: argparse.Namespace, p: Plan, master, interrupts, run: dict[str, Any], live) -> int:
    sc = p.scenario
    s = sc.sweep
    writer = SweepWriter(sc, run, args.out)
    rate = f"{s.rate_oct_per_min:g} oct/min" if s.rate_oct_per_min else f"{s.rate_Hz_per_s:g} Hz/s"
    print(f"{sc.name}: {sc.title}")
    print(f"{sc.name}: swept sine {s.start_Hz:g}-{s.stop_Hz:g} Hz at {rate} ({s.duration_s:.1f} s), law {s.law}; "
          f"plant {p.plant.fmu.name} ({p.plant.label}), master {run.get('master')}, step {p.step_s:g} s, noise "
          + (f"seed {sc.noise.seed}" if sc.noise.enabled else "off") + f"; writing {writer.dir}", flush=True)

    def on_frf(settings) -> None:
        if not args.quiet:
            print(f"{sc.name}: pretest FRF of {p.plant.fmu.name}, {settings.f_min_Hz:g}-{settings.f_max_Hz:g} Hz every "
                  f"{1 / settings.period_s:g} Hz, {settings.patterns} patterns", flush=True)

    try:
        q, h_info = prepare(p, on_frf)
        if not args.quiet:
            print(f"{sc.name}: H from {h_info['source']} at {h_info['points']} points"
                  + (f" (coherence >= {h_info['min_coherence']:.4f})" if "min_coherence" in h_info else "")
                  + "; sweeping", flush=True)
        options = {"realtime": args.realtime} if run.get("master") == "fmpy" else {}
        if live is not None:
            start_live_view(live, sc.name)
            options.update(on_progress=live.progress, operator=live.operator)
        result = master.run_closed_loop(sc, q.plant, plan=q, on_start=writer.started, **options)
        writer.run.update({k: v for k, v in result.run.items() if k != "run_id"})
        o = result.outcome
        if interrupts.signum is not None and o.status == "interrupted":
            o.message = interrupts.describe()
        writer.analysed(analyse(q, result.series), h_info)
        del result
        beyond = writer.entry.get("first_beyond_abort")
        if o.status == "aborted" and beyond:
            o.message += f": the block at {beyond['frequency_Hz']:.4g} Hz was beyond the abort band"
        if live is not None:
            live.finish(o.status, o.message, swept_report.format_sweep(sc, writer.entry).splitlines()[-2:]
                        if writer.entry is not None else None)
        out = writer.finish(o, None, plots=not args.no_plots)
    except BaseException as exc:
        record_failure(writer, exc, interrupts)
        raise
    print()
    if writer.entry is not None:
        print(swept_report.format_sweep(sc, writer.entry))
    return end_of_run(sc.name, o, out, interrupts, writer.problem)
