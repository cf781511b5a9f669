"""pybullet world of the arm and the breakfast scene: kinematic arm, physical objects, grasp, camera.

The arm is played back kinematically (``resetJointState`` to the controller's q each step,
held by position control during the physics step); the objects are simulated. The gripper is
a cylinder from the flange to the tool point (``tool_radius``; a link added to the URDF). Closing
the gripper around an object's grasp point attaches it to the flange with a fixed constraint.

Collision queries (for :class:`gesture_hri.robot.collision.CollisionGuard`): closest points
between the robot links and the scene bodies (table, objects, intrusions added at run time) and
between the robot's checked link pairs (:meth:`BreakfastSim.closest_pairs`), and the contact
forces on the robot (:meth:`BreakfastSim.contacts`). Exempt: the grasped object; the gripper
against an object whose grasp point is within ``grasp_zone`` of the tool (the fingers must
touch what they grasp; instead, the tool point halts at the grasp point's height, :meth:`grasp_pairs`);
the robot's base against the table it stands on.
"""
import os
import re
import tempfile
from pathlib import Path

import numpy as np
import pybullet as pb

from gesture_hri.robot.collision import Proximity
from gesture_hri.robot.model import RobotModel
from gesture_hri.robot.scene import BREAKFAST, Scene, SceneObject

GRIPPER_LINK = "gripper"
TABLE = "table"


def urdf_with_gripper(urdf_path: Path, flange_link: str, tool_offset, radius: float) -> str:
    """URDF text of the robot plus a fixed ``gripper`` link: a cylinder from the flange to the tool point.

    Relative mesh paths are made absolute, so that the text loads from anywhere.
    """
    text = Path(urdf_path).read_text()
    folder = Path(urdf_path).resolve().parent
    text = re.sub(r'filename="(?!/|package://)([^"]+)"', lambda m: f'filename="{folder / m.group(1)}"', text)
    offset = np.asarray(tool_offset, float)
    length = float(np.linalg.norm(offset))
    if length < 1e-6 or radius <= 0:
        return text
    axis = offset / length
    # rotation taking the cylinder's z axis onto the tool offset (roll-pitch-yaw)
    pitch = float(np.arctan2(np.hypot(axis[0], axis[1]), axis[2]))
    yaw = float(np.arctan2(axis[1], axis[0]))
    origin = (f'<origin xyz="{offset[0] / 2} {offset[1] / 2} {offset[2] / 2}" rpy="0 {pitch} {yaw}"/>'
              f'<geometry><cylinder radius="{radius}" length="{length}"/></geometry>')
    link = (f'<link name="{GRIPPER_LINK}"><inertial><mass value="0.1"/>'
            f'<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>'
            f'<visual>{origin}<material name="GripperGrey"><color rgba="0.3 0.3 0.3 1"/></material></visual>'
            f'<collision>{origin}</collision></link>'
            f'<joint name="{GRIPPER_LINK}_joint" type="fixed"><parent link="{flange_link}"/>'
            f'<child link="{GRIPPER_LINK}"/><origin xyz="0 0 0" rpy="0 0 0"/></joint>')
    return text.replace("</robot>", link + "</robot>")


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
        with tempfile.TemporaryDirectory(prefix="gesture_hri_urdf_") as folder:
            urdf = Path(folder) / "robot.urdf"
            urdf.write_text(urdf_with_gripper(model.urdf_path, model.spec.flange_link, model.spec.tool_offset,
                                              model.spec.tool_radius))
            self.robot = pb.loadURDF(str(urdf), useFixedBase=True, physicsClientId=self.client)
        self.joint_index, self.flange_index = self._index_joints()
        self.links = self._index_links()
        self.table = self._add_box(np.asarray(scene.table_size) / 2, scene.table_center, 0.0, (0.6, 0.45, 0.3, 1.0))
        self.bodies = {obj.name: self._add_object(obj) for obj in scene.objects}
        # name -> (shape, size) of every scene body, as SceneObject: for other collision libraries
        self.shapes = {TABLE: ("box", tuple(scene.table_size)), **{o.name: (o.shape, o.size) for o in scene.objects}}
        self.obstacles = {}  # intrusions added at run time: name -> body
        self._obstacle_serials, self._obstacle_serial = {}, 0  # name -> which putting of it (obstacle_ids)
        self.self_pairs = self._self_pairs()
        self.gripper_index = next((i for i, name in self.links.items() if name == GRIPPER_LINK), None)
        if self.gripper_index is not None:  # the fingers do not push what they may grasp (exempt, see above)
            for obj in scene.objects:
                if obj.grasp_point is not None:
                    pb.setCollisionFilterPair(self.robot, self.bodies[obj.name], self.gripper_index, -1, 0,
                                              physicsClientId=self.client)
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

    def _index_links(self) -> dict:
        """pybullet link index -> link name (-1: the base link)."""
        links = {-1: pb.getBodyInfo(self.robot, physicsClientId=self.client)[0].decode()}
        for i in range(pb.getNumJoints(self.robot, physicsClientId=self.client)):
            links[i] = pb.getJointInfo(self.robot, i, physicsClientId=self.client)[12].decode()
        return links

    def _self_pairs(self) -> list:
        """Robot link pairs checked against each other: not adjacent (joint parent/child, or both
        rigidly attached to one link), minus the robot's ``self_collision_disabled`` pairs."""
        parent = {i: pb.getJointInfo(self.robot, i, physicsClientId=self.client)[16] for i in self.links if i >= 0}
        fixed = {i for i in parent if pb.getJointInfo(self.robot, i, physicsClientId=self.client)[2] == pb.JOINT_FIXED}

        def body(i):  # the moving body a link belongs to (fixed links are merged into their parent)
            while i in fixed:
                i = parent[i]
            return i

        disabled = {frozenset(pair) for pair in self.model.spec.self_collision_disabled}
        pairs = []
        indices = sorted(self.links)
        for k, a in enumerate(indices):
            for b in indices[k + 1:]:
                ba, bb = body(a), body(b)
                adjacent = ba == bb or parent.get(ba) == bb or parent.get(bb) == ba
                if not adjacent and frozenset((self.links[a], self.links[b])) not in disabled:
                    pairs.append((a, b))
        return pairs

    def link_frames(self) -> dict:
        """Robot link name -> the Pinocchio frame of the body it moves with (the gripper: the flange)."""
        frames = {}
        for name in self.links.values():
            target = self.model.spec.flange_link if name == GRIPPER_LINK else name
            if self.model.model.existFrame(target):
                frames[name] = self.model.model.getFrameId(target)
        return frames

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

    def at_rest(self, linear: float = 1e-3, angular: float = 1e-2) -> bool:
        """Every scene object slower than ``linear`` m/s and ``angular`` rad/s (nothing falls, slides or rolls)."""
        for body in self.bodies.values():
            v, w = pb.getBaseVelocity(body, physicsClientId=self.client)
            if max(abs(c) for c in v) > linear or max(abs(c) for c in w) > angular:
                return False
        return True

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

    # -- intrusions -------------------------------------------------------------------
    def add_obstacle(self, name: str, size, position) -> None:
        """Put a static box (full extents ``size``, centre ``position``, base frame) into the scene;
        an obstacle of that name is replaced."""
        size, position = np.asarray(size, float), np.asarray(position, float)
        if not name or name == TABLE or name in self.bodies:
            raise ValueError(f"obstacle name {name!r} is empty or names a scene object")
        if size.shape != (3,) or position.shape != (3,) or not (np.all(np.isfinite(size)) and np.all(size > 0)
                                                               and np.all(np.isfinite(position))):
            raise ValueError(f"obstacle {name!r}: size {size.tolist()} must be 3 values > 0 and position "
                             f"{position.tolist()} 3 finite values")
        self.remove_obstacle(name)
        try:
            self.obstacles[name] = self._add_box(size / 2, position, 0.0, (0.9, 0.2, 0.2, 0.8))
        except pb.error as exc:  # the caller (the set_obstacle service) answers with the reason
            raise ValueError(f"obstacle {name!r}: pybullet refused it ({exc})") from None
        self.shapes[name] = ("box", tuple(size))
        self._obstacle_serial += 1
        self._obstacle_serials[name] = self._obstacle_serial

    def remove_obstacle(self, name: str) -> bool:
        """Take an intrusion out of the scene; False when there was none of that name."""
        body = self.obstacles.pop(name, None)
        if body is None:
            return False
        del self.shapes[name]
        del self._obstacle_serials[name]
        pb.removeBody(body, physicsClientId=self.client)
        return True

    # -- collision queries -------------------------------------------------------------
    def obstacle_ids(self) -> dict:
        """Name -> a number of each intrusion that changes whenever it is put (again) into the scene (pybullet
        reuses the body numbers of removed bodies): the collision guard sees a replaced obstacle as new."""
        return dict(self._obstacle_serials)

    def scene_bodies(self) -> dict:
        """Every body the robot must not hit: table, objects, intrusions (name -> body), less the grasped one."""
        bodies = self.scene_bodies_all()
        bodies.pop(self.grasped, None)
        return bodies

    def body_pose(self, name: str):
        """``(position, quaternion xyzw)`` of a scene body (table, object or intrusion)."""
        body = self.scene_bodies_all()[name]
        position, orientation = pb.getBasePositionAndOrientation(body, physicsClientId=self.client)
        return np.asarray(position), np.asarray(orientation)

    def scene_bodies_all(self) -> dict:
        return {TABLE: self.table, **self.bodies, **self.obstacles}

    def grasp_targets(self, grasp_zone: float) -> set:
        """Scene objects (not grasped) whose grasp point is within ``grasp_zone`` of the tool."""
        tool = self.model.tool_pose(self.q).translation
        return {o.name for o in self.scene.objects if o.grasp_point is not None and o.name != self.grasped
                and float(np.linalg.norm(self.grasp_point(o.name) - tool)) <= grasp_zone}

    def exempt(self, link: str, name: str, targets: set) -> bool:
        """Whether robot link ``link`` may touch scene body ``name``, ``targets`` being :meth:`grasp_targets`."""
        if name == TABLE and link == self.links[-1]:
            return True  # the base stands on the table
        return link == GRIPPER_LINK and name in targets

    def grasp_pairs(self, targets: set) -> list:
        """For each of the :meth:`grasp_targets` (their gripper pairs are exempt), the tool point against the plane through its
        grasp point across the object's up axis (grasps are top-down): a :class:`Proximity` whose stop
        distance is 0, so that the tool reaches the grasp point but does not drive on into the object."""
        tool = self.model.tool_pose(self.q).translation
        pairs = []
        for name in targets:
            up = np.asarray(pb.getMatrixFromQuaternion(self.object_pose(name)[1])).reshape(3, 3)[:, 2]
            pairs.append(Proximity(GRIPPER_LINK, tool, up, float((tool - self.grasp_point(name)) @ up), name, grasp=True))
        return pairs

    def closest_pairs(self, scene_distance: float, self_distance: float, grasp_zone: float) -> list:
        """:class:`Proximity` of each robot link and scene body, and each checked self pair, closer than
        ``scene_distance`` / ``self_distance`` (m), at the arm's current joint positions; and :meth:`grasp_pairs`."""
        targets = self.grasp_targets(grasp_zone)
        pairs = self.grasp_pairs(targets)
        for name, body in self.scene_bodies().items():
            for p in pb.getClosestPoints(self.robot, body, scene_distance, physicsClientId=self.client):
                if not self.exempt(self.links[p[3]], name, targets):
                    pairs.append(Proximity(self.links[p[3]], np.asarray(p[5]), np.asarray(p[7]), float(p[8]), name))
        for a, b in self.self_pairs:
            for p in pb.getClosestPoints(self.robot, self.robot, self_distance, linkIndexA=a, linkIndexB=b,
                                         physicsClientId=self.client):
                pairs.append(Proximity(self.links[a], np.asarray(p[5]), np.asarray(p[7]), float(p[8]),
                                       self.links[b], self.links[b], np.asarray(p[6])))
        return pairs

    def contacts(self, grasp_zone: float) -> list:
        """``(Proximity, normal force N)`` of each contact of the robot with a scene body (after the last step);
        pybullet's points that are only near (positive distance) are left out."""
        points = pb.getContactPoints(bodyA=self.robot, physicsClientId=self.client)
        if not points:
            return []
        names = {body: name for name, body in self.scene_bodies().items()}
        targets = self.grasp_targets(grasp_zone)
        out = []
        for p in points:
            name = names.get(p[2])
            if name is None or p[8] > 0 or self.exempt(self.links[p[3]], name, targets):
                continue  # the grasped object, not touching, or an exempt pair
            out.append((Proximity(self.links[p[3]], np.asarray(p[5]), np.asarray(p[7]), float(p[8]), name),
                        float(p[9])))
        return out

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
