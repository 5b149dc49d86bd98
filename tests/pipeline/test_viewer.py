"""The pictures of a scene's result: scene.html's figure, read without a browser and drawn by a real
headless one, the gripper drawn at a grasp's pose, and preview.png's labels of objects close
together."""

import json
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pytest

from model.figures import pyplot
from pipeline.grasping import Gripper
from pipeline.viewer import (
    MAX_TRACE_POINTS,
    gripper_mesh,
    object_label,
    palette,
    preview_figure,
    scene_figure,
)
from shapes.primitives import Primitive

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync"]


def _object(number, kind, confidence, grasp=None, rejected=False, recovery=False):
    return {"id": number, "n_points": 100, "class": kind, "confidence": confidence,
            "rejected": rejected, "score": 0.12 if rejected else None, "recovery": recovery,
            "primitive": {"kind": "cube" if recovery else kind, "residual": 0.002},
            "grasp": grasp}


def _boxes_scene(centres, background=500, size=0.04):
    """A result and its arrays: boxes of `size` standing at `centres` (x, y) on a table, z up;
    the first has a grasp across x, the last is unknown and refused by the rejector."""
    rng = np.random.default_rng(0)
    primitives = [Primitive("cube", np.full(3, size), np.eye(3), np.array([x, y, size / 2]))
                  for x, y in centres]
    clouds = [p.sample_surface(200, rng) for p in primitives]
    table = np.c_[rng.uniform(-0.3, 0.3, (background, 2)), np.zeros(background)]
    grasp = {"points": [[centres[0][0] - size / 2, centres[0][1], size / 2],
                        [centres[0][0] + size / 2, centres[0][1], size / 2]],
             "width": size, "score": 0.9, "approach": [0.0, 0.0, -1.0]}
    objects = [_object(n, "cube", 0.97, grasp if n == 0 else None) for n in range(len(centres))]
    objects[-1] = _object(len(centres) - 1, "unknown", 0.41, rejected=True, recovery=True)
    objects[-1]["grasp_rejected"] = {"reason": "too_wide"}
    result = {"source": "boxes", "up": [0.0, 0.0, 1.0], "objects": objects,
              "spec": {"gripper": asdict(Gripper())}}
    arrays = {"points": np.concatenate([table, *clouds]),
              "object_of": np.repeat(np.arange(-1, len(centres)), [background] + [200] * len(
                  centres)), "primitives": primitives}
    return result, arrays


def test_the_figure_has_a_trace_per_points_primitive_and_gripper_with_their_hover_text():
    result, arrays = _boxes_scene([(-0.1, 0.0), (0.1, 0.0)])
    traces = scene_figure(result, arrays).data
    assert [t.type for t in traces] == ["scatter3d", "scatter3d", "mesh3d", "mesh3d",
                                        "scatter3d", "mesh3d"]
    background, cube, cube_mesh, gripper, unknown, unknown_mesh = traces
    assert background.name == "background" and len(background.x) == 500
    assert background.marker.size < cube.marker.size
    assert "0: cube 0.97" in cube.hovertemplate and "grasp: width 4.0 cm" in cube.hovertemplate
    assert "fitted cube, residual 2.0 mm" in cube_mesh.hovertemplate
    assert "grasp of object 0" in gripper.hovertemplate
    assert unknown.name == "1: unknown 0.41 rejected (score 0.12), box fitted"
    assert "no grasp: too_wide" in unknown.hovertemplate
    assert "fitted cube" in unknown_mesh.hovertemplate and unknown_mesh.color == "rgb(255,127,14)"
    assert cube.marker.color == cube_mesh.color == "rgb(31,119,180)"  # tab10's first colour
    assert 0 < cube_mesh.opacity < 1 and len(cube_mesh.i) == len(arrays["primitives"][0].mesh()[1])
    # An object's points, primitive and gripper are shown and hidden together from the legend.
    assert cube.legendgroup == cube_mesh.legendgroup == gripper.legendgroup == "object 0"
    assert unknown.legendgroup == "object 1"


def test_a_large_background_is_thinned_and_objects_are_not():
    result, arrays = _boxes_scene([(-0.1, 0.0), (0.1, 0.0)], background=3 * MAX_TRACE_POINTS)
    background, cube = scene_figure(result, arrays).data[:2]
    assert len(background.x) == MAX_TRACE_POINTS and len(cube.x) == 200


def test_the_gripper_closes_on_the_contacts_from_behind_the_approach():
    gripper = Gripper(pad_size=0.02, finger_length=0.1, finger_thickness=0.01)
    grasp = {"points": [[0.0, -0.03, 0.05], [0.0, 0.03, 0.05]], "approach": [0.0, 0.0, -1.0]}
    vertices, triangles = gripper_mesh(grasp, gripper)
    assert vertices.shape == (32, 3) and triangles.shape == (48, 3) and triangles.max() == 31
    fingers = vertices[:16]
    # Outside the contacts across the grasp line, a pad wide, the tips a half pad past the contacts.
    for finger, side in ((fingers[:8], -1), (fingers[8:], 1)):
        assert np.allclose(sorted({round(side * y, 6) for y in finger[:, 1]}), [0.03, 0.04])
        assert np.allclose(sorted({round(x, 6) for x in finger[:, 0]}), [-0.01, 0.01])
        assert np.isclose(finger[:, 2].min(), 0.04) and np.isclose(finger[:, 2].max(), 0.14)
    # The palm and the wrist lie behind the fingers, back along the approach (here: above).
    assert vertices[16:, 2].min() >= 0.14 - 1e-9 and np.isclose(vertices[:, 2].max(), 0.2)


def _label_boxes(figure):
    figure.tight_layout()
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    return [text.get_bbox_patch().get_window_extent(renderer) for text in figure.axes[0].texts]


@pytest.mark.parametrize("centres", [
    [(0.0, 0.0), (0.05, 0.0)],  # two 4 cm boxes 1 cm apart along x
    [(0.0, 0.0), (0.0, 0.05)],  # along y
    [(0.0, 0.0), (0.0, 0.05), (0.0, 0.1), (0.0, 0.15), (0.0, 0.2)],  # a row
    [(0.0, 0.0), (0.05, 0.0), (0.1, 0.0), (0.05, 0.05)],  # a row and a neighbour
], ids=["pair-x", "pair-y", "row", "row-and-one"])
def test_preview_labels_of_objects_1_cm_apart_do_not_overlap(centres):
    result, arrays = _boxes_scene(centres)
    figure = preview_figure(result, arrays)
    boxes = _label_boxes(figure)
    assert len(boxes) == len(centres)
    for a in range(len(boxes)):
        assert figure.bbox.contains(boxes[a].x0, boxes[a].y0)
        assert figure.bbox.contains(boxes[a].x1, boxes[a].y1)
        for b in range(a):
            assert not boxes[a].overlaps(boxes[b]), (a, b)
    pyplot().close(figure)


def test_labels_at_the_objects_centres_would_overlap():
    # What the test above guards against: the same labels drawn at the centres of boxes 1 cm apart
    # (along y: side by side in the preview, whose x is the world's -y).
    result, arrays = _boxes_scene([(0.0, 0.0), (0.0, 0.05)])
    figure = preview_figure(result, arrays)
    for text in figure.axes[0].texts:
        text.set_position(text.xy)
        text.set_anncoords("data")
        text.set_horizontalalignment("left")
    boxes = _label_boxes(figure)
    assert boxes[0].overlaps(boxes[1])
    pyplot().close(figure)


def _scene_colours(png: Path, legend_left: float) -> np.ndarray:
    """The RGB colours (0..255, rows x columns x 3) of a screenshot left of the legend: what WebGL
    drew."""
    from matplotlib.image import imread

    return imread(png)[:, :int(legend_left), :3] * 255


@pytest.mark.slow
def test_scene_html_of_a_generated_scene_loads_and_draws_in_a_headless_browser(tmp_path):
    if not CHROMIUM.is_file():
        pytest.skip(f"no {CHROMIUM}: `make setup` as root installs it (apt-get install chromium)")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="playwright is not installed (the project's dev extra)")
    from model.inference import Classifier
    from pipeline.io import Cloud
    from pipeline.scene import process_scene, write_outputs
    from shapes.scenes import APART, make_scene

    # Objects apart and 6-20 cm, so that each one's colour shows in the page's default view.
    scene = make_scene(np.random.default_rng(1), replace(APART, views=2))
    cloud = Cloud(scene.points, viewpoint=scene.cameras[0], source="generated")
    result, arrays = process_scene(cloud, Classifier("default"))
    write_outputs(tmp_path / "scene", result, arrays)
    page_file = tmp_path / "scene" / "scene.html"
    assert not [p for p in page_file.parent.iterdir() if p.name.startswith(".")]  # no temp left
    written = json.loads((tmp_path / "scene" / "result.json").read_text())
    assert len(written["objects"]) >= 2
    expected = 1 + 2 * len(written["objects"]) + sum(o["grasp"] is not None
                                                      for o in written["objects"])
    problems = []
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        page = browser.new_page(viewport={"width": 1000, "height": 800})
        page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda error: problems.append(str(error)))
        page.goto(page_file.as_uri())
        page.wait_for_function("() => document.querySelector('.js-plotly-plot')?._fullLayout"
                               " && document.querySelector('.js-plotly-plot canvas')")
        page.wait_for_timeout(1000)  # WebGL draws on the next animation frames
        traces = page.evaluate("() => document.querySelector('.js-plotly-plot').data.length")
        legend_left = page.evaluate(
            "() => document.querySelector('.js-plotly-plot .legend').getBoundingClientRect().x")
        drawn = page.evaluate("() => [document.querySelectorAll('.js-plotly-plot canvas').length,"
                              " document.querySelectorAll('.js-plotly-plot svg').length]")
        page.screenshot(path=tmp_path / "page.png")
        # Not blank: the background's grey and every object's colour are in the 3D view.
        pixels = _scene_colours(tmp_path / "page.png", legend_left)
        near = [np.abs(pixels - colour).max(axis=2) < 12
                for colour in [(180, 180, 180), *(255 * palette(len(written["objects"])))]]
        assert all(mask.sum() > 20 for mask in near), [mask.sum() for mask in near]
        # The mouse over the first object shows its label.
        rows, columns = np.nonzero(near[1])
        page.mouse.move(float(columns[len(rows) // 2]), float(rows[len(rows) // 2]))
        page.wait_for_timeout(300)
        hover = page.evaluate("() => [...document.querySelectorAll('.hovertext')]"
                              ".map(e => e.textContent).join(' ')")
        browser.close()
    assert problems == []
    assert traces == expected and drawn[0] >= 1 and drawn[1] >= 1
    assert object_label(written["objects"][0]) in hover
