"""Build the jaw as MJCF with ``dm_control.mjcf``.

The skull is the world; the mandible is the one moving body, on a free joint, with
its frame at the centre of mass and aligned with the paper's axes (so its body-local
landmark coordinates are the Table 2 coordinates minus the centre of mass).

Forces, all through MuJoCo elements:

* each muscle is a spatial tendon from its origin (skull site) to its insertion
  (mandible site) driven by an actuator of constant force ``max_force * ctrl``
  (``ctrl`` in [0, 1]); the line of action follows the mandible as it moves;
* each TMJ and the food bolus is a spatial tendon of zero rest length between a
  skull anchor and a mandible site that coincide in the unloaded pose.  A
  zero-rest-length tendon's force ``-K * length`` along its own direction is
  exactly the isotropic spring ``F = -K * dx``, so it resists displacement in
  every direction;
* gravity along -y.

The joint model (``tmj.model``): the paper's spring is the tendon above.  The unilateral
joint (the spring only while the condyle presses into its fossa) has the same tendons,
which jawlab's solvers hold engaged or slack contact set by contact set (see
:func:`jawlab.solvers.kernel.forces._spring_law`); MuJoCo on its own would treat them
as two-sided springs, so the model carries the joint model and the fossa normal as a
custom text ``jawlab_tmj_model`` for a reader of the exported file.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dm_control import mjcf

from jawlab.model.params import MUSCLE_NAMES, SIDES, JawParams, mirror
from jawlab.model.patterns import ACTUATORS

#: MuJoCo time step for the dynamic solver is chosen from the model; this one only
#: applies to the exported file and an interactive viewer.
VIEWER_TIMESTEP = 2e-4  # s

_MUSCLE_RGBA = {
    "temporalis": (0.85, 0.2, 0.2, 1),
    "masseter": (0.9, 0.5, 0.1, 1),
    "medial_pterygoid": (0.6, 0.2, 0.7, 1),
    "lateral_pterygoid": (0.2, 0.5, 0.9, 1),
}
_BONE_RGBA = (0.92, 0.88, 0.78, 1)
_SKULL_RGBA = (0.75, 0.75, 0.75, 0.5)
_SPRING_RGBA = (0.1, 0.7, 0.3, 1)


def _side_point(point: np.ndarray, side: str) -> np.ndarray:
    return point if side == "left" else mirror(point)


@dataclass(frozen=True)
class JawLayout:
    """Names of the model's elements, so solvers never hard-code them."""

    tooth: str
    muscle_tendons: tuple[str, ...] = tuple(f"muscle_{a}" for a in ACTUATORS)
    tmj_tendons: tuple[str, str] = ("tmj_left", "tmj_right")
    food_tendon: str = "food"
    bite_site: str = "bite"
    condyle_sites: tuple[str, str] = ("condyle_left", "condyle_right")
    joint: str = "mandible"


def build_mjcf(params: JawParams, tooth: str, *, visual: bool = True) -> mjcf.RootElement:
    """The jaw with the food bolus at ``tooth`` as an MJCF model (SI units).

    ``visual=False`` leaves out the drawn bones, lights and cameras.  They carry no
    mass and take part in no contact, so the physics is identical; solvers use
    that lighter copy because kinematics of 45 drawn shapes is most of a step.
    """
    bite = params.tooth(tooth)  # raises ParameterError for an unknown tooth
    com = params.centre_of_mass
    root = mjcf.RootElement(model=f"jawlab_sellers2004_{tooth}")
    root.compiler.angle = "radian"
    root.compiler.inertiafromgeom = "false"  # the mandible's inertia is Table-given, not from shapes
    root.option.gravity = [0.0, -params.gravity, 0.0]
    root.option.timestep = VIEWER_TIMESTEP
    root.option.integrator = "implicitfast"
    root.visual.scale.framelength = 0.2
    root.visual.map.znear = 0.001
    root.statistic.center = [0.0, -0.01, 0.04]
    root.statistic.extent = 0.2
    root.default.geom.contype = 0  # visual only: no contacts anywhere in this model
    root.default.geom.conaffinity = 0
    root.default.geom.group = 1
    root.default.site.size = [0.002]
    root.default.site.group = 2

    world = root.worldbody
    if visual:
        world.add("light", name="key", pos=[0.3, 0.4, 0.6], dir=[-0.5, -0.6, -1], directional=True)
        world.add("camera", name="lateral", pos=[0.35, -0.01, 0.04], xyaxes=[0, 0, -1, 0, 1, 0])
        world.add("camera", name="frontal", pos=[0.0, -0.01, 0.4], xyaxes=[1, 0, 0, 0, 1, 0])
        world.add("camera", name="inferior", pos=[0.0, -0.4, 0.04], xyaxes=[1, 0, 0, 0, 0, -1])

    skull_sites: dict[str, mjcf.Element] = {}
    for muscle in MUSCLE_NAMES:
        for side in SIDES:
            name = f"origin_{muscle}_{side}"
            skull_sites[name] = world.add(
                "site", name=name, pos=_side_point(params.origin(muscle), side),
                rgba=_MUSCLE_RGBA[muscle], size=[0.003],
            )
    for side in SIDES:
        name = f"tmj_anchor_{side}"
        skull_sites[name] = world.add(
            "site", name=name, pos=_side_point(params.tmj_left, side), rgba=_SPRING_RGBA,
            size=[0.004],
        )
    skull_sites["food_anchor"] = world.add(
        "site", name="food_anchor", pos=bite, rgba=(0.3, 0.8, 0.3, 1), size=[0.004]
    )
    if visual:
        _add_skull_geometry(world, params)

    mandible = world.add("body", name="mandible", pos=com)
    mandible.add("joint", name="mandible", type="free")
    mandible.add("inertial", pos=[0, 0, 0], mass=params.mass, diaginertia=params.inertia)
    body_sites: dict[str, mjcf.Element] = {}
    for muscle in MUSCLE_NAMES:
        for side in SIDES:
            name = f"insertion_{muscle}_{side}"
            body_sites[name] = mandible.add(
                "site", name=name, pos=_side_point(params.insertion(muscle), side) - com,
                rgba=_MUSCLE_RGBA[muscle], size=[0.003],
            )
    for side in SIDES:
        name = f"condyle_{side}"
        body_sites[name] = mandible.add(
            "site", name=name, pos=_side_point(params.tmj_left, side) - com, size=[0.003]
        )
    body_sites["bite"] = mandible.add("site", name="bite", pos=bite - com, size=[0.003])
    if visual:
        _add_mandible_geometry(mandible, params, com)

    for muscle in MUSCLE_NAMES:
        for side in SIDES:
            tendon = root.tendon.add(
                "spatial", name=f"muscle_{muscle}_{side}", width=0.0015, rgba=_MUSCLE_RGBA[muscle]
            )
            tendon.add("site", site=skull_sites[f"origin_{muscle}_{side}"])
            tendon.add("site", site=body_sites[f"insertion_{muscle}_{side}"])
            # MuJoCo's sign convention: a negative tendon force shortens the tendon,
            # i.e. pulls the insertion toward the origin.  Force = -max_force * ctrl.
            root.actuator.add(
                "general", name=f"{muscle}_{side}", tendon=tendon, ctrllimited=True,
                ctrlrange=[0, 1], gainprm=[-params.max_force(muscle)],
            )

    def spring(name: str, anchor: str, site: str, stiffness: float, damping: float) -> None:
        tendon = root.tendon.add(
            "spatial", name=name, stiffness=stiffness, damping=damping, springlength=[0, 0],
            width=0.002, rgba=_SPRING_RGBA,
        )
        tendon.add("site", site=skull_sites[anchor])
        tendon.add("site", site=body_sites[site])

    for side in SIDES:
        spring(f"tmj_{side}", f"tmj_anchor_{side}", f"condyle_{side}", params.tmj_stiffness,
               params.tmj_damping)
    spring("food", "food_anchor", "bite", params.food_stiffness, params.food_damping)

    if params.tmj_model != "spring":  # the paper's file stays as it was
        n = ", ".join(repr(float(v)) for v in params.tmj_normal)
        root.custom.add("text", name="jawlab_tmj_model",
                        data=f"tmj.model={params.tmj_model}; tmj.normal=[{n}] (left; right "
                             "mirrored); the TMJ tendons act only while the condyle presses "
                             "into its fossa (s.n >= 0), which jawlab's solvers apply by "
                             "active sets; MuJoCo alone treats them as two-sided springs")

    # World positions of the spring ends on the mandible: the reported forces are
    # K * (position - anchor), read from these in every solver.
    root.sensor.add("framepos", name="bite_pos", objtype="site", objname=body_sites["bite"])
    for side in SIDES:
        root.sensor.add(
            "framepos", name=f"condyle_{side}_pos", objtype="site",
            objname=body_sites[f"condyle_{side}"],
        )
    return root


def _capsule(parent: mjcf.Element, a: np.ndarray, b: np.ndarray, radius: float, rgba) -> None:
    parent.add("geom", type="capsule", fromto=np.concatenate([a, b]), size=[radius], rgba=rgba)


def _add_mandible_geometry(body: mjcf.Element, params: JawParams, com: np.ndarray) -> None:
    """A stick-and-capsule mandible through the landmarks (visual only, no mass)."""
    for side in SIDES:
        def p(point: np.ndarray, side: str = side) -> np.ndarray:
            return _side_point(point, side) - com

        condyle = p(params.tmj_left)
        angle = p(params.insertion("masseter"))
        coronoid = p(params.insertion("temporalis"))
        teeth = [p(params.tooth(t)) for t in params.teeth]
        teeth.sort(key=lambda x: x[2])  # posterior to anterior along the tooth row
        _capsule(body, condyle, angle, 0.006, _BONE_RGBA)  # ramus
        _capsule(body, coronoid, angle, 0.005, _BONE_RGBA)  # anterior border of the ramus
        _capsule(body, angle, teeth[0] + [0, -0.01, 0], 0.007, _BONE_RGBA)  # body of mandible
        for a, b in zip(teeth[:-1], teeth[1:], strict=True):
            _capsule(body, a + [0, -0.01, 0], b + [0, -0.01, 0], 0.007, _BONE_RGBA)
        for t in teeth:
            body.add("geom", type="box", pos=t + [0, -0.003, 0], size=[0.003, 0.003, 0.003],
                     rgba=(1, 1, 1, 1))
    front = sorted((params.tooth(t) for t in params.teeth), key=lambda x: -x[2])[0] - com
    left_front, right_front = front + [0, -0.01, 0], mirror(front + com) - com + [0, -0.01, 0]
    _capsule(body, left_front, right_front, 0.007, _BONE_RGBA)  # symphysis


def _add_skull_geometry(world: mjcf.Element, params: JawParams) -> None:
    """Skull landmarks joined by translucent struts (visual only)."""
    for side in SIDES:
        tmj = _side_point(params.tmj_left, side)
        zyg = _side_point(params.origin("masseter"), side)
        temporal = _side_point(params.origin("temporalis"), side)
        pterygoid = _side_point(params.origin("medial_pterygoid"), side)
        lateral_plate = _side_point(params.origin("lateral_pterygoid"), side)
        _capsule(world, tmj + [0, 0.004, 0], zyg, 0.004, _SKULL_RGBA)  # zygomatic arch
        _capsule(world, tmj + [0, 0.004, 0], temporal, 0.003, _SKULL_RGBA)  # temporal squama
        _capsule(world, pterygoid, lateral_plate, 0.003, _SKULL_RGBA)  # pterygoid plates
        world.add("geom", type="ellipsoid", pos=tmj + [0, 0.006, 0], size=[0.008, 0.004, 0.006],
                  rgba=_SKULL_RGBA)  # glenoid fossa


def export_xml(params: JawParams, tooth: str) -> str:
    """Self-contained MJCF text that plain ``mujoco.MjModel.from_xml_string`` loads."""
    return build_mjcf(params, tooth).to_xml_string(precision=17)


def write_model_files(params: JawParams, folder) -> list:
    """The model as files a reader can take away: ``jaw-<tooth>.xml`` (self-contained MJCF,
    the food at that tooth; plain ``mujoco.MjModel.from_xml_path`` loads it) for every
    tooth, and ``params.toml``, the parameter set they were built from."""
    from pathlib import Path

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    for tooth in params.teeth:
        path = folder / f"jaw-{tooth}.xml"
        path.write_text(export_xml(params, tooth), "utf-8")
        written.append(path)
    path = folder / "params.toml"
    path.write_text(params.to_toml(), "utf-8")
    return [*written, path]
