"""The grasps the pipeline's is measured against, on the same objects: the oracle (the pipeline's
grasp rules on the true primitive), a random antipodal pair on the observed points, and the
recovery grasp (the bounding box of the observed points, as the pipeline grips an `unknown`).
"""

import numpy as np

from pipeline.grasping import Grasp, Gripper, approach_direction, best_grasp
from pipeline.reconstruction import fit_primitive
from pipeline.segmentation import estimate_normals
from shapes.kinds import RECOVERY_KIND
from shapes.primitives import Primitive

UP = np.array([0.0, 0.0, 1.0])
NORMAL_RADIUS = 0.01  # m: the pipeline's part normals (PartSpec.normal_radius)


def oracle_grasp(primitive: Primitive, centre_of_mass, gripper: Gripper) -> Grasp | None:
    """The pipeline's grasp rules on the true primitive, through its true centre of mass."""
    return best_grasp(primitive, UP, np.asarray(centre_of_mass, float), gripper)


def recovery_grasp(points: np.ndarray, gripper: Gripper) -> Grasp | None:
    """The thesis' recovery: the box of the points' moment-of-inertia frame, gripped as a box."""
    box = fit_primitive(RECOVERY_KIND, points, refine=False).primitive
    return best_grasp(box, UP, box.translation, gripper)


def random_antipodal(points: np.ndarray, viewpoint, rng: np.random.Generator, gripper: Gripper,
                     tries: int = 200) -> Grasp | None:
    """A random pair of observed points that the gripper can open to and whose estimated normals
    lie in the friction cones of the line between them (Dex-Net's antipodal sampler, without
    its ranking); a random pair in the opening range when no sampled pair is antipodal."""
    points = np.asarray(points, float)
    if len(points) < 2:
        return None
    normals = estimate_normals(points, NORMAL_RADIUS, viewpoint).vectors
    cone = np.cos(np.arctan(gripper.friction))
    in_range = None
    for _ in range(tries):
        i, j = rng.choice(len(points), 2, replace=False)
        line = points[j] - points[i]
        width = float(np.linalg.norm(line))
        if not gripper.min_width <= width <= gripper.max_width:
            continue
        pair = np.stack([points[i], points[j]])
        in_range = in_range or (pair, width)
        direction = line / width
        # Outward normals: the first faces away from the second, and the second away from it.
        if -(normals[i] @ direction) >= cone and normals[j] @ direction >= cone:
            return _grasp(pair, np.stack([normals[i], normals[j]]), width)
    if in_range is None:
        return None
    pair, width = in_range
    return _grasp(pair, np.full((2, 3), np.nan), width)


def _grasp(pair: np.ndarray, normals: np.ndarray, width: float) -> Grasp:
    return Grasp(pair, normals, width, float("nan"), approach_direction(pair, UP))
