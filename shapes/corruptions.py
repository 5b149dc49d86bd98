"""Corruption families for the robustness benchmark (as ModelNet-C and ImageNet-C do for theirs).

A family maps a rendered one-view `Sample` (world frame, floor at z = 0, z up: the frame the
voxelizer takes), a severity 1..5 and a random stream to corrupted points in that frame; its
`levels` are its severity table, in the family's `unit`. `Family.at_level` takes any level and
also says which of the corrupted points are not the object's, so that families can be chained (the
training-time randomization of `shapes.randomize` does). `scale_mode` changes the voxelizer
instead of the points (`Family.grid`).

Sensor effects (noise, dropout, density) perturb the rendered points; surfaces that a real
segmentation leaves with the object (floor rim, floor patch, tilted plane, a neighbour's fragment)
are ray-cast from the sample's own camera with the recipe's scanner, so they have the scan's
density, noise and occlusions. A family's random draws do not depend on the severity: from the
same stream, severity 5 corrupts a sample the same way as severity 1, only more (the same noise
scaled, nested sets of points removed, the same neighbour and plane).
"""

import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from shapes import CLASSES, InputError
from shapes.errors import lookup
from shapes.primitives import Primitive, sample_primitive
from shapes.rendering import Sample, aim, keep_rim
from shapes.scanner import FLOOR_ID, scan
from shapes.voxelize import VoxelSpec

if TYPE_CHECKING:
    from shapes.dataset import DatasetSpec

SEVERITIES = (1, 2, 3, 4, 5)
RIM_WIDTHS = (0.01, 0.02, 0.03, 0.04, 0.05)  # metres
PATCH_MULTIPLES = (1.2, 1.4, 1.6, 1.8, 2.0)  # patch radius over the object's horizontal reach
NEIGHBOUR_GAP = (0.0, 0.02)  # metres between the object and the neighbour, drawn uniformly
NEIGHBOUR_ID = 2  # `scan` gives mesh i the id i + 1: the object 1, the neighbour 2
REMNANT_WIDTH = 0.03  # metres of the tilted plane kept around the object
BAND_CENTRE = (0.3, 0.7)  # where a band occluder crosses the view: a quantile of the points

# Corrupted points and which of them are not the object's (floor, remnant, neighbour).
Cloud = tuple[np.ndarray, np.ndarray]


@dataclass(frozen=True)
class Family:
    """A corruption family: `corrupt(sample, level, rng, spec)` gives the corrupted Cloud."""

    name: str
    unit: str
    levels: tuple[float, ...]
    corrupt: Callable[[Sample, float, np.random.Generator, "DatasetSpec"], Cloud]
    grid: Callable[[VoxelSpec, float], VoxelSpec] = lambda voxel, level: voxel

    def level(self, severity: int) -> float:
        if severity not in SEVERITIES:
            raise InputError(f"severity must be one of {SEVERITIES}, got {severity!r}")
        return self.levels[severity - 1]

    def __call__(self, sample: Sample, severity: int, rng: np.random.Generator,
                 spec: "DatasetSpec") -> np.ndarray:
        """The points of `sample` corrupted at `severity` (the recipe `spec` rendered it)."""
        return self.at_level(sample, self.level(severity), rng, spec)[0]

    def at_level(self, sample: Sample, level: float, rng: np.random.Generator,
                 spec: "DatasetSpec") -> Cloud:
        """The points of `sample` corrupted at `level` (in `unit`), and which are not the
        object's."""
        if len(sample.cameras) != 1:
            raise InputError(f"corruptions need one-view samples, got {len(sample.cameras)} views")
        return self.corrupt(sample, level, rng, spec)

    def voxel(self, base: VoxelSpec, severity: int) -> VoxelSpec:
        """The voxelizer settings for `severity`, given the classifier's own."""
        return self.grid(base, self.level(severity))


def stream(seed: int, family: str, index: int) -> np.random.Generator:
    """The random stream of `family` on sample `index` (the same for every severity)."""
    return np.random.default_rng([seed, zlib.crc32(family.encode()), index])


def get_family(name: str) -> Family:
    return lookup(FAMILIES, name, "corruption family")


def _object_points(sample: Sample) -> np.ndarray:
    return sample.points[~sample.on_floor].astype(np.float64)


def _reach(primitive: Primitive) -> float:
    """The largest horizontal distance of the object's mesh from its vertical axis."""
    vertices, _ = primitive.mesh()
    return float(np.linalg.norm(vertices[:, :2] - primitive.translation[:2], axis=1).max())


def _subset(sample: Sample, index: np.ndarray) -> Cloud:
    return sample.points[index], sample.on_floor[index]


def _plus(sample: Sample, background: np.ndarray) -> Cloud:
    """The sample's points and `background` points after them."""
    return (np.concatenate([sample.points, background]),
            np.concatenate([sample.on_floor, np.ones(len(background), bool)]))


def _moved(sample: Sample, points: np.ndarray) -> Cloud:
    return points, sample.on_floor


def _rescan(sample: Sample, spec: "DatasetSpec", rng, margin: float, extra=(), floor=None):
    """The sample's scene (its object, `extra` meshes, the floor or `floor`) ray-cast again from its
    camera, with the ray pitch of the original view."""
    vertices, triangles = sample.primitive.mesh()
    target, radius = aim(vertices)
    return scan([(vertices, triangles), *extra], sample.cameras[0], target, radius, rng,
                spec.scanner, margin=margin, floor=floor)


def _image(points: np.ndarray, sample: Sample) -> np.ndarray:
    """The points' positions in the camera's image (tangents of the angles off its axis)."""
    camera = sample.cameras[0]
    forward = aim(sample.primitive.mesh()[0])[0] - camera
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-6:  # looking straight down
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    relative = points - camera
    across = relative @ np.stack([right, np.cross(right, forward)]).T
    return across / (relative @ forward)[:, None]


def rim(sample, width, rng, spec):
    """The floor within `width` of the object's points, in place of the sample's own rim."""
    view = _rescan(sample, spec, rng, margin=max(RIM_WIDTHS))
    return _with_band(sample, view.points[view.mesh_ids == FLOOR_ID], width)


def _with_band(sample, surface, width):
    """The sample's object points and those of `surface` within `width` of them."""
    objects = _object_points(sample)
    points = np.concatenate([objects, surface])
    return keep_rim(points, np.arange(len(points)) >= len(objects), width)


def floor_patch(sample, multiple, rng, spec):
    """A disc of floor centred under the object, `multiple` times its horizontal reach in radius;
    the part under and behind the object is hidden from the camera, as in a real scan."""
    reach = _reach(sample.primitive)
    view = _rescan(sample, spec, rng, margin=(max(PATCH_MULTIPLES) - 1) * reach)
    floor = view.points[view.mesh_ids == FLOOR_ID]
    inside = np.linalg.norm(floor[:, :2] - sample.primitive.translation[:2], axis=1)
    return _plus(sample, floor[inside <= multiple * reach])


def tilted_remnant(sample, degrees, rng, spec):
    """A REMNANT_WIDTH band around the object of a plane tilted by `degrees` about a random
    horizontal axis through the base's centre: background left by a bad plane removal (the rim
    family's band, on a plane that is not the floor)."""
    azimuth = rng.uniform(0, 2 * math.pi)
    axis = np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    half = 1.5 * _reach(sample.primitive) + 2 * REMNANT_WIDTH
    corners = np.array([[-half, -half, 0], [half, -half, 0], [half, half, 0], [-half, half, 0]])
    base = np.r_[sample.primitive.translation[:2], 0.0]
    plane = (corners @ _rotation(axis, math.radians(degrees)).T + base).astype(np.float32)
    view = _rescan(sample, spec, rng, margin=REMNANT_WIDTH,
                   floor=(plane, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)))
    return _with_band(sample, view.points[view.mesh_ids == FLOOR_ID], REMNANT_WIDTH)


def density(sample, count, rng, spec):
    """At most `count` of the points, drawn at random."""
    return _subset(sample, rng.permutation(len(sample.points))[:int(count)])


def noise(sample, multiple, rng, spec):
    """Depth noise `multiple` times the scanner's: the missing variance added along each point's
    camera ray, with the scanner's model (sigma grows with the square of the depth)."""
    camera = sample.cameras[0]
    target = aim(sample.primitive.mesh()[0])[0]
    forward = (target - camera) / np.linalg.norm(target - camera)
    rays = sample.points - camera
    distance = np.linalg.norm(rays, axis=1)
    rays /= distance[:, None]
    cos_axis = rays @ forward
    scanner = spec.scanner
    sigma = scanner.noise_base + scanner.noise_quadratic * (distance * cos_axis - 0.4) ** 2
    already = 1.0 if scanner.noise else 0.0
    extra = rng.normal(0.0, 1.0, len(rays)) * sigma * math.sqrt(multiple**2 - already) / cos_axis
    return _moved(sample, sample.points + rays * extra[:, None])


def dropout(sample, fraction, rng, spec):
    """`fraction` of the points removed at random (on top of the scanner's own dropout)."""
    order = rng.permutation(len(sample.points))
    return _subset(sample, np.sort(order[round(fraction * len(order)):]))


def _ordered_across(sample: Sample, angle: float) -> np.ndarray:
    """The indices of the sample's points in order along the direction `angle` of the camera's
    image."""
    across = _image(sample.points.astype(np.float64), sample) @ [math.cos(angle), math.sin(angle)]
    return np.argsort(across, kind="stable")


def occlusion(sample, fraction, rng, spec):
    """`fraction` of the points cut off by a straight edge in a random direction across the
    camera's image, as a foreground object's silhouette would hide them."""
    order = _ordered_across(sample, rng.uniform(0, 2 * math.pi))
    return _subset(sample, np.sort(order[:len(order) - round(fraction * len(order))]))


def band_occlusion(sample, fraction, rng, spec):
    """`fraction` of the points cut out by a straight band across the camera's image through the
    object, as a narrow foreground object (a bottle, a pole) in front of it hides the middle of
    the view and leaves it seen on both sides. The band is centred on a quantile in BAND_CENTRE of
    the points along a random direction, so up to half the points cut it never reaches an edge."""
    order = _ordered_across(sample, rng.uniform(0, math.pi))
    centre = rng.uniform(*BAND_CENTRE)
    cut = round(fraction * len(order))
    start = min(max(round(centre * len(order) - cut / 2), 0), len(order) - cut)
    return _subset(sample, np.sort(np.r_[order[:start], order[start + cut:]]))


def neighbour_fragment(sample, fraction, rng, spec):
    """The part of a random neighbouring primitive nearest the object, as many points as
    `fraction` of the object's: the neighbour stands beside the object (to the camera's left or
    right), NEIGHBOUR_GAP apart, and is scanned with it."""
    objects = _object_points(sample)
    neighbour = _beside(sample, rng, spec)
    view = _rescan(sample, spec, rng, margin=0.0, extra=[neighbour.mesh()])
    fragment = view.points[view.mesh_ids == NEIGHBOUR_ID]
    distance = cKDTree(objects).query(fragment)[0]
    nearest = np.argsort(distance, kind="stable")[:round(fraction * len(objects))]
    return _plus(sample, fragment[nearest])


def _beside(sample, rng, spec) -> Primitive:
    """A random primitive of the recipe on the floor beside the sample's object, its surface a
    random gap in NEIGHBOUR_GAP from the object's."""
    kind = CLASSES[rng.integers(len(CLASSES))]
    neighbour = sample_primitive(kind, rng, spec.primitives)
    gap = rng.uniform(*NEIGHBOUR_GAP)
    forward = sample.primitive.translation - sample.cameras[0]
    side = math.atan2(forward[1], forward[0]) + rng.choice([-1, 1]) * math.pi / 2
    side += rng.uniform(-math.pi / 4, math.pi / 4)
    direction = np.array([math.cos(side), math.sin(side), 0.0])
    # The neighbour's axis moved onto the object's, then `offset` along `direction`.
    shift = (sample.primitive.translation - neighbour.translation) * [1, 1, 0]
    surface = cKDTree(sample.primitive.sample_surface(2000, rng))
    theirs = neighbour.sample_surface(2000, rng) + shift
    # Apart by their reaches, then moved closer by the excess: a step closes the surfaces' gap by
    # at most its length, so the gap never falls below `gap`.
    offset = _reach(sample.primitive) + _reach(neighbour) + gap
    for _ in range(4):
        offset -= surface.query(theirs + offset * direction)[0].min() - gap
    return replace(neighbour, translation=neighbour.translation + shift + offset * direction)


def unchanged(sample, level, rng, spec):
    """The points as they are (for families that change the voxelizer instead)."""
    return sample.points, sample.on_floor


def up_error(sample, degrees, rng, spec):
    """The points rotated by `degrees` about a random horizontal axis through their centroid, as a
    wrong estimate of "up" would leave them."""
    azimuth = rng.uniform(0, 2 * math.pi)
    rotation = _rotation(np.array([math.cos(azimuth), math.sin(azimuth), 0.0]),
                         math.radians(degrees))
    centre = sample.points.mean(axis=0)
    return _moved(sample, (sample.points - centre) @ rotation.T + centre)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues' rotation matrix about the unit `axis`."""
    cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * cross + (1 - math.cos(angle)) * cross @ cross


def magnify(voxel: VoxelSpec, side: float) -> VoxelSpec:
    """The fixed scale ("magnify") with a grid `side` metres across, whatever the object's size."""
    return replace(voxel, scale="magnify", magnification=voxel.size / side)


FAMILIES = {family.name: family for family in (
    Family("rim", "width (m)", RIM_WIDTHS, rim),
    Family("floor_patch", "radius / object reach", PATCH_MULTIPLES, floor_patch),
    Family("tilted_remnant", "tilt (deg)", (5.0, 10.0, 15.0, 20.0, 25.0), tilted_remnant),
    Family("density", "points at most", (1000, 600, 400, 250, 150), density),
    Family("noise", "x scanner noise", (1.6, 2.2, 2.8, 3.4, 4.0), noise),
    Family("dropout", "fraction dropped", (0.12, 0.24, 0.36, 0.48, 0.6), dropout),
    Family("occlusion", "fraction cut", (0.1, 0.2, 0.3, 0.4, 0.5), occlusion),
    Family("band_occlusion", "fraction cut", (0.1, 0.2, 0.3, 0.4, 0.5), band_occlusion),
    Family("neighbour_fragment", "points / object's", (0.1, 0.2, 0.3, 0.4, 0.5),
           neighbour_fragment),
    Family("up_error", "tilt (deg)", (4.0, 8.0, 12.0, 16.0, 20.0), up_error),
    Family("scale_mode", "magnify: grid side (m)", (0.4, 0.5, 0.6, 0.8, 1.0),
           unchanged, magnify),
)}
