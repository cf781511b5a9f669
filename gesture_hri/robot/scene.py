"""The breakfast scene as simple shapes, in the robot base frame (table top at z = 0).

The arm stands on the table at the origin; the objects lie in front of it (+x). Each
object has a grasp point (object frame) where a top-down grasp holds it.
"""
from dataclasses import dataclass, field


@dataclass(frozen=True)
class SceneObject:
    """A box (``size`` = full x, y, z extents) or an upright cylinder (``size`` = radius, height)."""

    name: str
    shape: str
    size: tuple
    position: tuple
    mass: float
    rgba: tuple
    grasp_point: tuple | None = None

    def __post_init__(self):
        expected = {"box": 3, "cylinder": 2}
        if self.shape not in expected:
            raise ValueError(f"scene object {self.name!r}: shape must be 'box' or 'cylinder', got {self.shape!r}")
        if len(self.size) != expected[self.shape] or min(self.size) <= 0:
            raise ValueError(f"scene object {self.name!r}: size {self.size} needs {expected[self.shape]} positive values")

    @property
    def height(self) -> float:
        return self.size[2] if self.shape == "box" else self.size[1]


@dataclass(frozen=True)
class Scene:
    """A static table plus movable objects."""

    table_size: tuple
    table_center: tuple
    objects: tuple = field(default=())

    def object(self, name: str) -> SceneObject:
        for obj in self.objects:
            if obj.name == name:
                return obj
        raise KeyError(f"no object {name!r} in the scene; objects: {[o.name for o in self.objects]}")


BREAKFAST = Scene(
    table_size=(1.2, 1.4, 0.04),
    table_center=(0.4, 0.0, -0.02),
    objects=(
        SceneObject("cereal_box", "box", (0.06, 0.16, 0.22), (0.55, -0.25, 0.11), 0.3,
                    (0.9, 0.6, 0.1, 1.0), grasp_point=(0.0, 0.0, 0.10)),
        SceneObject("yogurt_bottle", "cylinder", (0.03, 0.14), (0.42, 0.32, 0.07), 0.2,
                    (0.95, 0.95, 0.9, 1.0), grasp_point=(0.0, 0.0, 0.06)),
        SceneObject("bowl", "cylinder", (0.08, 0.06), (0.6, 0.12, 0.03), 0.4, (0.2, 0.4, 0.9, 1.0)),
    ),
)
