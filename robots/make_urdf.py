"""Write the shipped URDF files from the UR arms' published standard DH parameters.

Run ``python -m robots.make_urdf`` after changing a parameter here; the URDFs in ``robots/urdf``
are committed so that nothing is generated at run time. Each arm link frame is a DH frame: the
origin of joint i+1 is DH frame i, reached from DH frame i-1 by ``Rz(theta_i) Tz(d_i) Tx(a_i)
Rx(alpha_i)``; the joint rotation ``Rz(theta_i)`` is the revolute joint about z and the fixed part
``Tz(d_i) Tx(a_i) Rx(alpha_i)`` is the next joint's origin (xyz = (a_i, 0, d_i), rpy = (alpha_i, 0,
0)). ``tool0`` is DH frame 6.

Geometry (``<collision>`` and the same shapes as ``<visual>``) is made of URDF primitives only,
cylinders and boxes, so that every consumer (Pinocchio with coal, RViz, a browser viewer) reads it
without meshes:

- the arm: per link, the joint housings as cylinders about their joint axes and the tubes as
  cylinders along the links, from ur_description's link offsets (``shoulder_offset``,
  ``elbow_offset``: where the upper-arm and forearm tubes sit along the joint axes) and radii
  rounded up from UR's published diameters (:class:`ArmBody`);
- the MiR100 body, 890 x 580 x 352 mm, on ``base_footprint``: mir_description puts the body mesh
  and its top surface ``act_wheel_dx`` = 37.646 mm ahead of the wheel axle, so the box is centred
  at x = 0.037646 m; it reaches down to the floor (the wheels and casters fill the clearance);
- the top module between the MiR's top (z = 0.352 m) and the arm plate (z = 0.842 m), see
  ``TOP_MODULE_*``;
- the tool of ``ur5e_mir100_tool150``: a cylinder along tool0 z up to the tool tip.

Masses, centres of mass and inertia tensors of the arm links are ur_description's (its
``physical_parameters.yaml``), moved into these DH link frames; the MiR100's 58 kg is
mir_description's, as a solid box. The kinematics do not depend on them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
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
ARM_LINKS = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
             "wrist_2_link", "wrist_3_link")

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ArmDH:
    """Standard DH parameters of a six-joint UR arm, metres and radians."""

    name: str
    d_m: tuple[float, ...]
    a_m: tuple[float, ...]
    alpha_rad: tuple[float, ...]


@dataclass(frozen=True)
class LinkInertia:
    """A link's mass (kg), centre of mass and inertia frame (in the link's DH frame, m and rad)
    and the inertia tensor about the centre of mass in that frame (kg m^2: xx, xy, xz, yy, yz,
    zz)."""

    mass_kg: float
    com_m: Vec3
    rpy_rad: Vec3
    tensor_kg_m2: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class ArmBody:
    """The arm's physical extent, metres, for the URDF's collision and visual cylinders.

    ``upper_arm_offset_m`` and ``forearm_offset_m`` are how far the upper-arm and forearm tubes
    sit along the (parallel) axes of joints 2 to 4 from the DH line, ur_description's
    ``shoulder_offset`` and ``elbow_offset``. Radii are UR's published diameters halved and
    rounded up to the next 5 mm, so the shapes enclose the real arm.
    """

    base_radius_m: float        # the fixed base (UR's footprint diameter / 2)
    base_height_m: float        # the fixed base ring's height above the mounting face
    shoulder_radius_m: float    # joint 1 and joint 2 housings
    elbow_radius_m: float       # joint 3 housings
    upper_arm_radius_m: float   # the upper-arm tube
    forearm_radius_m: float     # the forearm tube
    wrist_radius_m: float       # joint 4, 5 and 6 housings
    flange_radius_m: float      # the wrist 3 link up to the tool flange
    upper_arm_offset_m: float
    forearm_offset_m: float
    inertias: tuple[LinkInertia, ...]   # per arm link, in ARM_LINKS order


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

_HALF_PI = math.pi / 2
# ur_description's centres of mass are in its own link frames; its shoulder and wrist frames sit
# d1, d4, d5, d6 further along their z axes than these DH frames (same orientation), its upper
# arm and forearm frames are these. The offsets are added in _ur_inertias.
UR5E_BODY = ArmBody(
    base_radius_m=0.076, base_height_m=0.086, shoulder_radius_m=0.065, elbow_radius_m=0.065,
    upper_arm_radius_m=0.055, forearm_radius_m=0.045, wrist_radius_m=0.0475,
    flange_radius_m=0.045, upper_arm_offset_m=0.138, forearm_offset_m=0.007,
    inertias=(
        LinkInertia(3.761, (0.0, -0.00193, -0.02561), (_HALF_PI, 0.0, 0.0),
                    (0.0070021, 0.00000073, -0.00001053, 0.00648091, 0.00049994, 0.00657286)),
        LinkInertia(8.058, (-0.2125, 0.0, 0.11336), (0.0, 0.0, 0.0),
                    (0.01505885, -0.000054, 0.00000563, 0.33388086, -0.00000181, 0.33247207)),
        LinkInertia(2.846, (-0.2422, 0.0, 0.0265), (0.0, 0.0, 0.0),
                    (0.00399632, -0.00001365, 0.00137272, 0.07879254, -0.0000066, 0.0784851)),
        LinkInertia(1.37, (0.0, -0.01634, -0.0018), (_HALF_PI, 0.0, 0.0),
                    (0.00165491, -0.00000282, -0.00000438, 0.00135962, 0.00010157, 0.00126279)),
        LinkInertia(1.3, (0.0, 0.01634, -0.0018), (-_HALF_PI, 0.0, 0.0),
                    (0.00135617, -0.00000274, 0.00000444, 0.00127827, -0.00005048, 0.00096614)),
        LinkInertia(0.365, (0.0, 0.0, -0.001159), (0.0, 0.0, 0.0),
                    (0.00018694, 0.00000006, -0.00000017, 0.00018908, -0.00000092, 0.00025756)),
    ),
)
UR10E_BODY = ArmBody(
    base_radius_m=0.095, base_height_m=0.09, shoulder_radius_m=0.08, elbow_radius_m=0.07,
    upper_arm_radius_m=0.065, forearm_radius_m=0.05, wrist_radius_m=0.06,
    flange_radius_m=0.045, upper_arm_offset_m=0.1762, forearm_offset_m=0.0393,
    inertias=(
        LinkInertia(7.369, (0.021, -0.027, 0.0), (_HALF_PI, 0.0, 0.0),
                    (0.03408, 0.00002, -0.00425, 0.03529, 0.00008, 0.02156)),
        LinkInertia(13.051, (-0.2327, 0.0, 0.158), (0.0, 0.0, 0.0),
                    (0.02814, 0.00005, -0.01561, 0.77068, 0.00002, 0.76943)),
        LinkInertia(3.989, (-0.33155, 0.0, 0.068), (0.0, 0.0, 0.0),
                    (0.01014, 0.00008, 0.00916, 0.30928, 0.0, 0.30646)),
        LinkInertia(2.1, (0.0, -0.018, 0.007), (_HALF_PI, 0.0, 0.0),
                    (0.00296, -0.00001, 0.0, 0.00222, -0.00024, 0.00258)),
        LinkInertia(1.98, (0.0, 0.018, -0.007), (-_HALF_PI, 0.0, 0.0),
                    (0.00296, -0.00001, 0.0, 0.00222, -0.00024, 0.00258)),
        LinkInertia(0.615, (0.0, 0.0, -0.026), (0.0, 0.0, 0.0),
                    (0.0004, 0.0, 0.0, 0.00041, 0.0, 0.00034)),
    ),
)

# Arm base (DH frame 0) in the MiR100 base frame: seed Table 4.2, rotated pi about z.
MIR100_MOUNT_XYZ_M = (-0.26235, 0.1, 0.842)
MIR100_MOUNT_RPY_RAD = (0.0, 0.0, math.pi)

# The MiR100 body (mir_description): centred act_wheel_dx ahead of the wheel axle.
MIR100_BODY_SIZE_M = (0.89, 0.58, 0.352)
MIR100_BODY_CENTER_M = (0.037646, 0.0, 0.176)
MIR100_MASS_KG = 58.0
# The top module: a column from the MiR's top to the arm plate, centred under the arm mount in
# y and as long in x as the mount's distance to the MiR's rear edge allows (flush with it): 0.29 m
# square holds the UR's 149 mm (UR10e 190 mm) base on a plate with room for bolts and cables.
# A column rather than a cabinet over the whole MiR, so the arm keeps the space beside and in
# front of it for low reaches; a robot with a full-size cabinet changes these two numbers.
_MIR_REAR_X_M = MIR100_BODY_CENTER_M[0] - MIR100_BODY_SIZE_M[0] / 2
TOP_MODULE_SIZE_M = (
    2 * (MIR100_MOUNT_XYZ_M[0] - _MIR_REAR_X_M), 2 * (MIR100_MOUNT_XYZ_M[0] - _MIR_REAR_X_M),
    MIR100_MOUNT_XYZ_M[2] - MIR100_BODY_SIZE_M[2],
)
TOP_MODULE_CENTER_M = (
    MIR100_MOUNT_XYZ_M[0], MIR100_MOUNT_XYZ_M[1],
    (MIR100_MOUNT_XYZ_M[2] + MIR100_BODY_SIZE_M[2]) / 2,
)
TOOL_RADIUS_M = 0.025  # a nozzle or brush body, 50 mm across

# Cylinders lie along their own z: these turn z onto the link frame's x or y axis.
_ALONG_X = (0.0, _HALF_PI, 0.0)
_ALONG_Y = (_HALF_PI, 0.0, 0.0)
_ALONG_Z = (0.0, 0.0, 0.0)
# Space left between the shapes of links that turn against each other, metres.
_GAP_M = 0.005


@dataclass(frozen=True)
class Shape:
    """A URDF primitive on a link: ``cylinder`` (dims = radius, length; along its own z) or
    ``box`` (dims = size x, y, z), placed at xyz/rpy in the link frame (metres, radians)."""

    kind: str
    xyz_m: Vec3
    rpy_rad: Vec3
    dims_m: tuple[float, ...]
    name: str = ""  # the <collision> element's name; "<link>_<index>" when empty


def _cyl(xyz: Vec3, rpy: Vec3, radius: float, lo: float, hi: float) -> Shape:
    """A cylinder of ``radius`` spanning [lo, hi] along the link frame's axis that ``rpy`` turns
    z onto (x, y or z), through ``xyz`` (whose coordinate along that axis is replaced)."""
    axis = 0 if rpy == _ALONG_X else (1 if rpy == _ALONG_Y else 2)
    centre = list(xyz)
    centre[axis] = 0.5 * (lo + hi)
    return Shape("cylinder", (centre[0], centre[1], centre[2]), rpy, (radius, hi - lo))


def arm_shapes(arm: ArmDH, body: ArmBody) -> dict[str, list[Shape]]:
    """The collision cylinders of each arm link (and the fixed base on base_link), link frames.

    Joints 2, 3 and 4 turn about parallel axes, the z axes of upper_arm_link, forearm_link and
    wrist_1_link; a coordinate ``u`` along them measures how far a part sits from the DH line.
    Housings of links that turn against each other are kept ``_GAP_M`` apart along ``u``.
    """
    d1, d4, d5, d6 = arm.d_m[0], arm.d_m[3], arm.d_m[4], arm.d_m[5]
    a2, a3 = arm.a_m[1], arm.a_m[2]
    b = body
    s, e = b.upper_arm_offset_m, b.forearm_offset_m
    rs, re, rw = b.shoulder_radius_m, b.elbow_radius_m, b.wrist_radius_m
    o = 0.0
    wrist_1_start = e + rw + _GAP_M
    return {
        "base_link": [replace(_cyl((o, o, o), _ALONG_Z, b.base_radius_m, 0.0, b.base_height_m),
                              name="arm_base")],
        "shoulder_link": [
            _cyl((o, o, o), _ALONG_Z, rs, b.base_height_m + _GAP_M, d1),
            # joint 2 turns about -y of this frame: the housing spans u in [-rs, s - rs - gap]
            _cyl((o, o, d1), _ALONG_Y, rs, -(s - rs - _GAP_M), rs),
        ],
        "upper_arm_link": [
            _cyl((o, o, o), _ALONG_Z, rs, s - rs, s + rs),
            _cyl((o, o, s), _ALONG_X, b.upper_arm_radius_m, a2, 0.0),
            _cyl((a2, o, o), _ALONG_Z, re, s - re, s + re),
        ],
        "forearm_link": [
            _cyl((o, o, o), _ALONG_Z, re, e - re, s - re - _GAP_M),
            _cyl((o, o, e), _ALONG_X, b.forearm_radius_m, a3, 0.0),
            _cyl((a3, o, o), _ALONG_Z, rw, e - rw, e + rw),
        ],
        "wrist_1_link": [
            _cyl((o, o, o), _ALONG_Z, rw, wrist_1_start, d4),
            # joint 5 turns about -y of this frame; the housing's back cap sits on +y
            _cyl((o, o, d4), _ALONG_Y, rw, -rw, rw + 4 * _GAP_M),
        ],
        "wrist_2_link": [
            _cyl((o, o, o), _ALONG_Z, rw, rw + _GAP_M, d5),
            # joint 6 turns about +y of this frame; the housing's back cap sits on -y
            _cyl((o, o, d5), _ALONG_Y, rw, -rw - _GAP_M, rw),
        ],
        "wrist_3_link": [_cyl((o, o, o), _ALONG_Z, b.flange_radius_m, rw + _GAP_M, d6)],
    }


def body_shapes() -> dict[str, list[Shape]]:
    """The MiR100 body and the top module, boxes on base_footprint (the base frame)."""
    return {"base_footprint": [
        Shape("box", MIR100_BODY_CENTER_M, _ALONG_Z, MIR100_BODY_SIZE_M, "mir_body"),
        Shape("box", TOP_MODULE_CENTER_M, _ALONG_Z, TOP_MODULE_SIZE_M, "top_module"),
    ]}


def tool_shapes(tool_offset_z_m: float) -> dict[str, list[Shape]]:
    """The tool: a cylinder along tool0 z from the flange to the tool tip."""
    if not tool_offset_z_m:
        return {}
    return {"tool0": [replace(_cyl((0.0, 0.0, 0.0), _ALONG_Z, TOOL_RADIUS_M, 0.0, tool_offset_z_m),
                              name="tool")]}


def _f(x: float) -> str:
    return f"{x:.17g}"


def _origin(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> str:
    return (
        f'<origin xyz="{_f(xyz[0])} {_f(xyz[1])} {_f(xyz[2])}" '
        f'rpy="{_f(rpy[0])} {_f(rpy[1])} {_f(rpy[2])}"/>'
    )


def _geometry(shape: Shape) -> str:
    if shape.kind == "cylinder":
        return f'<cylinder radius="{_f(shape.dims_m[0])}" length="{_f(shape.dims_m[1])}"/>'
    return f'<box size="{" ".join(_f(x) for x in shape.dims_m)}"/>'


_COLOURS = {"base_footprint": ("mir_white", "0.92 0.92 0.9 1"),
            "tool0": ("tool_orange", "0.95 0.55 0.1 1")}
_ARM_COLOUR = ("ur_grey", "0.7 0.7 0.72 1")


def _inertial(inertia: LinkInertia | None) -> str:
    if inertia is None:  # a frame without a body of its own: a tiny inertia keeps consumers happy
        return ('    <inertial><mass value="0.1"/><origin xyz="0 0 0" rpy="0 0 0"/>'
                '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>\n')
    xx, xy, xz, yy, yz, zz = inertia.tensor_kg_m2
    return (f'    <inertial><mass value="{_f(inertia.mass_kg)}"/>'
            f"{_origin(inertia.com_m, inertia.rpy_rad)}"
            f'<inertia ixx="{_f(xx)}" ixy="{_f(xy)}" ixz="{_f(xz)}" iyy="{_f(yy)}" '
            f'iyz="{_f(yz)}" izz="{_f(zz)}"/></inertial>\n')


def _box_inertia(mass_kg: float, centre: Vec3, size: Vec3) -> LinkInertia:
    x, y, z = size
    k = mass_kg / 12.0
    xx, yy, zz = k * (y * y + z * z), k * (x * x + z * z), k * (x * x + y * y)
    return LinkInertia(mass_kg, centre, (0.0, 0.0, 0.0), (xx, 0.0, 0.0, yy, 0.0, zz))


def _link(name: str, shapes: list[Shape], inertia: LinkInertia | None) -> str:
    colour_name, rgba = _COLOURS.get(name, _ARM_COLOUR)
    parts = [f'  <link name="{name}">\n', _inertial(inertia)]
    for i, shape in enumerate(shapes):
        where = f"{_origin(shape.xyz_m, shape.rpy_rad)}<geometry>{_geometry(shape)}</geometry>"
        parts.append(f'    <visual>{where}<material name="{colour_name}"><color rgba="{rgba}"/>'
                     "</material></visual>\n")
        parts.append(f'    <collision name="{shape.name or f"{name}_{i}"}">{where}</collision>\n')
    parts.append("  </link>\n")
    return "".join(parts)


def _ur_inertias(arm: ArmDH, body: ArmBody) -> dict[str, LinkInertia]:
    """ur_description's inertias moved into the DH link frames (see the module docstring)."""
    shift_z = {"shoulder_link": arm.d_m[0], "wrist_1_link": arm.d_m[3],
               "wrist_2_link": arm.d_m[4], "wrist_3_link": arm.d_m[5]}
    out = {}
    for name, inertia in zip(ARM_LINKS, body.inertias, strict=True):
        x, y, z = inertia.com_m
        out[name] = LinkInertia(inertia.mass_kg, (x, y, z + shift_z.get(name, 0.0)),
                                inertia.rpy_rad, inertia.tensor_kg_m2)
    return out


def arm_on_mir100_urdf(arm: ArmDH, robot_name: str, tool_offset_z_m: float = 0.0,
                       body: ArmBody | None = None) -> str:
    """URDF text of ``arm`` mounted on a MiR100, rooted at ``base_footprint`` (floor, axle centre).

    ``tool_offset_z_m`` > 0 adds a ``tool_tip`` link that far along tool0's z axis and a tool
    cylinder up to it. ``body`` is the arm's physical extent (default: by the arm's name).
    """
    body = body or {"ur5e": UR5E_BODY, "ur10e": UR10E_BODY}[arm.name]
    shapes = {**arm_shapes(arm, body), **body_shapes(), **tool_shapes(tool_offset_z_m)}
    inertias = {
        **_ur_inertias(arm, body),
        "base_footprint": _box_inertia(MIR100_MASS_KG, MIR100_BODY_CENTER_M, MIR100_BODY_SIZE_M),
    }

    def link(name: str) -> str:
        return _link(name, shapes.get(name, []), inertias.get(name))

    parts = [f'<?xml version="1.0"?>\n<robot name="{robot_name}">\n']
    parts.append(link("base_footprint"))
    parts.append(link("base_link"))
    parts.append(
        '  <joint name="arm_mount" type="fixed">\n'
        f"    {_origin(MIR100_MOUNT_XYZ_M, MIR100_MOUNT_RPY_RAD)}\n"
        '    <parent link="base_footprint"/><child link="base_link"/>\n  </joint>\n'
    )
    parent = "base_link"
    prev_fixed = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    for i, (jname, lname) in enumerate(zip(JOINT_NAMES, ARM_LINKS, strict=True)):
        parts.append(link(lname))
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
    parts.append(link("tool0"))
    parts.append(
        '  <joint name="wrist_3_link-tool0_fixed_joint" type="fixed">\n'
        f"    {_origin(*prev_fixed)}\n"
        f'    <parent link="{parent}"/><child link="tool0"/>\n  </joint>\n'
    )
    if tool_offset_z_m:
        parts.append(link("tool_tip"))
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
