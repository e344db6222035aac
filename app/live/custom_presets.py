"""Custom presets posted over the API: validated exactly like preset files,
bounded in size and number, stored one JSON file each in
``<data_dir>/presets/<id>.json`` (written atomically), each with the digest of
the token that may delete it. Built-in ids are never shadowed."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

from app.live.access import new_token, require_stored, token_digest
from app.live.errors import Conflict, Forbidden, Invalid, NotFound, TooLarge, TooMany
from app.presets import Preset, PresetError, builtin_ids, custom_ids, is_slug, merged, parse_preset
from app.settings import Settings
from app.sim.atomic import write_text_atomic


def custom_dir(settings: Settings) -> Path:
    return settings.data_dir / "presets"


class CustomPresets:
    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.dir = custom_dir(settings)
        self._lock = threading.Lock()  # count, clash and write as one step

    def ids(self) -> list[str]:
        return custom_ids(self.dir)

    def validate(self, preset_id: str, data: dict[str, Any]) -> Preset:
        """The preset as its file would be read (``extends`` a built-in merged under it); Invalid names the field."""
        loc = ("body", "preset")
        size = len(json.dumps(data, separators=(",", ":")).encode())
        if size > self.settings.max_preset_bytes:
            raise TooLarge(f"preset: {size} bytes of JSON is above the limit "
                           f"max_preset_bytes={self.settings.max_preset_bytes}")
        if "id" in data and data["id"] != preset_id:
            raise Invalid(f"preset.id: must be the id {preset_id!r} (or left out), got {data['id']!r}", (*loc, "id"))
        data = {**data, "id": preset_id}
        try:
            preset = parse_preset(merged(data), f"custom preset {preset_id}")
        except PresetError as e:
            raise Invalid(str(e), (*loc, *e.loc)) from None
        # scheduled add_robots would pass a session's robot limit unseen (the session checks only its start)
        limit, robots = self.settings.max_robots_per_session, preset.world.robots
        for i, event in enumerate(preset.events):
            if event.action != "add_robots":
                continue
            robots += event.count or len(event.positions)
            if robots > limit:
                raise Invalid(f"preset.events.{i}: adds robots up to {robots} (world.robots plus the events), above "
                              f"the limit max_robots_per_session={limit}", (*loc, "events", i, "count"))
        return preset

    def add(self, preset_id: str, data: dict[str, Any]) -> tuple[Preset, str]:
        """Store a new custom preset; returns it and the token that may delete it."""
        if not is_slug(preset_id):
            raise Invalid(f"id: {preset_id[:80]!r} is not a preset id", ("body", "id"))
        if preset_id in builtin_ids():
            raise Conflict(f"preset {preset_id!r} is a built-in preset; choose another id")
        preset = self.validate(preset_id, data)
        token = new_token()
        record = {"preset": {**data, "id": preset_id}, "token_sha256": token_digest(token), "created": time.time()}
        with self._lock:
            if preset_id in self.ids():
                raise Conflict(f"custom preset {preset_id!r} exists; delete it first")
            if len(self.ids()) >= self.settings.max_custom_presets:
                raise TooMany(f"the limit max_custom_presets={self.settings.max_custom_presets} is reached; "
                              "delete one first")
            self.dir.mkdir(parents=True, exist_ok=True)
            write_text_atomic(self.dir / f"{preset_id}.json", json.dumps(record))  # whole file or none
        return preset, token

    def delete(self, preset_id: str, token: str | None) -> None:
        if preset_id in builtin_ids():
            raise Forbidden(f"preset {preset_id!r} is built in: it cannot be deleted")
        if preset_id not in self.ids():
            raise NotFound(f"custom preset {preset_id!r} not found")
        path = self.dir / f"{preset_id}.json"
        try:
            digest = json.loads(path.read_text()).get("token_sha256")
        except (OSError, ValueError, AttributeError):
            digest = None  # unreadable: only the admin token may remove it
        require_stored(digest, token, self.settings.admin_token, "preset")
        with self._lock:
            path.unlink(missing_ok=True)
