"""A virtual depth camera: ray-cast partial views of meshes standing on a floor.

Self-occlusion comes from ray casting (Open3D's RaycastingScene), so a view holds only the surface a
sensor sees. The sensor model follows a Kinect-style structured-light camera: a fixed angular pixel
pitch (so far objects get fewer points), axial noise growing with the square of depth (Nguyen,
Izadi & Lovell 2012: sigma = 1.2 mm + 1.9 mm * (z - 0.4 m)^2), random point dropout, and depth lost
at grazing incidence. A second noise model, `lateral`, adds the lateral jitter of time-of-flight and
stereo cameras (points displaced across their ray, not only along it), so that a generator need not
teach one sensor's noise only.
"""

import math
from dataclasses import dataclass

import numpy as np

from shapes import InputError

FLOOR_ID = 0
NOISE_MODELS = ("quadratic", "lateral")


@dataclass(frozen=True)
class ScannerSpec:
    """Viewpoints and sensor realism (lengths in metres, angles in degrees).

    distance, elevation: camera distance to the target and elevation above the floor plane, drawn
        uniformly (the azimuth is uniform over the full circle).
    pixel_pitch_mrad: angle between neighbouring rays (a Kinect v1: 58.5 deg / 640 px = 1.6 mrad).
    max_rays_across: cap on rays across the target; near objects are sampled no finer than this.
    noise, noise_base, noise_quadratic: axial depth noise on/off and its model's coefficients.
    noise_model: `quadratic` (the axial noise only) or `lateral` (and a Gaussian displacement
        across each ray of noise_lateral_px pixels' width at the point's distance).
    dropout: largest fraction of points dropped at random (each view draws 0..dropout).
    grazing_deg: incidence angle past which depth is lost, linearly more often up to 90 deg
        (90 turns it off).
    """

    distance: tuple[float, float] = (0.6, 2.0)
    elevation: tuple[float, float] = (15.0, 85.0)
    pixel_pitch_mrad: float = 1.6
    max_rays_across: int = 80
    noise: bool = True
    noise_base: float = 0.0012
    noise_quadratic: float = 0.0019
    noise_model: str = "quadratic"
    noise_lateral_px: float = 0.7
    dropout: float = 0.3
    grazing_deg: float = 75.0

    def __post_init__(self):
        low, high = self.distance
        if not 0 < low <= high:
            raise InputError(f"scanner.distance must be a range 0 < low <= high, got {[low, high]}")
        low, high = self.elevation
        if not 0 < low <= high <= 90:
            raise InputError(f"scanner.elevation must be a range in (0, 90], got {[low, high]}")
        if not 0 <= self.dropout < 1:
            raise InputError(f"scanner.dropout must be in [0, 1), got {self.dropout}")
        if self.noise_model not in NOISE_MODELS:
            raise InputError(f"scanner.noise_model must be one of {', '.join(NOISE_MODELS)}, "
                             f"got {self.noise_model!r}")
        if self.noise_lateral_px < 0:
            raise InputError(f"scanner.noise_lateral_px must be >= 0, got {self.noise_lateral_px}")
        if self.max_rays_across < 2 or self.pixel_pitch_mrad <= 0:
            raise InputError("scanner.max_rays_across must be >= 2 and pixel_pitch_mrad > 0")


@dataclass(frozen=True)
class View:
    """Scanned points with their surface normals and the id of the mesh each one hit."""

    points: np.ndarray
    normals: np.ndarray
    mesh_ids: np.ndarray
    camera: np.ndarray


def random_camera(rng: np.random.Generator, target: np.ndarray, spec: ScannerSpec) -> np.ndarray:
    """A camera position in the upper hemisphere around `target`."""
    distance = rng.uniform(*spec.distance)
    elevation = math.radians(rng.uniform(*spec.elevation))
    azimuth = rng.uniform(0, 2 * math.pi)
    direction = np.array([math.cos(elevation) * math.cos(azimuth),
                          math.cos(elevation) * math.sin(azimuth),
                          math.sin(elevation)])
    return target + distance * direction


def scan(meshes, camera, target, radius, rng, spec: ScannerSpec, margin: float = 0.0,
         floor=None) -> View:
    """Cast rays from `camera` at a scene of `meshes` on a floor, aimed at `target`.

    `meshes` are (vertices, triangles) pairs. The rays cover the meshes' image plus `margin` metres
    around it; their pitch is the sensor's, coarsened so that no more than max_rays_across span the
    sphere (target, radius). The floor, a flat square at z = 0 unless `floor` gives a mesh, has
    mesh id FLOOR_ID; the i-th mesh has id i + 1.
    """
    import open3d as o3d

    vertices = np.concatenate([v for v, _ in meshes])
    # One thread, so that results never depend on how work is spread over processes.
    scene = o3d.t.geometry.RaycastingScene(nthreads=1)
    scene.add_triangles(*(floor or _floor(2 * (np.abs(vertices[:, :2]).max() + margin))))
    for mesh_vertices, triangles in meshes:
        scene.add_triangles(mesh_vertices, triangles)
    directions, forward = _rays(camera, target, radius, vertices, margin, rng, spec)
    rays = np.empty((len(directions), 6), dtype=np.float32)
    rays[:, :3] = camera
    rays[:, 3:] = directions
    hits = scene.cast_rays(rays, nthreads=1)
    t_hit = hits["t_hit"].numpy()
    keep = np.isfinite(t_hit)
    t_hit = t_hit[keep].astype(np.float64)
    normals = hits["primitive_normals"].numpy()[keep]
    mesh_ids = hits["geometry_ids"].numpy()[keep].astype(np.int64)
    directions = directions[keep]

    cos_axis = directions @ forward  # depth z = t * cos_axis
    if spec.noise:
        depth = t_hit * cos_axis
        sigma = spec.noise_base + spec.noise_quadratic * (depth - 0.4) ** 2
        t_hit = t_hit + rng.normal(0.0, 1.0, len(t_hit)) * sigma / cos_axis
    cos_incidence = np.clip(np.abs(np.sum(normals * directions, 1)), 0, 1)
    lost = np.clip((np.degrees(np.arccos(cos_incidence)) - spec.grazing_deg)
                   / max(90 - spec.grazing_deg, 1e-9), 0, 1)
    lost = np.maximum(lost, rng.uniform(0, spec.dropout))
    kept = rng.random(len(t_hit)) >= lost
    points = camera + directions[kept] * t_hit[kept, None]
    if spec.noise and spec.noise_model == "lateral":
        # Drawn last, so that the rest of the scan is the quadratic model's, draw for draw.
        points += _across(directions[kept], rng) * (t_hit[kept, None] * spec.pixel_pitch_mrad
                                                    * 1e-3 * spec.noise_lateral_px)
    return View(points, normals[kept].astype(np.float64), mesh_ids[kept], camera)


def _across(directions: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A standard Gaussian displacement of unit variance per axis across each unit direction."""
    offsets = rng.normal(0.0, 1.0, directions.shape)
    return offsets - np.sum(offsets * directions, 1)[:, None] * directions


def _rays(camera, target, radius, vertices, margin, rng, spec):
    """Unit ray directions on a square pixel grid, over the image of `vertices` plus `margin`."""
    forward = target - camera
    distance = np.linalg.norm(forward)
    forward = forward / distance
    right = np.cross(forward, [0.0, 0.0, 1.0])
    if np.linalg.norm(right) < 1e-6:  # looking straight down
        right = np.array([1.0, 0.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    basis = np.stack([right, up])
    half_width = math.tan(math.asin(min(radius / distance, 0.99)))
    pitch = max(spec.pixel_pitch_mrad * 1e-3, 2 * half_width / (spec.max_rays_across - 1))
    # The vertices' image on the plane one metre in front of the camera, in pixels.
    relative = vertices - camera
    image = (relative @ basis.T) / (relative @ forward)[:, None] / pitch
    pad = margin / (distance - radius) / pitch + 1
    # A random sub-pixel phase, so the grid never lines up with the shape in the same way.
    phase = rng.uniform(0, 1, 2)
    low = np.floor(image.min(axis=0) - pad - phase) + phase
    high = image.max(axis=0) + pad
    u, v = np.meshgrid(np.arange(low[0], high[0]), np.arange(low[1], high[1]), indexing="ij")
    # forward, right and up are orthonormal: |forward + a right + b up| = sqrt(1 + a^2 + b^2).
    coefficients = np.stack([np.ones(u.size), pitch * u.ravel(), pitch * v.ravel()], 1)
    coefficients /= np.sqrt(1 + coefficients[:, 1] ** 2 + coefficients[:, 2] ** 2)[:, None]
    return coefficients @ np.stack([forward, right, up]), forward


def _floor(size: float) -> tuple[np.ndarray, np.ndarray]:
    h = size / 2
    vertices = np.array([[-h, -h, 0], [h, -h, 0], [h, h, 0], [-h, h, 0]], dtype=np.float32)
    return vertices, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.uint32)
