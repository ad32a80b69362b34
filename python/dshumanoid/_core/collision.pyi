# Self-collision with FCL (bindings/bind_collision.cpp, cpp/include/dshumanoid/collision/).
# Calling convention as the kinematics: (cmodel, cdata, model, data); queries read the body
# placements of the last forward_kinematics(model, data, q). Units: metres.
import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .model import RobotData, RobotModel

def read_stl(path: str | os.PathLike[str], scale: ArrayLike = ...) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
    """Binary or ASCII STL -> (vertices (n, 3) [scaled], faces (m, 3)); ValueError naming the file."""
def convex_hull(points: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int32]]:
    """Hull of points (n, 3) -> (vertices (k, 3), faces (m, 3) counter-clockwise from outside)."""

class PairDistance:
    body_a: str
    """First body of the pair (name)."""
    body_b: str
    """Second body of the pair (name), after body_a in the tree order."""
    pair: int
    distance: float
    """[m]; < 0 in collision (minus the penetration depth), 0 when touching"""
    point_a: NDArray[np.float64]
    """(3,) world witness point on body_a [m]"""
    point_b: NDArray[np.float64]
    """(3,) world witness point on body_b [m]"""

class CollisionData:
    placements_valid: bool
    """True once update_placements (or a query) has set the placements from a RobotData."""
    last_hit: int
    """object pair tried first by in_collision (warm start); 0 resets it"""
    @property
    def shape_placements(self) -> NDArray[np.float64]:
        """(nobjects, 4, 4) world_T_shape of every collision object [m]"""

class CollisionModel:
    @staticmethod
    def from_robot(model: RobotModel, *, shape: str = "convex_hull", samples: int = 2000, seed: int = 0,
                   margin: float = 0.05, often_fraction: float = 0.5, hull_tolerance: float = 0.0,
                   gjk_tolerance: float = 1e-11, cache_dir: str | os.PathLike[str] | None = None) -> CollisionModel: ...
    robot_name: str
    """Name of the RobotModel it was built from."""
    body_names: list[str]
    @property
    def num_pairs(self) -> int:
        """Number of checked body pairs (len(pairs))."""
    @property
    def num_objects(self) -> int:
        """Number of collision objects (len(objects))."""
    @property
    def pairs(self) -> list[tuple[str, str]]: ...
    @property
    def excluded(self) -> list[tuple[str, str, str, float]]:
        """(body_a, body_b, reason in {'adjacent', 'neutral', 'often', 'never'}, value)"""
    @property
    def objects(self) -> list[dict[str, Any]]: ...
    def geometry(self, body: str) -> list[dict[str, Any]]:
        """Objects of a body: type, origin (4, 4) body_T_shape, vertices (n, 3) / faces (m, 3) in the body
        frame for 'convex', size for 'box', radius/length for 'capsule'/'cylinder', ..."""
    def body_id(self, name: str) -> int:
        """Body index by name; ValueError naming the body and listing the bodies with geometry."""
    cache_file: str
    """File the pair filter was read from or written to ("" if none: no cache_dir)."""
    cache_hit: bool
    """True when the pair filter came from cache_file."""
    build_seconds: float
    """Time spent building (geometry + pair filter) [s]."""
    @property
    def hash(self) -> str:
        """Key of the cache, 16 hex digits: hash of the URDF content, joints, geometry and settings."""
    def create_data(self) -> CollisionData: ...

def update_placements(cmodel: CollisionModel, cdata: CollisionData, model: RobotModel, data: RobotData) -> None: ...
def in_collision(cmodel: CollisionModel, cdata: CollisionData, model: RobotModel, data: RobotData) -> bool: ...
def collision_pairs(cmodel: CollisionModel, cdata: CollisionData, model: RobotModel,
                    data: RobotData) -> list[tuple[str, str]]: ...
def min_distance(cmodel: CollisionModel, cdata: CollisionData, model: RobotModel, data: RobotData,
                 n: int = 1, max_distance: float = ...) -> list[PairDistance]:
    """The n closest checked body pairs (n <= 0: all) nearer than max_distance [m] (default: any), ascending
    by distance; pairs whose bounding spheres are max_distance apart are not computed."""
def time_self_collision(cmodel: CollisionModel, model: RobotModel, configurations: ArrayLike, repeats: int = 20,
                        n: int = 1) -> dict[str, Any]:
    """Per configuration: fk_us, in_collision_us, min_distance_us, fcl_in_collision_us; colliding, fcl_colliding,
    distance."""
