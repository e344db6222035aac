"""The controls of one controlling browser: run, parameters, robots and
barriers, the click mode, the shared view choices, and loading a preset here
or starting a new session.

They are built on that browser's own ``client.gui``: viser sends elements
added there only to that client and takes their updates only from that
client's websocket, so a watcher has no handle to forge. Values changed
elsewhere (the API, another controller) reach them through ``sync``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

import viser

from app.live.access import control_link
from app.live.errors import LabError
from app.live.manager import SessionManager
from app.live.session import RunSpec, Session
from app.ui.panel import NO_FIELD, ORDER_CONTROLS, Panel, notify_error, speed_label
from app.ui.param_controls import coerce, controls

log = logging.getLogger(__name__)

SPEEDS = ("0.5", "1", "2", "5", "10", "20", "50", "100", "max")

Created = Callable[[viser.ClientHandle, Session], None]  # a browser made a new session from the panel


def _guard(fn: Callable[[Any], object]) -> Callable[[Any], None]:
    """Run a GUI callback from the browser; a refused change is told to that browser."""
    def run(event: Any) -> None:
        if event.client is None:  # our own sync wrote the value: not a change to make
            return
        try:
            fn(event)
        except LabError as e:
            notify_error(event.client, e)
        except Exception as e:  # a GUI click must never kill the viewer thread
            log.exception("viewer callback failed")
            notify_error(event.client, e)
    return run


class ControlSet:
    def __init__(self, client: viser.ClientHandle, session: Session, manager: SessionManager, panel: Panel,
                 on_created: Created) -> None:
        self.client = client
        self.session = session
        self.manager = manager
        self.panel = panel
        self.on_created = on_created
        self.click_mode = "inspect"
        self._param_handles: dict[str, Any] = {}
        self._top: list[Any] = []  # what remove() takes away (folders take their children)

    def build(self, created: list[Session]) -> None:
        """Call with the session's lock held (it reads the live params and barriers)."""
        gui, s = self.client.gui, self.session
        info = s.info()
        with gui.add_folder("Run", order=ORDER_CONTROLS) as run:
            self.pause_btn = gui.add_button("Pause" if info["running"] else "Resume")
            self.pause_btn.on_click(_guard(lambda _: s.pause() if s.running else s.resume()))
            n_steps = gui.add_number("Steps", 10, min=1, max=self.manager.settings.max_steps_per_call, step=1)
            gui.add_button("Step").on_click(_guard(lambda _: s.step(int(n_steps.value))))
            gui.add_button("Reset").on_click(_guard(lambda _: s.reset()))
            speed = speed_label(info["speed"])
            self.speed: Any = gui.add_dropdown("Speed (x real time)", SPEEDS if speed in SPEEDS else (*SPEEDS, speed),
                                          initial_value=speed)
            self.speed.on_update(_guard(lambda e: s.set_speed(self.manager.check_speed(
                "max" if e.target.value == "max" else float(e.target.value)))))
        self._top.append(run)
        self._build_params()
        self._build_robots()
        self._build_view_choices()
        self._build_presets(created)

    def _build_params(self) -> None:
        gui, s = self.client.gui, self.session
        params = s.sim.params
        self._param_handles = {}
        with gui.add_folder(f"Parameters: {s.sim.behaviour.NAME}", order=ORDER_CONTROLS + 1) as folder:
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
                h.on_update(_guard(changed))
                self._param_handles[c.name] = h
        self._top.append(folder)

    def _build_robots(self) -> None:
        gui, s = self.client.gui, self.session
        with gui.add_folder("Robots", order=ORDER_CONTROLS + 2) as folder:
            count = gui.add_number("How many", 1, min=1, max=self.manager.settings.max_robots_per_session, step=1)
            gui.add_button("Add robots").on_click(_guard(lambda _: s.add_robots(int(count.value), [], [])))
            fields = type(s.sim.params).model_fields
            options = ["inspect", "kill", "remove"]
            if "goal_x" in fields and "goal_y" in fields:  # behaviours with a goal point take it from a floor click
                options.append("set goal")
            mode = gui.add_dropdown("Click does", tuple(options), initial_value="inspect",
                                    hint="kill: power the robot down (it stays as an obstacle); remove: take it out")
            mode.on_update(_guard(lambda e: setattr(self, "click_mode", e.target.value)))
            for bid in list(s.sim.barriers):
                def remove(_: Any, bid: str = bid) -> None:
                    s.remove_barrier(bid)
                gui.add_button(f"Remove barrier {bid}").on_click(_guard(remove))
        self._top.append(folder)

    def _build_view_choices(self) -> None:
        """The shared views' choices, inside the shared Views folder (above the plot)."""
        gui, panel, s = self.client.gui, self.panel, self.session
        with panel.views_folder:
            field: Any = gui.add_dropdown("Floor heatmap", (NO_FIELD, *s.field_names()),
                                          initial_value=panel.field_choice, order=1,
                                          hint="what every browser of this session sees on the floor")
            field.on_update(_guard(lambda e: panel.set_field(e.target.value)))
            names = tuple(s.sim.recorder.names)
            metric: Any = gui.add_dropdown("Plot", names, initial_value=panel.metric_choice or names[0], order=2,
                                      hint="the metric every browser of this session sees plotted")
            metric.on_update(_guard(lambda e: panel.set_metric(e.target.value)))
        self._field, self._metric = field, metric
        self._top += [field, metric]

    def _build_presets(self, created: list[Session]) -> None:
        gui = self.client.gui
        with self.panel.sessions_folder:
            ids = tuple(self.manager.preset_ids())  # built-in and custom
            preset = gui.add_dropdown("Preset", ids, initial_value=self.session.spec.preset.id,
                                      order=2)
            load = gui.add_button("Load preset here", order=3)

            def load_here(_: Any) -> None:
                p = self.manager.find_preset(preset.value)
                self.session.load(RunSpec(preset=p, seed=p.seed))
            load.on_click(_guard(load_here))
            new = gui.add_button("New session from preset", order=4)
            new.on_click(_guard(lambda e: self.on_created(e.client, self.manager.create(preset.value))))
            self._created_md = gui.add_markdown("", order=5)
        self._top += [preset, load, new, self._created_md]
        self.show_created(created)

    def show_created(self, created: list[Session]) -> None:
        """The sessions this browser made here, with their control links (only this browser sees them)."""
        lines = [f"- [{s.id}]({control_link(s.id, s.token)}) · {s.spec.preset.id}" for s in created]
        self._created_md.content = ("Yours, with control:\n\n" + "\n".join(lines)) if lines else ""

    # -- keeping up with the session --------------------------------------
    def sync(self, info: dict[str, Any], field: str, metric: str | None) -> None:
        """Show changes made elsewhere; writing a handle's value fires no change (``_guard``)."""
        self.pause_btn.label = "Pause" if info["running"] else "Resume"
        speed = speed_label(info["speed"])
        if speed not in self.speed.options:
            self.speed.options = (*SPEEDS, speed)
        self.speed.value = speed
        for name, h in self._param_handles.items():
            value = info["params"][name]
            if h.value != value:
                h.value = str(value) if isinstance(h, viser.GuiDropdownHandle) else value
        self._field.value = field
        if metric is not None:
            self._metric.value = metric

    def remove(self) -> None:
        for handle in self._top:
            if not handle._impl.removed:  # a server folder's reset may have taken it already
                handle.remove()
        self._top = []
        self._param_handles = {}
