"""The pictures of one scene's result: scene.html (interactive, 3D) and preview.png (from above).

Both are drawn from a scene's result (what result.json holds) and the arrays `process_segmented`
returns, with one colour per object (`palette`) and one label per object (`object_label`).

scene.html is a Plotly page with its JavaScript inline: it opens from the file in any browser, with
no server and no network, and can be copied alone. It holds the points coloured by object (the
background grey and smaller, thinned to `MAX_TRACE_POINTS`), each fitted primitive as a translucent
mesh in its object's colour, each grasp as a parallel-jaw gripper at its pose (`gripper_mesh`) and,
on hover, each object's id, class and confidence. Clicking an object in the legend hides or shows
its points, primitive and gripper together.

preview.png shows the scene from above its support plane, the grasps as lines; each object's label
sits in a column beside the map, joined to the object by a leader line, so that the labels of
neighbouring objects never cover each other.
"""

import numpy as np

from pipeline.classify import up_frame
from pipeline.grasping import Gripper
from shapes.atomic import atomic_path

MAX_TRACE_POINTS = 20_000  # per trace of the page: a Kinect frame's background is ~10x that
BACKGROUND = "#b4b4b4"
GRIPPER = "#303030"
LABEL_GAP_PT = 16  # between the centres of stacked labels: an 8 pt line in its box, and air


def palette(count: int) -> np.ndarray:
    """`count` RGB colours (0..1), matplotlib's tab10 cycled."""
    import matplotlib

    return np.array([matplotlib.colormaps["tab10"](i % 10)[:3] for i in range(max(count, 1))])


def object_label(item: dict) -> str:
    """An object of result.json in a line: `2: cylinder 0.97`, with what became of it when the
    classifier was unsure (`unknown`, gripped by its bounding box) or the rejector refused it."""
    label = f"{item['id']}: {item['class']} {item['confidence']:.2f}"
    if item["rejected"]:
        label += " rejected" + ("" if item["score"] is None else f" (score {item['score']:.2f})")
    if item["recovery"]:
        label += ", box fitted"
    return label


def write_scene_html(path, result: dict, arrays: dict) -> None:
    """scene.html of a scene, atomically (see the module's docstring)."""
    figure = scene_figure(result, arrays)
    with atomic_path(path) as tmp:
        figure.write_html(tmp, include_plotlyjs=True, full_html=True,
                          config={"displaylogo": False})


def scene_figure(result: dict, arrays: dict):
    """The page's figure: a background trace, then per object its points, its primitive's mesh
    and, when it has one, its gripper."""
    import plotly.graph_objects as go

    points, object_of = arrays["points"].astype(np.float32), arrays["object_of"]
    colours = [_css(c) for c in palette(len(result["objects"]))]
    gripper = Gripper(**result["spec"]["gripper"])
    traces = [_points_trace(points[object_of < 0], "background", BACKGROUND, 1.5,
                            "background<extra></extra>")]
    for item, primitive in zip(result["objects"], arrays["primitives"], strict=True):
        label, colour, group = object_label(item), colours[item["id"]], f"object {item['id']}"
        about = f"{item['n_points']} points<br>{_grasp_line(item)}"
        traces.append(_points_trace(points[object_of == item["id"]], label, colour, 2,
                                    f"<b>{label}</b><br>{about}<extra></extra>", group))
        fitted = item["primitive"]
        vertices, triangles = primitive.mesh()
        traces.append(_mesh_trace(vertices, triangles, colour, 0.5, group,
                                  f"<b>{label}</b><br>fitted {fitted['kind']}, residual "
                                  f"{1000 * fitted['residual']:.1f} mm<extra></extra>"))
        if item["grasp"]:
            traces.append(_mesh_trace(*gripper_mesh(item["grasp"], gripper), GRIPPER, 0.8, group,
                                      f"<b>grasp of {group}</b><br>{about}<extra></extra>"))
    figure = go.Figure(traces)
    figure.update_layout(
        title=f"{result['source']}: {len(result['objects'])} objects",
        margin={"l": 0, "r": 0, "t": 40, "b": 0}, legend={"itemsizing": "constant"},
        scene={"aspectmode": "data", "camera": _camera(points, np.array(result["up"]))})
    return figure


def _grasp_line(item: dict) -> str:
    grasp = item["grasp"]
    if grasp:
        return f"grasp: width {100 * grasp['width']:.1f} cm, score {grasp['score']:.2f}"
    rejected = item.get("grasp_rejected")
    return "no grasp" + (f": {rejected['reason']}" if rejected else "")


def gripper_mesh(grasp: dict, gripper: Gripper) -> tuple[np.ndarray, np.ndarray]:
    """A parallel-jaw gripper at a grasp's pose as one triangle mesh (vertices, triangles).

    Each finger is a box outside its contact, `finger_thickness` across the grasp line and
    `pad_size` wide, reaching `finger_length` back along the approach from its tip, which lies
    half a pad beyond the contact (the pad centred on it); the palm joins the fingers' backs and a
    wrist goes on back from its middle."""
    contacts = np.asarray(grasp["points"], float)
    approach = np.asarray(grasp["approach"], float)
    line = (contacts[1] - contacts[0]) / np.linalg.norm(contacts[1] - contacts[0])
    frame = np.stack([line, np.cross(approach, line), approach], axis=1)  # columns
    thick, pad, length = gripper.finger_thickness, gripper.pad_size, gripper.finger_length
    back = pad / 2 - length  # the fingers' back ends, along the approach from the contacts
    half_span = np.linalg.norm(contacts[1] - contacts[0]) / 2 + thick
    middle = contacts.mean(axis=0)
    boxes = [(contact + side * thick / 2 * line + (pad / 2 - length / 2) * approach,
              (thick / 2, pad / 2, length / 2))
             for contact, side in ((contacts[0], -1), (contacts[1], 1))]
    boxes.append((middle + (back - thick / 2) * approach, (half_span, pad / 2, thick / 2)))
    boxes.append((middle + (back - thick - length / 4) * approach, (thick / 2, thick / 2,
                                                                     length / 4)))
    parts = [_box(centre, frame, np.array(half)) for centre, half in boxes]
    vertices = np.concatenate([v for v, _ in parts])
    triangles = np.concatenate([t + 8 * i for i, (_, t) in enumerate(parts)])
    return vertices, triangles


def write_preview(path, result: dict, arrays: dict) -> None:
    """preview.png of a scene (see the module's docstring)."""
    from model.figures import save_figure

    save_figure(preview_figure(result, arrays), path, dpi=100)


def preview_figure(result: dict, arrays: dict):
    """The preview's figure (the caller saves and closes it)."""
    from model.figures import pyplot

    plt = pyplot()
    colours = palette(len(result["objects"]))
    object_of = arrays["object_of"]
    rotation = up_frame(np.array(result["up"]))
    flat = arrays["points"] @ rotation.T
    figure, axes = plt.subplots(figsize=(9, 7))
    axes.scatter(flat[object_of < 0, 0], flat[object_of < 0, 1], s=0.2, c="0.8")
    centres = {}
    for item in result["objects"]:
        mine = flat[object_of == item["id"], :2]
        centres[item["id"]] = mine.mean(axis=0)
        axes.scatter(mine[:, 0], mine[:, 1], s=0.5, color=colours[item["id"]])
        if item["grasp"]:
            ends = np.array(item["grasp"]["points"]) @ rotation.T
            axes.plot(ends[:, 0], ends[:, 1], "k-o", markersize=3)
    _label_columns(axes, result["objects"], centres, colours)
    axes.set_aspect("equal", adjustable="datalim")  # the box stays where the layout puts it
    axes.set_title(f"{result['source']}: {len(result['objects'])} objects")
    return figure


def _label_columns(axes, objects: list[dict], centres: dict, colours) -> None:
    """Each object's label beside the map, with a leader line to its centre: the left half of the
    objects (by x) in a column on the left, the others on the right, each column in the objects'
    order from top to bottom, stacked LABEL_GAP_PT apart around the map's middle height. The
    positions are in points from the map's sides, so they hold whatever size the map is drawn at."""
    from matplotlib.text import OffsetFrom

    by_x = sorted(objects, key=lambda item: centres[item["id"]][0])
    half = len(by_x) // 2
    for column, side, offset, align in ((by_x[:half], 0.0, -12, "right"),
                                        (by_x[half:], 1.0, 12, "left")):
        column = sorted(column, key=lambda item: -centres[item["id"]][1])
        anchor = OffsetFrom(axes, (side, 0.5), unit="points")
        for row, item in enumerate(column):
            colour = colours[item["id"]]
            axes.annotate(
                object_label(item), centres[item["id"]], fontsize=8, ha=align, va="center",
                xytext=(offset, ((len(column) - 1) / 2 - row) * LABEL_GAP_PT),
                textcoords=anchor, annotation_clip=False,
                bbox={"boxstyle": "round,pad=0.25", "fc": "white", "ec": colour, "lw": 0.8},
                arrowprops={"arrowstyle": "-", "color": colour, "lw": 0.8, "shrinkB": 0})


def _points_trace(points, name, colour, size, hover, group=None):
    import plotly.graph_objects as go

    shown = points[np.random.default_rng(0).choice(len(points), MAX_TRACE_POINTS, replace=False)
                   ] if len(points) > MAX_TRACE_POINTS else points
    return go.Scatter3d(x=shown[:, 0], y=shown[:, 1], z=shown[:, 2], mode="markers", name=name,
                        marker={"size": size, "color": colour}, hovertemplate=hover,
                        legendgroup=group)


def _mesh_trace(vertices, triangles, colour, opacity, group, hover):
    import plotly.graph_objects as go

    vertices, triangles = np.asarray(vertices, np.float32), np.asarray(triangles, np.int32)
    return go.Mesh3d(x=vertices[:, 0], y=vertices[:, 1], z=vertices[:, 2], i=triangles[:, 0],
                     j=triangles[:, 1], k=triangles[:, 2], color=colour, opacity=opacity,
                     flatshading=True, hovertemplate=hover, legendgroup=group, showlegend=False)


def _box(centre, frame, half) -> tuple[np.ndarray, np.ndarray]:
    """A box's 8 corners (centre + frame @ (+-half)) and its 12 triangles."""
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])
    triangles = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                          [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    return centre + (signs * half) @ frame.T, triangles


def _camera(points, up) -> dict:
    """Plotly's camera: `up` upward, the eye 45 degrees above the scene, on the side of the
    sensor for a cloud in its camera's frame (the sensor at the origin, off to one side)."""
    up = up / np.linalg.norm(up)
    toward = -points.mean(axis=0) if len(points) else np.zeros(3)
    toward = toward - (toward @ up) * up
    if np.linalg.norm(toward) < 0.2:  # the origin under the scene: its frame is not a camera's
        toward = np.eye(3)[np.argmin(np.abs(up))]
        toward = toward - (toward @ up) * up
    eye = 1.4 * (toward / np.linalg.norm(toward) + up)
    return {"up": _xyz(up), "eye": _xyz(eye), "center": _xyz(np.zeros(3))}


def _xyz(vector) -> dict:
    return dict(zip("xyz", np.asarray(vector, float).tolist(), strict=True))


def _css(rgb) -> str:
    return "rgb({},{},{})".format(*(round(255 * c) for c in rgb))
