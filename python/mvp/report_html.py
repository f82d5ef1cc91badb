"""``report.html`` of a run: one self-contained page (figures embedded, no network) a test
engineer files with the test: the verdict in words first, then the final table with the 95 %
intervals, the milestones, the uncertainty budget, the sensor report, the figures and the
timeline of the controller's states.

Built from what the run already wrote (the content of summary.json and the PNG figures);
nothing is computed here that summary.json does not hold.
"""
from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Any

from mvp.contract import state_name
from mvp.report import verdict_sentence

__all__ = ["report_html", "FIGURES"]

#: the figures the page shows, in order, with their captions (those that exist)
FIGURES = (("errors_vs_iteration.png", "Measured and true errors against the iteration"),
           ("amplitude_vs_iteration.png", "Amplitudes against the iteration"),
           ("phase_vs_iteration.png", "Relative phases against the iteration"),
           ("spectrum.png", "Spectrum at the final drive, with the targets; below, each line against the "
                            "tolerance bands"),
           ("time_response.png", "Time response over the run, every drive level labelled, and at the final drive "
                                 "against the target"))

_STYLE = """body{font-family:sans-serif;max-width:70em;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}
th{background:#eee}.met{background:#d8f0d8}.notmet{background:#f6d6d6}.nv{background:#f3e6c4}
h1{font-size:1.5em}.verdict{font-size:1.2em;font-weight:bold}img{max-width:100%}"""

_CLASS = {"met": "met", "not met": "notmet", "not verifiable": "nv"}


def _e(x: Any) -> str:
    return html.escape(str(x))


def _num(x: Any, fmt: str = "{:.3g}") -> str:
    return "-" if x is None else fmt.format(x)


def _verdict_lines(s: dict) -> list[str]:
    out = []
    for v in s.get("verdict") or []:
        sentence = verdict_sentence(v, [ln["frequency_Hz"] for ln in s["lines"]])
        out.append(f'<p class="verdict {_CLASS.get(v["overall"], "")}">{_e(sentence)}</p>')
        cells = "".join(f'<td class="{_CLASS.get(word, "")}">{_e(dof)}: {_e(word)}</td>' for dof, word in v["dof"].items())
        out.append(f"<table><tr>{cells}</tr></table>")
    if not out:
        its = s.get("iterations") or []
        last = its[-1] if its else None
        out.append(f'<p class="verdict">{_e(s["status"])}: no verdict'
                   + (f' (last measured error {_num(last["max_amplitude_error_pct"])} % / '
                      f'{_num(last["max_phase_error_deg"])}&deg;)' if last else "") + "</p>")
    return out


def _final_table(s: dict) -> list[str]:
    its = s.get("iterations") or []
    if not its:
        return ["<p>No acquisition was completed.</p>"]
    last = its[-1]
    head = ("<tr><th>line (Hz)</th><th>DOF</th><th>target</th><th>measured</th><th>error %</th><th>&plusmn; 95 %</th>"
            "<th>true error %</th><th>target phase &deg;</th><th>phase error &deg;</th><th>&plusmn; 95 %</th>"
            "<th>true phase error &deg;</th></tr>")
    rows = []
    for r in last["table"]:
        rows.append(f"<tr><td>{r['frequency_Hz']:g}</td><td>{_e(r['dof'])}</td><td>{r['target_amplitude']:.4g}</td>"
                    f"<td>{r['amplitude']:.4g}</td><td>{_num(r.get('amplitude_error_pct'))}</td>"
                    f"<td>{_num(r.get('amplitude_error_ci95_pct'))}</td><td>{_num(r.get('true_amplitude_error_pct'))}</td>"
                    f"<td>{r['target_phase_deg']:g}</td><td>{_num(r.get('phase_error_deg'))}</td>"
                    f"<td>{_num(r.get('phase_error_ci95_deg'))}</td><td>{_num(r.get('true_phase_error_deg'))}</td></tr>")
    per_it = ["<tr><th>iteration</th><th>time s</th><th>max |error| %</th><th>max |phase error| &deg;</th>"
              "<th>true %</th><th>true &deg;</th><th>intervals holding the truth</th></tr>"]
    for it in its:
        cov = it.get("interval_coverage")
        held = f"{cov['covered']} of {cov['total']}" if cov else "-"
        per_it.append(f"<tr><td>{it['iteration']}</td><td>{it['time_s']:.3f}</td>"
                      f"<td>{_num(it['max_amplitude_error_pct'])}</td><td>{_num(it['max_phase_error_deg'])}</td>"
                      f"<td>{_num(it.get('true_max_amplitude_error_pct'))}</td>"
                      f"<td>{_num(it.get('true_max_phase_error_deg'))}</td>"
                      f"<td>{held}</td></tr>")
    return [f"<h2>Final acquisition (iteration {last['iteration']})</h2><table>{head}{''.join(rows)}</table>",
            f"<h2>Every iteration</h2><table>{''.join(per_it)}</table>"]


def _budget(s: dict) -> list[str]:
    rows = s.get("uncertainty_budget")
    if not rows:
        return []
    body = "".join(f"<tr><td style='text-align:left'>{_e(r['source'])}</td><td>{r['amplitude_pct']:.3g}</td>"
                   f"<td>{r['phase_deg']:.3g}</td><td>{r['coverage_factor']:.3g}</td>"
                   f"<td style='text-align:left'>{_e(r['distribution'])}</td>"
                   f"<td style='text-align:left'>{_e(r['enters'])}</td></tr>" for r in rows)
    return ["<h2>Uncertainty budget</h2><table><tr><th>source</th><th>amplitude %</th><th>phase &deg;</th>"
            f"<th>k</th><th>distribution</th><th>how it enters</th></tr>{body}</table>"]


def _sensors(s: dict) -> list[str]:
    rep = (s.get("controller_report") or {}).get("sensors")
    out = []
    if rep:
        rows = "".join(f"<tr><td>{c['channel']}</td><td style='text-align:left'>{_e(c['status'])}</td>"
                       f"<td>{c['apparent_error_pct']:.3g}</td><td>{c['score']:.3g}</td></tr>"
                       for c in rep.get("channels", []))
        verdict = ("every channel consistent with the others" if not rep.get("warnings") else
                   f"{rep['warnings']} warning(s); suspect channel {rep.get('suspect_channel') or 'none'}"
                   + ("; the six DOF could not be determined without it" if rep.get("undetermined") else ""))
        out.append("<h2>Accelerometers</h2>"
                   f"<p>The controller's sensor check: {_e(verdict)}; left out: "
                   f"{_e(', '.join(map(str, rep.get('excluded') or [])) or 'none')}.</p>"
                   "<table><tr><th>channel</th><th>status</th><th>apparent error %</th>"
                   f"<th>residual score</th></tr>{rows}</table>")
    cal = s.get("calibration")
    if cal:
        out.append(f"<p>Calibration: {_e(cal['method'])}, class {_e(cal['class'])}, channels left out: "
                   f"{_e(cal['excluded'] or 'none')}</p>")
    return out


def _timeline(events: list | None) -> list[str]:
    if not events:
        return []
    rows = "".join(f"<tr><td>{t:.3f}</td><td>{it}</td><td style='text-align:left'>{_e(state_name(st))}</td></tr>"
                   for t, it, st in events)
    return [f"<h2>Timeline</h2><table><tr><th>t (s)</th><th>iteration</th><th>controller state</th></tr>{rows}</table>"]


def report_html(summary: dict, directory: Path, events: list | None = None) -> str:
    """The page of the run whose summary.json content is ``summary`` and whose figures are in
    ``directory``; ``events``: the series' (t_s, iteration, state) changes."""
    figures = []
    for name, caption in FIGURES:
        path = Path(directory) / name
        if path.is_file():
            data = base64.b64encode(path.read_bytes()).decode("ascii")
            figures.append(f'<figure><img alt="{_e(caption)}" src="data:image/png;base64,{data}">'
                           f"<figcaption>{_e(caption)}</figcaption></figure>")
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{_e(summary['scenario'])}: "
             f"{_e(summary['status'])}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{_e(summary['scenario'])}: {_e(summary['title'])}</h1>",
             *_verdict_lines(summary),
             f"<p>Status {_e(summary['status'])}: {_e(summary.get('message', ''))}. "
             f"{summary.get('simulated_time_s', 0):.3f} s simulated, run {_e(summary.get('run_id', ''))}, "
             f"master {_e(summary.get('master', ''))}, plant {_e(summary.get('plant_fmu', ''))}.</p>",
             *_final_table(summary), *_budget(summary), *_sensors(summary),
             "<h2>Figures</h2>" if figures else "", *figures, *_timeline(events),
             "<h2>Assumptions</h2><ul>" + "".join(f"<li>{_e(a)}</li>" for a in summary.get("assumptions", []))
             + "</ul></body></html>"]
    return "\n".join(p for p in parts if p)
