"""Synthetic tabletop scenes with ground truth: primitives resting on a table (z = 0, z up),
scanned by the virtual depth camera from one or several views and merged, each point labelled
with the object it belongs to.

Every object rests on the table in a stable pose (POSES): `standing` (a box on the face across its
longest side, a cylinder or cone on its base), `lying` (a box on another face, a cylinder on its
side, a cone on its slant) or `tipped` (a box leaning against a neighbour that stands on a face:
its bottom edge on the table, its centre of mass past that edge toward the neighbour, resting on
it, the neighbour heavy enough not to tip over). Each kind draws from the poses it has
(KIND_POSES): a cylinder or cone tilted against a neighbour rests on one point of its rim and
rolls off sideways (MuJoCo shows it), and a sphere rests alike in every pose. Objects never
overlap (checked on their meshes); a `touching` one is placed against a neighbour with a gap drawn
from spec.contact_gap, the others keep spec.clearance from everything.

    python -m shapes.scenes out=DIR [seed=0] [objects=N] [views=V]

writes DIR/scene.pcd (the merged points with `object_id`, metres, VIEWPOINT the first camera) and
DIR/truth.json (each object's kind, dims, rotation, translation, pose and neighbour).
"""

import math
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from shapes import CLASSES, InputError
from shapes.atomic import write_json
from shapes.primitives import Primitive, PrimitiveSpec
from shapes.scanner import FLOOR_ID, NOISE_MODELS, ScannerSpec, random_camera, scan

POSES = ("standing", "lying", "tipped")
KIND_POSES = {"cube": POSES, "cylinder": ("standing", "lying"), "cone": ("standing", "lying"),
              "sphere": ("standing",)}
EDGE_STEP = 0.002  # spacing of the points along mesh edges that the gaps are measured from
LEAN_GAP = 0.0005  # a tipped object's largest gap to what it leans on
TIP_MARGIN = 0.003  # how far past its table edge a tipped box's centre of mass must be
# A leaning box pushes its support over when its weight times its lever (its centre of mass past
# its table edge) exceeds the support's weight times its own lever to the far edge of its base (a
# horizontal contact force: the contact's height cancels); this is that ratio's largest value.
SUPPORT_MOMENT = 0.5
# Boxes thinner than this fall from a lean in MuJoCo's trials (its soft contacts on thin edges).
LEAN_THINNEST = 0.02
TRIES = 40  # draws of an object's dims and spot before its pose (or the scene) is given up


def _check_weights(poses: dict):
    unknown = set(poses) - set(POSES)
    if unknown:
        raise InputError(f"poses has an unknown pose {sorted(unknown)[0]!r} "
                         f"(known: {', '.join(POSES)})")
    weights = list(poses.values())
    if any(not w >= 0 for w in weights) or sum(weights) <= 0:
        raise InputError("poses weights must be >= 0 and not all zero")


@dataclass(frozen=True)
class SceneSpec:
    """What a scene is drawn from (lengths in metres, angles in degrees). The default is a grasp
    trial's tabletop: 1-5 objects, some wider than a gripper opens, seen by one camera.

    objects: how many (an int, or a range low, high), each of a class drawn from `classes`;
    area: side of the square of table they stand in; bumps: the floor's height noise (0: a flat
    table); table_margin: how far around the objects the camera sees the table (a depth camera
    over a tabletop sees its whole top, so that a small object alone still stands on a plane
    large enough to be found); views: merged scans, one camera each; poses: relative weights of
    POSES (each kind draws from those of KIND_POSES it has, and stands if it has none of weight
    > 0);
    touching: chance that an object not tipped is placed against a neighbour, with a gap drawn
    from contact_gap; clearance: the least gap of an object placed apart; lean_deg: a tipped
    box's tilt from upright; noise_models: each scene's scanner noise model is drawn from these
    (empty: the scanner's own); primitives: the objects' dimensions (its attitude fields are not
    used: `poses` is). The scanner sees the whole scene, so it may cast more rays across than when
    it scans one shape: by default as many as a Kinect's pitch (1.6 mrad) gives over the table.
    """

    objects: int | tuple[int, int] = (1, 5)
    classes: tuple[str, ...] = CLASSES
    area: float = 0.8
    bumps: float = 0.0
    table_margin: float = 0.15
    views: int = 1
    poses: dict = field(default_factory=lambda: {"standing": 0.5, "lying": 0.3, "tipped": 0.2})
    touching: float = 0.3
    contact_gap: tuple[float, float] = (0.0, 0.003)
    clearance: float = 0.03
    lean_deg: tuple[float, float] = (15.0, 35.0)
    noise_models: tuple[str, ...] = NOISE_MODELS
    primitives: PrimitiveSpec = field(default_factory=lambda: PrimitiveSpec(size=(0.03, 0.25)))
    scanner: ScannerSpec = field(default_factory=lambda: ScannerSpec(
        distance=(0.8, 1.2), elevation=(35.0, 70.0), max_rays_across=1000))

    def __post_init__(self):
        given = self.objects
        objects = (given, given) if isinstance(given, int) else given
        object.__setattr__(self, "objects", tuple(objects) if isinstance(objects, tuple | list)
                           else objects)
        if (not isinstance(self.objects, tuple) or len(self.objects) != 2
                or not all(isinstance(n, int) and not isinstance(n, bool) for n in self.objects)
                or not 1 <= self.objects[0] <= self.objects[1]):
            raise InputError(f"objects must be a count >= 1 or a range 1 <= low <= high, "
                             f"got {given!r}")
        if not self.classes or not set(self.classes) <= set(CLASSES):
            raise InputError(f"classes must be some of {', '.join(CLASSES)}, "
                             f"got {self.classes!r}")
        if not self.area > 0 or not self.bumps >= 0 or not self.table_margin >= 0:
            raise InputError(f"area must be > 0, bumps and table_margin >= 0, got "
                             f"{self.area}, {self.bumps}, {self.table_margin}")
        if not isinstance(self.views, int) or self.views < 1:
            raise InputError(f"views must be an integer >= 1, got {self.views!r}")
        _check_weights(self.poses)
        if not 0 <= self.touching <= 1:
            raise InputError(f"touching must be a probability in [0, 1], "
                             f"got {self.touching}")
        low, high = self.contact_gap
        if not 0 <= low <= high or not self.clearance >= 0:
            raise InputError(f"contact_gap must be a range 0 <= low <= high and clearance "
                             f">= 0, got {[low, high]}, {self.clearance}")
        low, high = self.lean_deg
        if not 0 < low <= high < 90:
            raise InputError(f"lean_deg must be a range in (0, 90), got {[low, high]}")
        if isinstance(self.noise_models, str) or not set(self.noise_models) <= set(NOISE_MODELS):
            raise InputError(f"noise_models must be a list of {', '.join(NOISE_MODELS)}, "
                             f"got {self.noise_models!r}")


# Three objects of 6-20 cm apart on a sand-like floor, four merged views: the scenes the
# segmentation tests and the evaluation's generated scenes are measured on.
APART = SceneSpec(objects=3, area=0.6, bumps=0.003, table_margin=0.0, views=4,
                  poses={"standing": 0.6, "lying": 0.4}, touching=0.0, noise_models=(),
                  primitives=PrimitiveSpec(size=(0.06, 0.2)),
                  scanner=ScannerSpec(distance=(0.8, 1.2), elevation=(35.0, 70.0),
                                      max_rays_across=500))


@dataclass(frozen=True)
class Scene:
    """The merged points, per point the object (0 for the floor, i + 1 for primitives[i]), and
    per object its pose and the index of the object it was placed against (None: apart)."""

    points: np.ndarray
    object_id: np.ndarray
    primitives: list[Primitive]
    cameras: np.ndarray
    poses: list[str]
    touches: list[int | None]
    noise_model: str


def make_scene(rng: np.random.Generator, spec: SceneSpec = SceneSpec()) -> Scene:
    bodies = _arrange(rng, spec)
    primitives = [body.primitive for body in bodies]
    meshes = [p.mesh() for p in primitives]
    floor = _bumpy_floor(rng, spec.area, spec.bumps)
    scanner = spec.scanner
    if spec.noise_models:
        scanner = replace(scanner, noise_model=spec.noise_models[
            rng.integers(len(spec.noise_models))])
    target = np.array([0.0, 0.0, 0.05])
    radius = spec.area * 0.75
    views = [scan(meshes, random_camera(rng, target, scanner), target, radius, rng, scanner,
                  spec.table_margin, floor) for _ in range(spec.views)]
    points = np.concatenate([v.points for v in views])
    ids = np.concatenate([v.mesh_ids for v in views])
    return Scene(points, np.where(ids == FLOOR_ID, 0, ids), primitives,
                 np.array([v.camera for v in views]), [b.pose for b in bodies],
                 [b.touches for b in bodies], scanner.noise_model)


# --- placing the objects ---------------------------------------------------------------------

@dataclass(frozen=True)
class _Body:
    """An object being placed: its primitive where it was made, moved by `offset` (horizontal),
    its mesh for distance queries and points along its mesh edges (where it was made)."""

    home: Primitive
    pose: str
    scene: object  # open3d.t.geometry.RaycastingScene of the mesh where it was made
    edges: np.ndarray
    reach: float  # horizontal radius around its centre
    radius: float  # radius around its centre
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    touches: int | None = None

    @classmethod
    def of(cls, primitive: Primitive, pose: str) -> "_Body":
        import open3d as o3d

        vertices, triangles = primitive.mesh()
        scene = o3d.t.geometry.RaycastingScene(nthreads=1)
        scene.add_triangles(vertices, triangles)
        relative = vertices - primitive.translation
        return cls(primitive, pose, scene, _edge_points(vertices, triangles),
                   float(np.linalg.norm(relative[:, :2], axis=1).max()),
                   float(np.linalg.norm(relative, axis=1).max()))

    @property
    def primitive(self) -> Primitive:
        home = self.home
        return Primitive(home.kind, home.dims, home.rotation, home.translation + self.offset)

    @property
    def centre(self) -> np.ndarray:
        return self.home.translation + self.offset

    def moved_to(self, xy: np.ndarray) -> "_Body":
        """The body with its centre above `xy`."""
        return replace(self, offset=np.r_[xy - self.home.translation[:2], 0.0])

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return self.scene.compute_signed_distance(
            (points - self.offset).astype(np.float32), nthreads=1).numpy()

    def gap(self, other: "_Body", within: float) -> float:
        """The least distance between the two meshes (< 0: they overlap) where it is less than
        `within`; more than `within` (inf, say) otherwise."""
        if np.linalg.norm(self.centre - other.centre) > self.radius + other.radius + within:
            return math.inf
        return min(_least(self, other.edges + other.offset, within),
                   _least(other, self.edges + self.offset, within))

    def inside(self, area: float) -> bool:
        return np.linalg.norm(self.centre[:2], np.inf) + self.reach <= area / 2


def _least(body: _Body, points: np.ndarray, within: float) -> float:
    """The least signed distance to `body` of the points within `within` of its bounding box
    (inf when there are none: the others are farther)."""
    local = np.abs((points - body.centre) @ body.home.rotation)
    near = (local <= body.home.dims / 2 + within).all(axis=1)
    return float(body.signed_distance(points[near]).min()) if near.any() else math.inf


def _edge_points(vertices: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Points along every edge of a mesh, EDGE_STEP apart or closer, its vertices among them.
    The least distance between two convex meshes is between a vertex or edge of one and the
    other, so these points measure it."""
    edges = np.unique(np.sort(np.concatenate([triangles[:, [0, 1]], triangles[:, [1, 2]],
                                              triangles[:, [2, 0]]]), axis=1), axis=0)
    start, end = vertices[edges[:, 0]].astype(float), vertices[edges[:, 1]].astype(float)
    steps = np.maximum(np.ceil(np.linalg.norm(end - start, axis=1) / EDGE_STEP), 1).astype(int)
    which = np.repeat(np.arange(len(edges)), steps + 1)
    first = np.repeat(np.cumsum(steps + 1) - (steps + 1), steps + 1)
    fraction = (np.arange(len(which)) - first) / steps[which]
    return start[which] + fraction[:, None] * (end[which] - start[which])


def _arrange(rng, spec: SceneSpec) -> list[_Body]:
    """The scene's objects, placed. Tipped ones are placed last, as they lean on the others."""
    count = int(rng.integers(spec.objects[0], spec.objects[1] + 1))
    kinds = [spec.classes[rng.integers(len(spec.classes))] for _ in range(count)]
    drawn = [(kind, _draw_pose(rng, {pose: spec.poses.get(pose, 0) for pose in KIND_POSES[kind]}))
             for kind in kinds]
    placed: list[_Body] = []
    for kind, pose in sorted(drawn, key=lambda item: item[1] == "tipped"):
        body = _place(rng, spec, kind, pose, placed)
        if body is None and pose == "tipped":  # nothing to lean on: rest on its own
            resting = {name: w for name, w in spec.poses.items() if name != "tipped"}
            body = _place(rng, spec, kind, _draw_pose(rng, resting or {"standing": 1}), placed)
        if body is None:
            raise InputError(f"could not place {count} objects apart in a {spec.area} m square: "
                             f"make the scene area larger or the objects fewer or smaller")
        placed.append(body)
    return placed


def _draw_pose(rng, weights: dict) -> str:
    """A pose drawn by its weight; "standing" when none weighs anything."""
    if not sum(weights.values()) > 0:
        return "standing"
    names = list(weights)
    p = np.array([weights[n] for n in names], dtype=float)
    return names[rng.choice(len(names), p=p / p.sum())]


def _place(rng, spec: SceneSpec, kind: str, pose: str, placed: list[_Body]) -> _Body | None:
    """An object of `kind` in `pose` placed among `placed`, or None when TRIES draws failed."""
    from shapes.kinds import get_kind

    supports = [i for i, body in enumerate(placed) if _holds_a_lean(body)]
    if pose == "tipped" and not supports:
        return None
    touching = bool(placed) and rng.random() < spec.touching
    for _ in range(TRIES):
        dims = get_kind(kind).sample_dims(rng, spec.primitives)
        if pose == "tipped":
            body = _lean(rng, spec, dims, placed, supports[rng.integers(len(supports))])
        elif touching:
            body = _against(rng, spec, _Body.of(_resting(rng, spec, kind, dims, pose), pose),
                            placed, int(rng.integers(len(placed))))
        else:
            body = _apart(rng, spec, _Body.of(_resting(rng, spec, kind, dims, pose), pose),
                          placed)
        if body is not None:
            return body
    return None


def _holds_a_lean(body: _Body) -> bool:
    """Whether an object can be leant on: it stands on a face (a box not itself leaning, a
    standing cylinder or cone)."""
    if body.pose == "tipped":
        return False
    return body.home.kind == "cube" or (body.home.kind != "sphere" and body.pose == "standing")


def _apart(rng, spec, body: _Body, placed) -> _Body | None:
    room = spec.area / 2 - body.reach
    if room < 0:
        return None
    body = body.moved_to(rng.uniform(-room, room, 2))
    return body if all(body.gap(other, spec.clearance) >= spec.clearance
                       for other in placed) else None


def _against(rng, spec, body: _Body, placed, neighbour: int) -> _Body | None:
    """The body slid toward placed[neighbour] from a random side until their gap is one drawn
    from spec.contact_gap."""
    azimuth = rng.uniform(0, 2 * math.pi)
    direction = np.array([math.cos(azimuth), math.sin(azimuth)])
    body = _slide(body, placed[neighbour], direction, rng.uniform(*spec.contact_gap))
    if body is None or not _fits(body, spec, placed, neighbour):
        return None
    return replace(body, touches=neighbour)


def _lean(rng, spec, dims, placed, support: int) -> _Body | None:
    """A box standing on the face across its longest side, its thinner other side toward
    placed[support], tilted toward it on a bottom edge and slid against it; None unless it
    would fall toward the support without it and rests on it above its centre of mass and past
    it (so the box lies between its two contacts)."""
    if dims.min() < LEAN_THINNEST:
        return None
    tilt, yaw = math.radians(rng.uniform(*spec.lean_deg)), rng.uniform(0, 2 * math.pi)
    longest = int(np.argmax(dims))
    holder = placed[support]
    thinner = min((i for i in range(3) if i != longest), key=lambda i: dims[i])
    # Tilting about world x moves the top toward -y; the yaw turns that toward the support.
    rotation = (_rot_z(yaw) @ Rotation.from_euler("x", tilt).as_matrix()
                @ _box_axes(longest, thinner))
    primitive = _on_table("cube", dims, rotation)
    toward = _rot_z(yaw)[:2, 1] * -1
    lever = _lever(primitive, toward)
    if lever <= TIP_MARGIN:
        return None
    body = _slide(_Body.of(primitive, "tipped"), holder, toward, LEAN_GAP / 2)
    if body is None or not _fits(body, spec, placed, support):
        return None
    points = body.edges + body.offset
    contact = points[np.argmin(np.abs(holder.signed_distance(points)))]
    if (contact[:2] - body.centre[:2]) @ toward <= 0 or contact[2] <= body.centre[2]:
        return None
    holds = -_lever(holder.primitive, -toward) * _volume(holder.primitive)
    if _volume(primitive) * lever > SUPPORT_MOMENT * holds:
        return None
    return replace(body, touches=support)


def _fits(body: _Body, spec, placed, neighbour: int) -> bool:
    """In the area, not overlapping the neighbour, and farther than contact_gap's upper end from
    every other placed object (so that it touches only the one it records)."""
    others = spec.contact_gap[1]
    return body.inside(spec.area) and all(
        body.gap(other, others) >= (0.0 if i == neighbour else others)
        for i, other in enumerate(placed))


def _slide(body: _Body, target: _Body, direction: np.ndarray, gap: float) -> _Body | None:
    """The body moved along the horizontal unit `direction` toward `target` until the gap between
    them is `gap` (within 0.01 mm); None when it passes the target without touching it."""
    span = body.reach + target.reach + gap + 0.01
    start = target.centre[:2] - direction * span
    within = gap + 0.001
    near, far = span, 0.0  # how far it has moved from `start`: at near the bodies overlap
    if body.moved_to(start + direction * near).gap(target, within) >= gap:
        return None
    while near - far > 1e-5:
        middle = (near + far) / 2
        if body.moved_to(start + direction * middle).gap(target, within) >= gap:
            far = middle
        else:
            near = middle
    return body.moved_to(start + direction * far)


# --- resting poses -----------------------------------------------------------------------------

def _resting(rng, spec: SceneSpec, kind: str, dims: np.ndarray, pose: str) -> Primitive:
    """A primitive standing or lying on the table at the origin, at a random yaw."""
    from shapes.kinds import get_kind

    yaw = _rot_z(rng.uniform(0, 2 * math.pi))
    if kind == "cube":
        longest = int(np.argmax(dims))
        up = longest if pose == "standing" else rng.choice([i for i in range(3) if i != longest])
        rotation = yaw @ _box_axes(up, rng.choice([i for i in range(3) if i != up]))
    else:  # a solid of revolution: its axis tilted as its kind lies, spun about it
        tilt = get_kind(kind).tilt(pose, dims, rng, spec.primitives)
        rotation = yaw @ Rotation.from_euler("XZ", [tilt, rng.uniform(0, 2 * math.pi)]).as_matrix()
    return _on_table(kind, dims, rotation)


def _box_axes(up: int, across: int) -> np.ndarray:
    """The rotation taking local axis `up` to world z and `across` to world y."""
    rotation = np.zeros((3, 3))
    rotation[2, up] = rotation[1, across] = 1.0
    third = 3 - up - across
    rotation[0, third] = 1.0
    rotation[0, third] = np.linalg.det(rotation)  # right-handed
    return rotation


def _on_table(kind: str, dims: np.ndarray, rotation: np.ndarray) -> Primitive:
    """The primitive with its lowest point on the table, its centre above the origin."""
    lying = Primitive(kind, np.asarray(dims, float), rotation, np.zeros(3))
    lowest = lying.mesh()[0][:, 2].min()
    return replace(lying, translation=np.array([0.0, 0.0, -float(lowest)]))


def _lever(primitive: Primitive, direction: np.ndarray) -> float:
    """How far the centre of mass lies past all the table contacts along the horizontal
    `direction` (> 0: it falls that way; < 0: minus its lever against tipping that way)."""
    vertices = primitive.mesh()[0]
    contacts = vertices[vertices[:, 2] < vertices[:, 2].min() + 1e-4, :2]
    return float(((_mass_centre(primitive)[:2] - contacts) @ direction).min())


def _mass_centre(primitive: Primitive) -> np.ndarray:
    """Of the solid: a cone's lies a quarter of its height above its base, the others' at the
    centre of their bounding box."""
    if primitive.kind != "cone":
        return primitive.translation
    return primitive.translation - primitive.rotation[:, 2] * primitive.dims[2] / 4


def _volume(primitive: Primitive) -> float:
    width, _, height = primitive.dims
    return {"cube": float(np.prod(primitive.dims)), "cylinder": math.pi / 4 * width**2 * height,
            "cone": math.pi / 12 * width**2 * height, "sphere": math.pi / 6 * width**3
            }[primitive.kind]


def _rot_z(angle: float) -> np.ndarray:
    return Rotation.from_euler("z", angle).as_matrix()


def _bumpy_floor(rng, area, bumps, cells=40):
    """A floor 1.5 times the area across, its height noisy, never above 0 under the area (so that
    the objects do not sink into it)."""
    size = area * 1.5
    u = np.linspace(-size / 2, size / 2, cells + 1)
    x, y = np.meshgrid(u, u, indexing="ij")
    z = rng.normal(0, bumps, x.shape)
    under = (np.abs(x) <= area / 2 + size / cells) & (np.abs(y) <= area / 2 + size / cells)
    z[under] = np.minimum(z[under], 0)
    vertices = np.stack([x.ravel(), y.ravel(), z.ravel()], 1).astype(np.float32)
    index = np.arange((cells + 1) ** 2).reshape(cells + 1, cells + 1)
    a, b, c, d = (index[:-1, :-1], index[1:, :-1], index[1:, 1:], index[:-1, 1:])
    triangles = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3),
                                np.stack([a, c, d], -1).reshape(-1, 3)]).astype(np.uint32)
    return vertices, triangles


# --- the command line ---------------------------------------------------------------------------

OPTIONS = {"out": str, "seed": int, "objects": int, "views": int}


def write_scene(out, scene: Scene, seed: int) -> None:
    """DIR/scene.pcd and DIR/truth.json (see the module's docstring), atomically."""
    from shapes.pcd import write_pcd

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_pcd(out / "scene.pcd", scene.points, {"object_id": scene.object_id.astype(np.int32)},
              scene.cameras[0])
    write_json(out / "truth.json", {
        "seed": seed, "frame": "world: metres, z up, the table top at z = 0",
        "cameras": scene.cameras, "noise_model": scene.noise_model,
        "objects": [{"id": i + 1, "kind": p.kind, "dims": p.dims, "rotation": p.rotation,
                     "translation": p.translation, "pose": pose,
                     "touches": None if other is None else other + 1,
                     "parameters": p.parameters()}
                    for i, (p, pose, other) in enumerate(zip(scene.primitives, scene.poses,
                                                              scene.touches, strict=True))]})


def parse_options(arguments: list[str]) -> dict:
    """`key=value` arguments of OPTIONS as typed values; `out` is required, seed defaults to 0."""
    options = {"seed": 0}
    for argument in arguments:
        key, equals, value = argument.partition("=")
        if not equals or key not in OPTIONS:
            raise InputError(f"unknown argument {argument!r} (known: "
                             f"{', '.join(f'{k}=...' for k in OPTIONS)})")
        try:
            options[key] = OPTIONS[key](value)
        except ValueError:
            raise InputError(f"{key} must be an integer, got {value!r}") from None
        if OPTIONS[key] is int and options[key] < (0 if key == "seed" else 1):
            raise InputError(f"{key} must be {'>= 0' if key == 'seed' else '>= 1'}, "
                             f"got {options[key]}")
    if not options.get("out"):
        raise InputError("out=DIR is required: the folder scene.pcd and truth.json go to")
    return options


def main(arguments: list[str]) -> None:
    try:
        options = parse_options(arguments)
        spec = SceneSpec()
        if "objects" in options:
            spec = replace(spec, objects=options["objects"])
        if "views" in options:
            spec = replace(spec, views=options["views"])
        started = time.perf_counter()
        scene = make_scene(np.random.default_rng(options["seed"]), spec)
        write_scene(options["out"], scene, options["seed"])
    except InputError as error:
        sys.exit(f"error: {error}")
    kinds = ", ".join(f"{p.kind} {pose}" for p, pose in zip(scene.primitives, scene.poses,
                                                              strict=True))
    print(f"wrote {len(scene.points)} points of {len(scene.primitives)} objects ({kinds}) to "
          f"{Path(options['out']).resolve()} in {time.perf_counter() - started:.1f} s "
          f"(seed {options['seed']})")


if __name__ == "__main__":
    main(sys.argv[1:])
