"""How far the jaw moves: point displacements from the pose, the equilibria table and the
``jawlab equilibria`` command."""

from __future__ import annotations

import io
import json

import numpy as np
import pandas as pd
import pytest

from jawlab.cli import main
from jawlab.experiments import displacement as dsp
from jawlab.model.params import load_params
from jawlab.model.patterns import ACTUATORS, pattern_name

EXPECTED_COLUMNS = [
    "pattern", "muscles", "food_x_N", "food_y_N", "food_z_N",
    "tmj_left_x_N", "tmj_left_y_N", "tmj_left_z_N",
    "tmj_right_x_N", "tmj_right_y_N", "tmj_right_z_N",
    "condyle_left_dx_mm", "condyle_left_dy_mm", "condyle_left_dz_mm",
    "condyle_right_dx_mm", "condyle_right_dy_mm", "condyle_right_dz_mm",
    "bite_dx_mm", "bite_dy_mm", "bite_dz_mm", "rotation_deg",
]


@pytest.fixture(scope="module")
def params():
    return load_params(None, [])


@pytest.fixture(scope="module")
def table(params):
    return dsp.equilibria_table(params, "M1")


def test_the_table_has_the_columns_in_order_and_one_row_per_pattern(table):
    assert list(table.columns) == EXPECTED_COLUMNS
    assert table.pattern.tolist() == list(range(256))
    assert table.muscles[0] == "none" and table.muscles[255] == "+".join(ACTUATORS)
    assert all(table.muscles[k] == pattern_name(k) for k in (1, 2, 37, 128))
    # bit k switches actuator k: pattern 1 is the first actuator alone
    assert table.muscles[1] == ACTUATORS[0] and table.muscles[1 << 7] == ACTUATORS[7]


@pytest.mark.parametrize("k_tmj,k_food", [(1e5, 1e6), (2.5e4, 1e6), (1e5, 2.5e5)])
def test_displacement_is_force_over_stiffness(params, k_tmj, k_food):
    """Zero-rest-length springs: each spring point's displacement (from the pose) is its
    spring's force (from the solver's sensors) over its stiffness, exactly."""
    model = params.replace(**{"tmj.stiffness": k_tmj, "food.stiffness": k_food})
    t = dsp.equilibria_table(model, "M1")
    for point, force, k in (("condyle_left", "tmj_left", k_tmj),
                            ("condyle_right", "tmj_right", k_tmj), ("bite", "food", k_food)):
        d = t[[f"{point}_d{a}_mm" for a in "xyz"]].to_numpy() / 1e3
        f = t[[f"{force}_{a}_N" for a in "xyz"]].to_numpy()
        np.testing.assert_allclose(d, f / k, rtol=0, atol=1e-9)  # 1 nm
    # a soft joint moves the condyles by about 2 cm under full load
    if k_tmj == 2.5e4:
        assert 10 < t.condyle_right_dy_mm.max() < 30


def test_rest_pose_does_not_move(params):
    qpos = np.concatenate([params.centre_of_mass, [1.0, 0, 0, 0]])[None]
    for d in dsp.point_displacements(params, "M1", qpos).values():
        np.testing.assert_allclose(d, 0.0, atol=1e-15)
    assert dsp.rotation_angle(qpos)[0] == 0.0


def test_a_pure_rotation_moves_points_by_the_chord(params):
    """Turned by angle a about an axis through the centre of mass, a point at distance r
    from the axis moves by 2 r sin(a / 2)."""
    a = 0.1
    qpos = np.concatenate([params.centre_of_mass, [np.cos(a / 2), np.sin(a / 2), 0, 0]])[None]
    d = dsp.point_displacements(params, "M1", qpos)
    for name, p0 in dsp.rest_points(params, "M1").items():
        r = np.linalg.norm((p0 - params.centre_of_mass)[1:])  # distance from the x axis
        assert np.linalg.norm(d[name]) == pytest.approx(2 * r * np.sin(a / 2), rel=1e-12)
    assert np.degrees(dsp.rotation_angle(qpos)[0]) == pytest.approx(np.degrees(a))


@pytest.mark.slow
def test_the_summary(params, tmp_path, table):
    s = dsp.displacement_summary(params, "M1", store_root=tmp_path)
    assert set(s.by_tooth.tooth) == set(params.teeth)
    levels = dsp.stiffness_levels()
    assert levels["tmj_stiffness"] == (25000.0, 50000.0, 100000.0, 200000.0, 400000.0)
    assert len(s.by_stiffness) == 2 * 2 * 5
    # the summary at M1 and the paper's parameters is the table's
    right = np.linalg.norm(table[[f"condyle_right_d{a}_mm" for a in "xyz"]], axis=1)
    assert s.value("condyle_right_mm") == pytest.approx(right.max(), rel=1e-6)
    assert s.value("condyle_right_mm", statistic="all_muscles") == pytest.approx(right[255],
                                                                                  rel=1e-6)
    assert s.value("rotation_deg") == pytest.approx(table.rotation_deg.max(), rel=1e-6)
    # the best-estimate level is the default model
    assert s.value("condyle_left_mm", parameter="tmj_stiffness", level=1e5) == pytest.approx(
        s.value("condyle_left_mm"))
    # softer joints move further; the condyles barely feel the food's stiffness
    tmj = [s.value("condyle_right_mm", parameter="tmj_stiffness", level=k)
           for k in levels["tmj_stiffness"]]
    assert tmj == sorted(tmj, reverse=True)
    bite = [s.value("bite_mm", parameter="food_stiffness", level=k)
            for k in levels["food_stiffness"]]
    assert bite == sorted(bite, reverse=True)


# ------------------------------------------------------------------ the command
def _run(argv, capsys):
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("fmt", ["csv", "json", "table"])
def test_the_command_writes_each_format(fmt, capsys, table):
    code, out, err = _run(["equilibria", "--tooth", "M1", "--format", fmt], capsys)
    assert code == 0 and err == ""
    if fmt == "csv":
        frame = pd.read_csv(io.StringIO(out))
    elif fmt == "json":
        frame = pd.DataFrame(json.loads(out))
    else:
        lines = out.splitlines()
        assert lines[0].split() == EXPECTED_COLUMNS and len(lines) == 257
        return
    assert list(frame.columns) == EXPECTED_COLUMNS and len(frame) == 256
    np.testing.assert_allclose(frame.condyle_right_dy_mm, table.condyle_right_dy_mm, atol=1e-5)


def test_the_command_writes_a_file(tmp_path, capsys):
    path = tmp_path / "new" / "eq.csv"
    code, out, err = _run(["equilibria", "--set", "tmj.stiffness=2.5e4", "--format", "csv",
                           "-o", str(path)], capsys)
    assert code == 0 and out == "" and err == ""
    frame = pd.read_csv(path)
    np.testing.assert_allclose(frame.condyle_left_dy_mm / 1e3,
                               frame.tmj_left_y_N / 2.5e4, atol=1e-8)


def test_bad_inputs_exit_2_with_one_line_before_any_work(tmp_path, capsys, monkeypatch):
    import jawlab.experiments.displacement as mod

    def no_work(*a, **k):
        raise AssertionError("solved before checking the input")

    monkeypatch.setattr(mod, "equilibria_table", no_work)
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    cases = [
        (["equilibria", "--tooth", "X9"], "X9"),
        (["equilibria", "--solver", "quantum"], "quantum"),
        (["equilibria", "--format", "xml"], "xml"),
        (["equilibria", "--threads", "0"], "--threads"),
        (["equilibria", "--set", "tmj.stiffness=-5"], "tmj.stiffness"),
        (["equilibria", "--set", "tmj.stifness=5e4"], "tmj.stifness"),
        (["equilibria", "--params", str(tmp_path / "missing.toml")], "missing.toml"),
        (["equilibria", "-o", "/proc/x/y.csv"], "/proc/x"),
        (["equilibria", "-o", str(tmp_path)], str(tmp_path)),
        (["equilibria", "-o", str(a_file / "y.csv")], "a-file"),
    ]
    failures = []
    for argv, word in cases:
        code, out, err = _run(argv, capsys)
        lines = err.splitlines()
        if code != 2 or len(lines) != 1 or word not in lines[0] or "Traceback" in err:
            failures.append((argv, code, err))
    assert not failures, failures
    assert not any(tmp_path.glob("**/*.csv"))
