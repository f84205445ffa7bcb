"""What Fig. 1 draws, read from the compiled MuJoCo model itself.

The MJCF that the solvers use (with its visual geometry) is loaded with plain
``mujoco``, put through ``mj_forward``, and the world positions of its sites, tendons
and geoms are collected: the figure then shows what MuJoCo simulates, not a second
drawing of the parameters.  MuJoCo is imported only when a drawing is made.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from jawlab.model.params import JawParams


@dataclass
class JawDrawing:
    """World-frame geometry (m) read from a compiled MuJoCo jaw after ``mj_forward``."""

    tooth: str
    #: (end a, end b, radius, rgba, on_mandible)
    capsules: list[tuple[np.ndarray, np.ndarray, float, np.ndarray, bool]] = field(
        default_factory=list)
    #: (8 corners (8, 3), rgba)
    boxes: list[tuple[np.ndarray, np.ndarray]] = field(default_factory=list)
    #: (centre, rotation (3, 3), semi-axes (3,), rgba)
    ellipsoids: list[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]] = field(
        default_factory=list)
    #: muscle tendons: (muscle, side, path points (k, 3), rgba)
    muscles: list[tuple[str, str, np.ndarray, np.ndarray]] = field(default_factory=list)
    #: zero-rest-length springs: name -> (skull anchor, mandible end)
    springs: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    #: sites by name
    sites: dict[str, np.ndarray] = field(default_factory=dict)


def jaw_drawing(params: JawParams, tooth: str) -> JawDrawing:
    """Compile the exported MJCF (with its visual geometry), run ``mj_forward`` and collect
    the positions of everything Fig. 1 draws."""
    import mujoco

    from jawlab.model.mjcf import export_xml

    model = mujoco.MjModel.from_xml_string(export_xml(params, tooth))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return drawing_from_model(model, data, tooth)


def drawing_from_model(model, data, tooth: str) -> JawDrawing:
    """Geometry of a forwarded MuJoCo jaw model (see :func:`jaw_drawing`)."""
    import mujoco

    obj = mujoco.mjtObj
    out = JawDrawing(tooth=tooth)
    mandible = mujoco.mj_name2id(model, obj.mjOBJ_BODY, "mandible")
    for i in range(model.nsite):
        out.sites[mujoco.mj_id2name(model, obj.mjOBJ_SITE, i)] = data.site_xpos[i].copy()
    for i in range(model.ngeom):
        kind = model.geom_type[i]
        centre = data.geom_xpos[i].copy()
        rot = data.geom_xmat[i].reshape(3, 3).copy()
        size = model.geom_size[i].copy()
        rgba = model.geom_rgba[i].copy()
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            axis = rot[:, 2] * size[1]  # a capsule's axis is its local z; size = (radius, half-length)
            out.capsules.append((centre - axis, centre + axis, float(size[0]), rgba,
                                 model.geom_bodyid[i] == mandible))
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            signs = np.array(np.meshgrid([-1, 1], [-1, 1], [-1, 1])).reshape(3, -1).T
            out.boxes.append((centre + (signs * size) @ rot.T, rgba))
        elif kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
            out.ellipsoids.append((centre, rot, size, rgba))
    for i in range(model.ntendon):
        name = mujoco.mj_id2name(model, obj.mjOBJ_TENDON, i)
        adr, num = model.tendon_adr[i], model.tendon_num[i]
        path = np.array([data.site_xpos[model.wrap_objid[k]] for k in range(adr, adr + num)
                         if model.wrap_type[k] == mujoco.mjtWrap.mjWRAP_SITE])
        if name.startswith("muscle_"):
            muscle, side = name.removeprefix("muscle_").rsplit("_", 1)
            out.muscles.append((muscle, side, path, model.tendon_rgba[i].copy()))
        else:
            out.springs[name] = (path[0], path[-1])
    return out
