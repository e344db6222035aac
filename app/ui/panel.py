"""The read-only side panel every browser of a session sees: title, status
(with a failed session's error), the shared views (heatmap and plotted
metric), the live plot, the CSV download and the other sessions.

It lives on the session's shared ``server.gui``: nothing here changes the
session. The controls that do (``ui/controls.py``) are built per
controlling browser on ``client.gui``; the view choices among them set
``field_choice`` / ``metric_choice`` here, which every browser then sees
(one heatmap in the shared scene, one plot: no per-watcher work per frame).
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np
import viser

from app.live.manager import SessionManager
from app.live.session import Session

log = logging.getLogger(__name__)

NO_FIELD = "(none)"
PLOT_POINTS = 2000  # the live plot's resolution: 32 kB per refresh at most, whatever the session's length

# top-level order of the panel; a controller's folders (ui/controls.py) slot in between
ORDER_TITLE, ORDER_STATUS, ORDER_ACCESS, ORDER_CONTROLS, ORDER_VIEWS, ORDER_SESSIONS = 1, 2, 3, 10, 20, 30


def notify_error(client: viser.ClientHandle | None, error: Exception) -> None:
    if client is not None:
        client.add_notification(title="Not done", body=str(getattr(error, "message", error)), color="red",
                                with_close_button=True, auto_close_seconds=6.0)


def speed_label(speed: float | None) -> str:
    return "max" if speed is None else f"{speed:g}"


class Panel:
    def __init__(self, server: viser.ViserServer, session: Session, manager: SessionManager) -> None:
        self.server = server
        self.gui = server.gui
        self.session = session
        self.manager = manager
        self.field_choice = NO_FIELD
        self.metric_choice: str | None = None
        self._plotted: tuple[object, ...] | None = None  # what the plot shows now (replot skips a repeat)

    # -- building -------------------------------------------------------
    def build(self) -> None:
        gui, s = self.gui, self.session
        gui.reset()
        gui.configure_theme(show_share_button=False, control_width="medium")  # sharing needs the internet
        info = s.info()
        self.title = gui.add_markdown(f"**Swarm Lab** · session `{s.id}` · preset `{info['preset']}`",
                                      order=ORDER_TITLE)
        self.status = gui.add_markdown("", order=ORDER_STATUS)
        self.field_choice = NO_FIELD
        self._build_views()
        self._build_sessions()
        self.refresh_status()

    def _build_views(self) -> None:
        gui, s = self.gui, self.session
        with gui.add_folder("Views", order=ORDER_VIEWS) as self.views_folder:
            self.view_line = gui.add_markdown("", order=3)
            names = list(s.sim.recorder.names)
            self.metric_choice = names[1] if len(names) > 1 else names[0]
            self.plot = gui.add_uplot(
                data=(np.zeros(1), np.zeros(1)),
                series=({"label": "time (s)"}, {"label": self.metric_choice, "stroke": "#1f5eea", "width": 2}),
                scales={"x": {"time": False}}, aspect=1.6, order=4)
            self._plotted = None
            download = gui.add_button("Download metrics CSV", order=5)

            def send(event: Any) -> None:
                if event.client is None:
                    return
                try:
                    text, name = s.metrics_csv()
                    event.client.send_file_download(name, text.encode())
                except Exception as e:  # a GUI click must never kill the viewer thread
                    log.exception("viewer: CSV download")
                    notify_error(event.client, e)
            download.on_click(send)
        self._show_view_line()

    def _build_sessions(self) -> None:
        with self.gui.add_folder("Sessions", expand_by_default=False, order=ORDER_SESSIONS) as self.sessions_folder:
            self.sessions_md = self.gui.add_markdown("", order=1)
        self.refresh_sessions()

    # -- the shared views (set by controllers) ---------------------------
    def set_field(self, name: str) -> None:
        self.field_choice = name
        self._show_view_line()

    def set_metric(self, name: str) -> None:
        self.metric_choice = name
        self._show_view_line()
        self.replot()

    def _show_view_line(self) -> None:
        self.view_line.content = (f"Heatmap: `{self.field_choice}` · plot: `{self.metric_choice}` "
                                  f"(chosen by the session's controllers)")

    # -- refreshing -----------------------------------------------------
    def refresh_sessions(self) -> None:
        if not self.manager.settings.public_read:  # other sessions need their own links: list none
            self.sessions_md.content = "Other sessions open with the link their teacher shares."
            return
        lines = []
        for other in self.manager.list():
            here = " (this one)" if other.id == self.session.id else ""
            lines.append(f"- [{other.id}](/viewer/{other.id}/) · {other.spec.preset.id}{here}")
        self.sessions_md.content = "Watch another session:\n\n" + "\n".join(lines)

    def refresh_status(self) -> dict[str, Any]:
        """Show the session's status; returns its info for the controllers' sync."""
        info = self.session.info()
        speed = speed_label(info["speed"])
        err = f"  \n**failed:** {info['error']}" if info["error"] else ""
        self.status.content = (f"{info['status']} · step {info['step']} · t = {info['sim_time']:.1f} s · "
                               f"{'max' if speed == 'max' else 'x' + speed} · "
                               f"{info['robots_alive']} alive, {info['robots_dead']} dead · "
                               f"{info['steps_per_second']:.0f} steps/s{err}")
        return info

    def replot(self) -> None:
        """The plotted metric, sent again only when it changed, and at most PLOT_POINTS points of it:
        a live session keeps up to 20,000 samples, and every browser gets the plot."""
        name = self.metric_choice
        rows = self.session.sim.recorder.rows
        key = (name, self.session.generation, len(rows), rows[-1][0] if rows else None)
        if key == self._plotted:
            return
        series = self.session.metrics_series()
        if name not in series:
            return
        self._plotted = key
        x = np.asarray(series["time_s"], dtype=float)
        y = np.asarray(series[name], dtype=float)
        if len(x) > PLOT_POINTS:  # every k-th sample, and always the latest
            keep = np.unique(np.r_[np.arange(0, len(x), -(-len(x) // PLOT_POINTS)), len(x) - 1])
            x, y = x[keep], y[keep]
        self.plot.series = ({"label": "time (s)"}, {"label": name, "stroke": "#1f5eea", "width": 2})
        self.plot.data = (x, y)
