"""A real viser client without a browser: it opens the websocket as viser's
page does (subprotocol ``viser-v<version>``), sends the camera message that
makes the server count it as connected, decodes what the server sends
(zstd-compressed msgpack, see viser/infra/_infra.py ``_message_producer``)
and can send GUI updates and scene clicks, forged or not."""

from __future__ import annotations

import threading
from typing import Any

import msgspec
import viser
import websockets.sync.client
import zstandard
from viser import _messages as vm

from tests.waiting import wait_for


class ViserClient:
    def __init__(self, url: str) -> None:
        self.ws = websockets.sync.client.connect(url, subprotocols=[f"viser-v{viser.__version__}"],  # type: ignore[list-item]
                                                 max_size=None, compression=None, open_timeout=10)
        self.gui: dict[str, dict[str, Any]] = {}  # uuid -> {"type", "label", "container"}
        self.notifications: list[dict[str, Any]] = []
        self.received: list[str] = []  # every message as text, to check what a client was never sent
        self.close_code: int | None = None
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()
        self.send(vm.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(0.0, 0.0, 3.0), fov=1.0, near=0.01,
                                         far=100.0, image_height=600, image_width=800, look_at=(0.0, 0.0, 0.0),
                                         up_direction=(0.0, 0.0, 1.0)))

    def send(self, message: vm.Message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def _read(self) -> None:
        dctx = zstandard.ZstdDecompressor()
        try:
            for raw in self.ws:
                assert isinstance(raw, bytes)
                size, csize = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
                inner = msgspec.msgpack.decode(dctx.decompress(raw[16:16 + csize], max_output_size=size))
                with self._lock:
                    for m in inner["messages"]:
                        self._apply(m)
        except websockets.ConnectionClosed:
            pass
        self.close_code = self.ws.close_code  # what the server closed with (1000 after our own close)

    def _apply(self, m: dict[str, Any]) -> None:
        kind = m["type"]
        if not kind.startswith("Scene"):  # frames are large and hold no text
            self.received.append(repr(m))
        if kind == "GuiRemoveMessage":
            self.gui.pop(m["uuid"], None)
        elif kind == "NotificationShowMessage":
            self.notifications.append(m["props"])
        elif kind.startswith("Gui") and "props" in m and "container_uuid" in m:
            self.gui[m["uuid"]] = {"type": kind, "label": m["props"].get("label"), "container": m["container_uuid"]}

    # -- what the client has ----------------------------------------------
    def labels(self) -> set[str]:
        with self._lock:
            return {g["label"] for g in self.gui.values() if g["label"]}

    def count(self, label: str) -> int:
        with self._lock:
            return sum(g["label"] == label for g in self.gui.values())

    def uuid_of(self, label: str) -> str:
        with self._lock:
            found = [u for u, g in self.gui.items() if g["label"] == label]
        assert found, f"no GUI element {label!r} in {sorted(self.labels())}"
        return found[0]

    def wait_for(self, predicate: Any, timeout: float = 10.0) -> bool:
        return wait_for(predicate, timeout)

    # -- what the client does ---------------------------------------------
    def update(self, uuid: str, value: Any) -> None:
        self.send(vm.GuiUpdateMessage(uuid=uuid, updates={"value": value}))

    def press(self, label: str) -> None:
        self.update(self.uuid_of(label), True)

    def click_scene(self, x: float, y: float) -> None:
        self.send(vm.ScenePointerMessage(event_type="click", ray_origin=(x, y, 2.0), ray_direction=(0.0, 0.0, -1.0),
                                         screen_pos=((0.5, 0.5),), modifier=None))

    def close(self) -> None:
        self.ws.close()
        self._thread.join(timeout=5)
