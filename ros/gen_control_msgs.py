#!/usr/bin/python3
"""Generate ROS 1 Python classes of control_msgs' FollowJointTrajectory action with genpy.

Debian ships rospy, actionlib, trajectory_msgs and friends but no ROS 1 control_msgs. This
script reads the interface definitions in ``ros/control_msgs/`` (the .action and JointTolerance
.msg), splits the action into the seven messages actionlib exchanges (Goal, Result, Feedback,
and their Action* envelopes with header, goal id and status), and writes a ``control_msgs``
Python package with genpy. The message definitions it depends on (std_msgs/Header,
actionlib_msgs/GoalID and GoalStatus, trajectory_msgs/JointTrajectory and its point) come
from the installed ROS packages' own classes (their ``_full_text``), so the MD5 sums are those
a real UR driver checks on connect.

Run with the system's python3 (genpy and genmsg are Debian packages):

    /usr/bin/python3 ros/gen_control_msgs.py [OUT_DIR]     # default: ros/build

then put OUT_DIR on PYTHONPATH (mmplan_executor.py does that itself).
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFINITIONS = HERE / "control_msgs"
DEFAULT_OUT = HERE / "build"
PACKAGE = "control_msgs"
ACTION = "FollowJointTrajectory"

# Installed message classes whose definitions the action needs (with their own dependencies).
DEPENDENCIES = ("std_msgs/Header", "actionlib_msgs/GoalID", "actionlib_msgs/GoalStatus",
                "trajectory_msgs/JointTrajectory", "trajectory_msgs/JointTrajectoryPoint")
_SECTION = "\n" + "=" * 80 + "\nMSG: "


def installed_definitions(full_type: str) -> dict[str, str]:
    """{'pkg/Type': definition text} of an installed genpy class and everything it embeds."""
    package, name = full_type.split("/")
    cls = getattr(importlib.import_module(f"{package}.msg"), name)
    own, *embedded = cls._full_text.split(_SECTION)
    texts = {full_type: own}
    for section in embedded:
        header, _, text = section.partition("\n")
        texts[header.strip()] = text
    return texts


def split_action(text: str, name: str) -> dict[str, str]:
    """The seven message definitions (short name -> text) that actionlib makes of an .action."""
    parts = text.split("\n---")
    if len(parts) != 3:
        raise ValueError(f"{name}.action: expected goal --- result --- feedback")
    goal, result, feedback = (p.lstrip("-") for p in parts)
    return {
        f"{name}Goal": goal,
        f"{name}Result": result,
        f"{name}Feedback": feedback,
        f"{name}ActionGoal": f"Header header\nactionlib_msgs/GoalID goal_id\n{name}Goal goal\n",
        f"{name}ActionResult":
            f"Header header\nactionlib_msgs/GoalStatus status\n{name}Result result\n",
        f"{name}ActionFeedback":
            f"Header header\nactionlib_msgs/GoalStatus status\n{name}Feedback feedback\n",
        f"{name}Action": f"{name}ActionGoal action_goal\n{name}ActionResult action_result\n"
                         f"{name}ActionFeedback action_feedback\n",
    }


def package_definitions() -> dict[str, str]:
    """control_msgs' message definitions (short name -> text) this project needs."""
    texts = {p.stem: p.read_text() for p in sorted((DEFINITIONS / "msg").glob("*.msg"))}
    action = (DEFINITIONS / "action" / f"{ACTION}.action").read_text()
    texts.update(split_action(action, ACTION))
    return texts


def generate(out_dir: Path = DEFAULT_OUT) -> dict[str, str]:
    """Write ``out_dir/control_msgs/msg/_*.py``; returns {type: md5sum} of what it wrote."""
    import genmsg
    import genmsg.msg_loader as loader
    import genpy.generator

    context = loader.MsgContext.create_default()
    for dep in DEPENDENCIES:
        for full_type, text in installed_definitions(dep).items():
            if not context.is_registered(full_type):
                context.register(full_type, loader.load_msg_from_string(context, text, full_type))
    specs = {}
    for short, text in package_definitions().items():
        full_type = f"{PACKAGE}/{short}"
        specs[short] = loader.load_msg_from_string(context, text, full_type)
        context.register(full_type, specs[short])
    msg_dir = out_dir / PACKAGE / "msg"
    msg_dir.mkdir(parents=True, exist_ok=True)
    md5 = {}
    for short, spec in specs.items():
        lines = genpy.generator.msg_generator(context, spec, {})
        (msg_dir / f"_{short}.py").write_text("\n".join(lines) + "\n")
        md5[spec.full_name] = genmsg.compute_md5(context, spec)
    (msg_dir / "__init__.py").write_text("".join(f"from ._{s} import *\n" for s in specs))
    (out_dir / PACKAGE / "__init__.py").write_text("")
    return md5


def main(argv: list[str]) -> int:
    out_dir = Path(argv[1]).resolve() if len(argv) > 1 else DEFAULT_OUT
    for full_type, md5 in sorted(generate(out_dir).items()):
        print(f"{md5}  {full_type}")
    print(f"wrote {out_dir / PACKAGE}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
