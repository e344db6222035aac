"""The robots as rows: one struct of arrays, stable integer ids."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Swarm:
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    heading: np.ndarray = field(default_factory=lambda: np.zeros(0))
    alive: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    led: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), dtype=np.uint8))
    energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    carrying: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    travelled: np.ndarray = field(default_factory=lambda: np.zeros(0))  # metres driven
    next_id: int = 0

    @property
    def n(self) -> int:
        return len(self.ids)

    @property
    def n_alive(self) -> int:
        return int(self.alive.sum())

    def append(self, pos: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """Add robots; returns their ids."""
        k = len(pos)
        new_ids = np.arange(self.next_id, self.next_id + k, dtype=np.int64)
        self.next_id += k
        self.ids = np.concatenate([self.ids, new_ids])
        self.pos = np.concatenate([self.pos, pos])
        self.heading = np.concatenate([self.heading, heading])
        self.alive = np.concatenate([self.alive, np.ones(k, dtype=bool)])
        self.led = np.concatenate([self.led, np.zeros((k, 3), dtype=np.uint8)])
        self.energy = np.concatenate([self.energy, np.ones(k)])
        self.carrying = np.concatenate([self.carrying, np.full(k, -1, dtype=np.int64)])
        self.travelled = np.concatenate([self.travelled, np.zeros(k)])
        return new_ids

    def keep(self, rows: np.ndarray) -> None:
        """Keep only ``rows``, in order (ids stay sorted, so ``rows_of`` still works)."""
        for name in ("ids", "pos", "heading", "alive", "led", "energy", "carrying", "travelled"):
            setattr(self, name, getattr(self, name)[rows])

    def rows_of(self, robot_ids: np.ndarray | list[int]) -> np.ndarray:
        """Row indices of the given ids; raises KeyError naming an unknown id."""
        ids = np.asarray(robot_ids, dtype=np.int64)
        if self.n == 0:
            bad = np.ones(len(ids), dtype=bool)
        else:
            rows = np.searchsorted(self.ids, ids)  # ids are appended in increasing order
            bad = (rows >= self.n) | (self.ids[np.minimum(rows, self.n - 1)] != ids)
        if np.any(bad):
            raise KeyError(f"unknown robot id {int(ids[np.argmax(bad)])}")
        return rows
