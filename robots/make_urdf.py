"""Write the shipped URDF files from the UR arms' published standard DH parameters.

Run ``python -m robots.make_urdf`` after changing a parameter here; the URDFs in ``robots/urdf``
are committed so that nothing is generated at run time. Each arm link frame is a DH frame: the
origin of joint i+1 is DH frame i, reached from DH frame i-1 by ``Rz(theta_i) Tz(d_i) Tx(a_i)
Rx(alpha_i)``; the joint rotation ``Rz(theta_i)`` is the revolute joint about z and the fixed part
``Tz(d_i) Tx(a_i) Rx(alpha_i)`` is the next joint's origin (xyz = (a_i, 0, d_i), rpy = (alpha_i, 0,
0)). ``tool0`` is DH frame 6.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

URDF_DIR = Path(__file__).resolve().parent / "urdf"

JOINT_NAMES = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)


@dataclass(frozen=True)
class ArmDH:
    """Standard DH parameters of a six-joint UR arm, metres and radians."""

    name: str
    d_m: tuple[float, ...]
    a_m: tuple[float, ...]
    alpha_rad: tuple[float, ...]


UR5E = ArmDH(
    "ur5e",
    d_m=(0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996),
    a_m=(0.0, -0.425, -0.3922, 0.0, 0.0, 0.0),
    alpha_rad=(math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0),
)
UR10E = ArmDH(
    "ur10e",
    d_m=(0.1807, 0.0, 0.0, 0.17415, 0.11985, 0.11655),
    a_m=(0.0, -0.6127, -0.57155, 0.0, 0.0, 0.0),
    alpha_rad=(math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0),
)

# Arm base (DH frame 0) in the MiR100 base frame: seed Table 4.2, rotated pi about z.
MIR100_MOUNT_XYZ_M = (-0.26235, 0.1, 0.842)
MIR100_MOUNT_RPY_RAD = (0.0, 0.0, math.pi)


def _f(x: float) -> str:
    return f"{x:.17g}"


def _origin(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> str:
    return (
        f'<origin xyz="{_f(xyz[0])} {_f(xyz[1])} {_f(xyz[2])}" '
        f'rpy="{_f(rpy[0])} {_f(rpy[1])} {_f(rpy[2])}"/>'
    )


def _link(name: str) -> str:
    # A tiny inertia keeps every URDF consumer (Gazebo, RViz, Pinocchio) happy; kinematics only.
    return (
        f'  <link name="{name}">\n'
        '    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/>'
        '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>\n'
        "  </link>\n"
    )


def arm_on_mir100_urdf(arm: ArmDH, robot_name: str, tool_offset_z_m: float = 0.0) -> str:
    """URDF text of ``arm`` mounted on a MiR100, rooted at ``base_footprint`` (floor, axle centre).

    ``tool_offset_z_m`` > 0 adds a ``tool_tip`` link that far along tool0's z axis.
    """
    parts = [f'<?xml version="1.0"?>\n<robot name="{robot_name}">\n']
    parts.append(_link("base_footprint"))
    parts.append(_link("base_link"))
    parts.append(
        '  <joint name="arm_mount" type="fixed">\n'
        f"    {_origin(MIR100_MOUNT_XYZ_M, MIR100_MOUNT_RPY_RAD)}\n"
        '    <parent link="base_footprint"/><child link="base_link"/>\n  </joint>\n'
    )
    links = ["shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
             "wrist_2_link", "wrist_3_link"]
    parent = "base_link"
    prev_fixed = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for i, (jname, lname) in enumerate(zip(JOINT_NAMES, links, strict=True)):
        parts.append(_link(lname))
        parts.append(
            f'  <joint name="{jname}" type="revolute">\n'
            f"    {_origin(*prev_fixed)}\n"
            f'    <parent link="{parent}"/><child link="{lname}"/>\n'
            '    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{_f(-2 * math.pi)}" upper="{_f(2 * math.pi)}" effort="150" '
            f'velocity="{_f(math.pi)}"/>\n'
            "  </joint>\n"
        )
        prev_fixed = ((arm.a_m[i], 0.0, arm.d_m[i]), (arm.alpha_rad[i], 0.0, 0.0))
        parent = lname
    parts.append(_link("tool0"))
    parts.append(
        '  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">\n'
        f"    {_origin(*prev_fixed)}\n"
        f'    <parent link="{parent}"/><child link="tool0"/>\n  </joint>\n'
    )
    if tool_offset_z_m:
        parts.append(_link("tool_tip"))
        parts.append(
            '  <joint name="tool0-tool_tip" type="fixed">\n'
            f"    {_origin((0.0, 0.0, tool_offset_z_m), (0.0, 0.0, 0.0))}\n"
            '    <parent link="tool0"/><child link="tool_tip"/>\n  </joint>\n'
        )
    parts.append("</robot>\n")
    return "".join(parts)


def main() -> None:
    URDF_DIR.mkdir(exist_ok=True)
    files = {
        "ur5e_mir100.urdf": arm_on_mir100_urdf(UR5E, "ur5e_mir100"),
        "ur5e_mir100_tool150.urdf": arm_on_mir100_urdf(UR5E, "ur5e_mir100_tool150", 0.15),
        "ur10e_mir100.urdf": arm_on_mir100_urdf(UR10E, "ur10e_mir100"),
    }
    for name, text in files.items():
        (URDF_DIR / name).write_text(text)
        print(f"wrote {URDF_DIR / name}")


if __name__ == "__main__":
    main()
