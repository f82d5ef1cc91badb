"""The live view's cost to a campaign (a ``make bench`` row, :func:`live_view_row`).

The same campaign through the fmpy master three ways, in rounds of the three in a rotating
order (the machine is shared; the fastest of each is taken): without the live view; with it served but no page open
(the campaign publishes its progress, the state is kept); with one page's worth of client, a
separate process reading the server-sent events over HTTP as a browser does. Two measures:

- the wall time of each over the plain one, less 1 (what the operator waits; noisy on a loaded
  machine, where two runs of the same campaign differ by more than the live view costs);
- the CPU time of the thread that steps (the campaign's), each over the plain one, less 1: what
  the view's presence (its threads, the GIL) takes from the loop, steadier than the wall time;
- the live view's own work in the campaign's process: the time spent in its progress callback
  (in the campaign's threads) plus the CPU time of the server's thread (the events' JSON, HTTP),
  as a fraction of the plain campaign's wall time: the steadier figure, and an upper bound of
  what the view takes from the stepping (the core steps without the GIL meanwhile).

The server's start (binding, uvicorn's thread) is timed apart: it happens once, before the campaign.
"""
from __future__ import annotations

import subprocess
import sys
import time

from mvp import scenario as scen
from mvp.cosim import campaign
from mvp.cosim import fmpy_master as master

__all__ = ["measure", "live_view_row", "GOAL_FRACTION"]

#: the live view may cost a campaign this fraction of its wall time
GOAL_FRACTION = 0.05

#: the page's stand-in: reads /api/events until the server ends the stream, prints the events' count
_CLIENT = """
import sys, urllib.request
n = 0
with urllib.request.urlopen(sys.argv[1] + "api/events", timeout=60) as stream:
    print("connected", flush=True)
    for line in stream:
        n += line.startswith(b"event: status")
print(n)
"""


def _campaign(sc, p, cpu: dict, variant: str, **kw) -> float:
    """The campaign's wall time; ``cpu[variant]`` keeps the least CPU time of the stepping thread."""
    t0, c0 = time.perf_counter(), time.thread_time()
    master.run_closed_loop(sc, p.plant, plan=p, **kw)
    cpu[variant] = min(cpu.get(variant, float("inf")), time.thread_time() - c0)
    return time.perf_counter() - t0


def _thread_cpu_s(thread) -> float:
    return time.clock_gettime(time.pthread_getcpuclockid(thread.ident))


def measure(name: str = "trial2", repeat: int = 3) -> dict:
    """Wall times (s) of ``name``'s campaign plain, live without a client and live with one SSE
    client (the least of ``repeat`` rounds each); the live view's own work (s) in each live variant
    (its least); the server's start; the events the client received."""
    from mvp.live import LiveView
    sc = scen.load(name)
    p = campaign.plan(sc)
    variants = ("plain", "live", "live+client")
    wall = {k: float("inf") for k in variants}
    work = {k: float("inf") for k in variants[1:]}
    cpu: dict[str, float] = {}
    start_s, events = float("inf"), 0
    for round_ in range(max(1, repeat)):
        # each round in another order, so that no variant always runs first (or after another)
        for variant in variants[round_ % 3:] + variants[:round_ % 3]:
            if variant == "plain":
                wall["plain"] = min(wall["plain"], _campaign(sc, p, cpu, variant))
                continue
            t0 = time.perf_counter()
            view = LiveView(p, {"run_id": "bench", "master": "fmpy"}).start()
            start_s = min(start_s, time.perf_counter() - t0)
            client = None
            if variant == "live+client":
                client = subprocess.Popen([sys.executable, "-c", _CLIENT, view.url], stdout=subprocess.PIPE, text=True)
                client.stdout.readline()                       # connected
            spent = [0.0]

            def timed_progress(pr, _progress=view.progress, _spent=spent):
                t = time.perf_counter()
                _progress(pr)
                _spent[0] += time.perf_counter() - t
            try:
                cpu0 = _thread_cpu_s(view.server.thread)
                wall[variant] = min(wall[variant], _campaign(sc, p, cpu, variant, on_progress=timed_progress,
                                                             operator=view.operator))
                work[variant] = min(work[variant], spent[0] + _thread_cpu_s(view.server.thread) - cpu0)
                view.finish("bench", "done")
            finally:
                view.close()
            if client is not None:
                events = max(events, int(client.stdout.read().strip() or 0))
                client.wait(10)
    plain = wall["plain"]
    return {"scenario": name, "wall_s": wall, "live_work_s": work, "server_start_s": start_s,
            "client_events": events, "stepping_cpu_s": cpu,
            "stepping_cpu_cost": {k: cpu[k] / cpu["plain"] - 1.0 for k in variants[1:]}, "wall_cost": {k: wall[k] / plain - 1.0 for k in variants[1:]},
            "work_fraction": {k: work[k] / plain for k in variants[1:]}}


def live_view_row(name: str = "trial2", repeat: int = 3) -> str:
    m = measure(name, repeat)
    w, c, f, sc = m["wall_s"], m["wall_cost"], m["work_fraction"], m["stepping_cpu_cost"]
    ok = max(f.values()) < GOAL_FRACTION and max(sc.values()) < GOAL_FRACTION
    return (f"{name} campaign {w['plain']:.2f} s wall; --live without a page {w['live']:.2f} s "
            f"({100 * c['live']:+.1f} %), with one page open {w['live+client']:.2f} s ({100 * c['live+client']:+.1f} %, "
            f"{m['client_events']} events); the stepping thread's CPU time {100 * sc['live']:+.1f} % / "
            f"{100 * sc['live+client']:+.1f} %; the view's own work {100 * f['live']:.2f} % / "
            f"{100 * f['live+client']:.2f} % of the wall time (goal < {100 * GOAL_FRACTION:g} %: "
            f"{'met' if ok else 'NOT met'}); the server's start {1e3 * m['server_start_s']:.0f} ms")
