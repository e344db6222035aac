"""How a session is streamed to each browser within its byte budget.

A frame of the robot mesh carries, per robot, its position (3 float32) and
orientation (4 float32), plus its colour (3 bytes) when a LED changed: 31
bytes. Up to the budget the mesh goes out at the full frame rate; a large
swarm first gets a lower rate, then, below ``MIN_MESH_RATE``, a float16
point cloud (9 bytes a robot) as an overview.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

MESH_BYTES_PER_ROBOT = 12 + 16 + 3
POINT_BYTES_PER_ROBOT = 6 + 3
MIN_MESH_RATE = 10.0


@dataclass(frozen=True)
class StreamPlan:
    mode: Literal["mesh", "points"]
    rate: float  # frames per second

    def bytes_per_second(self, robots: int) -> float:
        return robots * self.rate * (MESH_BYTES_PER_ROBOT if self.mode == "mesh" else POINT_BYTES_PER_ROBOT)


def plan(robots: int, frame_rate: float, budget: float) -> StreamPlan:
    """The mode and rate that keep ``robots`` within ``budget`` bytes per second."""
    n = max(1, robots)
    mesh_rate = min(frame_rate, budget / (n * MESH_BYTES_PER_ROBOT))
    if mesh_rate >= min(MIN_MESH_RATE, frame_rate):
        return StreamPlan("mesh", mesh_rate)
    return StreamPlan("points", min(frame_rate, budget / (n * POINT_BYTES_PER_ROBOT)))
