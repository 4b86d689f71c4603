"""ROS messages of grasp synthesis: the request in, the hand and object trajectories out."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

import handgrasp.runtime as rt
from handgrasp.convert import stamp_from_ns

from .plan import GraspPlan

#: topics of the synthesizer's outputs, and their message types
TRAJECTORY_TOPIC, OBJECT_TOPIC = "/grasp/trajectory", "/grasp/object_trajectory"
RESULT_TOPIC = "/grasp/result"
OUTPUT_TYPES = {TRAJECTORY_TOPIC: "trajectory_msgs/msg/JointTrajectory",
                OBJECT_TOPIC: "nav_msgs/msg/Path", RESULT_TOPIC: "std_msgs/msg/String"}
WORLD_FRAME = "world"


def _duration(seconds: float) -> Any:
    msg = rt.get_message("builtin_interfaces/msg/Duration")()
    msg.sec = int(np.floor(seconds))
    msg.nanosec = int(round((seconds - np.floor(seconds)) * 1e9)) % 1_000_000_000
    return msg


def joint_trajectory(plan: GraspPlan, stamp_ns: int, frame_id: str = WORLD_FRAME) -> Any:
    """trajectory_msgs/JointTrajectory of the hand (JOINT_NAMES_33, palm in ``frame_id``)."""
    from hand_tracking.model import JOINT_NAMES_33

    msg = rt.get_message("trajectory_msgs/msg/JointTrajectory")()
    msg.header.stamp, msg.header.frame_id = stamp_from_ns(stamp_ns), frame_id
    msg.joint_names = list(JOINT_NAMES_33)
    velocities = np.gradient(plan.hand_q, plan.times, axis=0)
    point_type = rt.get_message("trajectory_msgs/msg/JointTrajectoryPoint")
    for t, q, v in zip(plan.times, plan.hand_q, velocities):
        point = point_type()
        point.positions, point.velocities = q.copy(), v.copy()
        point.time_from_start = _duration(float(t))
        msg.points.append(point)
    return msg


def object_path(plan: GraspPlan, stamp_ns: int, frame_id: str = WORLD_FRAME) -> Any:
    """nav_msgs/Path of the object frame's reference poses, one per frame (stamp + t)."""
    msg = rt.get_message("nav_msgs/msg/Path")()
    msg.header.stamp, msg.header.frame_id = stamp_from_ns(stamp_ns), frame_id
    pose_type = rt.get_message("geometry_msgs/msg/PoseStamped")
    for t, pose in zip(plan.times, plan.object_poses):
        stamped = pose_type()
        stamped.header.stamp = stamp_from_ns(stamp_ns + int(round(t * 1e9)))
        stamped.header.frame_id = frame_id
        p, o = stamped.pose.position, stamped.pose.orientation
        p.x, p.y, p.z = (float(v) for v in pose[:3])
        o.x, o.y, o.z, o.w = (float(v) for v in pose[3:])
        msg.poses.append(stamped)
    return msg


def result(figures: dict) -> Any:
    """std_msgs/String holding a JSON summary (the plan's figures, or ``ok: false`` + reason)."""
    msg = rt.get_message("std_msgs/msg/String")()
    msg.data = json.dumps(figures)
    return msg


def summary(plan: GraspPlan) -> dict:
    """The plan's figures without the motion arrays."""
    full = plan.to_json()
    motion = ("times", "hand_q", "object_poses")
    return {"ok": True, **{k: v for k, v in full.items() if k not in motion}}


def plan_messages(plan: GraspPlan, stamp_ns: int, frame_id: str = WORLD_FRAME) -> dict[str, Any]:
    """The synthesizer's output messages by topic."""
    return {TRAJECTORY_TOPIC: joint_trajectory(plan, stamp_ns, frame_id),
            OBJECT_TOPIC: object_path(plan, stamp_ns, frame_id),
            RESULT_TOPIC: result(summary(plan))}


def request_fields(msg: Any) -> dict[str, Any]:
    """The GraspRequest as synthesis arguments: spec, mass/friction (None = default when 0),
    grip, object_pose (7,) (identity when the quaternion is zero) and target (3,) or None (an
    all-zero target pose)."""
    def pose7(pose) -> np.ndarray:
        p, o = pose.position, pose.orientation
        return np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w], dtype=float)

    object_pose = pose7(msg.object_pose)
    if not np.any(object_pose[3:]):
        object_pose[6] = 1.0
    target = pose7(msg.target_pose)
    return {"spec": msg.object_spec, "mass": msg.mass if msg.mass > 0 else None,
            "friction": msg.friction if msg.friction > 0 else None, "grip": msg.grip or "auto",
            "object_pose": object_pose, "target": target[:3] if np.any(target) else None}
