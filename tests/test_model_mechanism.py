"""Mechanism format: the examples load, and every user error names its field."""

import copy
import json
import math
import pickle

import numpy as np
import pytest

from solver.model import MechanismError, compile_mechanism, load_mechanism
from solver.model.expr import MAX_DEPTH, MAX_TEXT

EXAMPLES = ["planar_2dof", "planar_2dof_printed", "viviani", "fourbar"]


def planar() -> dict:
    """The planar example as a fresh dict."""
    with open("examples/planar_2dof.json") as f:
        return json.load(f)


def set_eq(i: int, text: str):
    """A mutation replacing equation i."""
    def mutate(d):
        """Set the equation."""
        d["equations"][i] = text
    return mutate


def set_var(i: int, **fields):
    """A mutation updating (or, with value None, deleting) fields of variable i."""
    def mutate(d):
        """Update the variable."""
        for key, value in fields.items():
            if value is None:
                d["variables"][i].pop(key, None)
            else:
                d["variables"][i][key] = value
    return mutate


def set_top(key: str, value):
    """A mutation setting a top-level field."""
    def mutate(d):
        """Set the field."""
        d[key] = value
    return mutate


def velocity(columns, rows):
    """A mutation adding an explicit velocity matrix."""
    return set_top("velocity", {"columns": columns, "rows": rows})


GOOD_ROWS = [["0"] * 8 for _ in range(6)]
COLUMNS = ["x", "y", "tA", "tE", "tB", "tC", "tD", "tG"]

BAD = {
    "unknown name": (set_eq(1, "z + 2*sin(tD)"), "equations[1]", "unknown name 'z'"),
    "duplicate name": (set_var(3, name="tA"), "variables[3].name", "duplicate name 'tA'"),
    "trig of a real": (set_eq(0, "cos(x) + y"), "equations[0]", "non-angle variable 'x'"),
    "bare angle": (set_eq(0, "x + tA"), "equations[0]", "only appear inside cos"),
    "unsupported function": (set_eq(2, "tan(tA) + x"), "equations[2]", "unsupported function"),
    "attribute call": (set_eq(2, "math.cos(tA)"), "equations[2]", "unsupported"),
    "subscript": (set_eq(2, "x[0] + y"), "equations[2]", "unsupported syntax: Subscript"),
    "conditional": (set_eq(2, "x if y else 1"), "equations[2]", "unsupported syntax: IfExp"),
    "lambda": (set_eq(2, "(lambda: x)()"), "equations[2]", "unsupported"),
    "string constant": (set_eq(2, "x + 'a'"), "equations[2]", "unsupported constant"),
    "comparison": (set_eq(2, "x <= 1"), "equations[2]", "comparisons are not supported"),
    "two equals": (set_eq(2, "x = y = 1"), "equations[2]", "more than one '='"),
    "syntax error": (set_eq(2, "x + * y"), "equations[2]", "invalid syntax"),
    "exponent too large": (set_eq(0, "x**7 + y"), "equations[0]", "exponent must be an integer"),
    "non-integer exponent": (set_eq(0, "x**2.5 + y"), "equations[0]", "exponent must be an int"),
    "negative exponent": (set_eq(0, "x**-1 + y"), "equations[0]", "exponent must be an integer"),
    "variable exponent": (set_eq(0, "x**y"), "equations[0]", "exponent must be a constant"),
    "division by non-constant": (set_eq(0, "1/x + y"), "equations[0]", "non-constant"),
    "division by zero": (set_eq(0, "x/(2 - 2)"), "equations[0]", "division by zero"),
    "non-integer angle multiple": (set_eq(2, "cos(0.5*tA) + x"), "equations[2]", "integer"),
    "product of angles": (set_eq(2, "cos(tA*tB) + x"), "equations[2]", "product of angles"),
    "nested trig": (set_eq(2, "cos(cos(tA)) + x"), "equations[2]", "inside cos/sin"),
    "constant equation": (set_eq(2, "1 = 1"), "equations[2]", "does not depend"),
    "text too long": (set_eq(0, "x" + " + y" * MAX_TEXT), "equations[0]", "text too long"),
    "nesting too deep": (set_eq(0, "-" * (MAX_DEPTH + 2) + "x"), "equations[0]",
                         "nesting too deep"),
    "parentheses too deep": (set_eq(0, "(" * 300 + "x" + ")" * 300), "equations[0]",
                             "invalid syntax"),
    "too many terms": (set_eq(0, "(x + y + cos(tA) + sin(tA) + cos(tB) + sin(tB) + cos(tC))**6"
                                 " * (cos(tD) + sin(tD) + cos(tG) + sin(tG) + 1)**6"),
                       "equations[0]", "too many terms"),
    "empty equations": (set_top("equations", []), "equations", "empty"),
    "empty variables": (set_top("variables", []), "variables", "empty"),
    "empty range": (set_var(0, range=[1, 1]), "variables[0].range", "empty range"),
    "inverted range": (set_var(0, range=[2, 1]), "variables[0].range", "inverted range"),
    "infinite range": (set_var(1, range=[-math.inf, 4]), "variables[1].range[0]", "finite"),
    "nan range": (set_var(1, range=[math.nan, 4]), "variables[1].range[0]", "finite"),
    "nan value": (set_var(2, value=math.nan), "variables[2].value", "finite"),
    "infinite value": (set_var(0, range=None, value=math.inf), "variables[0].value", "finite"),
    "huge integer bound": (set_var(0, range=[0, 10**400]), "variables[0].range[1]", "finite"),
    "short range": (set_var(1, range=[1]), "variables[1].range[1]", "required"),
    "missing real range": (set_var(0, range=None), "variables[0].range", "needs a finite range"),
    "angle range outside": (set_var(2, range=[-4, 3]), "variables[2].range", "one turn"),
    "range and value": (set_var(0, value=1.0), "variables[0].value", "not both"),
    "angle value outside": (set_var(2, value=4.0), "variables[2].value", "[-pi, pi]"),
    "huge real range": (set_var(0, range=[0, 1e10]), "variables[0].range", "at most 1e+06"),
    "huge real value": (set_var(0, range=None, value=-2e6), "variables[0].value",
                        "at most 1e+06"),
    "bad kind": (set_var(0, kind="prismatic"), "variables[0].kind", "'real' or 'angle'"),
    "bad role": (set_var(0, role="actuated"), "variables[0].role", "input"),
    "reserved name": (set_var(0, name="pi"), "variables[0].name", "reserved"),
    "bad name": (set_var(0, name="1x"), "variables[0].name", "pattern"),
    "extra field": (set_var(0, colour="red"), "variables[0].colour", "not permitted"),
    "inputs != outputs": (set_var(1, role="passive"), "variables", "roles do not add up"),
    "wrong role count": (set_var(7, role=None), "variables", "N + n = 8"),
    "velocity columns": (velocity(COLUMNS[:-1] + ["x"], GOOD_ROWS), "velocity.columns",
                         "exactly the variables with a role"),
    "velocity rows": (velocity(COLUMNS, GOOD_ROWS[:5]), "velocity.rows", "one per equation"),
    "velocity row length": (velocity(COLUMNS, GOOD_ROWS[:5] + [["0"] * 7]),
                            "velocity.rows[5]", "one per column"),
    "velocity entry": (velocity(COLUMNS, GOOD_ROWS[:5] + [["0"] * 7 + ["w"]]),
                       "velocity.rows[5][7]", "unknown name 'w'"),
    "equation not a string": (set_eq(0, 3), "equations[0]", "string"),
}


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_load_and_compile(name):
    model = compile_mechanism(load_mechanism(f"examples/{name}.json"))
    assert model.N == len(model.mechanism.equations)


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_names_its_field(case):
    mutate, field, words = BAD[case]
    d = planar()
    mutate(d)
    with pytest.raises(MechanismError) as info:
        load_mechanism(copy.deepcopy(d))
    assert info.value.field == field, str(info.value)
    assert words in info.value.message
    assert str(info.value) == f"{field}: {info.value.message}"


def test_error_pickles():
    err = pickle.loads(pickle.dumps(MechanismError("variables[2].range", "inverted range")))
    assert (err.field, err.message) == ("variables[2].range", "inverted range")


def test_velocity_without_roles():
    d = json.load(open("examples/viviani.json"))
    d["velocity"] = {"columns": [], "rows": [[], []]}
    with pytest.raises(MechanismError, match="needs roles") as info:
        load_mechanism(d)
    assert info.value.field == "velocity"


def test_bad_json_file(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"name": "x", "variables": [')
    with pytest.raises(MechanismError) as info:
        load_mechanism(path)
    assert info.value.field == "json" and "line 1" in info.value.message


def test_json_infinity_is_rejected(tmp_path):
    d = planar()
    path = tmp_path / "inf.json"
    path.write_text(json.dumps(d).replace("[-4, 4]", "[-Infinity, 4]", 1))
    with pytest.raises(MechanismError) as info:
        load_mechanism(str(path))
    assert info.value.field == "variables[0].range[0]"


def test_missing_file_and_non_object(tmp_path):
    with pytest.raises(MechanismError) as info:
        load_mechanism(tmp_path / "missing.json")
    assert info.value.field == "file"
    path = tmp_path / "list.json"
    path.write_text("[1, 2]")
    with pytest.raises(MechanismError) as info:
        load_mechanism(path)
    assert info.value.field == "document"


def test_no_roles_is_a_plain_system():
    d = planar()
    for v in d["variables"]:
        del v["role"]
    model = compile_mechanism(load_mechanism(d))
    assert (model.n, model.has_roles, model.columns) == (0, False, ())
    assert model.L_at(model.q_lo).shape == (6, 0)


def test_equation_sides_and_pi():
    d = planar()
    d["equations"][0] = "2*cos(tD) + 1.5*cos(tC) + 0*pi = x"
    a = compile_mechanism(load_mechanism(d))
    b = compile_mechanism(load_mechanism(planar()))
    assert a.phi[0].terms == b.phi[0].terms


def test_fixed_value():
    d = planar()
    d["variables"][2] = {"name": "tA", "kind": "angle", "value": 0.5, "role": "input"}
    d["variables"][0] = {"name": "x", "kind": "real", "value": 1.25, "role": "output"}
    model = compile_mechanism(load_mechanism(d))
    assert model.q_lo[0] == model.q_hi[0] == 1.25
    c, s = model.qnames.index("cos(tA)"), model.qnames.index("sin(tA)")
    assert model.q_lo[c] < math.cos(0.5) < model.q_hi[c] < model.q_lo[c] + 1e-11
    assert model.q_lo[s] < math.sin(0.5) < model.q_hi[s] < model.q_lo[s] + 1e-11
    assert not model.limits


def test_random_text_gives_a_mechanism_or_a_mechanism_error():
    rng = np.random.default_rng(0)
    tokens = ["x", "y", "tA", "tB", "cos(", "sin(", "(", ")", "+", "-", "*", "/", "**", "=",
              "2", "0.5", "pi", "1e308", "7", ",", "[", "lambda", ".", "'", "@", " "]
    outcomes = set()
    for _ in range(400):
        d = planar()
        d["equations"][0] = "".join(rng.choice(tokens, rng.integers(1, 15)))
        try:
            load_mechanism(d)
            outcomes.add("ok")
        except MechanismError as err:
            assert err.field == "equations[0]"
            outcomes.add("error")
    assert outcomes == {"ok", "error"}
