"""One scene through the whole chain: segmentation, classification, reconstruction, grasping.

The stages are exposed so that callers (the evaluation) reuse what they have already computed:
`segment` downsamples and segments a cloud, `process_segmented` classifies, fits and grasps each
object of a segmented scene (an object the classifier's rejector refused whole is `rejected` in its
result, with its open-set `score`: null without a rejector); `process_scene` chains them. Each
returns the scene's result (what `result.json` holds) and the arrays the figures are drawn from;
`write_outputs` writes result.json, PLY files and the pictures (a PNG preview, an HTML 3D view).
An object's grasp is the best of its candidates that passes the checks against the scan
(`pipeline.grasp_checks`, whose `grasp_fields` documents `grasp` and `grasp_rejected`).
"""

import time
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from pipeline import checks
from pipeline.classify import UNKNOWN, PartSpec, classify_object
from pipeline.grasp_checks import (
    ScanCheckSpec,
    choose_grasp,
    grasp_fields,
    gripper_reach,
    scan_view,
)
from pipeline.grasping import Gripper, ranked_grasps
from pipeline.io import Cloud, unit_length, voxel_downsample, write_ply
from pipeline.segmentation import SceneSegments, SceneSpec, point_spacing, segment_scene
from pipeline.viewer import palette, write_preview, write_scene_html
from shapes.atomic import atomic_path, write_json
from shapes.fitting import fit_primitive
from shapes.kinds import RECOVERY_KIND
from shapes.settings import build

# The point spacing (`point_spacing`: the side of each point's share of the surface) of a densely
# scanned surface after the voxel grid filter, per voxel edge (3.6-4.1 mm at 4 mm: every cloud of
# ../shared/real).
GRID_SPACING = 0.95
SPARSE = 1.25  # a cloud whose points lie farther apart than this times that is a sparser scan
MAX_LENGTH_SCALE = 4.0  # beyond, no scaling helps (a cloud in millimetres read as metres)


@dataclass(frozen=True)
class PipelineSpec:
    """The chain's parameters; `units` is the cloud files' length unit (every length here is in
    metres; `pipeline.io.in_metres` scales a cloud read in `units`). `scale_to_spacing`: a cloud
    sparser than the voxel grid leaves a dense scan (`length_scale`) is segmented, split into
    parts and checked with its neighbourhoods grown to match (`scaled`)."""

    units: str = "m"
    voxel_size: float = 0.004
    scale_to_spacing: bool = True
    scene: SceneSpec = field(default_factory=SceneSpec)
    parts: PartSpec = field(default_factory=PartSpec)
    gripper: Gripper = field(default_factory=Gripper)
    grasp_checks: ScanCheckSpec = field(default_factory=ScanCheckSpec)

    def __post_init__(self):
        unit_length(self.units)
        checks.positive("voxel_size", self.voxel_size)
        checks.flag("scale_to_spacing", self.scale_to_spacing)

    def length_scale(self, spacing: float) -> float:
        """How much sparser than a dense scan on the voxel grid a downsampled cloud whose points
        lie `spacing` apart (`point_spacing`) is: 1 up to SPARSE times the grid's spacing (or
        without scale_to_spacing), else the ratio, at most MAX_LENGTH_SCALE."""
        ratio = spacing / (GRID_SPACING * self.voxel_size)
        if not self.scale_to_spacing or not ratio > SPARSE:
            return 1.0
        return float(min(ratio, MAX_LENGTH_SCALE))

    def scaled(self, factor: float) -> "PipelineSpec":
        """The spec for a cloud `factor` times sparser: the radii its neighbourhoods are measured
        over (normals, DoN, clustering, region growing) and the pads' surface tolerance times
        `factor`, the least point counts of a support, an object, a piece, a part and a pad over
        its square, so that each still spans the same surface. Lengths that are the objects'
        (heights, gaps, the table's side) and the gripper stay."""
        if factor == 1:
            return self

        def fewer(count: int) -> int:
            return max(3, round(count / factor ** 2))

        scene, parts, pads = self.scene, self.parts, self.grasp_checks
        return replace(
            self,
            scene=replace(scene, normal_radius=scene.normal_radius * factor,
                          don_radius=scene.don_radius * factor,
                          tolerance=scene.tolerance * factor,
                          min_background=fewer(scene.min_background),
                          min_object=fewer(scene.min_object), min_piece=fewer(scene.min_piece)),
            parts=replace(parts, normal_radius=parts.normal_radius * factor,
                          min_part=fewer(parts.min_part)),
            grasp_checks=replace(pads, surface_tolerance=pads.surface_tolerance * factor,
                                 min_pad_points=fewer(pads.min_pad_points)))

    @classmethod
    def from_config(cls, config) -> "PipelineSpec":
        """From a config with units, voxel_size, scene, parts, gripper and grasp_checks
        (configs/pipeline.yaml); a wrong value raises InputError naming it as the config does
        (`scene.tolerance`)."""
        groups = {"scene": SceneSpec, "parts": PartSpec, "gripper": Gripper,
                  "grasp_checks": ScanCheckSpec}
        values = {name: build(kind, config.get(name), name) for name, kind in groups.items()}
        return cls(config.get("units", cls.units), config.get("voxel_size", cls.voxel_size),
                   config.get("scale_to_spacing", cls.scale_to_spacing), **values)


@dataclass(frozen=True)
class SegmentedScene:
    """A scene after the chain's first two stages: downsampled, then segmented."""

    cloud: Cloud  # the downsampled cloud
    segments: SceneSegments
    n_points: int  # of the cloud given to `segment`
    timings: dict
    spacing: float = float("nan")  # its points' (`point_spacing`)
    length_scale: float = 1.0  # PipelineSpec.length_scale of that spacing: what it was segmented at


def downsample(cloud: Cloud, spec: PipelineSpec) -> Cloud:
    """Stage 1: the voxel grid filter at spec.voxel_size (fields kept)."""
    return voxel_downsample(cloud, spec.voxel_size)


def segment(cloud: Cloud, spec: PipelineSpec, downsampled: bool = False) -> SegmentedScene:
    """Stages 1-2: downsample (unless `cloud` is `downsampled` already) and segment the scene, at
    the lengths its point spacing asks for (PipelineSpec.length_scale)."""
    tick = time.perf_counter()
    down = cloud if downsampled else downsample(cloud, spec)
    timings = {"downsample": time.perf_counter() - tick}
    tick = time.perf_counter()
    spacing = point_spacing(down.points)
    factor = spec.length_scale(spacing)
    segments = segment_scene(down.points, spec.scaled(factor).scene, cloud.viewpoint)
    timings["segmentation"] = time.perf_counter() - tick
    return SegmentedScene(down, segments, len(cloud), timings, spacing, factor)


def process_scene(cloud: Cloud, classifier, spec: PipelineSpec = PipelineSpec()) -> tuple[
        dict, dict]:
    """The whole chain on a cloud as read; see `process_segmented`."""
    return process_segmented(segment(cloud, spec), classifier, spec)


def process_segmented(scene: SegmentedScene, classifier,
                      spec: PipelineSpec = PipelineSpec()) -> tuple[dict, dict]:
    """Stages 3-5 on a segmented scene: each object classified, its primitive fitted, its grasp.

    Returns the scene's result and, for the figures, {"points", "object_of" (per point of the
    downsampled cloud, -1: none), "background", "primitives"}.
    """
    down, segments, spec = scene.cloud, scene.segments, spec.scaled(scene.length_scale)
    objects, object_of, primitives = [], np.full(len(down), -1), []
    times = {"classification": 0.0, "reconstruction": 0.0, "grasping": 0.0}
    for number, index in enumerate(segments.objects):
        object_of[index] = number
        points = down.points[index]
        tick = time.perf_counter()
        decision = classify_object(points, segments.up, classifier, spec.parts,
                                   segments.viewpoint)
        times["classification"] += time.perf_counter() - tick
        tick = time.perf_counter()
        kind = RECOVERY_KIND if decision.label == UNKNOWN else decision.label
        chosen = [p.index for p in decision.parts if p.label == kind and not decision.recovery]
        fit = fit_primitive(kind, points[np.concatenate(chosen)] if chosen else points,
                            refine=not decision.recovery)
        times["reconstruction"] += time.perf_counter() - tick
        primitives.append(fit.primitive)
        tick = time.perf_counter()
        # Several parts: the grasp goes through the whole object's centre, not the fitted part's.
        mass_centre = points.mean(axis=0) if len(decision.parts) > 1 else fit.primitive.translation
        view = scan_view(down.points, index, segments.viewpoint, fit.primitive.translation,
                         gripper_reach(fit.primitive.dims, spec.gripper, spec.grasp_checks),
                         segments.up, segments.support, spec.grasp_checks.occluded_depth,
                         segments.artefacts)
        chosen = choose_grasp(ranked_grasps(fit.primitive, segments.up, mass_centre, spec.gripper,
                                            segments.viewpoint, segments.support),
                              view, spec.gripper, spec.grasp_checks)
        times["grasping"] += time.perf_counter() - tick
        objects.append({
            "id": number, "n_points": len(index), "class": decision.label,
            "confidence": decision.confidence,
            "probabilities": np.asarray(decision.probabilities).tolist(),
            "iterations": decision.iterations, "recovery": decision.recovery,
            "rejected": decision.rejected, "score": decision.score,
            "parts": [{"n_points": len(p.index), "class": p.label, "confidence": p.confidence,
                       "iteration": p.iteration, "rejected": not p.accepted, "score": p.score}
                      for p in decision.parts],
            "primitive": {"kind": fit.primitive.kind, **fit.primitive.parameters(),
                          "residual": fit.residual, "dims": fit.primitive.dims.tolist(),
                          "rotation": fit.primitive.rotation.tolist(),
                          "translation": fit.primitive.translation.tolist()},
            **grasp_fields(chosen),
        })
    timings = scene.timings | times
    result = {"source": down.source, "n_points": scene.n_points, "n_downsampled": len(down),
              "up": segments.up.tolist(), "up_from": segments.up_from,
              "viewpoint": segments.viewpoint.tolist(),
              "point_spacing": scene.spacing,
              "length_scale": scene.length_scale,
              "background": {"n_points": len(segments.background)},
              "artefacts": {"n_points": len(segments.artefacts)},
              "objects": objects, "timings_s": {k: round(v, 4) for k, v in timings.items()},
              "spec": asdict(spec)}
    return result, {"points": down.points, "object_of": object_of,
                    "background": segments.background, "primitives": primitives}


def write_outputs(folder, result: dict, arrays: dict) -> None:
    """result.json, segments.ply (objects coloured, background grey), primitives.ply (the fitted
    shapes as meshes, coloured alike), grasps.ply, preview.png and scene.html (pipeline.viewer)."""
    folder.mkdir(parents=True, exist_ok=True)
    points, object_of = arrays["points"], arrays["object_of"]
    colours = palette(len(result["objects"]))
    point_colours = np.full((len(points), 3), 0.8)
    point_colours[object_of >= 0] = colours[object_of[object_of >= 0]]
    write_ply(folder / "segments.ply", points, point_colours)
    if arrays["primitives"]:
        _write_meshes(folder / "primitives.ply", arrays["primitives"], colours)
    grasps = [o["grasp"]["points"] for o in result["objects"] if o["grasp"]]
    if grasps:
        write_ply(folder / "grasps.ply", np.concatenate(grasps))
    write_preview(folder / "preview.png", result, arrays)
    write_scene_html(folder / "scene.html", result, arrays)
    write_json(folder / "result.json", result)


def _write_meshes(path, primitives, palette) -> None:
    import open3d as o3d

    mesh = o3d.geometry.TriangleMesh()
    for number, primitive in enumerate(primitives):
        vertices, triangles = primitive.mesh()
        part = o3d.geometry.TriangleMesh(o3d.utility.Vector3dVector(vertices.astype(float)),
                                         o3d.utility.Vector3iVector(triangles.astype(np.int32)))
        part.paint_uniform_color(palette[number])
        mesh += part
    with atomic_path(path) as tmp:
        if not o3d.io.write_triangle_mesh(str(tmp), mesh):
            raise OSError(f"could not write {path}")
