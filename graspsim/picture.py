"""A picture of a trial's final state: MuJoCo's offscreen renderer, or, when no GL context can
be made (no EGL or OSMesa, no display), a matplotlib drawing of the final poses."""

import itertools

import mujoco
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from graspsim import mjcf
from graspsim.trial import Trial

VIEW_DISTANCE = 0.55  # m from the target
VIEW_AZIMUTH, VIEW_ELEVATION = 135.0, -25.0  # degrees
BOX_FACES = ((0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5))


def picture(trial: Trial, width: int = 480, height: int = 360) -> np.ndarray:
    """An RGB image (height x width x 3, uint8) of the trial's final state, looking at its
    target."""
    try:
        renderer = mujoco.Renderer(trial.model, height, width)
    except Exception:  # each GL backend fails its own way (ImportError, RuntimeError, FatalError)
        return drawing(trial, width, height)
    with renderer:
        camera = mujoco.MjvCamera()
        camera.lookat[:] = _target_centre(trial)
        camera.distance, camera.azimuth, camera.elevation = (VIEW_DISTANCE, VIEW_AZIMUTH,
                                                             VIEW_ELEVATION)
        renderer.update_scene(trial.data, camera)
        return renderer.render().copy()


def drawing(trial: Trial, width: int = 480, height: int = 360) -> np.ndarray:
    """The matplotlib stand-in for `picture`: objects and gripper as shaded polygons."""
    model, data = trial.model, trial.data
    figure = Figure(figsize=(width / 100, height / 100), dpi=100)
    canvas = FigureCanvasAgg(figure)
    axes = figure.add_subplot(projection="3d")
    for geom in range(model.ngeom):
        faces = _geom_faces(model, data, geom)
        if faces is not None:
            axes.add_collection3d(Poly3DCollection(
                faces, facecolor=model.geom_rgba[geom, :3], edgecolor="none", alpha=0.9))
    centre = _target_centre(trial)
    reach = VIEW_DISTANCE / 2
    axes.set(xlim=(centre[0] - reach, centre[0] + reach), ylim=(centre[1] - reach,
             centre[1] + reach), zlim=(0, 2 * reach), xlabel="x", ylabel="y", zlabel="z")
    axes.set_box_aspect((1, 1, 1))
    axes.view_init(elev=-VIEW_ELEVATION, azim=VIEW_AZIMUTH + 180)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _target_centre(trial: Trial) -> np.ndarray:
    return trial.data.xipos[trial.model.body(mjcf.object_name(trial.target)).id].copy()


def _geom_faces(model, data, geom: int):
    """World-frame polygons of a mesh or box geom (the table plane is left out)."""
    rotation, position = data.geom_xmat[geom].reshape(3, 3), data.geom_xpos[geom]
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = model.geom_dataid[geom]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        vertices = model.mesh_vert[start:start + count] @ rotation.T + position
        first, faces = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
        return vertices[model.mesh_face[first:first + faces]]
    if model.geom_type[geom] == mujoco.mjtGeom.mjGEOM_BOX:
        corners = np.array(list(itertools.product((-1, 1), repeat=3))) * model.geom_size[geom]
        return (corners @ rotation.T + position)[np.array(BOX_FACES)]
    return None
