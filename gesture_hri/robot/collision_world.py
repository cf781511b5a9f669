"""Closest points between the arm and the scene with hpp-fcl (Pinocchio's collision library).

:class:`FclWorld` answers the same queries as :meth:`BreakfastSim.closest_pairs` (and forwards
the contact forces and link frames to the simulation). It is the measured alternative: the
servo uses pybullet's ``getClosestPoints``, which costs less here (bench/robot.py, "collision
checks": pybullet skips far pairs in its broad phase, Pinocchio's ``computeDistances`` runs GJK
on every pair) and is the geometry of the contact forces; the tests cross-check pybullet's
distances and the distance rows with this one. The robot links are the URDF's collision meshes
as convex hulls plus the gripper cylinder, placed by Pinocchio's forward kinematics; the scene
bodies are mirrored from the simulation (shapes, and poses at each check); the link pairs checked
against each other, the exemptions and the grasp pairs are the simulation's.
"""
import numpy as np
import pinocchio as pin

try:  # Pinocchio 3 ships hpp-fcl as ``coal`` or ``hppfcl`` depending on the build
    import hppfcl as fcl
except ImportError:  # pragma: no cover - depends on the wheel
    import coal as fcl

from gesture_hri.robot.collision import Proximity
from gesture_hri.robot.model import example_robot_data_dir
from gesture_hri.robot.simulation import GRIPPER_LINK


def _shape(kind: str, size):
    if kind == "box":
        return fcl.Box(*[float(v) for v in size])
    radius, height = size
    return fcl.Cylinder(float(radius), float(height))


def _convex_hull(mesh):
    """The convex hull of a mesh (qhull). ``buildConvexRepresentation`` alone keeps every vertex, and
    GJK's hill-climbing support search then stops at inner vertices (distances off by centimetres)."""
    mesh.buildConvexRepresentation(False)
    points = fcl.StdVec_Vec3s()
    for point in np.asarray(mesh.convex.points()):
        points.append(point)
    return fcl.Convex.convexHull(points, False, "Qt")


def _z_onto(axis) -> np.ndarray:
    """A rotation taking the z axis onto the unit vector ``axis``."""
    z = np.array([0.0, 0.0, 1.0])
    v, c = np.cross(z, axis), float(z @ axis)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    k = pin.skew(v)
    return np.eye(3) + k + k @ k / (1.0 + c)


class FclWorld:
    """Distance queries of one :class:`BreakfastSim` with hpp-fcl (see the module docstring)."""

    def __init__(self, model, sim):
        self.model, self.sim = model, sim
        self.data = model.model.createData()
        self._build()

    def _build(self) -> None:
        """Geometry of the links, the gripper and the scene bodies, and the pairs to compute."""
        model, sim = self.model, self.sim
        folders = [str(model.urdf_path.parent)]
        try:
            folders.append(str(example_robot_data_dir().parent.parent))
        except FileNotFoundError:
            pass
        geom = pin.buildGeomFromUrdf(model.model, str(model.urdf_path), pin.GeometryType.COLLISION,
                                     package_dirs=folders)
        links = {}  # link name -> geometry index
        for index, obj in enumerate(geom.geometryObjects):
            if isinstance(obj.geometry, fcl.BVHModelBase):
                obj.geometry = _convex_hull(obj.geometry)
            links[model.model.frames[obj.parentFrame].name] = index
        spec = model.spec
        offset = np.asarray(spec.tool_offset, float)
        if sim.gripper_index is not None:
            flange = model.model.getFrameId(spec.flange_link)
            frame = model.model.frames[flange]
            placement = frame.placement * pin.SE3(_z_onto(offset / np.linalg.norm(offset)), offset / 2)
            links[GRIPPER_LINK] = geom.addGeometryObject(pin.GeometryObject(
                GRIPPER_LINK, frame.parentJoint, flange, placement,
                fcl.Cylinder(spec.tool_radius, float(np.linalg.norm(offset)))))
        self.shapes = dict(sim.shapes)
        bodies = {name: geom.addGeometryObject(pin.GeometryObject(name, 0, 0, pin.SE3.Identity(), _shape(*shape)))
                  for name, shape in self.shapes.items()}
        self.pairs = []  # (link, other: scene body or link, is_self)
        for name, body in bodies.items():
            for link, index in links.items():
                if not sim.exempt(link, name, set()):  # the base stands on the table
                    geom.addCollisionPair(pin.CollisionPair(index, body))
                    self.pairs.append((link, name, False))
        for a, b in sim.self_pairs:
            if sim.links[a] in links and sim.links[b] in links:
                geom.addCollisionPair(pin.CollisionPair(links[sim.links[a]], links[sim.links[b]]))
                self.pairs.append((sim.links[a], sim.links[b], True))
        self.geom, self.bodies = geom, bodies
        self.gdata = pin.GeometryData(geom)

    def obstacle_ids(self) -> dict:
        return self.sim.obstacle_ids()

    def link_frames(self) -> dict:
        return self.sim.link_frames()

    def contacts(self, grasp_zone: float) -> list:
        return self.sim.contacts(grasp_zone)

    def closest_pairs(self, scene_distance: float, self_distance: float, grasp_zone: float) -> list:
        """As :meth:`BreakfastSim.closest_pairs`, at the simulation's current joint positions."""
        if self.sim.shapes != self.shapes:  # an intrusion came or went
            self._build()
        present = self.sim.scene_bodies()
        for name, index in self.bodies.items():
            if name in present:
                position, quaternion = self.sim.body_pose(name)
                self.geom.geometryObjects[index].placement = pin.SE3(pin.Quaternion(
                    quaternion[3], *quaternion[:3]).toRotationMatrix(), position)
        targets = self.sim.grasp_targets(grasp_zone)
        for k, (link, other, is_self) in enumerate(self.pairs):
            active = is_self or (other in present and not self.sim.exempt(link, other, targets))
            if active:
                self.gdata.activateCollisionPair(k)
            else:
                self.gdata.deactivateCollisionPair(k)
        pin.computeDistances(self.model.model, self.data, self.geom, self.gdata, self.sim.q)
        out = self.sim.grasp_pairs(targets)
        for k, (link, other, is_self) in enumerate(self.pairs):
            if not self.gdata.activeCollisionPairs[k]:
                continue
            result = self.gdata.distanceResults[k]
            if result.min_distance > (self_distance if is_self else scene_distance):
                continue
            normal = -np.asarray(result.normal)  # hpp-fcl's points from the link to the other body
            point = np.asarray(result.getNearestPoint1())
            if is_self:
                out.append(Proximity(link, point, normal, float(result.min_distance), other, other,
                                     np.asarray(result.getNearestPoint2())))
            else:
                out.append(Proximity(link, point, normal, float(result.min_distance), other))
        return out
