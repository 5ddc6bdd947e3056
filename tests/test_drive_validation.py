"""The drive-file validator: every kind of malformed robot.toml is a RobotFileError naming the
file and the field (explicit cases), and random malformed files generated with hypothesis never
give a traceback or any other exception."""

import copy
import math
import shutil
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from totp_bench.locations import package_data
from totp_bench.errors import RobotFileError
from totp_bench.model import load_robot

REFERENCE = package_data() / "robots" / "gsk_rb03a1"
BASE_DOC = tomllib.loads((REFERENCE / "robot.toml").read_text())
HYPOTHESIS = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --- a minimal TOML writer (enough for robot files and their mutations) ---------------------------
def _toml_str(text: str) -> str:
    esc = "".join(ch if (ch not in '"\\' and ord(ch) >= 0x20 and ord(ch) != 0x7F) else f"\\u{ord(ch):04x}" for ch in text)
    return f'"{esc}"'


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return _toml_str(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{_toml_str(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


def _inline(table: dict):
    return [f"{_toml_str(k)} = {_toml_value(v)}" for k, v in table.items()]


def dump_toml(doc: dict) -> str:
    """Top-level scalars, then [tables] ([a.b] when all values are tables), then [[arrays of tables]]."""
    lines = [f"{_toml_str(k)} = {_toml_value(v)}" for k, v in doc.items()
             if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))]
    for k, v in doc.items():
        if isinstance(v, dict) and v and all(isinstance(x, dict) for x in v.values()):
            for sub, table in v.items():
                lines += [f"[{_toml_str(k)}.{_toml_str(sub)}]", *_inline(table)]
        elif isinstance(v, dict):
            lines += [f"[{_toml_str(k)}]", *_inline(v)]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for table in v:
                lines += [f"[[{_toml_str(k)}]]", *_inline(table)]
    return "\n".join(lines) + "\n"


def test_the_writer_round_trips_the_reference_file():
    assert tomllib.loads(dump_toml(BASE_DOC)) == BASE_DOC


# --- a robot folder to mutate ----------------------------------------------------------------------
@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """A copy of the reference robot; each check overwrites its robot.toml."""
    dst = tmp_path_factory.mktemp("robot") / "bad_robot"
    shutil.copytree(REFERENCE, dst)
    return dst


def load_doc(folder, doc):
    (folder / "robot.toml").write_text(dump_toml(doc), encoding="utf-8")
    return load_robot(folder)


def edited(edit):
    doc = copy.deepcopy(BASE_DOC)
    edit(doc)
    return doc


def _set(path, value):
    def edit(doc):
        *head, last = path
        for key in head:
            doc = doc[key]
        doc[last] = value
    return edit


def _del(path):
    def edit(doc):
        *head, last = path
        for key in head:
            doc = doc[key]
        del doc[last]
    return edit


M200 = ("motors", "sgm7j_200w")
J3 = ("joints", 2)
CASES = {
    "missing [robot]": (_del(("robot",)), "missing table [robot]"),
    "unknown table": (_set(("robots",), {"x": 1}), "unknown field 'robots'"),
    "missing urdf": (_del(("robot", "urdf")), "[robot]: missing field 'urdf'"),
    "urdf file missing": (_set(("robot", "urdf"), "nope.urdf"), "field 'urdf' names"),
    "urdf of wrong type": (_set(("robot", "urdf"), 3), "field 'urdf' must be a file name or a table"),
    "urdf not a URDF": (_set(("robot", "urdf"), "robot.toml"), "could not read the URDF"),
    "package not installed": (_set(("robot", "urdf"), {"package": "no-such-package-zz", "file": "a.urdf"}),
                              "names package 'no-such-package-zz', which is not installed"),
    "package file missing": (_set(("robot", "urdf"), {"package": "example-robot-data", "file": "robots/nope.urdf"}),
                             "package 'example-robot-data' has no file 'robots/nope.urdf'"),
    "package file ambiguous": (_set(("robot", "urdf"), {"package": "example-robot-data", "file": "anymal.urdf"}),
                               "give a longer path"),
    "package table field": (_set(("robot", "urdf"), {"package": "example-robot-data", "path": "x"}),
                            "field 'urdf': unknown field 'path'"),
    "tool frame": (_set(("robot", "tool_frame"), "flange"), "field 'tool_frame' names 'flange'"),
    "default path missing": (_set(("robot", "default_path"), "nope.toml"), "field 'default_path' names"),
    "description type": (_set(("robot", "description"), 5), "field 'description' must be a str"),
    "motor description type": (_set(M200 + ("description",), [1]), "[motors.sgm7j_200w]: field 'description' must be a str"),
    "wrong joint count": (lambda d: d["joints"].pop(), "5 [[joints]] entries but the URDF robot.urdf has 6"),
    "joints missing": (_del(("joints",)), "missing [[joints]] entries"),
    "joint not a table": (_set(("joints", 0), 5), "[[joints]] #1: must be a table"),
    "joint order": (lambda d: d["joints"].reverse(), "field 'name' must match URDF joint #1 'joint_1'"),
    "bad motor name": (_set(J3 + ("motor",), "sgm7j_999w"), "field 'motor' names 'sgm7j_999w', which is not in [motors]"),
    "motors not tables": (_set(("motors",), 3), "[motors] must be a table of motor tables"),
    "motor not a table": (_set(("motors", "spare"), 3), "[motors.spare]: must be a table"),
    "missing gear ratio": (_del(J3 + ("gear_ratio",)), "joint 'joint_3': missing field 'gear_ratio'"),
    "zero gear ratio": (_set(J3 + ("gear_ratio",), 0), "field 'gear_ratio' must not be zero"),
    "gear ratio text": (_set(J3 + ("gear_ratio",), "100"), "field 'gear_ratio' must be a finite number"),
    "gear ratio absurd": (_set(J3 + ("gear_ratio",), 1e300), "field 'gear_ratio' = 1e+300 gives joint-side limits"),
    "NaN torque": (_set(M200 + ("acceleration_curve", 1), [4500, math.nan]), "field 'acceleration_curve': point 1 must be"),
    "non-increasing speeds": (_set(M200 + ("acceleration_curve", 1), [7000, 2.23]), "speeds must be strictly increasing"),
    "negative torque": (_set(M200 + ("continuous_curve", 2), [6000, -0.5]), "torques must be positive (point 2"),
    "curve not from rest": (_set(M200 + ("continuous_curve", 0), [10, 0.637]), "the first point must be at speed 0 rpm"),
    "curve too short": (_set(M200 + ("continuous_curve",), [[0, 0.637], [3000, 0.637]]), "below max_speed_rpm = 6000"),
    "curve of one point": (_set(M200 + ("continuous_curve",), [[0, 0.637]]), "must be a list of at least two"),
    "negative max speed": (_set(M200 + ("max_speed_rpm",), -6000), "[motors.sgm7j_200w] (used by joint 'joint_1'): field 'max_speed_rpm' must be > 0"),
    "missing max speed": (_del(M200 + ("max_speed_rpm",)), "[motors.sgm7j_200w] (used by joint 'joint_1'): missing field 'max_speed_rpm'"),
    "negative rotor inertia": (_set(M200 + ("rotor_inertia",), -1e-5), "[motors.sgm7j_200w] (used by joint 'joint_1'): field 'rotor_inertia' must be >= 0"),
    "negative friction": (_set(J3 + ("viscous_friction",), -1.0), "joint 'joint_3': field 'viscous_friction' must be >= 0"),
    "NaN friction": (_set(J3 + ("coulomb_friction",), math.nan), "field 'coulomb_friction' must be a finite number"),
    "friction twice": (_set(J3 + ("motor_viscous_friction",), 1e-3), "give 'viscous_friction' (joint side) or 'motor_viscous_friction'"),
    "misspelt joint field": (_set(J3 + ("viscous_fricton",), 1.0), "joint 'joint_3': unknown field 'viscous_fricton'"),
    "misspelt motor field": (_set(M200 + ("rotor_inertai",), 1.0), "[motors.sgm7j_200w]: unknown field 'rotor_inertai'"),
    "zero acceleration limit": (_set(J3 + ("acceleration_limit",), 0.0), "field 'acceleration_limit' must be > 0"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_malformed_drive_file_is_a_clear_error(case, folder):
    edit, expected = CASES[case]
    with pytest.raises(RobotFileError) as exc:
        load_doc(folder, edited(edit))
    assert str(folder / "robot.toml") in str(exc.value)
    assert expected in str(exc.value)


def test_motor_side_friction_is_reflected_through_the_gear(folder):
    doc = edited(_del(J3 + ("viscous_friction",)))
    del doc["joints"][2]["coulomb_friction"]
    doc["joints"][2].update(motor_viscous_friction=2e-4, motor_coulomb_friction=0.05)  # gear 100
    r = load_doc(folder, doc)
    assert r.viscous[2] == pytest.approx(2e-4 * 100**2) and r.coulomb[2] == pytest.approx(0.05 * 100)


@pytest.mark.parametrize("content, expected", [
    (b"[robot\n", "not valid TOML"),
    (b"\xff\xfe[robot]\n", "not valid TOML"),
])
def test_unreadable_drive_file(content, expected, folder):
    (folder / "robot.toml").write_bytes(content)
    with pytest.raises(RobotFileError, match=expected):
        load_robot(folder)


def test_drive_file_missing_or_a_folder(tmp_path):
    (tmp_path / "robot").mkdir()
    with pytest.raises(RobotFileError, match="robot.toml: file not found"):
        load_robot(tmp_path / "robot")
    (tmp_path / "robot" / "robot.toml").mkdir()
    with pytest.raises(RobotFileError, match="robot.toml: a folder, not a file"):
        load_robot(tmp_path / "robot")


# --- property-based: random malformed files --------------------------------------------------------
def _leaves(doc, prefix=()):
    """Paths to every value of the document (tables and lists included)."""
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else ()
    for key, val in items:
        yield prefix + (key,)
        yield from _leaves(val, prefix + (key,))


LEAVES = sorted(_leaves(BASE_DOC), key=str)
FIELDS = [p for p in LEAVES if isinstance(p[-1], str)]  # named fields (not list positions)


def _kind(v) -> str:
    if isinstance(v, bool):
        return "bool"
    return {int: "number", float: "number", str: "str", list: "list", dict: "table"}[type(v)]


def _get(path):
    val = BASE_DOC
    for key in path:
        val = val[key]
    return val


ANY_VALUE = st.one_of(
    st.text(max_size=8), st.booleans(), st.integers(-2**63, 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True), st.lists(st.integers(-5, 5), max_size=3),
    st.dictionaries(st.from_regex(r"[a-z]{1,4}", fullmatch=True), st.integers(0, 3), max_size=2))
BAD_NUMBER = st.sampled_from([math.nan, math.inf, -math.inf, -1.0, 0.0, -1e-300, 1e300, 1e-300, -(2**63)])
ALL_KEYS = {k for p in FIELDS for k in p if isinstance(k, str)}
NEW_KEY = st.from_regex(r"[a-z_]{1,12}", fullmatch=True).filter(lambda k: k not in ALL_KEYS)


@st.composite
def type_change(draw):
    """(path, value): a named field set to a value of another kind."""
    path = draw(st.sampled_from(FIELDS))
    value = draw(ANY_VALUE.filter(lambda v: _kind(v) != _kind(_get(path))))
    return path, value


@st.composite
def mutation(draw):
    """A random edit of the reference document: (description, edit function)."""
    op = draw(st.sampled_from(["delete", "any value", "bad number", "unknown key", "drop joint", "duplicate joint",
                               "swap joints", "motor name", "shuffle curve", "negate torque", "nan in curve"]))
    if op == "delete":
        path = draw(st.sampled_from(LEAVES))
        return op, _del(path)
    if op == "any value":
        path = draw(st.sampled_from(LEAVES))
        return op, _set(path, draw(ANY_VALUE))
    if op == "bad number":
        path = draw(st.sampled_from([p for p in LEAVES if _kind(_get(p)) == "number"]))
        return op, _set(path, draw(BAD_NUMBER))
    if op == "unknown key":
        table = draw(st.sampled_from([()] + [p for p in LEAVES if _kind(_get(p)) == "table"]))
        return op, _set(table + (draw(NEW_KEY),), draw(ANY_VALUE.filter(lambda v: v != {})))  # {}: an unused motor
    i, j = draw(st.integers(0, 5)), draw(st.integers(0, 5))
    if op == "drop joint":
        return op, lambda d: d["joints"].pop(i)
    if op == "duplicate joint":
        return op, lambda d: d["joints"].insert(j, copy.deepcopy(d["joints"][i]))
    if op == "swap joints":
        j = (i + 1 + j % 5) % 6
        return op, lambda d: d["joints"].__setitem__(slice(None), _swapped(d["joints"], i, j))
    if op == "motor name":
        return op, _set(("joints", i, "motor"), draw(st.text(max_size=10)))
    curve = ("motors", draw(st.sampled_from(sorted(BASE_DOC["motors"]))),
             draw(st.sampled_from(["acceleration_curve", "continuous_curve"])))
    if op == "shuffle curve":
        return op, _set(curve, draw(st.permutations(_get(curve))))
    k = draw(st.integers(0, len(_get(curve)) - 1))
    point = list(_get(curve + (k,)))
    point[draw(st.integers(0, 1))] = -abs(point[1]) if op == "negate torque" else math.nan
    return op, _set(curve + (k,), point)


def _swapped(items, i, j):
    out = list(items)
    out[i], out[j] = out[j], out[i]
    return out


MUST_FAIL = {"drop joint", "duplicate joint", "swap joints", "negate torque", "nan in curve", "unknown key"}


def _names_the_file(message: str, folder) -> bool:
    return str(folder / "robot.toml") in message or str(folder / "robot.urdf") in message


@HYPOTHESIS
@given(change=type_change())
def test_a_field_of_the_wrong_kind_is_named(folder, change):
    path, value = change
    with pytest.raises(RobotFileError) as exc:
        load_doc(folder, edited(_set(path, value)))
    msg = str(exc.value)
    assert _names_the_file(msg, folder), msg
    assert f"'{path[-1]}'" in msg or f"[{path[-1]}]" in msg or f"[motors.{path[-1]}]" in msg, msg


@HYPOTHESIS
@given(change=mutation())
def test_random_malformed_files_give_only_clear_errors(folder, change):
    op, edit = change
    try:
        load_doc(folder, edited(edit))
    except RobotFileError as exc:
        assert _names_the_file(str(exc), folder), str(exc)
    else:
        assert op not in MUST_FAIL


@HYPOTHESIS
@given(data=st.data())
def test_corrupted_bytes_give_only_clear_errors(folder, data):
    raw = (REFERENCE / "robot.toml").read_bytes()
    at = data.draw(st.integers(0, len(raw)))
    cut = data.draw(st.integers(0, 40))
    junk = data.draw(st.binary(max_size=6))
    (folder / "robot.toml").write_bytes(raw[:at] + junk + raw[at + cut:])
    try:
        load_robot(folder)
    except RobotFileError as exc:
        assert _names_the_file(str(exc), folder), str(exc)
