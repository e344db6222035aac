"""The senses of Kube & Zhang's box-pushing robots (004), for all robots at once.

- ``box_light`` (N, 2): the two forward CdS photocells (left, right) at the
  height of the box's 100 W bulb, in units of the room's ambient light. The
  box to push is every movable object of kind "box"; its bulb shines
  horizontally from its centre. Walls, obstacles and barriers shade it
  (robots do not). Reading = 1 + sum over boxes of
  ``BOX_LAMP * lobe(off-axis angle) / d**2``; ``lobe`` is 1 on the cell's
  axis and falls to 0 at ``PHOTOCELL_HALF_FOV`` (a limited field of view:
  "SEEK-BOX, with its limited field-of-view, can lose sight of its target").
  The 4 x ambient threshold of the paper is crossed on the axis at
  ``BOX_DETECT_RANGE``.
- ``goal_light`` (N, 4): the four upward photocells "arranged in a square"
  (front-left, rear-left, rear-right, front-right), each tilted
  ``GOAL_CELL_TILT`` from the vertical toward its corner, under the goal's
  spotlight "placed vertically at eight feet" (a zone of kind "light"; the
  lamp hangs ``GOAL_LIGHT_HEIGHT`` above its centre). Reading = 1 +
  ``GOAL_LAMP * max(0, cos(angle between cell axis and lamp)) / r**2``.
- ``touch`` (N,) bool: the forward push microswitch, a bumper arc of
  ``TOUCH_ANGLES`` that closes when the robot presses on a box, a robot, a
  puck, a wall, an obstacle or a barrier (within ``TOUCH_GAP``).
- ``red_camera`` (N, 2): what an s-bot's omnidirectional camera makes of red
  light (cooperative transport, 001 Sec. 12.3.2): bearing (robot frame) and
  distance to the surface of the nearest red source within
  ``RED_CAMERA_RANGE`` (distance ``inf`` when none). Red sources: the
  red-ringed objects to transport (movable objects of kind "puck") and
  robots whose LEDs are red; walls, obstacles and barriers hide them.
- ``idle_wheel`` (N,): the unpowered idle wheel's ground speed along the
  heading (m/s), from the body's real velocity: a robot whose wheels turn
  against a box that does not move reads ~0.

Not seen by the IR obstacle sensors: the lit box. The paper subtracts the
ambient infrared ("taking a detector reading while the emitter is off");
next to a 100 W incandescent bulb both readings saturate, so the box gives
no echo and robots can close on it while still avoiding each other (this
reading is ours; it is what lets AVOID and box contact coexist, digest B10).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from app.sim.geometry import points_in_polygon, segments_cross
from app.sim.models import RobotModel
from app.sim.physics import FLOOR_FRICTION, GRAVITY

if TYPE_CHECKING:
    from app.sim.interface import Observation
    from app.sim.simulation import Simulation

SENSORS = frozenset({"box_light", "goal_light", "touch", "idle_wheel", "red_camera"})

PHOTOCELL_ANGLES = (math.radians(15.0), math.radians(-15.0))  # left, right box photocells
PHOTOCELL_HALF_FOV = math.radians(35.0)
BOX_DETECT_RANGE = 3.0  # m: on the axis, the bulb reads 4 x ambient here
BOX_LAMP = 3.0 * BOX_DETECT_RANGE**2  # ambient units x m^2

GOAL_LIGHT_HEIGHT = 2.44  # m, eight feet
GOAL_CELL_AZIMUTHS = (math.radians(45.0), math.radians(135.0), math.radians(-135.0), math.radians(-45.0))
GOAL_CELL_TILT = math.radians(45.0)
GOAL_LAMP = 20.0  # ambient units x m^2: straight below, a cell reads 1 + 20 cos(45 deg) / 2.44^2 = 3.4

RED_CAMERA_RANGE = 1.5  # m

TOUCH_ANGLES = (math.radians(-35.0), 0.0, math.radians(35.0))
TOUCH_GAP = 0.005  # m


def lit_box_mass(model: RobotModel, robots_to_move: float = 2.5) -> float:
    """Mass (kg) of a box whose floor friction equals ``robots_to_move`` robots' drive force.

    Floor friction of a movable object is FLOOR_FRICTION * m * g (physics.py);
    a robot pushing head-on presses with at most its motor force F. With
    FLOOR_FRICTION m g = 2.5 F, two robots (2 F) cannot move the box and
    three (3 F) can, with 0.5 F to spare for misaligned pushes
    (3 F cos 33 deg = 2.5 F). For the kube model (F = 1.5 N): 0.765 kg.
    """
    return robots_to_move * model.motor_force / (FLOOR_FRICTION * GRAVITY)


def _lobe(cos_off: np.ndarray, half_fov: float) -> np.ndarray:
    c = math.cos(half_fov)
    return np.clip((cos_off - c) / (1.0 - c), 0.0, 1.0)


def box_light(pos: np.ndarray, heading: np.ndarray, lamps: np.ndarray,
              occluders: np.ndarray | None = None) -> np.ndarray:
    """Readings (N, 2) of the left and right box photocells, in ambient units."""
    n = len(pos)
    out = np.ones((n, len(PHOTOCELL_ANGLES)))
    if n == 0 or len(lamps) == 0:
        return out
    for lamp in np.asarray(lamps, float).reshape(-1, 2):
        delta = lamp[None, :] - pos
        d2 = np.maximum(np.einsum("ij,ij->i", delta, delta), 1e-6)
        bearing = np.arctan2(delta[:, 1], delta[:, 0]) - heading
        lit = np.ones(n, dtype=bool)
        if occluders is not None and len(occluders):
            lit = ~segments_cross(pos, np.broadcast_to(lamp, pos.shape), occluders)
        for k, a in enumerate(PHOTOCELL_ANGLES):
            out[:, k] += np.where(lit, BOX_LAMP * _lobe(np.cos(bearing - a), PHOTOCELL_HALF_FOV) / d2, 0.0)
    return out


def goal_light(pos: np.ndarray, heading: np.ndarray, lamps: np.ndarray) -> np.ndarray:
    """Readings (N, 4) of the upward photocells (front-left, rear-left, rear-right,
    front-right) under overhead lamps at ``lamps`` (floor positions below them)."""
    n = len(pos)
    out = np.ones((n, len(GOAL_CELL_AZIMUTHS)))
    st, ct = math.sin(GOAL_CELL_TILT), math.cos(GOAL_CELL_TILT)
    for lamp in np.asarray(lamps, float).reshape(-1, 2):
        delta = lamp[None, :] - pos
        r2 = np.einsum("ij,ij->i", delta, delta) + GOAL_LIGHT_HEIGHT**2
        r = np.sqrt(r2)
        bearing = np.arctan2(delta[:, 1], delta[:, 0]) - heading
        horiz = np.sqrt(np.maximum(r2 - GOAL_LIGHT_HEIGHT**2, 0.0)) / r  # cos(elevation)
        vert = GOAL_LIGHT_HEIGHT / r
        for k, az in enumerate(GOAL_CELL_AZIMUTHS):
            cos_a = st * horiz * np.cos(bearing - az) + ct * vert
            out[:, k] += GOAL_LAMP * np.maximum(cos_a, 0.0) / r2
    return out


def touch(pos: np.ndarray, heading: np.ndarray, model: RobotModel, sim: Simulation) -> np.ndarray:
    """The forward push switch (N,) bool: something within TOUCH_GAP of the bumper arc."""
    n = len(pos)
    if n == 0:
        return np.zeros(0, dtype=bool)
    a = heading[:, None] + np.asarray(TOUCH_ANGLES)[None, :]
    reach = model.radius + TOUCH_GAP
    pts = (pos[:, None, :] + reach * np.stack([np.cos(a), np.sin(a)], axis=-1)).reshape(-1, 2)
    hit = np.zeros(len(pts), dtype=bool)
    # other robots (a bumper point is reach > radius from its own centre)
    dist, _ = cKDTree(pos).query(pts, k=1, distance_upper_bound=model.radius)
    hit |= np.isfinite(dist)
    # movable objects: boxes as rectangles, pucks as circles
    obj_pos, obj_ang = sim.physics.object_state()
    for k, obj in enumerate(sim.world.objects):
        rel = pts - obj_pos[k]
        if obj.kind == "box":
            c, s = math.cos(obj_ang[k]), math.sin(obj_ang[k])
            x = rel[:, 0] * c + rel[:, 1] * s
            y = rel[:, 1] * c - rel[:, 0] * s
            w, h = obj.box_size
            hit |= (np.abs(x) <= w / 2) & (np.abs(y) <= h / 2)
        else:
            hit |= np.einsum("ij,ij->i", rel, rel) <= obj.puck_radius**2
    # walls, obstacles, barriers
    hw, hh = sim.half_size
    hit |= (np.abs(pts[:, 0]) >= hw) | (np.abs(pts[:, 1]) >= hh)
    hit |= sim.geometry.near_surface(pts, TOUCH_GAP / 2)
    for solid in sim.geometry.solids:
        hit |= points_in_polygon(pts, solid)
    return np.asarray(hit.reshape(n, -1).any(axis=1))


def idle_wheel(velocity: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Ground speed (N,) along the heading, m/s (negative when pushed back)."""
    return velocity[:, 0] * np.cos(heading) + velocity[:, 1] * np.sin(heading)


def red_camera(pos: np.ndarray, heading: np.ndarray, sources: np.ndarray, radii: np.ndarray,
               self_index: np.ndarray | None = None, occluders: np.ndarray | None = None) -> np.ndarray:
    """Bearing and distance (N, 2) to the nearest red source surface in range.

    ``sources`` (K, 2) with ``radii`` (K,); ``self_index`` (K,) the robot row
    of a source that is a robot (-1 for objects), so a robot does not see itself.
    """
    n = len(pos)
    out = np.zeros((n, 2))
    out[:, 1] = np.inf
    if n == 0 or len(sources) == 0:
        return out
    tree = cKDTree(sources)
    near = tree.query_ball_point(pos, RED_CAMERA_RANGE + float(radii.max()), return_sorted=False)
    ii = np.repeat(np.arange(n), [len(x) for x in near])
    if len(ii) == 0:
        return out
    jj = np.concatenate([np.asarray(x, dtype=np.intp) for x in near])
    keep = ii != (self_index[jj] if self_index is not None else -1)
    ii, jj = ii[keep], jj[keep]
    delta = sources[jj] - pos[ii]
    d = np.sqrt(np.einsum("ij,ij->i", delta, delta)) - radii[jj]
    ok = d <= RED_CAMERA_RANGE
    if occluders is not None and len(occluders) and ok.any():
        ok[ok] = ~segments_cross(pos[ii[ok]], sources[jj[ok]], occluders)
    ii, jj, d, delta = ii[ok], jj[ok], d[ok], delta[ok]
    if len(ii) == 0:
        return out
    order = np.lexsort((d, ii))  # nearest first within each robot
    ii, d, delta = ii[order], d[order], delta[order]
    first = np.ones(len(ii), dtype=bool)
    first[1:] = ii[1:] != ii[:-1]
    rows = ii[first]
    out[rows, 1] = np.maximum(d[first], 0.0)
    out[rows, 0] = (np.arctan2(delta[first, 1], delta[first, 0]) - heading[rows] + np.pi) % (2 * np.pi) - np.pi
    return out


def red_sources(sim: Simulation) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Red light in the world: the pucks (red-ringed objects), then robots with red LEDs."""
    rows = [k for k, o in enumerate(sim.world.objects) if o.kind == "puck"]
    sw = sim.swarm
    red = np.flatnonzero(sw.alive & (sw.led[:, 0] >= 200) & (sw.led[:, 1] < 100) & (sw.led[:, 2] < 100))
    pos = np.vstack([sim.physics.object_state()[0][rows].reshape(-1, 2), sw.pos[red]])
    radii = np.concatenate([[sim.world.objects[k].puck_radius for k in rows], np.full(len(red), sim.model.radius)])
    index = np.concatenate([np.full(len(rows), -1, dtype=np.intp), red])
    return pos, radii, index


def box_lamps(sim: Simulation) -> np.ndarray:
    """Centres (B, 2) of the lit boxes (movable objects of kind "box")."""
    rows = [k for k, o in enumerate(sim.world.objects) if o.kind == "box"]
    if not rows:
        return np.zeros((0, 2))
    return sim.physics.object_state()[0][rows]


def goal_lamps(sim: Simulation) -> np.ndarray:
    """Floor positions (L, 2) below the overhead goal lights (zones of kind "light")."""
    return np.array([z.center for z in sim.world.zones if z.kind == "light"], dtype=float).reshape(-1, 2)


def sense(sim: Simulation, obs: Observation, want: frozenset[str]) -> None:
    """Fill the box-pushing fields of ``obs`` that the behaviour declared."""
    sw = sim.swarm
    if "box_light" in want:
        obs.box_light = box_light(sw.pos, sw.heading, box_lamps(sim), sim.geometry.occluders)
    if "goal_light" in want:
        obs.goal_light = goal_light(sw.pos, sw.heading, goal_lamps(sim))
    if "touch" in want:
        obs.touch = touch(sw.pos, sw.heading, sim.model, sim)
    if "red_camera" in want:
        obs.red_camera = red_camera(sw.pos, sw.heading, *red_sources(sim), occluders=sim.geometry.occluders)
    if "idle_wheel" in want:
        obs.idle_wheel = idle_wheel(sim.physics.robot_velocity(), sw.heading)
    if not sw.alive.all():
        for name in ("box_light", "goal_light", "touch", "idle_wheel", "red_camera"):
            arr = getattr(obs, name)
            if arr is not None:
                arr[~sw.alive] = 0
