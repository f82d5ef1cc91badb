"""The operator's live view: a local web page served while a campaign runs (``simulate --live``).

Layers, one way: the campaign publishes :class:`~mvp.cosim.operation.Progress` through its
``on_progress`` hook (after every block of steps: a heartbeat; after every acquisition: the
record) -> :class:`~mvp.live.state.LiveState` keeps the page's data -> the ASGI app
(:mod:`mvp.live.server`: starlette, served by uvicorn from a background thread on 127.0.0.1
only) sends it as JSON (``GET /api/status``) and as server-sent events (``GET /api/events``) to
the page (``page.html``: one static file, no build step, no network; plots drawn as inline SVG).
The buttons post to ``/api/abort``, ``/api/hold`` and ``/api/resume``, which set the campaign's
:class:`~mvp.cosim.operation.Operator` requests; the campaign applies them through the
controller's ``enable`` input between blocks (see :mod:`mvp.cosim.operation`). See README.md
beside this file.
"""
from __future__ import annotations

from mvp.cosim.operation import ENABLE_INPUT, Operator

__all__ = ["LiveView", "check_controller"]


def check_controller(p) -> None:
    """Raise ValueError unless the plan's controller FMU has the ``enable`` input the Abort needs."""
    from fmpy import read_model_description
    md = read_model_description(str(p.controller_fmu))
    if not any(v.name == ENABLE_INPUT and v.causality == "input" for v in md.modelVariables):
        raise ValueError(f"--live: the controller FMU {p.controller_fmu} has no '{ENABLE_INPUT}' input; the "
                         f"live view's Abort ramps the drive down through it")


class LiveView:
    """The live page of one campaign: :meth:`start` serves it, :attr:`operator` carries its
    buttons' requests to the campaign, :meth:`progress` takes the campaign's progress,
    :meth:`finish` the outcome, :meth:`close` stops serving."""

    def __init__(self, p, run: dict, port: int = 0, host: str = "127.0.0.1"):
        from mvp.live.server import Server
        from mvp.live.state import LiveState
        check_controller(p)
        self.operator = Operator()
        self.state = LiveState(p, run, self.operator)
        self.server = Server(self.state, self.operator, host=host, port=port)

    @property
    def url(self) -> str:
        return self.server.url

    def start(self) -> "LiveView":
        self.server.start()
        return self

    def progress(self, pr) -> None:
        self.state.progress(pr)

    def finish(self, status: str, message: str, verdict: list[str] | None = None,
               sensor_report: dict | None = None) -> None:
        self.state.finish(status, message, verdict, sensor_report)

    def close(self) -> None:
        self.server.close()
