"""Scene segmentation building blocks on Open3D's KD-tree and NumPy (PCL's are not in Open3D).

Normals with their surface variation (PCL's curvature), Difference of Normals, Euclidean cluster
extraction and region growing with PCL's semantics, the thesis' background test (a cluster whose
normals are mostly aligned is the support surface), and the split of touching objects at concave
creases (after Stein et al.'s LCCP, 2014), and the joins of an object's pieces that an object in
front of it cut apart or that the sensor lost the rim between; the points no surface gave (a
time-of-flight camera's mixed pixels) set apart first.
"""

import heapq
from dataclasses import dataclass, field

import numpy as np

from pipeline import checks
from pipeline.io import voxel_centroids
from shapes import InputError

NO_SUPPORT = ("cutout", "refuse")
FRAMES = ("auto", "camera", "z_up")
# A depth camera sees nothing farther than this from its optical axis (Kinect: 35 degrees at the
# image's corners, the widest time-of-flight modes 60): points beyond it are in another frame.
SENSOR_HALF_FOV_DEG = 75.0
SENSOR_MIN_RANGE = 0.05  # m: no depth camera measures nearer (Kinect: 0.5, the nearest 0.07)
SENSOR_DISTANCE = 1.0  # m: where a cloud with no sensor position is taken to be seen from


@dataclass(frozen=True)
class Normals:
    """Unit normals oriented toward a view point, and the surface variation
    lambda_min / (lambda_0 + lambda_1 + lambda_2) of each point's neighbourhood (0: flat)."""

    vectors: np.ndarray
    curvature: np.ndarray

    def subset(self, index) -> "Normals":
        return Normals(self.vectors[index], self.curvature[index])


def estimate_normals(points: np.ndarray, radius: float, viewpoint=(0.0, 0.0, 0.0),
                     max_neighbours: int | None = None) -> Normals:
    """Normals from the covariance of the neighbours within `radius`, as PCL's radius search;
    `max_neighbours` caps them to the nearest ones (faster, but a smaller scale in dense parts).

    A point with fewer than 3 neighbours has a zero normal and curvature 0.
    """
    import open3d as o3d

    if not radius > 0:
        raise InputError(f"normal radius must be > 0, got {radius}")
    points = np.asarray(points, float)
    # Centred: Open3D sums the raw coordinates' squares, so 10 km from the origin (a georeferenced
    # scan) a normal is already a third of a degree off, and 100 km away noise.
    centred = points - points.mean(axis=0) if len(points) else points
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centred))
    search = (o3d.geometry.KDTreeSearchParamRadius(radius) if max_neighbours is None
              else o3d.geometry.KDTreeSearchParamHybrid(radius, max_neighbours))
    cloud.estimate_covariances(search)
    covariances = np.asarray(cloud.covariances)
    # Open3D gives a point with fewer than 3 neighbours the identity, which no neighbourhood of a
    # radius under 1 m has (its variances are at most radius^2).
    alone = np.all(covariances == np.eye(3), axis=(1, 2))
    values, vectors = np.linalg.eigh(covariances)  # ascending eigenvalues
    normals = vectors[:, :, 0]
    total = values.sum(axis=1)
    degenerate = (total <= 0) | alone
    curvature = np.divide(values[:, 0], total, out=np.zeros(len(total)), where=~degenerate)
    normals[degenerate] = 0
    return Normals(_toward(normals, points, viewpoint), np.clip(curvature, 0, 1 / 3))


def _toward(normals: np.ndarray, points: np.ndarray, viewpoint) -> np.ndarray:
    """Each point's normal turned to face the viewpoint."""
    away = np.sum(normals * (np.asarray(viewpoint, float) - points), axis=1) < 0
    return normals * np.where(away, -1.0, 1.0)[:, None]


def coarse_normals(points: np.ndarray, radius: float, viewpoint=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Unit normals at a large `radius` (DoN's large scale), oriented toward the viewpoint: each
    point gets the normal of its cell's centroid among the centroids of a grid of radius / 5
    cells, all within `radius` counted (about 80 on a surface). On a Kinect scene at 4 cm they lie
    closer to the normals of every point within 4 cm than the 200 nearest points' do (99th
    percentile 4 against 8 degrees), at a fifth of the time."""
    points = np.asarray(points, float)
    centroids, cell = voxel_centroids(points, radius / 5)
    return _toward(estimate_normals(centroids, radius, viewpoint).vectors[cell], points, viewpoint)


def difference_of_normals(points: np.ndarray, small: float, large: float,
                          viewpoint=(0.0, 0.0, 0.0)) -> np.ndarray:
    """DoN = (n(small radius) - n(large radius)) / 2 per point (Ioannou et al. 2012), the large
    scale's normals by `coarse_normals`; its norm lies in [0, 1]: 0 where the surface looks the
    same at both scales."""
    if not 0 < small < large:
        raise InputError(f"DoN radii must satisfy 0 < small < large, got {small}, {large}")
    return (estimate_normals(points, small, viewpoint).vectors
            - coarse_normals(points, large, viewpoint)) / 2


def euclidean_clusters(points: np.ndarray, tolerance: float, min_size: int = 1,
                       max_size: int | None = None) -> list[np.ndarray]:
    """PCL's Euclidean cluster extraction: points chained by neighbours closer than `tolerance`;
    clusters smaller than min_size or larger than max_size are dropped. Largest first."""
    import open3d as o3d

    if not tolerance > 0:
        raise InputError(f"cluster tolerance must be > 0, got {tolerance}")
    if len(points) == 0:
        return []
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.asarray(points, float)))
    # DBSCAN with one point per core is exactly single-linkage at distance eps.
    labels = np.asarray(cloud.cluster_dbscan(eps=tolerance, min_points=1))
    order = np.argsort(labels, kind="stable")
    bounds = np.flatnonzero(np.diff(labels[order])) + 1
    clusters = [c for c in np.split(order, bounds)
                if len(c) >= min_size and (max_size is None or len(c) <= max_size)]
    return sorted(clusters, key=len, reverse=True)


def aligned_fraction(normals: np.ndarray, tolerance_deg: float = 15.0) -> tuple[float, np.ndarray]:
    """The fraction of `normals` within `tolerance_deg` of their dominant direction, and that
    direction (the principal axis of the normals, signed like their mean)."""
    normals = normals[np.linalg.norm(normals, axis=1) > 0]
    if len(normals) == 0:
        return 0.0, np.zeros(3)
    _, vectors = np.linalg.eigh(normals.T @ normals)
    dominant = vectors[:, -1]
    if dominant @ normals.sum(axis=0) < 0:
        dominant = -dominant
    aligned = normals @ dominant >= np.cos(np.radians(tolerance_deg))
    return float(aligned.mean()), dominant


def is_background(normals: np.ndarray, threshold: float = 0.8,
                  tolerance_deg: float = 15.0) -> bool:
    """The thesis' test: a cluster is the support surface when >= threshold of its normals align."""
    return aligned_fraction(normals, tolerance_deg)[0] >= threshold


def region_growing(points: np.ndarray, normals: Normals, neighbours: int = 30,
                   smoothness_deg: float = 3.0, curvature: float = 1.0, min_size: int = 1,
                   max_size: int | None = None) -> list[np.ndarray]:
    """PCL's RegionGrowing: regions grow from seeds taken by ascending curvature.

    A neighbour (one of the `neighbours` nearest) joins the region when its normal is within
    `smoothness_deg` of the current point's (either sign); it goes on growing the region (becomes
    a seed) when its curvature is below `curvature`. Regions outside [min_size, max_size] are
    dropped, their points left unsegmented. Largest first.
    """
    from scipy.spatial import cKDTree

    count = len(points)
    if count == 0:
        return []
    if neighbours < 1 or not smoothness_deg > 0:
        raise InputError("region growing needs neighbours >= 1 and smoothness_deg > 0")
    k = min(neighbours + 1, count)
    nearest = cKDTree(points).query(points, k=k)[1][:, 1:].reshape(count, k - 1)
    cosine = np.cos(np.radians(smoothness_deg))
    label = np.full(count, -1)
    regions = []
    for seed in np.argsort(normals.curvature, kind="stable"):
        if label[seed] >= 0:
            continue
        label[seed] = len(regions)
        members, queue = [seed], [seed]
        while queue:
            current = queue.pop()
            candidates = nearest[current]
            candidates = candidates[label[candidates] < 0]
            smooth = np.abs(normals.vectors[candidates] @ normals.vectors[current]) >= cosine
            joined = candidates[smooth]
            label[joined] = len(regions)
            members.extend(joined.tolist())
            queue.extend(joined[normals.curvature[joined] < curvature].tolist())
        regions.append(np.array(members))
    kept = [r for r in regions if len(r) >= min_size and (max_size is None or len(r) <= max_size)]
    return sorted(kept, key=len, reverse=True)


@dataclass(frozen=True)
class SceneSpec:
    """Scene segmentation parameters (metres; defaults for Kinect tabletop scenes at 0.6-2 m).

    normal_radius, don_radius: the two DoN scales (PCL's r_s, r_l). don_max: points whose DoN is
    at most this are "smooth" (creases, such as where an object meets the table, are not).
    tolerance: Euclidean clustering distance. min_background: smallest support surface.
    aligned, aligned_deg: the thesis' background test. margin: objects start this far above the
    support plane. min_height: a cluster or piece whose top is lower than this above the plane is
    a remnant of the support surface, not an object. min_object, max_object: cluster sizes kept
    (points; min_object a few square centimetres of the smallest object seen, the grid's cells, so
    that min_height, not the count, rules out small slivers). split: cut each cluster at its
    concave creases (`split_concave`: touching and stacked objects) with the smooth patches'
    smoothness_deg and curvature, and concave_deg, its tolerance; pieces smaller than min_piece
    (points) stay with their neighbour (a face that a crease cut off an object is no object)
    unless a concave crease is all their border (a small object against a large one).
    occluded_gap, hidden: pieces of separate clusters closer than occluded_gap whose gap is, for at
    least the fraction `hidden` of it, behind a third object seen from the sensor are one object
    cut apart by that occluder (`join_occluded`). convex_gap, convex: objects farther apart than
    tolerance and closer than convex_gap whose nearest point pairs meet convexly, for at least the
    fraction `convex` of them, are one object whose rim the sensor lost (`join_convex`; 0: never).
    min_density: a point with fewer others within normal_radius than this fraction of the
    cloud's median count is a sensor artefact, no surface (0: none is); relative, so that a
    sparser scan keeps its surfaces.
    frame: the cloud's frame (`cloud_frame`): "camera", a depth camera's optical frame, "up" at
    camera_pitch_deg (`camera_up`); "z_up", a world frame with z up (ROS's REP 103), the sensor
    where the cloud says or, where it says nothing, where its surfaces face (`facing_position`);
    "auto", the camera's where a camera at the viewpoint can have seen the points, z_up's where
    not. no_support: what a cloud with no support surface is: "cutout", a single object cut out
    of its scene, its objects clustered from all its points with "up" from its frame, or
    "refuse"; support_side: with "cutout", a plane that carries no object and is narrower than
    this is a face of such an object, not an empty table.
    """

    normal_radius: float = 0.01
    don_radius: float = 0.04
    don_max: float = 0.1
    tolerance: float = 0.01
    min_background: int = 100
    aligned: float = 0.8
    aligned_deg: float = 15.0
    margin: float = 0.01
    min_height: float = 0.02
    min_object: int = 50
    max_object: int | None = None
    split: bool = True
    min_piece: int = 200
    split_smoothness_deg: float = 10.0
    split_curvature: float = 0.05
    concave_deg: float = 10.0
    occluded_gap: float = 0.15
    hidden: float = 0.75
    convex_gap: float = 0.04
    convex: float = 0.6
    min_density: float = 0.33
    frame: str = "auto"
    no_support: str = "cutout"
    camera_pitch_deg: float = 45.0
    support_side: float = 0.3

    def __post_init__(self):
        for name in ("normal_radius", "don_radius", "tolerance", "split_curvature",
                     "occluded_gap", "support_side"):
            checks.positive(name, getattr(self, name))
        checks.ordered("normal_radius", self.normal_radius, "don_radius", self.don_radius,
                       strict=True)
        checks.non_negative("margin", self.margin)
        checks.non_negative("min_height", self.min_height)
        checks.non_negative("convex_gap", self.convex_gap)
        for name in ("don_max", "aligned", "hidden", "convex"):
            checks.fraction(name, getattr(self, name))
        for name in ("aligned_deg", "split_smoothness_deg", "concave_deg"):
            checks.angle(name, getattr(self, name))
        checks.count("min_background", self.min_background)
        checks.count("min_object", self.min_object)
        checks.count("min_piece", self.min_piece)
        checks.fraction("min_density", self.min_density)
        if self.max_object is not None:
            checks.count("max_object", self.max_object)
            checks.ordered("min_object", self.min_object, "max_object", self.max_object)
        checks.flag("split", self.split)
        checks.choice("frame", self.frame, FRAMES)
        checks.choice("no_support", self.no_support, NO_SUPPORT)
        checks.number("camera_pitch_deg", self.camera_pitch_deg)
        if not 0 <= self.camera_pitch_deg <= 90:
            raise InputError(f"camera_pitch_deg must lie in [0, 90] degrees, "
                             f"got {self.camera_pitch_deg}")


@dataclass(frozen=True)
class SceneSegments:
    normals: Normals  # at normal_radius, for every point
    background: np.ndarray  # indices of the support surface
    up: np.ndarray  # its normal, toward the sensor's side
    support: float  # its plane's height along up (up . x on it)
    objects: list[np.ndarray]  # indices, largest first
    # or, with no support surface (background empty, support lowest), "camera" or "z_up"
    up_from: str = "plane"
    artefacts: np.ndarray = field(default_factory=lambda: np.zeros(0, int))  # indices
    viewpoint: np.ndarray = field(default_factory=lambda: np.zeros(3))  # the normals face it


DENSITY_SAMPLE = 2000  # points whose neighbours tell a cloud's density


def density_sample(points: np.ndarray) -> np.ndarray:
    """Indices of DENSITY_SAMPLE of the points (all where fewer), drawn the same way for the same
    cloud."""
    return np.random.default_rng(0).choice(len(points), min(len(points), DENSITY_SAMPLE),
                                           replace=False)


def neighbour_sample(points: np.ndarray, radius: float) -> np.ndarray:
    """How many other points lie within `radius` of each of the `density_sample` points."""
    import open3d as o3d

    centred = points - points.mean(axis=0) if len(points) else points
    tree = o3d.geometry.KDTreeFlann(o3d.geometry.PointCloud(o3d.utility.Vector3dVector(centred)))
    sample = density_sample(points)
    return np.array([tree.search_radius_vector_3d(centred[i], radius)[0] - 1 for i in sample],
                    int)


SPACING_NEIGHBOURS = 8  # point_spacing: the nearest points whose disc gives a point's share


def point_spacing(points: np.ndarray) -> float:
    """The side of the square of surface each point has to itself: sqrt(pi r^2 / k), r the median
    distance from the `density_sample` points to their k-th nearest other point, k =
    SPACING_NEIGHBOURS. An even grid's spacing reads about its own (0.89 of it), and a scan of
    lines 1.5 cm apart with points 4 mm along them reads 8 mm, where the nearest point lies 4 mm
    off; NaN for fewer than 2 points."""
    from scipy.spatial import cKDTree

    if len(points) < 2:
        return float("nan")
    sample = density_sample(points)
    neighbours = min(SPACING_NEIGHBOURS, len(points) - 1)
    # An unbalanced tree builds in half the time, and answers 2000 queries as fast.
    tree = cKDTree(points, balanced_tree=False, compact_nodes=False)
    distances, _ = tree.query(points[sample], k=neighbours + 1)
    return float(np.sqrt(np.pi / neighbours) * np.median(distances[:, neighbours]))


def check_density(points: np.ndarray, counts: np.ndarray, radius: float) -> None:
    """Refuse a cloud most of whose points have no surface around them within `radius` (`counts`:
    `neighbour_sample`'s): one in other units than metres (millimetres: every point is alone at
    1 cm) or far sparser than the lengths preset expects, which no later stage could segment."""
    alone = float(np.mean(counts < 2)) if len(counts) else 0.0
    if alone > 0.5:
        extent = " x ".join(f"{side:.3g}" for side in np.ptp(points, axis=0))
        raise InputError(
            f"{alone:.0%} of the points have fewer than 3 neighbours within normal_radius="
            f"{radius:g} m (the cloud spans {extent}): lengths are metres, so a cloud in "
            "millimetres needs units=mm; a sparser scan needs larger lengths (lengths=laser)")


def sparse_points(points: np.ndarray, radius: float, least: int) -> np.ndarray:
    """Indices of the points with fewer than `least` others within `radius`."""
    import open3d as o3d

    if not len(points) or not least:
        return np.zeros(0, int)
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points - points.mean(axis=0)))
    _, dense = cloud.remove_radius_outlier(least, radius)
    return np.setdiff1d(np.arange(len(points)), dense)


def segment_scene(points: np.ndarray, spec: SceneSpec = SceneSpec(),
                  viewpoint=(0.0, 0.0, 0.0)) -> SceneSegments:
    """Difference of Normals, Euclidean clusters of the smooth points, the support surface as the
    largest cluster that passes the background test (or a table in front of it that objects rest
    on: `support_surface`), and objects as the clusters of what lies above its plane (fitted to
    it) but other planes as wide as a table, cut at concave creases, the pieces that rise
    min_height above it kept and those that an occluder cut apart or whose rim the sensor lost
    joined again. The sensor's artefacts, points with fewer others within normal_radius than
    min_density of the cloud's typical count, are neither support nor object (normals zero).

    A cloud with no support surface (`spec.no_support`): refused, or one cut out of its scene, its
    objects clustered from all its points with "up" from its frame (`frame_up`). A plane that
    carries nothing and whose shorter side is under `support_side` is no table but a face of such
    an object (a box's), the rest of which lies behind it. The normals face the sensor at
    `viewpoint`; where none can have been there (a world frame's origin, which records no sensor
    position, or beneath the support: `_beneath`), they face the one that `facing_position` puts
    where the surfaces face. `SceneSegments.viewpoint` gives which.
    """
    counts = neighbour_sample(points, spec.normal_radius)
    check_density(points, counts, spec.normal_radius)
    # Sensor artefacts: the points that no surface gave (speckle, and the mixed pixels a
    # time-of-flight camera strews between an edge and what lies behind it), which would chain
    # objects together, tilt the normals of the edges they hang from and block grasps.
    least = round(spec.min_density * float(np.median(counts))) if len(counts) else 0
    artefacts = sparse_points(points, spec.normal_radius, least)
    kept = np.setdiff1d(np.arange(len(points)), artefacts)
    surfaces, viewpoint = points[kept], np.asarray(viewpoint, float)
    frame = cloud_frame(surfaces, viewpoint, spec.frame)
    if no_sensor_recorded(frame, viewpoint):
        up = np.array([0.0, 0.0, 1.0])
    else:
        found = _segment_surfaces(surfaces, spec, viewpoint, frame)
        up = _beneath(surfaces, found, spec)
    if up is not None:  # seen from where the surfaces face: the whole cloud's, then its objects'
        first = _segment_surfaces(surfaces, spec,
                                  facing_position(surfaces, [], up, spec.normal_radius), frame)
        viewpoint = facing_position(surfaces, first.objects, first.up, spec.normal_radius)
        found = _segment_surfaces(surfaces, spec, viewpoint, frame)
    every = Normals(np.zeros((len(points), 3)), np.zeros(len(points)))
    every.vectors[kept], every.curvature[kept] = found.normals.vectors, found.normals.curvature
    return SceneSegments(every, kept[found.background], found.up, found.support,
                         [kept[o] for o in found.objects], found.up_from, artefacts, viewpoint)


def _beneath(points: np.ndarray, found: SceneSegments, spec: SceneSpec) -> np.ndarray | None:
    """Where the viewpoint lies beneath the support (`under_support`: a world frame's origin
    under the table, no sensor's place), the support's far side, above which one must have
    been; None where it may be the sensor's."""
    if found.up_from == "plane" and under_support(points, found, spec.min_object,
                                                  spec.min_height):
        return -found.up
    return None


def _segment_surfaces(points: np.ndarray, spec: SceneSpec, viewpoint, frame: str
                      ) -> SceneSegments:
    """segment_scene on the points that are surfaces (its indices are theirs), seen from
    `viewpoint`."""
    normals = estimate_normals(points, spec.normal_radius, viewpoint, max_neighbours=40)
    large = coarse_normals(points, spec.don_radius, viewpoint)
    smooth = np.flatnonzero(np.linalg.norm(normals.vectors - large, axis=1) / 2 <= spec.don_max)
    found = support_surface(points, normals, smooth, spec)
    if found is not None:
        background, up, support, walls = found
        height = points @ up - support
        above = np.setdiff1d(np.flatnonzero(height > spec.margin), walls, assume_unique=True)
        objects = scene_objects(points, normals, above, height, spec, viewpoint)
        if (objects or spec.no_support == "refuse"
                or shorter_side(points[background]) >= spec.support_side):
            return SceneSegments(normals, background, up, support, objects)
    elif spec.no_support == "refuse":
        raise InputError("no support surface: no smooth cluster has "
                         f">= {spec.aligned:.0%} aligned normals")
    up = frame_up(frame, spec.camera_pitch_deg)
    along = points @ up
    support = float(along.min())  # what the object rests on, if anything
    objects = scene_objects(points, normals, np.arange(len(points)), along - support, spec,
                            viewpoint)
    return SceneSegments(normals, np.empty(0, int), up, support, objects, frame)


def support_surface(points: np.ndarray, normals: Normals, smooth: np.ndarray, spec: SceneSpec
                    ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray] | None:
    """The support surface's points, its plane (unit normal, offset) and the points of the other
    planes as wide as a table (support_side: walls, the floor; no objects), among the clusters
    of the `smooth` points that pass the background test. The support is the largest (the
    thesis' rule) unless a wide one lies wholly on its sensor side with objects resting on it: a
    table in front of a larger wall or above the floor (a box's top there carries nothing).
    None where no cluster passes."""
    candidates = []
    for cluster in euclidean_clusters(points[smooth], spec.tolerance, spec.min_background):
        fraction, direction = aligned_fraction(normals.vectors[smooth[cluster]], spec.aligned_deg)
        if fraction >= spec.aligned and (
                not candidates or shorter_side(points[smooth[cluster]]) >= spec.support_side):
            candidates.append((smooth[cluster], direction))
    if not candidates:
        return None
    planes = [(index, *support_plane(points[index], direction, spec.margin))
              for index, direction in candidates]
    chosen = 0
    if len(planes) > 1:
        rest = np.delete(points, np.concatenate([index for index, _ in candidates]), axis=0)

        def on(k, plane):  # candidate k lies wholly on the sensor side of `plane`
            _, up, support = planes[plane]
            return np.mean(points[planes[k][0]] @ up - support > spec.margin) >= 0.95

        for _ in planes:  # each step moves to a plane wholly in front: at most one per plane
            above = [(resting_objects(rest, *planes[k][1:], spec), k) for k in range(len(planes))
                     if k != chosen and on(k, chosen) and not on(chosen, k)]
            count, best = max(above, default=(0, chosen))
            if count == 0:
                break
            chosen = best
    # The first candidate, the largest, may be narrower than a table (a box's face).
    walls = [index for k, (index, _) in enumerate(candidates) if k != chosen
             and (k > 0 or shorter_side(points[index]) >= spec.support_side)]
    return (*planes[chosen], np.concatenate(walls) if walls else np.empty(0, int))


def resting_objects(points: np.ndarray, up: np.ndarray, support: float, spec: SceneSpec) -> int:
    """How many clusters of the `points` above a plane (normal `up`, offset `support`) rest on
    it: their lowest point within a clustering step of the margin, their top min_height above."""
    height = points @ up - support
    above = np.flatnonzero(height > spec.margin)
    return sum(height[above[c]].min() <= spec.margin + spec.tolerance
               and height[above[c]].max() >= spec.min_height
               for c in euclidean_clusters(points[above], spec.tolerance, spec.min_object,
                                           spec.max_object))


# m: a piece narrower than this (`shorter_side`) is one line of points, as a sensor that scans
# lines cuts off an object's top seen at a slant (3-7 mm), no object (those of ../shared/real: 6.7
# cm or more)
LINE_WIDTH = 0.008


def scene_objects(points: np.ndarray, normals: Normals, above: np.ndarray, height: np.ndarray,
                  spec: SceneSpec, viewpoint) -> list[np.ndarray]:
    """The objects among the points `above` the support (each point's `height` over it), largest
    first: Euclidean clusters cut at concave creases, the pieces that rise min_height and span a
    surface (at least LINE_WIDTH across) kept, those an occluder cut apart or whose rim the
    sensor lost joined again."""
    clusters = [above[c] for c in euclidean_clusters(points[above], spec.tolerance,
                                                      spec.min_object, spec.max_object)]
    pieces = [[index[piece] for piece in split_concave(
        points[index], normals.subset(index), spec.tolerance, spec.split_smoothness_deg,
        spec.split_curvature, spec.concave_deg, spec.min_piece, spec.min_object)]
        if spec.split else [index]
        for index in clusters]
    pieces = [[piece for piece in group if height[piece].max() >= spec.min_height
               and shorter_side(points[piece]) >= LINE_WIDTH] for group in pieces]
    objects = join_occluded(points, pieces, viewpoint, spec.tolerance, spec.occluded_gap,
                            spec.hidden)
    objects = join_convex(points, normals, objects, spec.tolerance, spec.convex_gap, spec.convex)
    return sorted(objects, key=len, reverse=True)


def shorter_side(points: np.ndarray) -> float:
    """A planar patch's shorter side, as a rectangle's with its spread: sqrt(12) times the
    standard deviation along its second principal axis (a square's in every direction)."""
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)[1]
    return float(np.sqrt(12 / len(points)) * spread)


def cloud_frame(points: np.ndarray, viewpoint, frame: str) -> str:
    """`frame`, "camera" or "z_up"; for "auto" the camera's where a camera at the `viewpoint`
    can have seen the points (`in_camera_view`), z_up's otherwise."""
    if frame == "auto":
        return "camera" if in_camera_view(points, viewpoint) else "z_up"
    return frame


def no_sensor_recorded(frame: str, viewpoint) -> bool:
    """Whether a cloud in `frame` says nothing of where its sensor stood: a world frame's
    viewpoint at its origin (a PCD's default VIEWPOINT), which no camera there saw."""
    return frame == "z_up" and not np.any(viewpoint)


def in_camera_view(points: np.ndarray, viewpoint) -> bool:
    """Whether 99 % of the points lie within SENSOR_HALF_FOV_DEG of the optical axis (z) from
    the `viewpoint` and at least SENSOR_MIN_RANGE from it, as a depth camera there sees them in
    its own frame (an object standing on its frame's origin or re-centred on it, or far out in a
    map or a robot's base frame, does not)."""
    rays = np.asarray(points, float) - np.asarray(viewpoint, float)
    lengths = np.maximum(np.linalg.norm(rays, axis=1), 1e-12)
    off_axis = np.degrees(np.arccos(np.clip(rays[:, 2] / lengths, -1, 1)))
    return bool(np.percentile(off_axis, 99) <= SENSOR_HALF_FOV_DEG
                and np.percentile(lengths, 1) >= SENSOR_MIN_RANGE)


def under_support(points: np.ndarray, found: SceneSegments, least: int,
                  min_height: float) -> bool:
    """Whether the viewpoint lies beneath the support surface: nothing rises above it within its
    extent, and at least `least` points lie beneath (a sensor there would have seen them
    through the table: it was the origin of a world frame under the table)."""
    table = points[found.background]
    centre = table.mean(axis=0)
    axes = np.linalg.svd(table - centre, full_matrices=False)[2][:2]
    extent = (table - centre) @ axes.T
    across = (points - centre) @ axes.T
    within = np.all((across >= extent.min(axis=0)) & (across <= extent.max(axis=0)), axis=1)
    height = points[within] @ found.up - found.support
    return np.sum(height > min_height) < least <= np.sum(height < -min_height)


def facing_position(points: np.ndarray, objects: list[np.ndarray], up, radius: float
                    ) -> np.ndarray:
    """Where a sensor that saw the points stood, taken SENSOR_DISTANCE from the `objects'`
    centre (indices into `points`; none: all the points as one) and 45 degrees above the side
    their surfaces face: across `up`, the sum of each object's normals turned away from its own
    centre (a view sees the side of an object that faces it)."""
    up = np.asarray(up, float) / np.linalg.norm(up)
    objects = objects or [np.arange(len(points))]
    outward = np.zeros(3)
    for index in objects:
        own = points[index]
        outward -= estimate_normals(own, radius, own.mean(axis=0), max_neighbours=40
                                    ).vectors.sum(axis=0)
    seen = np.concatenate(objects)
    across = outward - (outward @ up) * up
    direction = across / max(np.linalg.norm(across), 1e-12) + up
    return points[seen].mean(axis=0) + SENSOR_DISTANCE * direction / np.linalg.norm(direction)


def frame_up(frame: str, pitch_deg: float) -> np.ndarray:
    """"Up" in a cloud with no support surface: the camera's convention (`camera_up`) or z."""
    return camera_up(pitch_deg) if frame == "camera" else np.array([0.0, 0.0, 1.0])


def camera_up(pitch_deg: float) -> np.ndarray:
    """"Up" in a depth camera's optical frame (x right, y down, z forward) when the camera looks
    down by `pitch_deg`: the rule for clouds without a support plane."""
    pitch = np.radians(pitch_deg)
    return np.array([0.0, -np.cos(pitch), -np.sin(pitch)])


def support_plane(points: np.ndarray, up: np.ndarray, inlier: float,
                  rounds: int = 3) -> tuple[np.ndarray, float]:
    """The plane through the support surface's `points`: its unit normal (on `up`'s side) and
    offset (normal . x on the plane), by least squares refitted `rounds` times on the points
    within `inlier` of the last fit.

    The normals' dominant direction alone tilts by about a degree on depth scans (the noise lies
    along the view rays), which lifts a table's far side above any margin.
    """
    keep = np.ones(len(points), bool)
    for _ in range(rounds):
        centre = points[keep].mean(axis=0)
        normal = np.linalg.svd(points[keep] - centre, full_matrices=False)[2][2]
        normal = normal if normal @ up >= 0 else -normal
        distance = (points - centre) @ normal
        keep = np.abs(distance) <= inlier
        if keep.sum() < 3:
            break
    return normal, float(centre @ normal)


GAP_PAIRS = 5  # join_occluded: the closest point pairs across a gap that are tested...
GAP_SAMPLES = 10  # ...at this many points each


def join_occluded(points: np.ndarray, pieces: list[list[np.ndarray]], viewpoint,
                  tolerance: float, occluded_gap: float, hidden: float) -> list[np.ndarray]:
    """The pieces (indices into `points`, grouped by the cluster they were cut from), with those
    of different clusters joined where an object in front of them cut one object apart.

    Two pieces closer than `occluded_gap` are joined when the straight lines across their gap (at
    its GAP_PAIRS narrowest places) lie, for at least the fraction `hidden` of their points,
    behind a measured point of a third piece or of the table: the sensor could not see the gap, so
    nothing says it is empty. A gap in the open (table seen through it), in a sensor's shadow
    (no point in front) or behind one of the two pieces themselves keeps them apart. Joins go
    narrowest gap first, each piece in one join at most: an occluder cuts an object in two, and a
    piece seen between two objects is no bridge that makes them one.
    """
    from scipy.spatial import cKDTree

    flat = [piece for group in pieces for piece in group]
    cluster_of = np.repeat(np.arange(len(pieces)), [len(group) for group in pieces])
    if len(flat) < 2:
        return flat
    cluster_of_point = np.full(len(points), -1)
    for number, group in enumerate(pieces):
        for index in group:
            cluster_of_point[index] = number
    view = _SensorView(points, viewpoint)
    joined = []
    for a in range(len(flat)):
        tree = cKDTree(points[flat[a]])
        for b in range(a + 1, len(flat)):
            if cluster_of[a] == cluster_of[b]:
                continue
            gaps, nearest = tree.query(points[flat[b]], distance_upper_bound=occluded_gap)
            if not np.isfinite(gaps).any():
                continue
            ends = np.argsort(gaps)[:GAP_PAIRS]
            ends = ends[np.isfinite(gaps[ends])]
            t = np.linspace(0, 1, GAP_SAMPLES + 2)[1:-1, None]
            across = np.concatenate([points[flat[a][nearest[e]]] * (1 - t)
                                     + points[flat[b][e]] * t for e in ends])
            others = ~np.isin(cluster_of_point, cluster_of[[a, b]])
            if view.behind(across, others, tolerance).mean() >= hidden:
                joined.append((gaps[ends[0]], a, b))
    return _join_pairs(flat, sorted(joined))


CONVEX_PAIRS = 20  # join_convex: the closest point pairs across a gap that are tested


def join_convex(points: np.ndarray, normals: Normals, objects: list[np.ndarray],
                tolerance: float, convex_gap: float, convex: float) -> list[np.ndarray]:
    """The objects (indices into `points`) with those joined whose gap is wider than `tolerance`
    and narrower than `convex_gap` and whose CONVEX_PAIRS nearest point pairs across it meet
    convexly, (n_a - n_b) . (a - b) >= 0, for at least the fraction `convex` of them.

    A depth camera loses the pixels along a depth edge: a can's top and its side, a bowl's rim
    and its inside come out as separate clusters, but they fold outward into each other, as the
    faces of one convex object do. Two objects side by side or stacked face each other across
    their gap, a concave fold (split_concave's test across a crease). Objects closer than
    `tolerance` were one cluster, and split_concave has judged their border. Narrowest gap first,
    each object in one join at most.
    """
    from scipy.spatial import cKDTree

    trees = [cKDTree(points[index]) for index in objects]
    joins = []
    for a in range(len(objects)):
        for b in range(a + 1, len(objects)):
            gaps, pairs = _nearest_pairs(points, objects[a], objects[b], trees[a], trees[b],
                                         convex_gap)
            if not len(gaps) or gaps[0] <= tolerance:
                continue
            ia, ib = pairs.T
            folds = np.einsum("ij,ij->i", normals.vectors[ia] - normals.vectors[ib],
                              points[ia] - points[ib])
            if np.mean(folds >= 0) >= convex:
                joins.append((gaps[0], a, b))
    return _join_pairs(objects, sorted(joins))


def _nearest_pairs(points, a, b, tree_a, tree_b, within: float) -> tuple[np.ndarray, np.ndarray]:
    """The CONVEX_PAIRS closest (point of a, point of b) pairs closer than `within`, nearest
    first, found from both sides (the same whichever is a): their distances and indices."""
    to_a, in_a = tree_a.query(points[b], distance_upper_bound=within)
    to_b, in_b = tree_b.query(points[a], distance_upper_bound=within)
    found_a, found_b = np.isfinite(to_a), np.isfinite(to_b)
    gaps = np.r_[to_a[found_a], to_b[found_b]]
    pairs = np.r_[np.c_[a[in_a[found_a]], b[found_a]], np.c_[a[found_b], b[in_b[found_b]]]]
    order = np.lexsort((pairs[:, 1], pairs[:, 0], gaps))
    gaps, pairs = gaps[order], pairs[order]
    keep = np.sort(np.unique(pairs, axis=0, return_index=True)[1])[:CONVEX_PAIRS]
    return gaps[keep], pairs[keep]


def _join_pairs(flat: list[np.ndarray], joins: list[tuple]) -> list[np.ndarray]:
    """The pieces `flat` joined in pairs along `joins` (gap, a, b), in their order, each piece in
    one pair at most."""
    partner = {}
    for _, a, b in joins:
        if a not in partner and b not in partner:
            partner[a], partner[b] = b, a
    return [np.concatenate([flat[p], flat[partner[p]]]) if p in partner else flat[p]
            for p in range(len(flat)) if partner.get(p, p) >= p]


class _SensorView:
    """The scene's points as the sensor saw them: their directions from the view point (on an
    image plane facing the scene's centre) and their ranges."""

    def __init__(self, points: np.ndarray, viewpoint):
        from scipy.spatial import cKDTree

        self.viewpoint = np.asarray(viewpoint, float)
        axis = np.mean(points - self.viewpoint, axis=0)
        axis /= np.linalg.norm(axis)
        side = np.eye(3)[np.argmin(np.abs(axis))]
        x = np.cross(side, axis)
        x /= np.linalg.norm(x)
        self.frame = np.array([x, np.cross(axis, x), axis])
        self.ranges = np.linalg.norm(points - self.viewpoint, axis=1)
        self.tree = cKDTree(self._directions(points))

    def _directions(self, points: np.ndarray) -> np.ndarray:
        local = (points - self.viewpoint) @ self.frame.T
        return local[:, :2] / local[:, 2:]

    def behind(self, points: np.ndarray, others: np.ndarray, tolerance: float) -> np.ndarray:
        """Per point: a scene point where `others` is true lies more than `tolerance` in front of
        it, within tolerance / 2 of its line of sight."""
        ranges = np.linalg.norm(points - self.viewpoint, axis=1)
        out = np.zeros(len(points), bool)
        for number, (direction, distance) in enumerate(zip(self._directions(points), ranges,
                                                           strict=True)):
            near = np.array(self.tree.query_ball_point(direction, tolerance / 2 / distance), int)
            near = near[others[near]]
            out[number] = bool((self.ranges[near] < distance - tolerance).any())
        return out


SPLIT_NEIGHBOURS = 20  # region growing's neighbours for the smooth patches of split_concave
MIN_PATCH = 10  # smaller patches are left to the nearest piece


def split_concave(points: np.ndarray, normals: Normals, tolerance: float,
                  smoothness_deg: float = 10.0, curvature: float = 0.05,
                  concave_deg: float = 10.0, min_size: int = 200,
                  min_object: int = 50) -> list[np.ndarray]:
    """Cut one cluster into objects where its surface folds inward.

    A point pair closer than `tolerance` across the border of two smooth patches (region
    growing) is joinable when it is convex, (n_a - n_b) . (a - b) >= 0, or nearly parallel (within
    `concave_deg`): two faces of one box meet convexly, a box on a box or two cans side by side
    meet in a concave crease. Patches merge into pieces by average linkage: the two pieces whose
    border pairs are joinable in the largest fraction merge while that fraction is at least a half,
    counted over all their border pairs, so one patch pair that looks convex does not join two
    objects whose border is concave elsewhere. Points left out of the patches go to the nearest
    patch; pieces under `min_size` go to the nearest larger piece unless they have `min_object`
    points and their whole border is concave (at most CONCAVE_BORDER of its pairs joinable: a
    small object against a large one). The whole cluster when nothing splits.
    """
    from scipy.spatial import cKDTree

    patches = region_growing(points, normals, SPLIT_NEIGHBOURS, smoothness_deg, curvature,
                             MIN_PATCH)
    if len(patches) < 2:
        return [np.arange(len(points))]
    patch = np.full(len(points), -1)
    for number, index in enumerate(patches):
        patch[index] = number
    patch = _to_nearest(points, patch, patch >= 0)  # creases join a patch beside them
    a, b = cKDTree(points).query_pairs(tolerance, output_type="ndarray").T
    border = patch[a] != patch[b]
    a, b = a[border], b[border]
    na, nb = normals.vectors[a], normals.vectors[b]
    convex = np.einsum("ij,ij->i", na - nb, points[a] - points[b]) >= 0
    parallel = np.einsum("ij,ij->i", na, nb) >= np.cos(np.radians(concave_deg))
    pairs = np.zeros((len(patches), len(patches)))
    joinable = np.zeros_like(pairs)
    np.add.at(pairs, (patch[a], patch[b]), 1)
    np.add.at(joinable, (patch[a], patch[b]), convex | parallel)
    pairs, joinable = pairs + pairs.T, joinable + joinable.T
    piece_of_patch, pairs, joinable = _average_linkage(pairs, joinable)
    piece = piece_of_patch[patch]
    sizes = np.bincount(piece)
    with np.errstate(invalid="ignore"):
        concave = np.nan_to_num(joinable.sum(1) / pairs.sum(1)) <= CONCAVE_BORDER
    keep = (sizes >= min_size) | (concave & (sizes >= min_object))
    if keep.sum() < 2:
        return [np.arange(len(points))]
    piece = _to_nearest(points, piece, keep[piece])
    return [np.flatnonzero(piece == p) for p in np.unique(piece)]


CONCAVE_BORDER = 0.1  # split_concave: a small piece this little joinable to its neighbours stays


def _average_linkage(pairs: np.ndarray, joinable: np.ndarray,
                     least: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge patches while two groups' border pairs are joinable in a fraction >= `least`, the
    largest first (ties: the lowest patch numbers; the merged group keeps the lower). `pairs`
    and `joinable` count border pairs per patch pair (symmetric). Returns each patch's group and
    the two counts per group pair.

    Only groups that share a border are ever compared, from a heap of their fractions (an
    entry is stale once either group merged): a cluster of thousands of patches (a scan seen
    from a wrong viewpoint) takes seconds, where comparing every pair at each merge took
    minutes."""
    count = len(pairs)
    borders: list[dict[int, list[float]]] = [{} for _ in range(count)]
    for i, j in zip(*np.nonzero(np.triu(pairs, 1)), strict=True):
        borders[i][j] = [pairs[i, j], joinable[i, j]]
        borders[j][i] = borders[i][j]  # one count per border, seen from either side
    heap = [(-(q / p), i, j) for i in range(count) for j, (p, q) in borders[i].items() if i < j]
    heapq.heapify(heap)
    group, alive = np.arange(count), np.ones(count, bool)
    while heap:
        negative, i, j = heapq.heappop(heap)
        if not (alive[i] and alive[j]) or j not in borders[i]:
            continue
        p, q = borders[i][j]
        if -negative != q / p:
            continue  # the two groups' border grew since
        if q / p < least:
            break
        del borders[i][j], borders[j][i]
        for k, (pk, qk) in borders[j].items():  # j's borders become i's
            del borders[k][j]
            if k in borders[i]:
                borders[i][k][0] += pk
                borders[i][k][1] += qk
            else:
                borders[i][k] = borders[k][i] = [pk, qk]
        borders[j] = {}
        alive[j] = False
        group[group == j] = i
        for k, (pk, qk) in borders[i].items():
            heapq.heappush(heap, (-(qk / pk), min(i, k), max(i, k)))
    survivors = np.flatnonzero(alive)
    renumber = np.full(count, -1)
    renumber[survivors] = np.arange(len(survivors))
    between = np.zeros((2, len(survivors), len(survivors)))
    for i in survivors:
        for k, (p, q) in borders[i].items():
            between[:, renumber[i], renumber[k]] = p, q
    return renumber[group], between[0], between[1]


def _to_nearest(points: np.ndarray, label: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """`label` with the points outside `keep` given the label of their nearest kept point."""
    from scipy.spatial import cKDTree

    kept, rest = np.flatnonzero(keep), np.flatnonzero(~keep)
    label = label.copy()
    if len(rest):
        label[rest] = label[kept[cKDTree(points[kept]).query(points[rest])[1]]]
    return label
