import math
import tomllib

import numpy as np
import pytest

from jawlab.model.params import (
    DEFAULT_TEETH,
    ParameterError,
    default_params,
    default_params_text,
    load_params,
    parse_override,
)


def test_defaults_match_the_paper_tables(params):
    assert params.teeth == DEFAULT_TEETH
    assert params.max_force("temporalis") == 410.0
    assert params.max_force("lateral_pterygoid") == 37.0
    np.testing.assert_allclose(params.tmj_left, [0.0481, 0.0002, 0.0076])  # cm -> m
    np.testing.assert_allclose(params.tooth("M1"), [0.0212, -0.0432, 0.0506])
    # The centre of mass is 4.5 cm below and 3.6 cm anterior to the TMJ, in the midline.
    np.testing.assert_allclose(params.centre_of_mass - params.tmj_left * [0, 1, 1], [0, -0.045, 0.036])


def test_schema_keys_and_units_are_the_public_contract():
    doc = tomllib.loads(default_params_text())
    assert doc["gravity"] == 9.81
    assert doc["mandible"]["inertia"] == [0.00058, 0.0004, 0.00027]
    assert doc["tmj"]["stiffness"] == 100000.0 and doc["food"]["stiffness"] == 1000000.0
    assert doc["muscles"]["temporalis"]["origin"] == [6.07, 7.80, 2.42]
    assert set(doc["muscles"]) == {"temporalis", "masseter", "medial_pterygoid", "lateral_pterygoid"}


def test_overrides_in_toml_syntax():
    p = load_params(overrides=["tmj.stiffness=5e4", "muscles.masseter.origin=[6,0.3,4.4]"])
    assert p.tmj_stiffness == 5e4
    np.testing.assert_allclose(p.origin("masseter"), [0.06, 0.003, 0.044])
    assert default_params().tmj_stiffness == 1e5  # defaults untouched


def test_a_user_may_add_a_bite_point(tmp_path):
    p = load_params(overrides=["teeth.X1=[0, -4.9, 7.6]"])
    assert p.teeth[-1] == "X1" and len(p.teeth) == 9
    f = tmp_path / "p.toml"
    f.write_text("[teeth]\nMID = [0.0, -4.9, 7.6]\n[tmj]\nstiffness = 2e5\n")
    p = load_params(f)
    assert "MID" in p.teeth and "M1" in p.teeth and p.tmj_stiffness == 2e5


def test_replace_file_is_the_whole_set(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text(default_params().to_toml())
    assert load_params(f, replace=True).canonical_json() == default_params().canonical_json()


def test_to_toml_round_trips():
    p = load_params(overrides=["teeth.X1=[0, -4.9, 7.6]", "food.damping=3"])
    assert tomllib.loads(p.to_toml()) == p.doc


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("tmj.stiffness=-1", "tmj.stiffness"),
        ("tmj.stiffness=0", "tmj.stiffness"),
        ("food.stiffness=nan", "food.stiffness"),
        ("food.stiffness=inf", "food.stiffness"),
        ("mandible.mass='heavy'", "mandible.mass"),
        ("mandible.inertia=[1,2]", "mandible.inertia"),
        ("mandible.inertia=[1,2,-3]", "mandible.inertia[2]"),
        ("tmj.position=[1,2,true]", "tmj.position[2]"),
        ("muscles.masseter.max_force=0", "muscles.masseter.max_force"),
        ("muscles.masseter.insertion=[5.98,0.27,4.40]", "muscles.masseter.insertion"),
        ("muscles.buccinator.max_force=10", "muscles.buccinator"),
        ("muscles.masseter.pcsa=9", "muscles.masseter.pcsa"),
        ("foo.bar=1", "foo"),
        ("tmj.stifness=1", "tmj.stifness"),
        ("teeth.X1=[1,2]", "teeth.X1"),
        ("tmj.damping=-5", "tmj.damping"),
        ("gravity=[0,-9.81,0]", "gravity"),
    ],
)
def test_bad_values_name_their_dotted_key(override, key):
    with pytest.raises(ParameterError) as err:
        load_params(overrides=[override])
    assert str(err.value).startswith(key + ":" if "[" not in key else key)


@pytest.mark.parametrize("text", ["noequals", "=3", "a..b=1", "tmj.stiffness=[1,"])
def test_malformed_overrides(text):
    with pytest.raises(ParameterError):
        parse_override(text)


def test_unknown_tooth_names_the_known_ones(params):
    with pytest.raises(ParameterError, match=r"teeth\.X9: unknown tooth .*M1"):
        params.tooth("X9")


def test_malformed_file_names_the_file(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("[tmj\nstiffness = 1")
    with pytest.raises(ParameterError, match="bad.toml: not valid TOML"):
        load_params(f)
    with pytest.raises(ParameterError, match="missing.toml: cannot read"):
        load_params(tmp_path / "missing.toml")
    g = tmp_path / "partial.toml"
    g.write_text("[food]\nstiffness = -3\n")
    with pytest.raises(ParameterError, match="food.stiffness: must be positive"):
        load_params(g)


def test_missing_key_in_a_replacing_file(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text("gravity = 9.81\n")
    with pytest.raises(ParameterError, match="^mandible: missing"):
        load_params(f, replace=True)


def test_canonical_json_changes_with_any_value(params):
    other = params.replace(**{"tmj.position": [4.81, 0.02, 0.77]})
    assert other.canonical_json() != params.canonical_json()
    assert math.isclose(other.tmj_left[2], 0.0077)


# ------------------------------------------------------------------ a tooth checked once
def test_bite_point_checks_a_tooth_once_into_a_value_passed_on():
    import pickle

    from jawlab.model.params import Tooth

    params = default_params()
    m1 = params.bite_point("M1")
    assert isinstance(m1, Tooth) and m1 == "M1" and m1.name == "M1"
    assert hash(m1) == hash("M1") and f"{m1}" == "M1" and repr(m1) == "'M1'"
    np.testing.assert_array_equal(m1.position, params.tooth("M1"))
    assert params.bite_point(m1) is m1  # checked where it was made: not looked up again
    back = pickle.loads(pickle.dumps(m1))  # to worker processes and dask workers
    assert isinstance(back, Tooth) and back == "M1" and back.position == m1.position
    with pytest.raises(AttributeError):
        m1.position = (0.0, 0.0, 0.0)
    with pytest.raises(ParameterError, match=r"teeth\.M9: unknown tooth \(known: I1, "):
        params.bite_point("M9")
    assert params.bite_points() == params.teeth
    assert all(isinstance(t, Tooth) for t in params.bite_points())


def test_one_check_each_for_sobol_n_and_the_free_components():
    """The power of two behind --n, n_start/n_max and jawlab.sobol's n, and the free
    components behind --free and jawlab.recruit's free, are one function each: every door
    accepts and refuses the same values."""
    import doctest

    from jawlab.cli import _free, _sobol_n
    from jawlab.errors import UsageError
    from jawlab.experiments.global_sensitivity import _power_of_two
    from jawlab.model import directions, inputs
    from jawlab.model import params as params_module
    from jawlab.model.directions import free_components
    from jawlab.model.inputs import is_power_of_two

    for n in (0, 1, 2, 3, 4, 6, 8, 1000, 1024, -4):
        ok = is_power_of_two(n)
        assert ok == (n >= 2 and bin(n).count("1") == 1)
        for check in (lambda n=n: _sobol_n(str(n), "--n"),
                      lambda n=n: _power_of_two(n, "n_max")):
            if ok:
                assert check() == n
            else:
                with pytest.raises(ValueError, match="power of two"):
                    check()
    assert not is_power_of_two(True) and not is_power_of_two(2.0)
    assert is_power_of_two(1, least=1) and is_power_of_two(np.int64(64))
    for text, ok in (("", ""), ("xz", "xz"), ("x,z", "xz"), ("y", "y"), ("xyz", None),
                     ("xx", None), ("q", None)):
        if ok is None:
            with pytest.raises(ValueError, match="free components"):
                free_components(text)
            with pytest.raises(UsageError, match="--free"):
                _free(text)
        else:
            assert free_components(text) == _free(text) == ok
    for module in (params_module, inputs, directions):
        assert doctest.testmod(module).failed == 0


def test_no_layer_looks_a_tooth_up_only_to_check_it():
    """A bare ``params.tooth(name)`` statement (the position thrown away) is a check made
    again below the door; the door makes a :class:`Tooth` (``bite_point``) and passes it
    on.  (The book's notebook command, ``jawlab/book``, checks its notebook parameter at
    its own door.)"""
    import ast
    from pathlib import Path

    import jawlab

    root = Path(jawlab.__file__).parent
    bare = []
    for path in sorted(root.rglob("*.py")):
        if path.relative_to(root).parts[0] == "book":
            continue
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if (isinstance(node, ast.Expr) and isinstance(node.value, ast.Call)
                    and isinstance(node.value.func, ast.Attribute)
                    and node.value.func.attr in ("tooth", "bite_point")):
                bare.append(f"{path.relative_to(root)}:{node.lineno}")
    assert bare == []
