"""pybullet world of the arm and the breakfast scene: kinematic arm, physical objects, grasp, camera.

The arm is played back kinematically (``resetJointState`` to the controller's q each step,
held by position control during the physics step); the objects are simulated. Closing the
gripper around an object's grasp point attaches it to the flange with a fixed constraint.
"""
import os

import numpy as np
import pybullet as pb

from gesture_hri.robot.model import RobotModel
from gesture_hri.robot.scene import BREAKFAST, Scene, SceneObject


class BreakfastSim:
    """One pybullet client (DIRECT, or GUI when asked and a display exists) with the arm and the scene."""

    def __init__(self, model: RobotModel, scene: Scene = BREAKFAST, *, gui: bool = False,
                 time_step: float = 1.0 / 250.0, grasp_distance: float = 0.03, q0=None):
        self.model = model
        self.scene = scene
        self.grasp_distance = float(grasp_distance)
        self.gui = bool(gui and os.environ.get("DISPLAY"))
        self.client = pb.connect(pb.GUI if self.gui else pb.DIRECT)
        pb.setGravity(0, 0, -9.81, physicsClientId=self.client)
        pb.setTimeStep(time_step, physicsClientId=self.client)
        self.robot = pb.loadURDF(str(model.urdf_path), useFixedBase=True, physicsClientId=self.client)
        self.joint_index, self.flange_index = self._index_joints()
        self.table = self._add_box(np.asarray(scene.table_size) / 2, scene.table_center, 0.0, (0.6, 0.45, 0.3, 1.0))
        self.bodies = {obj.name: self._add_object(obj) for obj in scene.objects}
        self.grasped = None
        self._constraint = None
        self.gripper_closed = False
        self.q = np.asarray(model.home if q0 is None else q0, float).copy()
        self.set_joint_positions(self.q)
        for _ in range(50):
            pb.stepSimulation(physicsClientId=self.client)

    def _index_joints(self):
        by_name, flange = {}, None
        for i in range(pb.getNumJoints(self.robot, physicsClientId=self.client)):
            info = pb.getJointInfo(self.robot, i, physicsClientId=self.client)
            by_name[info[1].decode()] = i
            if info[12].decode() == self.model.spec.flange_link:
                flange = i
        missing = [n for n in self.model.joint_names if n not in by_name]
        if missing or flange is None:
            raise ValueError(f"{self.model.urdf_path}: pybullet model lacks joints {missing} or flange link")
        return [by_name[n] for n in self.model.joint_names], flange

    def _add_box(self, half, position, mass, rgba):
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(half), physicsClientId=self.client)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=list(half), rgbaColor=list(rgba), physicsClientId=self.client)
        return pb.createMultiBody(mass, col, vis, list(position), physicsClientId=self.client)

    def _add_object(self, obj: SceneObject):
        if obj.shape == "box":
            body = self._add_box(np.asarray(obj.size) / 2, obj.position, obj.mass, obj.rgba)
        else:
            radius, height = obj.size
            col = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=radius, height=height, physicsClientId=self.client)
            vis = pb.createVisualShape(pb.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=list(obj.rgba),
                                       physicsClientId=self.client)
            body = pb.createMultiBody(obj.mass, col, vis, list(obj.position), physicsClientId=self.client)
        pb.changeDynamics(body, -1, lateralFriction=0.8, physicsClientId=self.client)
        return body

    def set_joint_positions(self, q, qdot=None) -> None:
        """Place the arm at ``q`` (and hold it there during the next physics steps)."""
        self.q = np.asarray(q, float).copy()
        qdot = np.zeros_like(self.q) if qdot is None else np.asarray(qdot, float)
        for index, value, rate in zip(self.joint_index, self.q, qdot):
            pb.resetJointState(self.robot, index, value, rate, physicsClientId=self.client)
        pb.setJointMotorControlArray(self.robot, self.joint_index, pb.POSITION_CONTROL, targetPositions=self.q.tolist(),
                                     forces=[500.0] * len(self.q), physicsClientId=self.client)

    def step(self, q=None, qdot=None) -> None:
        """Optionally move the arm to ``q``, then advance the physics one time step."""
        if q is not None:
            self.set_joint_positions(q, qdot)
        pb.stepSimulation(physicsClientId=self.client)

    def flange_pose(self):
        state = pb.getLinkState(self.robot, self.flange_index, computeForwardKinematics=True, physicsClientId=self.client)
        return np.asarray(state[4]), np.asarray(state[5])

    def object_pose(self, name: str):
        """``(position, quaternion xyzw)`` of a scene object."""
        position, orientation = pb.getBasePositionAndOrientation(self.bodies[name], physicsClientId=self.client)
        return np.asarray(position), np.asarray(orientation)

    def object_poses(self) -> dict:
        return {name: self.object_pose(name) for name in self.bodies}

    def grasp_point(self, name: str) -> np.ndarray:
        """World position of an object's grasp point."""
        obj = self.scene.object(name)
        position, orientation = self.object_pose(name)
        rotation = np.asarray(pb.getMatrixFromQuaternion(orientation)).reshape(3, 3)
        return position + rotation @ np.asarray(obj.grasp_point, float)

    def close_gripper(self) -> str | None:
        """Close the gripper; attach the nearest graspable object within ``grasp_distance``. Returns its name."""
        self.gripper_closed = True
        if self.grasped is not None:
            return self.grasped
        tool = self.model.tool_pose(self.q).translation
        candidates = [(np.linalg.norm(self.grasp_point(o.name) - tool), o.name)
                      for o in self.scene.objects if o.grasp_point is not None]
        candidates = [c for c in candidates if c[0] <= self.grasp_distance]
        if not candidates:
            return None
        name = min(candidates)[1]
        flange_pos, flange_orn = self.flange_pose()
        obj_pos, obj_orn = self.object_pose(name)
        inv_pos, inv_orn = pb.invertTransform(flange_pos.tolist(), flange_orn.tolist())
        rel_pos, rel_orn = pb.multiplyTransforms(inv_pos, inv_orn, obj_pos.tolist(), obj_orn.tolist())
        self._constraint = pb.createConstraint(self.robot, self.flange_index, self.bodies[name], -1, pb.JOINT_FIXED,
                                               [0, 0, 0], rel_pos, [0, 0, 0], rel_orn, physicsClientId=self.client)
        pb.changeConstraint(self._constraint, maxForce=2000.0, physicsClientId=self.client)
        self.grasped = name
        return name

    def open_gripper(self) -> None:
        """Open the gripper, releasing any grasped object."""
        self.gripper_closed = False
        if self._constraint is not None:
            pb.removeConstraint(self._constraint, physicsClientId=self.client)
        self._constraint = None
        self.grasped = None

    def camera_image(self, width: int = 320, height: int = 240) -> np.ndarray:
        """RGB image (height x width x 3, uint8) of the scene from a fixed viewpoint (TINY renderer)."""
        view = pb.computeViewMatrix([1.5, -1.0, 0.9], [0.45, 0.0, 0.15], [0, 0, 1])
        projection = pb.computeProjectionMatrixFOV(55.0, width / height, 0.05, 5.0)
        _, _, rgba, _, _ = pb.getCameraImage(width, height, view, projection, renderer=pb.ER_TINY_RENDERER,
                                             physicsClientId=self.client)
        return np.asarray(rgba, np.uint8).reshape(height, width, 4)[:, :, :3]

    def save_image(self, path, width: int = 320, height: int = 240) -> None:
        """Write :meth:`camera_image` as a PNG file."""
        from matplotlib.image import imsave

        imsave(str(path), self.camera_image(width, height), format="png")

    def close(self) -> None:
        if pb.isConnected(self.client):
            pb.disconnect(self.client)
