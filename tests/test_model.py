import mujoco
import numpy as np

from jawlab.model.compiled import CompiledJaw
from jawlab.model.mjcf import build_mjcf, export_xml
from jawlab.model.patterns import ACTUATORS


def test_export_loads_in_plain_mujoco(tmp_path, params):
    path = tmp_path / "jaw.xml"
    path.write_text(export_xml(params, "M1"))
    m = mujoco.MjModel.from_xml_path(str(path))
    assert (m.nq, m.nv, m.nu, m.nbody) == (7, 6, 8, 2)
    assert m.ntendon == 11 and m.ngeom > 20  # 8 muscles + 2 TMJs + food; visible bones
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
    assert tuple(names) == ACTUATORS
    food = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, "food")
    assert m.tendon_stiffness[food] == params.food_stiffness
    np.testing.assert_array_equal(m.tendon_lengthspring[food], [0, 0])
    assert m.body_mass[1] == params.mass
    np.testing.assert_allclose(m.body_inertia[1], params.inertia)
    assert np.all(m.geom_contype == 0) and np.all(m.geom_conaffinity == 0)


def _generalised_force(m, qpos, ctrl):
    d = mujoco.MjData(m)
    d.qpos[:] = qpos
    d.ctrl[:] = ctrl
    mujoco.mj_forward(m, d)
    return d.qfrc_passive + d.qfrc_actuator - d.qfrc_bias


def test_drawn_geometry_does_not_change_the_physics(params):
    """The solvers' copy omits the drawn bones: same forces at any pose."""
    full = mujoco.MjModel.from_xml_string(export_xml(params, "P4"))
    bare = CompiledJaw(params, "P4").model
    rng = np.random.default_rng(1)
    for _ in range(5):
        qpos = full.qpos0.copy()
        qpos[:3] += rng.normal(scale=1e-3, size=3)
        quat = np.r_[1.0, rng.normal(scale=0.03, size=3)]
        qpos[3:] = quat / np.linalg.norm(quat)
        ctrl = rng.uniform(size=8)
        np.testing.assert_allclose(
            _generalised_force(full, qpos, ctrl), _generalised_force(bare, qpos, ctrl), rtol=1e-12
        )


def test_muscles_pull_the_insertion_toward_the_origin(params):
    """The masseter alone lifts the jaw: the tooth pushes up on the food."""
    m = CompiledJaw(params, "M1").model
    d = mujoco.MjData(m)
    d.ctrl[ACTUATORS.index("masseter_left")] = 1.0
    mujoco.mj_forward(m, d)
    a = ACTUATORS.index("masseter_left")
    assert d.actuator_force[a] == -params.max_force("masseter")
    assert d.qfrc_actuator[1] > 0  # +y on the centre of mass


def test_builder_is_compositional(params):
    root = build_mjcf(params, "M1")
    assert root.find("site", "origin_temporalis_right").pos[0] < 0  # mirrored
    assert root.find("tendon", "tmj_left") is not None
    assert root.find("actuator", "masseter_right").tendon.name == "muscle_masseter_right"
