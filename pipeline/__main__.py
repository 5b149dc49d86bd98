"""Hydra entry point: scanned scenes to classified objects and grasping points.

    python -m pipeline input=PATH [checkpoint=default|RUN|geometric] [rejector=beside|null|FILE]
                      [merge=true] [units=m|cm|mm] [lengths=kinect|laser]

PATH is a cloud file, a folder (each cloud file one scene) or a list `[a.pcd,b.pcd]`; with
`merge=true` a list is several views of one scene; `units` is the files' length unit (the outputs
are in metres, as every length of the config). Each scene's result.json, PLY files, PNG
preview and scene.html (its 3D view) go to RUN/SCENE/. A bad scene gets its reason in its
result.json; the run goes on, and ends with a summary line ("3 scenes: 2 done, 1 failed"); it
exits 1 when no scene was done. A wrong config value stops the run before its first scene.

SCENE is the file's stem (merged views: the stems joined by `+`), with every character but
letters, digits and `._+-` replaced by `_`, leading dots dropped (never `.`, `..` or hidden) and
`scene` when nothing is left. Scenes of one run whose names collide (`s.pcd`, `s.xyz`) keep their
extension (`s_pcd`, `s_xyz`); a name still taken gets `_2`, `_3`, ...

`checkpoint=geometric` classifies by fitting the four primitives instead (pipeline.geometric).
"""

import re
import sys
from collections import Counter
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, ListConfig, OmegaConf

from pipeline import checks
from pipeline.classify import load_classifier
from pipeline.io import SUFFIXES, in_metres, merge, read_cloud
from pipeline.scene import PipelineSpec, process_scene, write_outputs
from shapes import InputError, run_entry_point
from shapes.atomic import write_json

UNSAFE = re.compile(r"[^A-Za-z0-9._+-]")
CUTOUT_NOTES = {"camera": " (no support surface: up from the camera)",
                "z_up": " (no support surface: up is the cloud's z axis)"}
MAX_NAME = 100  # characters: many merged views must not pass the file system's 255 bytes


def scenes(source, merge_views: bool) -> list[tuple[str, list[Path]]]:
    """(folder name, files) per scene."""
    if isinstance(source, list | ListConfig):
        files = [Path(p) for p in source]
        groups = [files] if merge_views else [[p] for p in files]
    elif (path := Path(source)).is_dir():
        groups = [[p] for p in sorted(path.iterdir()) if p.suffix.lower() in SUFFIXES]
    else:
        groups = [[path]]
    return list(zip(scene_names(groups), groups, strict=True))


def scene_names(groups: list[list[Path]]) -> list[str]:
    """One safe folder name per scene (its files), unique in the run (the module's docstring)."""
    stems = [safe_name("+".join(p.stem for p in files)) for files in groups]
    # Case-folded: on a case-insensitive file system `S` and `s` are one folder.
    repeated = Counter(stem.casefold() for stem in stems)
    names = [safe_name(f"{stem}_{files[0].suffix[1:]}")
             if repeated[stem.casefold()] > 1 and files[0].suffix else stem
             for stem, files in zip(stems, groups, strict=True)]
    taken, unique = set(), []
    for name in names:
        candidate, number = name, 1
        while candidate.casefold() in taken:
            number += 1
            candidate = f"{name}_{number}"
        taken.add(candidate.casefold())
        unique.append(candidate)
    return unique


def safe_name(name: str) -> str:
    """`name` as one folder name: safe characters only, never empty, `.`, `..` or hidden."""
    return UNSAFE.sub("_", name).lstrip(".")[:MAX_NAME] or "scene"


def scene_folder(run: Path, name: str) -> Path:
    """RUN/name, refused unless it lies right inside the run folder (a link out of it, say)."""
    folder = (run / name).resolve()
    if folder.parent != run.resolve():
        raise InputError(f"scene folder {run / name} lies outside the run folder {run}")
    return folder


@hydra.main(version_base="1.3", config_path="../configs", config_name="pipeline")
def main(config: DictConfig) -> None:
    from tqdm import tqdm

    if config.input is None:
        sys.exit("error: input=PATH is required (a cloud file, a folder or a list)")
    try:
        spec = PipelineSpec.from_config(config)
        checks.flag("merge", config.merge)
        run = Path(HydraConfig.get().runtime.output_dir)
        work = [(name, files, scene_folder(run, name)) for name, files in scenes(
            OmegaConf.to_object(config.input) if isinstance(config.input, ListConfig)
            else config.input, config.merge)]
        if not work:
            raise InputError(f"no point cloud files in {config.input}")
        classifier = load_classifier(config.checkpoint, config.rejector, config.symmetric)
    except InputError as error:
        sys.exit(f"error: {error}")
    failed = 0
    for name, files, folder in tqdm(work, unit="scene", disable=not sys.stderr.isatty()):
        try:
            cloud = in_metres(merge([read_cloud(f) for f in files]), spec.units)
            if len(cloud) < 2:
                raise InputError(f"{len(cloud)} finite point: too few for a scene")
            result, arrays = process_scene(cloud, classifier, spec)
            write_outputs(folder, result, arrays)
            found = ", ".join(f"{o['class']} ({o['confidence']:.2f})" for o in result["objects"])
            note = CUTOUT_NOTES.get(result["up_from"], "")
            if result["length_scale"] != 1:
                note += (f" (a point per {result['point_spacing'] * 1000:.1f} mm square: "
                         f"lengths x{result['length_scale']:.2f})")
            print(f"{name}: {found or 'no objects'}{note}")
        except InputError as error:
            failed += 1
            folder.mkdir(parents=True, exist_ok=True)
            write_json(folder / "result.json", {"source": [str(f) for f in files],
                                                "error": str(error), "objects": []})
            print(f"{name}: skipped: {error}")
    done = len(work) - failed
    print(f"{len(work)} scene{'' if len(work) == 1 else 's'}: {done} done, {failed} failed")
    if not done:
        sys.exit("error: no scene was done")

if __name__ == "__main__":
    run_entry_point(main)
