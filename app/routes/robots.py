"""``GET /robots`` and ``GET /robots/{name}``: the robots that can be planned for."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app.convert import base_frame
from app.errors import unknown_robot
from app.schemas import ErrorResponse, RobotInfo, RobotSummary
from robots.geometry import robot_geometry
from robots.spec import REGISTRY, RobotSpec, UnknownRobotError, get_robot

router = APIRouter(tags=["robots"])


@router.get("/robots", response_model=list[RobotSummary],
            summary="The robots that can be planned for")
async def robots() -> list[dict[str, Any]]:
    return [{"name": s.name, "description": s.description, "joint_names": list(s.arm_joints),
             "ee_frame": s.ee_frame} for s in REGISTRY.values()]


@router.get("/robots/{name}", response_model=RobotInfo,
            summary="One robot: joint names, limits, mount, frames",
            responses={404: {"model": ErrorResponse, "description": "Unknown robot"}})
def robot(name: str) -> dict[str, Any]:
    # A plain def: FastAPI runs it on its thread pool. The first call for a robot reads its
    # collision model from robots/collision/ (files, ~50 ms), or builds it when the URDF has
    # changed since (1-3 s of sampling); neither should hold the event loop.
    try:
        spec = get_robot(name)
    except UnknownRobotError as exc:
        raise unknown_robot(str(exc), exc.known) from None
    return robot_info(spec)


def robot_info(spec: RobotSpec) -> dict[str, Any]:
    """The RobotInfo of ``spec``: joint names, limits, mount, frames and the planner's
    collision geometry (SI units)."""
    return {
        "name": spec.name, "description": spec.description,
        "joint_names": list(spec.arm_joints), "ee_frame": spec.ee_frame,
        "base_frame": base_frame(spec),
        "limits": {k: list(v) if isinstance(v, tuple) else v
                   for k, v in spec.limits.__dict__.items()},
        "mount": {"xyz_m": list(spec.mount_xyz_m), "rpy_rad": list(spec.mount_rpy_rad)},
        "q_nominal_rad": list(spec.q_nominal_rad), "frames": list(spec.frames),
        "urdf_file": spec.urdf_file,
        "geometry": robot_geometry(spec).as_dict(),
    }
