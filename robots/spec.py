"""Robot specs and the registry: which URDF, which joints, which end-effector frame, which limits.

Adding a robot is adding a URDF under ``robots/urdf`` and a :class:`RobotSpec` to ``REGISTRY``;
nothing in ``solver/`` names a robot. All quantities are SI: metres, radians, seconds.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, replace
from pathlib import Path

from robots.make_urdf import JOINT_NAMES, MIR100_MOUNT_RPY_RAD, MIR100_MOUNT_XYZ_M

URDF_DIR = Path(__file__).resolve().parent / "urdf"


class UnknownRobotError(KeyError):
    """The requested robot name is not in the registry."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.name = name
        self.known = sorted(REGISTRY)

    def __str__(self) -> str:
        return f"unknown robot {self.name!r}; known robots: {', '.join(self.known)}"


@dataclass(frozen=True)
class Limits:
    """Joint and base limits. Arm arrays are per joint, in the spec's joint order.

    Base speeds are of the unicycle command (v forward along the heading, omega about world z);
    base accelerations bound the change between successive commands divided by the time
    between their midpoints.
    """

    q_min_rad: tuple[float, ...]
    q_max_rad: tuple[float, ...]
    qdot_max_rad_s: tuple[float, ...]
    qddot_max_rad_s2: tuple[float, ...]
    v_forward_max_m_s: float = 1.5
    v_backward_max_m_s: float = 1.3
    omega_max_rad_s: float = 1.5
    v_accel_max_m_s2: float = 2.0
    omega_accel_max_rad_s2: float = 2.5
    # The lag a base driver ramping at the accelerations above may add to the path (m): it
    # bounds the step between successive commands (inf: no bound). Not tied to the position
    # tolerance: at the report's 0.1 mm a bound of 0.1 mm took the ramped base's lag from 0.25
    # / 0.38 to 0.07 / 0.07 mm (infinity / triangle, 101 samples; the triangle 87 -> 146
    # iterations), but the triangle on 501 samples from 619 iterations to the time limit.
    base_ramp_error_m: float = 1e-3

    def override(self, **changes: object) -> Limits:
        """A copy with the given fields replaced (scalars broadcast to per-joint tuples)."""
        fixed: dict[str, object] = {}
        n = len(self.q_min_rad)
        for key, value in changes.items():
            if value is None:
                continue
            if key in ("q_min_rad", "q_max_rad", "qdot_max_rad_s", "qddot_max_rad_s2"):
                if isinstance(value, (int, float)):
                    value = (float(value),) * n
                value = tuple(float(x) for x in value)  # type: ignore[union-attr]
                if len(value) != n:
                    raise ValueError(f"{key} needs {n} values, got {len(value)}")
            fixed[key] = value
        return replace(self, **fixed)  # type: ignore[arg-type]


@dataclass(frozen=True)
class RobotSpec:
    """A mobile manipulator: an arm (from a URDF rooted at the base frame) on a unicycle base.

    The URDF's root is the base frame: on the floor, at the centre of the wheel axle, x forward,
    z up. The base pose in the world is (x, y, phi): translation in the floor plane and heading.
    """

    name: str
    urdf_file: str
    arm_joints: tuple[str, ...]
    ee_frame: str
    limits: Limits
    # A comfortable arm configuration used to seed the initial guess (arm reaching to the base's
    # left side, elbow up, tool horizontal and pointing away from the base).
    q_nominal_rad: tuple[float, ...]
    # Further IK seeds for the initial guess, tried when the nominal one misses targets.
    ik_seeds_rad: tuple[tuple[float, ...], ...]
    mount_xyz_m: tuple[float, float, float]
    mount_rpy_rad: tuple[float, float, float]
    # Seeds tried only when the first usable guess has its wrist or elbow near a singularity
    # at a tenth of its samples or more (solver/guess.py); the one with fewer is kept.
    clear_wrist_seeds_rad: tuple[tuple[float, ...], ...] = ()
    description: str = ""

    @property
    def urdf_path(self) -> Path:
        return URDF_DIR / self.urdf_file

    @property
    def n_joints(self) -> int:
        return len(self.arm_joints)

    @property
    def frames(self) -> tuple[str, ...]:
        """The URDF's link frames, root first (read from the shipped file, no model built)."""
        root = ET.parse(self.urdf_path).getroot()
        return tuple(link.attrib["name"] for link in root.iter("link"))


# Joint acceleration default: pi rad/s^2 (180 deg/s^2). UR publishes no hard joint acceleration
# limit; URScript's movej default is 1.4 rad/s^2 and the hardware does far more, so pi binds only
# on aggressive paths while keeping commands gentle on the gearboxes.
# Joint positions: the UR's own ranges, +-2 pi for every joint but the elbow (+-pi). The
# thesis' +-pi stays available through a request's limits; with it, plans parked joints on
# the bound (the infinity's shoulder_pan at pi) where a turn of 2 pi was free.
_UR_LIMITS = Limits(
    q_min_rad=(-2 * math.pi, -2 * math.pi, -math.pi, -2 * math.pi, -2 * math.pi, -2 * math.pi),
    q_max_rad=(2 * math.pi, 2 * math.pi, math.pi, 2 * math.pi, 2 * math.pi, 2 * math.pi),
    qdot_max_rad_s=(math.pi,) * 6,
    qddot_max_rad_s2=(math.pi,) * 6,
)
_Q_NOMINAL = (math.pi / 2, -2.2, 1.9, 0.3, math.pi / 2, 0.0)
# Near the top of the UR's reach with a horizontal tool the nominal posture (wrist_2 = pi/2)
# cannot reach the targets by local IK steps; these two (wrist_2 ~ +-0.3) do, but keep the
# wrist near its singularity (the seed ellipse and infinity symbol: |sin q5| < 0.05 at every
# sample).
_UR_SEEDS = ((1.5, -1.6, 0.3, 0.3, 0.3, 0.0), (1.5, -1.6, 0.3, 0.3, -0.3, 0.0))
# Up with the upper arm raised, the forearm bent back and wrist_2 at -1.23 (|sin q5| 0.94,
# |sin q3| 0.54), the tool horizontal 0.95 m above the arm's base: those paths plan from it
# with |sin q5| >= 0.75. Not among the seeds above: as one of them it changed the guess of
# paths that no seed reaches clear of the body (robustness case 103: 52 -> 1300+ iterations).
_UR_CLEAR_WRIST_SEEDS = ((1.91, -0.8, -0.57, -1.78, -1.23, -3.11),)

REGISTRY: dict[str, RobotSpec] = {
    spec.name: spec
    for spec in (
        RobotSpec(
            name="ur5e_mir100",
            urdf_file="ur5e_mir100.urdf",
            arm_joints=JOINT_NAMES,
            ee_frame="tool0",
            limits=_UR_LIMITS,
            q_nominal_rad=_Q_NOMINAL,
            ik_seeds_rad=_UR_SEEDS,
            clear_wrist_seeds_rad=_UR_CLEAR_WRIST_SEEDS,
            mount_xyz_m=MIR100_MOUNT_XYZ_M,
            mount_rpy_rad=MIR100_MOUNT_RPY_RAD,
            description="UR5e on a MiR100 (the seed's robot); end effector tool0 (DH frame 6)",
        ),
        RobotSpec(
            name="ur5e_mir100_tool150",
            urdf_file="ur5e_mir100_tool150.urdf",
            arm_joints=JOINT_NAMES,
            ee_frame="tool_tip",
            limits=_UR_LIMITS,
            q_nominal_rad=_Q_NOMINAL,
            ik_seeds_rad=_UR_SEEDS,
            clear_wrist_seeds_rad=_UR_CLEAR_WRIST_SEEDS,
            mount_xyz_m=MIR100_MOUNT_XYZ_M,
            mount_rpy_rad=MIR100_MOUNT_RPY_RAD,
            description="UR5e on a MiR100 with a 0.15 m tool along tool0 z (a nozzle or brush)",
        ),
        RobotSpec(
            name="ur10e_mir100",
            urdf_file="ur10e_mir100.urdf",
            arm_joints=JOINT_NAMES,
            ee_frame="tool0",
            limits=replace(_UR_LIMITS, qdot_max_rad_s=(2 * math.pi / 3,) * 2 + (math.pi,) * 4),
            q_nominal_rad=_Q_NOMINAL,
            ik_seeds_rad=_UR_SEEDS,
            clear_wrist_seeds_rad=_UR_CLEAR_WRIST_SEEDS,
            mount_xyz_m=MIR100_MOUNT_XYZ_M,
            mount_rpy_rad=MIR100_MOUNT_RPY_RAD,
            description="UR10e on a MiR100 (same mount); base and shoulder joints 120 deg/s",
        ),
    )
}


def get_robot(name: str) -> RobotSpec:
    """The registered spec called ``name``; raises :class:`UnknownRobotError`."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise UnknownRobotError(name) from None
