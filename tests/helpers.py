"""Small worlds and a scripted controller for tests."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from app.behaviours.base import BaseBehaviour, BehaviourParams
from app.sim.interface import BehaviourMemory, Command, Observation
from app.sim.simulation import Simulation
from app.sim.spec import WorldSpec


class WheelsParams(BehaviourParams):
    left: float = 0.0
    right: float = 0.0


@dataclass
class WheelsMemory(BehaviourMemory):
    seen: np.ndarray


class ConstantWheels(BaseBehaviour):
    """Drives every robot with the same wheel speeds; keeps the last observation."""

    NAME = "test_constant_wheels"
    Params = WheelsParams
    SENSORS = frozenset({"ir", "ir_robot", "sound", "ground"})
    METRICS = ("mean_x",)

    def init(self, n: int, params: Any, rng: np.random.Generator) -> WheelsMemory:
        return WheelsMemory(seen=np.zeros(n))

    def step(self, obs: Observation, mem: Any, params: Any, rng: np.random.Generator) -> Command:
        self.last_obs = obs
        n = obs.n
        return Command(left=np.full(n, params.left), right=np.full(n, params.right),
                       led=np.full((n, 3), 200, dtype=np.uint8))

    def metrics(self, sim: Simulation, mem: Any, params: Any) -> dict[str, float]:
        return {"mean_x": float(sim.swarm.pos[:, 0].mean()) if sim.swarm.n else 0.0}


def world(positions: list[tuple[float, float]], headings: list[float] | None = None, size: float = 2.0,
          model: str = "sbot", **extra: Any) -> WorldSpec:
    return WorldSpec.model_validate({
        "arena": {"width": size, "height": size},
        "robot_model": model,
        "robots": len(positions),
        "placement": {"mode": "positions", "positions": positions, "headings": headings or [0.0] * len(positions)},
        **extra,
    })


def wheels_sim(spec: WorldSpec, left: float, right: float, dt: float = 0.1, substeps: int = 1,
               seed: int = 0) -> Simulation:
    return Simulation(spec, ConstantWheels(), WheelsParams(left=left, right=right), seed=seed, dt=dt,
                      substeps=substeps, metrics_every=10)
