"""Robot models as data: bodies, wheels, motors and sensor layouts.

Every length is in metres, every speed in m/s, every angle in radians with
0 straight ahead and positive to the left (counter-clockwise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np


def _ring(n: int, offset: float = 0.0) -> tuple[float, ...]:
    """``n`` sensor directions spread evenly around the body."""
    return tuple(offset + 2.0 * math.pi * k / n for k in range(n))


@dataclass(frozen=True)
class RobotModel:
    """A differential-drive robot: geometry, motor limits and sensors."""

    name: str
    radius: float  # body radius (m)
    wheel_base: float  # distance between the wheels (m)
    max_speed: float  # top wheel speed (m/s)
    mass: float  # kg
    motor_force: float  # N: the force limit of the drive (pushes, gets blocked)
    ir_angles: tuple[float, ...]  # IR proximity sensor directions (rad)
    ir_range: float  # IR detection range beyond the body surface (m)
    ir_exponent: float  # reading = (1 - gap / ir_range) ** ir_exponent: IR is steep near the body
    ir_aperture: float  # full opening angle of one IR sector (rad)
    ir_noise: float = 0.05  # white noise, fraction of the signal range
    mic_angles: tuple[float, ...] = field(default=_ring(4, math.pi / 4))
    sound_range: float = 1.0  # sound is heard up to this centre distance (m)
    description: str = ""

    @property
    def max_turn_rate(self) -> float:
        """Turn rate (rad/s) with the wheels at opposite full speeds."""
        return 2.0 * self.max_speed / self.wheel_base

    @property
    def motor_torque(self) -> float:
        """Torque limit (N m): the drive force acting at half the wheel base."""
        return self.motor_force * self.wheel_base / 2.0

    @property
    def ir_directions(self) -> np.ndarray:
        """Unit vectors (S, 2) of the IR sensors in the robot frame."""
        a = np.asarray(self.ir_angles)
        return np.stack([np.cos(a), np.sin(a)], axis=1)

    @property
    def mic_directions(self) -> np.ndarray:
        """Unit vectors (4, 2) of the directional microphones in the robot frame."""
        a = np.asarray(self.mic_angles)
        return np.stack([np.cos(a), np.sin(a)], axis=1)


_EPUCK_IR = tuple(
    math.radians(a) for a in (-17.0, -46.0, -90.0, -151.5, 151.5, 90.0, 46.0, 17.0)
)

# Jasmine micro-robot (001, trophallaxis experiments): 3 x 3 cm body.
_JASMINE = RobotModel(
    name="jasmine",
    radius=0.015,
    wheel_base=0.024,
    max_speed=0.10,
    mass=0.05,
    motor_force=0.25,
    ir_angles=_ring(6),
    ir_range=0.06,
    ir_exponent=2.0,
    ir_aperture=math.radians(60.0),
    description="Jasmine-like micro-robot: 3 cm body, 10 cm/s, 6 IR sectors",
)

MODELS: dict[str, RobotModel] = {
    # 002 (aggregation thesis) s-bot fast model: radius 2.9 cm, 0.3 cm per 0.1 s
    # step, 15 IR sensors reading up to 13 cm, 4 microphones hearing to 100 cm.
    "sbot": RobotModel(
        name="sbot",
        radius=0.029,
        wheel_base=0.048,
        max_speed=0.03,
        mass=0.2,
        motor_force=1.0,
        ir_angles=_ring(15),
        # 13 cm is the largest centre distance at which IR still sees a
        # robot (002 Sec. 5.4 uses it as the high ECS threshold): 7.2 cm
        # beyond the surface. IR falls steeply: with exponent 4 a robot at
        # 9 cm reads 10% of the range (the avoid threshold, Sec. 4), so an
        # approaching robot reaches the 10 cm at which robots are "reliably
        # detected" (Sec. 5.1) before avoidance turns it away.
        ir_range=0.072,
        ir_exponent=4.0,
        ir_aperture=2.0 * math.pi / 15,
        description="s-bot fast model of the aggregation study (002): r 2.9 cm, 3 cm/s",
    ),
    # 003 (flocking thesis) e-puck: 7 cm diameter, 13 cm/s, 8 IR sensors
    # at the Webots angles, axle 52 mm.
    "epuck": RobotModel(
        name="epuck",
        radius=0.035,
        wheel_base=0.052,
        max_speed=0.13,
        mass=0.2,
        motor_force=1.0,
        ir_angles=_EPUCK_IR,
        ir_range=0.07,
        ir_exponent=2.0,
        ir_aperture=math.radians(30.0),
        description="e-puck of the flocking study (003): 7 cm diameter, 13 cm/s",
    ),
    "jasmine": _JASMINE,
    # Jasmine III of the kinetic energy-foraging study (001 Sec. 12.6): the
    # same 3 cm body and IR ring, at the v = 30 cm/s of the chapter's coverage
    # estimate (Sec. 12.6.2, eq. 12.17); docking contacts are the dock's slots.
    "jasmine3": replace(
        _JASMINE,
        name="jasmine3",
        max_speed=0.30,
        description="Jasmine III of the energy-foraging study (001 Sec. 12.6): 3 cm body, 30 cm/s, 6 IR sectors",
    ),
    # Kube & Zhang's box-pushing micro-robots (004). The paper gives the
    # sensors (2 forward IR obstacle sensors, a touch switch, 2 box
    # photocells, 4 upward goal photocells, an idle wheel) but no size or
    # speed. Size is a reading: 12 cm across, so that three fit on a side of
    # the 16-inch box and ten find free spots round it (Fig. 5). Speed: the
    # "1/8 inch and 2 degree" increments per 100 ms command read as a
    # displacement give 3.2 cm/s, too slow to cross the 16 ft room in the
    # two minutes of the experiments (digest B10), so they are read as the
    # resolution and the top speed is 12 cm/s. Motor force 1.5 N: the heavy
    # box is weighed against it (see app/sim/light.py, lit_box_mass).
    "kube": RobotModel(
        name="kube",
        radius=0.06,
        wheel_base=0.10,
        max_speed=0.12,
        mass=0.8,
        motor_force=1.5,
        ir_angles=(math.radians(20.0), math.radians(-20.0)),  # left, right
        ir_range=0.15,
        ir_exponent=1.0,
        ir_aperture=math.radians(40.0),
        ir_noise=0.02,
        description="Kube & Zhang box-pushing robot (004): 12 cm, 12 cm/s, 2 forward IR sensors",
    ),
    # The swarm-bot s-bot at its real size, for cooperative transport (001
    # Sec. 12.3.2, Gross et al.): about 12 cm across, a gripper on a turret,
    # a ring of RGB LEDs, an omnidirectional camera, 15 IR proximity sensors.
    # Speed and drive force are readings (the chapter gives none): 10 cm/s, 1 N.
    "swarmbot": RobotModel(
        name="swarmbot",
        radius=0.058,
        wheel_base=0.08,
        max_speed=0.10,
        mass=0.66,
        motor_force=1.0,
        ir_angles=_ring(15),
        ir_range=0.10,
        ir_exponent=2.0,
        ir_aperture=2.0 * math.pi / 15,
        description="s-bot at full size for cooperative transport (001 Sec. 12.3.2): 11.6 cm, 10 cm/s, gripper",
    ),
    # Kilobot-like: 3.3 cm diameter, about 1 cm/s.
    "kilobot": RobotModel(
        name="kilobot",
        radius=0.0165,
        wheel_base=0.025,
        max_speed=0.01,
        mass=0.016,
        motor_force=0.08,
        ir_angles=_ring(8),
        ir_range=0.07,
        ir_exponent=2.0,
        ir_aperture=math.radians(45.0),
        description="Kilobot-like: 3.3 cm diameter, 1 cm/s, 8 proximity sectors",
    ),
    # 000 (clustering and sorting notes), Vardy et al. 2014: modified SRV-1,
    # 12.5 x 10.8 cm, forward camera, one-puck passive gripper. The body is a
    # disc of the mean half-size (the sensors treat every robot as a disc).
    # Speed, mass, motors and the IR ring are not given: 15 cm/s, and eight
    # short-range sectors standing in for the camera's obstacle pixels.
    "srv1": RobotModel(
        name="srv1",
        radius=0.058,
        wheel_base=0.09,
        max_speed=0.15,
        mass=0.4,
        motor_force=3.0,
        ir_angles=_ring(8),
        ir_range=0.15,
        ir_exponent=2.0,
        ir_aperture=math.radians(45.0),
        description="SRV-1-like robot of the sorting experiments (000): 12.5 x 10.8 cm as a 11.6 cm disc, 15 cm/s",
    ),
}


def get_model(name: str) -> RobotModel:
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"unknown robot model {name!r}; known: {', '.join(MODELS)}") from None
