"""The side panel of a session's viewer: sessions, run controls, the
behaviour's parameters (generated from its Params), robots, barriers,
fields, live plots and the CSV download.

The panel lives on the session's own viser server, so its values are the
session's shared state: every browser watching the session sees the same
sliders, as it sees the same robots.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from app.live.errors import LabError
from app.live.manager import SessionManager, find_preset
from app.live.session import RunSpec, Session
from app.presets import preset_ids
from app.ui.param_controls import coerce, controls

log = logging.getLogger(__name__)

SPEEDS = ("0.5", "1", "2", "5", "10", "20", "50", "100", "max")
NO_FIELD = "(none)"


def _notify_error(client: viser.ClientHandle | None, error: Exception) -> None:
    if client is not None:
        client.add_notification(title="Not done", body=str(getattr(error, "message", error)), color="red",
                                with_close_button=True, auto_close_seconds=6.0)


class Panel:
    def __init__(self, server: viser.ViserServer, session: Session, manager: SessionManager) -> None:
        self.server = server
        self.gui = server.gui
        self.session = session
        self.manager = manager
        self.field_choice = NO_FIELD
        self.click_mode = "inspect"
        self.metric_choice: str | None = None
        self._syncing = False
        self._param_handles: dict[str, Any] = {}

    def _guard(self, fn: Callable[[Any], object]) -> Callable[[Any], None]:
        """Run a GUI callback; a refused change is told to the browser that made it."""
        def run(event: Any) -> None:
            if self._syncing:
                return
            try:
                fn(event)
            except LabError as e:
                _notify_error(event.client, e)
            except Exception as e:  # a GUI click must never kill the viewer thread
                log.exception("viewer callback failed")
                _notify_error(event.client, e)
        return run

    # -- building -------------------------------------------------------
    def build(self) -> None:
        gui, s = self.gui, self.session
        gui.reset()
        gui.configure_theme(show_share_button=False, control_width="medium")  # sharing needs the internet
        info = s.info()
        self.title = gui.add_markdown(f"**Swarm Lab** · session `{s.id}` · preset `{info['preset']}`")
        self.status = gui.add_markdown("")
        self._build_run(info)
        self._build_params()
        self._build_robots()
        self._build_views(s.field_names())
        self._build_sessions()
        self.refresh_status()

    def _build_run(self, info: dict[str, Any]) -> None:
        gui, s = self.gui, self.session
        with gui.add_folder("Run"):
            self.pause_btn = gui.add_button("Pause" if info["running"] else "Resume")
            self.pause_btn.on_click(self._guard(lambda _: s.pause() if s.running else s.resume()))
            n_steps = gui.add_number("Steps", 10, min=1, max=self.manager.settings.max_steps_per_call, step=1)
            gui.add_button("Step").on_click(self._guard(lambda _: s.step(int(n_steps.value))))
            gui.add_button("Reset").on_click(self._guard(lambda _: s.reset()))
            speed = "max" if info["speed"] is None else _speed_label(info["speed"])
            options = SPEEDS if speed in SPEEDS else (*SPEEDS, speed)
            self.speed = gui.add_dropdown("Speed (x real time)", options, initial_value=speed)
            self.speed.on_update(self._guard(lambda e: s.set_speed(self.manager.check_speed(
                "max" if e.target.value == "max" else float(e.target.value)))))

    def _build_params(self) -> None:
        gui, s = self.gui, self.session
        params = s.sim.params
        self._param_handles = {}
        with gui.add_folder(f"Parameters: {s.sim.behaviour.NAME}"):
            for c in controls(type(params)):
                value = getattr(params, c.name)
                h: Any
                if c.kind == "checkbox":
                    h = gui.add_checkbox(c.name, bool(value), hint=c.hint)
                elif c.kind == "dropdown":
                    h = gui.add_dropdown(c.name, c.options, initial_value=str(value), hint=c.hint)
                elif c.kind == "slider":
                    assert c.low is not None and c.high is not None and c.step is not None
                    h = gui.add_slider(c.name, c.low, c.high, c.step, value, hint=c.hint)
                else:
                    try:
                        h = gui.add_number(c.name, value, min=c.low, max=c.high, step=c.step, hint=c.hint)
                    except ValueError:  # a live value outside the box's bounds: the server still checks
                        h = gui.add_number(c.name, value, step=c.step, hint=c.hint)

                def changed(event: Any, c: Any = c) -> None:
                    s.set_params({c.name: coerce(c, event.target.value)})
                h.on_update(self._guard(changed))
                self._param_handles[c.name] = h

    def _build_robots(self) -> None:
        gui, s = self.gui, self.session
        with gui.add_folder("Robots"):
            count = gui.add_number("How many", 1, min=1, max=self.manager.settings.max_robots_per_session, step=1)
            gui.add_button("Add robots").on_click(self._guard(lambda _: s.add_robots(int(count.value), [], [])))
            fields = type(s.sim.params).model_fields
            options = ["inspect", "kill", "remove"]
            if "goal_x" in fields and "goal_y" in fields:  # behaviours with a goal point take it from a floor click
                options.append("set goal")
            mode = gui.add_dropdown("Click does", tuple(options), initial_value="inspect",
                                    hint="kill: power the robot down (it stays as an obstacle); remove: take it out")
            mode.on_update(lambda e: setattr(self, "click_mode", e.target.value))
            barriers = list(s.sim.barriers)
            for bid in barriers:
                def remove(_: Any, bid: str = bid) -> None:
                    s.remove_barrier(bid)
                gui.add_button(f"Remove barrier {bid}").on_click(self._guard(remove))

    def _build_views(self, field_names: list[str]) -> None:
        gui, s = self.gui, self.session
        with gui.add_folder("Views"):
            choice = gui.add_dropdown("Floor heatmap", (NO_FIELD, *field_names), initial_value=NO_FIELD)
            choice.on_update(lambda e: setattr(self, "field_choice", e.target.value))
            names = list(s.sim.recorder.names)
            self.metric_choice = names[1] if len(names) > 1 else names[0]
            metric = gui.add_dropdown("Plot", tuple(names), initial_value=self.metric_choice)
            self.plot = gui.add_uplot(
                data=(np.zeros(1), np.zeros(1)),
                series=({"label": "time (s)"}, {"label": self.metric_choice, "stroke": "#1f5eea", "width": 2}),
                scales={"x": {"time": False}}, aspect=1.6)

            def choose(event: Any) -> None:
                self.metric_choice = event.target.value
                self.replot()
            metric.on_update(choose)
            download = gui.add_button("Download metrics CSV")

            def send(event: Any) -> None:
                text, name = s.metrics_csv()
                if event.client is not None:
                    event.client.send_file_download(name, text.encode())
            download.on_click(self._guard(send))

    def _build_sessions(self) -> None:
        gui = self.gui
        with gui.add_folder("Sessions", expand_by_default=False):
            self.sessions_md = gui.add_markdown("")
            ids = preset_ids()
            preset = gui.add_dropdown("Preset", tuple(ids), initial_value=self.session.spec.preset.id)
            gui.add_button("Load preset here").on_click(self._guard(lambda _: self._load(preset.value)))
            gui.add_button("New session from preset").on_click(self._guard(lambda _: self._create(preset.value)))
        self.refresh_sessions()

    # -- actions --------------------------------------------------------
    def _load(self, preset_id: str) -> None:
        preset = find_preset(preset_id)
        self.session.load(RunSpec(preset=preset, seed=preset.seed))

    def _create(self, preset_id: str) -> None:
        self.manager.create(preset_id)
        self.refresh_sessions()

    # -- refreshing -----------------------------------------------------
    def refresh_sessions(self) -> None:
        lines = []
        for other in self.manager.list():
            here = " (this one)" if other.id == self.session.id else ""
            lines.append(f"- [{other.id}](/viewer/{other.id}/) · {other.spec.preset.id}{here}")
        self.sessions_md.content = "Watch another session:\n\n" + "\n".join(lines)

    def refresh_status(self) -> None:
        info = self.session.info()
        speed = "max" if info["speed"] is None else f"x{_speed_label(info['speed'])}"
        err = f"  \n**failed:** {info['error']}" if info["error"] else ""
        self.status.content = (f"{info['status']} · step {info['step']} · t = {info['sim_time']:.1f} s · {speed} · "
                               f"{info['robots_alive']} alive, {info['robots_dead']} dead · "
                               f"{info['steps_per_second']:.0f} steps/s{err}")
        self.pause_btn.label = "Pause" if info["running"] else "Resume"
        # a change made elsewhere (API, another browser) shows here without firing the callbacks
        self._syncing = True
        try:
            for name, h in self._param_handles.items():
                if h.value != info["params"][name]:
                    h.value = info["params"][name]
        finally:
            self._syncing = False

    def replot(self) -> None:
        series = self.session.metrics_series()
        name = self.metric_choice
        if name not in series:
            return
        x = np.asarray(series["time_s"], dtype=float)
        y = np.asarray(series[name], dtype=float)
        self.plot.series = ({"label": "time (s)"}, {"label": name, "stroke": "#1f5eea", "width": 2})
        self.plot.data = (x, y)


def _speed_label(speed: float) -> str:
    return f"{speed:g}"
