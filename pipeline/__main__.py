"""Hydra entry point: scanned scenes to classified objects and grasping points.

    python -m pipeline input=PATH [checkpoint=default] [merge=true] [sensor=kinect|laser]

PATH is a cloud file, a folder (each cloud file one scene) or a list `[a.pcd,b.pcd]`; with
`merge=true` a list is several views of one scene. Each scene's result.json, PLY files and PNG
preview go to RUN/SCENE/. A bad scene gets its reason in its result.json; the run goes on.
"""

import json
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, ListConfig, OmegaConf

from model.inference import Classifier
from pipeline.io import SUFFIXES, merge, read_cloud
from pipeline.scene import PipelineSpec, process_scene, write_outputs
from shapes import InputError
from shapes.atomic import atomic_path


def scenes(source, merge_views: bool) -> list[tuple[str, list[Path]]]:
    """(name, files) per scene."""
    if isinstance(source, list | ListConfig):
        files = [Path(p) for p in source]
        return [("+".join(p.stem for p in files), files)] if merge_views else \
            [(p.stem, [p]) for p in files]
    path = Path(source)
    if path.is_dir():
        return [(p.stem, [p]) for p in sorted(path.iterdir()) if p.suffix.lower() in SUFFIXES]
    return [(path.stem, [path])]


@hydra.main(version_base="1.3", config_path="../configs", config_name="pipeline")
def main(config: DictConfig) -> None:
    from tqdm import tqdm

    if config.input is None:
        sys.exit("error: input=PATH is required (a cloud file, a folder or a list)")
    try:
        spec = PipelineSpec.from_config(config)
        classifier = Classifier(config.checkpoint)
    except InputError as error:
        sys.exit(f"error: {error}")
    run = Path(HydraConfig.get().runtime.output_dir)
    work = scenes(OmegaConf.to_object(config.input) if isinstance(config.input, ListConfig)
                  else config.input, config.merge)
    if not work:
        sys.exit(f"error: no point cloud files in {config.input}")
    for name, files in tqdm(work, unit="scene", disable=not sys.stderr.isatty()):
        folder = run / name
        try:
            cloud = merge([read_cloud(f) for f in files])
            if len(cloud) < 2:
                raise InputError(f"{len(cloud)} finite point: too few for a scene")
            result, arrays = process_scene(cloud, classifier, spec)
            write_outputs(folder, result, arrays)
            found = ", ".join(f"{o['class']} ({o['confidence']:.2f})" for o in result["objects"])
            print(f"{name}: {found or 'no objects'}")
        except InputError as error:
            folder.mkdir(parents=True, exist_ok=True)
            with atomic_path(folder / "result.json") as tmp:
                tmp.write_text(json.dumps({"source": [str(f) for f in files],
                                           "error": str(error), "objects": []}, indent=2))
            print(f"{name}: skipped: {error}")


if __name__ == "__main__":
    main()
