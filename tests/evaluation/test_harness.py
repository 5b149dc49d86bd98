"""The evaluation's scenes: a scene is scored with all its labelled objects or not at all."""

import numpy as np

from evaluation.harness import SceneCache, labelled_scenes
from evaluation.labels import read_manifest
from pipeline.scene import PipelineSpec


def _write_labelled_pcd(path, labels):
    rows = "\n".join(f"{i * 0.01} 0 0 {label}" for i, label in enumerate(labels))
    path.write_text("VERSION .7\nFIELDS x y z label\nSIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\n"
                    f"WIDTH {len(labels)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
                    f"POINTS {len(labels)}\nDATA ascii\n{rows}\n")


def test_a_scene_is_evaluated_with_all_its_objects_or_listed_as_not_evaluated(tmp_path):
    for name in ("whole.pcd", "bad_row.pcd", "missing_object.pcd"):
        _write_labelled_pcd(tmp_path / name, [0] * 5 + [1] * 5 + [2] * 5)
    manifest = tmp_path / "manifest.csv"
    manifest.write_text("cloud,labels,class,note\n"
                        "whole.pcd,1-1,cube,\nwhole.pcd,2-2,sphere,\n"
                        "bad_row.pcd,1-1,cube,\nbad_row.pcd,2-2,pyramid,\n"
                        "missing_object.pcd,1-1,cube,\nmissing_object.pcd,7-7,cone,\n")
    read = read_manifest(manifest)
    assert read.incomplete == {tmp_path / "bad_row.pcd"}
    scenes, problems = labelled_scenes(read, SceneCache(PipelineSpec(voxel_size=0.001)))
    assert [s.name for s in scenes] == ["whole.pcd"]
    assert [(kind, index.tolist()) for kind, index in scenes[0].objects] == [
        ("cube", list(range(5, 10))), ("sphere", list(range(10, 15)))]
    assert problems == [
        "bad_row.pcd: scene not evaluated: a manifest row of it is bad",
        f"missing_object.pcd: scene not evaluated: {tmp_path / 'missing_object.pcd'}: no point "
        "has a label in 7-7"]
    assert np.isfinite(scenes[0].cloud.points).all()


def test_a_manifest_cloud_in_millimetres_is_read_in_metres(tmp_path):
    _write_labelled_pcd(tmp_path / "scan.pcd", [0] * 5)  # 5 points 0.01 apart along x
    metres = SceneCache(PipelineSpec(voxel_size=1e-6)).cloud(tmp_path / "scan.pcd")
    millimetres = SceneCache(PipelineSpec(units="mm", voxel_size=1e-6)).cloud(tmp_path / "scan.pcd")
    assert len(metres) == len(millimetres) == 5
    assert np.allclose(millimetres.points, metres.points / 1000)


def test_a_cut_out_object_takes_up_and_viewpoint_from_its_frame(tmp_path):
    from pipeline.io import write_ply
    from pipeline.segmentation import camera_up
    from tests.pipeline.test_segmentation import _in_camera_frame, _sphere

    ball = _sphere(3000, 0.05, (0, 0, 0.05))
    seen = _in_camera_frame(ball)[:, 2] < 0.8  # the half facing a camera at -y, above
    write_ply(tmp_path / "camera.ply", _in_camera_frame(ball)[seen])
    write_ply(tmp_path / "world.ply", ball[seen])  # on its world frame's origin, z up
    cache = SceneCache(PipelineSpec())
    up, frame, viewpoint = cache.frame(tmp_path / "camera.ply", None)
    assert frame == "camera" and np.allclose(up, camera_up(45.0)) and not np.any(viewpoint)
    up, frame, viewpoint = cache.frame(tmp_path / "world.ply", None)
    assert frame == "z_up" and np.allclose(up, [0, 0, 1])
    assert viewpoint[2] > 0.5 and viewpoint[1] < 0  # above it, on the camera's side


def test_a_written_manifest_reads_back_as_its_objects(tmp_path):
    from evaluation.labels import LabelledObject, write_manifest

    objects = [LabelledObject(tmp_path / "scenes" / "a.pcd", (20, 29), "cube", "boxes"),
               LabelledObject(tmp_path / "b.pcd", None, "other", "a bowl, cut out")]
    write_manifest(tmp_path / "manifest.csv", objects)
    read = read_manifest(tmp_path / "manifest.csv")
    assert read.objects == objects and read.problems == []
    lines = (tmp_path / "manifest.csv").read_text().splitlines()
    assert lines[1] == "scenes/a.pcd,20-29,cube,boxes"


def test_a_derived_manifest_writes_every_cloud_inside_its_folder(tmp_path):
    from evaluation.labels import derive_manifest

    scans = tmp_path / "elsewhere" / "scans"
    scans.mkdir(parents=True)
    listing = tmp_path / "lists"
    listing.mkdir()
    # One cloud by an absolute path, one through '..': neither lies below the manifest's folder.
    (listing / "manifest.csv").write_text(f"cloud,labels,class,note\n{scans / 'a.pcd'},all,cube,\n"
                                          "../elsewhere/scans/b.pcd,20-29,sphere,\n")

    def copy(source, target):
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(source.name)
        return "copied"

    manifest = derive_manifest(listing / "manifest.csv", tmp_path / "out", copy)
    assert sorted(p.name for p in (tmp_path / "out").rglob("*.pcd")) == ["a.pcd", "b.pcd"]
    assert [item.cloud for item in read_manifest(manifest).objects] == [
        tmp_path / "out" / "a.pcd", tmp_path / "out" / "b.pcd"]
