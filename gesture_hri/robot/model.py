"""Pinocchio model of the simulated arm: URDF resolution, tool frame, kinematics.

A robot is named by a :class:`RobotSpec`: the URDF (``pybullet_data:<relative path>``,
``example_robot_data:<relative path>`` or a plain file path), the flange link, a tool
offset from the flange (the gripper: a cylinder of ``tool_radius`` from the flange to the tool
point), a home configuration and the link pairs never checked against each other. :data:`ROBOTS` lists the built-in ones;
the KUKA iiwa of pybullet_data is the default.
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

TOOL_FRAME = "tool0"

# Rated joint speeds of the LBR iiwa 14 R820 (rad/s); the URDF's 10 rad/s is not physical.
IIWA_MAX_JOINT_VELOCITY = (1.71, 1.71, 1.75, 2.27, 2.44, 3.14, 3.14)


@dataclass(frozen=True)
class RobotSpec:
    """Where a robot's URDF is and how its tool frame is defined."""

    urdf: str
    flange_link: str
    tool_offset: tuple = (0.0, 0.0, 0.0)
    home: tuple = ()
    max_joint_velocity: tuple = ()
    controlled_joints: tuple = field(default=())
    tool_radius: float = 0.03
    self_collision_disabled: tuple = field(default=())


ROBOTS = {
    "kuka_iiwa": RobotSpec(
        urdf="pybullet_data:kuka_iiwa/model.urdf",
        flange_link="lbr_iiwa_link_7",
        tool_offset=(0.0, 0.0, 0.15),
        home=(0.0, 0.55, 0.0, -1.45, 0.0, 1.15, 0.0),
        max_joint_velocity=IIWA_MAX_JOINT_VELOCITY,
        # like an SRDF's disable_collisions: the convex hulls of link 5 and link 7 overlap in 6 % of
        # random joint positions (2000 samples) where the real wrist's meshes do not; the other pairs
        # never came closer than 10 cm in 3000 uniformly random joint positions (MoveIt Setup
        # Assistant's "never in collision", with twice the largest proximity threshold as margin)
        self_collision_disabled=(("lbr_iiwa_link_5", "lbr_iiwa_link_7"),) + tuple(
            (f"lbr_iiwa_link_{a}", b if b == "gripper" else f"lbr_iiwa_link_{b}")
            for a, b in ((1, 4), (1, 6), (1, 7), (1, "gripper"), (2, 6), (2, 7), (3, 6), (3, 7), (3, "gripper"),
                         (4, 6), (4, 7), (4, "gripper"))),
    ),
    "panda": RobotSpec(
        urdf="example_robot_data:panda_description/urdf/panda.urdf",
        flange_link="panda_link8",
        tool_offset=(0.0, 0.0, 0.10),
        home=(0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785),
        max_joint_velocity=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
        controlled_joints=tuple(f"panda_joint{i}" for i in range(1, 8)),
    ),
}


def example_robot_data_dir() -> Path:
    """The ``robots`` folder that the example-robot-data wheel installs."""
    import pinocchio

    prefix = Path(pinocchio.__file__).resolve()
    for parent in prefix.parents:
        candidate = parent / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("example-robot-data robots folder not found next to the pinocchio installation")


def resolve_urdf(spec: str) -> Path:
    """Turn ``pybullet_data:...``, ``example_robot_data:...`` or a path into an existing URDF path."""
    if spec.startswith("pybullet_data:"):
        import pybullet_data

        path = Path(pybullet_data.getDataPath()) / spec.split(":", 1)[1]
    elif spec.startswith("example_robot_data:"):
        path = example_robot_data_dir() / spec.split(":", 1)[1]
    else:
        path = Path(spec)
    if not path.is_file():
        raise FileNotFoundError(f"URDF {spec!r}: no such file {path}")
    return path


class RobotModel:
    """Kinematics of one arm: joint limits, tool frame placement and Jacobians (Pinocchio)."""

    def __init__(self, spec: RobotSpec):
        self.spec = spec
        self.urdf_path = resolve_urdf(spec.urdf)
        full = pin.buildModelFromUrdf(str(self.urdf_path))
        if spec.controlled_joints:
            keep = set(spec.controlled_joints)
            missing = keep - set(full.names)
            if missing:
                raise ValueError(f"{self.urdf_path}: controlled_joints not in the URDF: {sorted(missing)}")
            lock = [full.getJointId(n) for n in full.names[1:] if n not in keep]
            full = pin.buildReducedModel(full, lock, pin.neutral(full))
        if not full.existFrame(spec.flange_link):
            raise ValueError(f"{self.urdf_path}: flange link {spec.flange_link!r} not found")
        flange = full.frames[full.getFrameId(spec.flange_link)]
        placement = flange.placement * pin.SE3(np.eye(3), np.asarray(spec.tool_offset, float))
        full.addFrame(pin.Frame(TOOL_FRAME, flange.parentJoint, full.getFrameId(spec.flange_link),
                                placement, pin.FrameType.OP_FRAME))
        self.model = full
        self.data = full.createData()
        self.tool_id = full.getFrameId(TOOL_FRAME)
        self.nq = full.nq
        self.joint_names = list(full.names[1:])
        self.base_link = full.frames[1].name if len(full.frames) > 1 else "universe"
        self.lower = np.array(full.lowerPositionLimit, float)
        self.upper = np.array(full.upperPositionLimit, float)
        urdf_vel = np.array(full.velocityLimit, float)
        rated = np.asarray(spec.max_joint_velocity, float) if spec.max_joint_velocity else urdf_vel
        self.max_velocity = np.minimum(urdf_vel, rated)
        self.home = np.asarray(spec.home, float) if spec.home else pin.neutral(full)
        if self.home.shape != (self.nq,):
            raise ValueError(f"robot home has {self.home.size} values, the model has {self.nq} joints")

    def tool_pose(self, q) -> pin.SE3:
        """Pose of the tool frame in the base frame at ``q``."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        return self.data.oMf[self.tool_id].copy()

    def tool_jacobian(self, q) -> tuple:
        """``(pose, J)``: tool pose and the 6xn Jacobian of its origin, base-frame axes (linear; angular)."""
        q = np.asarray(q, float)
        jac = pin.computeFrameJacobian(self.model, self.data, q, self.tool_id, pin.LOCAL_WORLD_ALIGNED)
        pin.updateFramePlacement(self.model, self.data, self.tool_id)
        return self.data.oMf[self.tool_id].copy(), jac


def load_robot(name: str = "kuka_iiwa", **overrides) -> RobotModel:
    """Build a :class:`RobotModel` for a robot of :data:`ROBOTS`, fields optionally overridden."""
    if name not in ROBOTS:
        raise ValueError(f"unknown robot {name!r}; known: {sorted(ROBOTS)}")
    spec = ROBOTS[name]
    if overrides:
        spec = RobotSpec(**{**spec.__dict__, **{k: v for k, v in overrides.items() if v is not None}})
    return RobotModel(spec)
