"""Live changes to a running simulation. Every change, whether it comes from
the API, the viewer or a preset's scheduled events, is one of these, applied
between steps by the run loop and logged with its step so a run can be
replayed."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass(frozen=True)
class SetParams:
    values: dict[str, Any]
    kind: str = "set_params"


@dataclass(frozen=True)
class KillRobots:
    robot_ids: list[int]
    kind: str = "kill_robots"


@dataclass(frozen=True)
class RemoveRobots:
    """Take robots out of the arena altogether (their ids are never reused)."""

    robot_ids: list[int]
    kind: str = "remove_robots"


@dataclass(frozen=True)
class AddRobots:
    count: int
    positions: list[tuple[float, float]] = field(default_factory=list)
    headings: list[float] = field(default_factory=list)
    kind: str = "add_robots"


@dataclass(frozen=True)
class RemoveBarrier:
    barrier_id: str
    kind: str = "remove_barrier"


Command = SetParams | KillRobots | RemoveRobots | AddRobots | RemoveBarrier


def describe(cmd: Command) -> dict[str, Any]:
    return asdict(cmd)
