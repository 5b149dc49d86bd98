"""The grasps the pipeline's is measured against, on the same objects: the oracle (the pipeline's
grasp rules on the true primitive, its candidates checked for clearance against the true scene as
the pipeline's are against the scan), a random antipodal pair on the observed points, and the
recovery grasp (the bounding box of the observed points, as the pipeline grips an `unknown`).
"""

import numpy as np

from pipeline.grasp_checks import ScanCheckSpec, ScanView, gripper_reach, is_clear
from pipeline.grasping import Grasp, Gripper, approach_direction, best_grasp, ranked_grasps
from pipeline.segmentation import estimate_normals
from shapes.fitting import fit_primitive
from shapes.kinds import RECOVERY_KIND
from shapes.primitives import Primitive, triangle_areas

UP = np.array([0.0, 0.0, 1.0])
NORMAL_RADIUS = 0.01  # m: the pipeline's part normals (PartSpec.normal_radius)
DEFAULT_CHECKS = ScanCheckSpec()
SURFACE_SPACING = 0.003  # m between the points the oracle's clearance check samples the scene at


def oracle_grasp(primitives: list[Primitive], target: int, centre_of_mass, gripper: Gripper,
                 spec: ScanCheckSpec = DEFAULT_CHECKS) -> Grasp | None:
    """The pipeline's grasp rules on the true primitive `primitives[target]`, through its true
    centre of mass: the best candidate whose open gripper clears the true scene (the other
    primitives and the table, `pipeline.grasp_checks.is_clear`), else the best one (None: no pair
    fits the opening)."""
    primitive = primitives[target]
    ranked = [g for g in ranked_grasps(primitive, UP, np.asarray(centre_of_mass, float), gripper)
              if g.score > 0]
    if not ranked:
        return None
    view = true_view(primitives, target, gripper_reach(primitive.dims, gripper, spec))
    return next((g for g in ranked[:spec.max_candidates] if is_clear(g, view, gripper, spec)),
                ranked[0])


def true_view(primitives: list[Primitive], target: int, reach: float) -> ScanView:
    """The scene as the oracle sees it: points SURFACE_SPACING apart over the target's true
    surface (`own`), the other primitives' and the table's within `reach` of its centre."""
    rng = np.random.default_rng(0)
    surfaces = [_surface_points(p, rng) for p in primitives]
    centre = primitives[target].translation
    steps = np.arange(-reach, reach + SURFACE_SPACING, SURFACE_SPACING)
    table = np.stack(np.meshgrid(steps + centre[0], steps + centre[1], [0.0]), -1).reshape(-1, 3)
    others = np.concatenate([table, *(s for k, s in enumerate(surfaces) if k != target)])
    near = np.linalg.norm(others - centre, axis=1) <= reach
    return ScanView(surfaces[target], others[near], centre + UP)


def _surface_points(primitive: Primitive, rng: np.random.Generator) -> np.ndarray:
    area = triangle_areas(primitive.mesh()).sum()
    return primitive.sample_surface(max(100, int(area / SURFACE_SPACING ** 2)), rng)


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
