"""Plants (model/plants.py) and model-set files (model/plant_file.py): the robot as it really is
against the planning model (issue 21). Reference numbers come from the URDF text itself, not from
the code under test."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from conftest import edited_robot
from totp_bench.errors import PlantFileError, TotpError
from totp_bench.locations import package_data
from totp_bench.model import load_robot
from totp_bench.model.plant_file import load_model_set, robot_model_set
from totp_bench.model.plants import AddedMass, PlantSpec, plant_robot, plants

G = 9.81  # pinocchio's default gravity
GSK_URDF = package_data() / "robots" / "gsk_rb03a1" / "robot.urdf"


@pytest.fixture(scope="module")
def gsk():
    return load_robot("gsk_rb03a1")


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


def _qs(robot, n=4, seed=1):
    rng = np.random.default_rng(seed)
    return [rng.uniform(-1.0, 1.0, robot.nq) for _ in range(n)]


def _snapshot(robot):
    """Everything of a robot a plant could change, as plain copies."""
    return (robot.name, robot.description, [robot.model.inertias[j].matrix().copy() for j in range(robot.model.njoints)],
            robot.model.armature.copy(), [(d.joint, d.gear_ratio, d.rotor_inertia, d.viscous_friction, d.coulomb_friction,
                                    d.max_speed_rpm, d.acceleration_limit) for d in robot.drives])


def _same_model(a, b, tol=0.0):
    for j in range(a.model.njoints):
        assert np.max(np.abs(a.model.inertias[j].matrix() - b.model.inertias[j].matrix())) <= tol, j
    assert np.max(np.abs(a.model.armature - b.model.armature)) <= tol


# --- building a plant ---------------------------------------------------------------------------
@pytest.mark.parametrize("name, extra", [("gsk_rb03a1", dict(payload_link="payload", payload_scale=1.0)),
                                         ("puma560", {})])
def test_scales_of_one_give_the_nominal_model_exactly(name, extra):
    robot = load_robot(name)
    spec = PlantSpec("as planned", link_mass_scale={"link_1": 1.0, "link_3": 1.0}, friction_scale=1.0,
                     rotor_inertia_scale=[1.0] * 6, **extra)
    p = plant_robot(robot, spec)
    assert p.model is not robot.model
    _same_model(p, robot, tol=0.0)                       # bit for bit
    assert np.array_equal(p.viscous, robot.viscous) and np.array_equal(p.coulomb, robot.coulomb)
    assert [d.rotor_inertia for d in p.drives] == [d.rotor_inertia for d in robot.drives]
    assert p.name == f"{name} [as planned]"


def _payload_share():
    """From the URDF text: the payload's mass and its horizontal lever arm about joints 2, 3 (at
    x = joint_2's origin) and 5 at q = 0 (every joint origin and the payload's <inertial> origin
    are along x or z, the arm upright)."""
    root = ET.parse(GSK_URDF).getroot()
    ox = {j.get("name"): float(j.find("origin").get("xyz").split()[0]) for j in root.iter("joint")}
    link = next(ln for ln in root.iter("link") if ln.get("name") == "payload")
    m = float(link.find("inertial/mass").get("value"))
    cx = float(link.find("inertial/origin").get("xyz").split()[0])
    to_j6 = ox["joint_3"] + ox["joint_4"] + ox["joint_5"] + ox["joint_6"] + ox["payload_joint"]  # from joint_2
    lever = {1: to_j6 + cx, 2: to_j6 + cx, 4: ox["joint_6"] + ox["payload_joint"] + cx}
    return m, lever


@pytest.mark.parametrize("scale", [1.2, 0.8])
def test_payload_scale_changes_gravity_by_the_payload_share(gsk, scale):
    m, lever = _payload_share()
    assert m == 3.0 and lever[1] == pytest.approx(0.418)            # the URDF as documented
    g0 = gsk.gravity(np.zeros(6))
    assert g0 == pytest.approx([0, -17.56, -17.53, 0, -4.29, 0], abs=0.01)   # the arm holds ~17.6 N m
    p = plant_robot(gsk, PlantSpec("payload", payload_link="payload", payload_scale=scale))
    dg = p.gravity(np.zeros(6)) - g0
    for j in range(6):
        # a positive turn about +y lowers a mass at +x: holding it takes -m g x
        want = -(scale - 1) * m * G * lever[j] if j in lever else 0.0
        assert dg[j] == pytest.approx(want, rel=1e-9, abs=1e-12), j
    assert p.model.inertias[6].mass == pytest.approx(gsk.model.inertias[6].mass + (scale - 1) * m, rel=1e-14)


def test_payload_scale_equals_the_payload_edited_in_the_urdf(gsk, tmp_path):
    """Mass and rotational inertia x 1.2, centre of mass kept: the same as writing 3.6 kg and
    0.0024 kg m^2 into the URDF."""
    folder = edited_robot(tmp_path, urdf=lambda t: t.replace(
        '<mass value="3.0"/>\n      <inertia ixx="0.002" iyy="0.002" izz="0.002"',
        '<mass value="3.6"/>\n      <inertia ixx="0.0024" iyy="0.0024" izz="0.0024"'))
    edited = load_robot(folder)
    p = plant_robot(gsk, PlantSpec("payload +20 %", payload_link="payload", payload_scale=1.2))
    _same_model(p, edited, tol=1e-14)
    for q in _qs(gsk):
        qd, qdd = np.sin(q + 1), np.cos(q)
        assert np.allclose(p.inverse_dynamics(q, qd, qdd), edited.inverse_dynamics(q, qd, qdd), rtol=0, atol=1e-12)


def _ur5_folder(tmp_path, extra: str):
    """The ur5 folder with its URDF copied in (from the installed package) and `extra` inserted."""
    from totp_bench.model.plants import robot_urdf
    src = robot_urdf(load_robot("ur5"))
    dst = tmp_path / "ur5_edit"
    dst.mkdir()
    text = src.read_text()
    assert text.count("</robot>") == 1
    (dst / "robot.urdf").write_text(text.replace("</robot>", extra + "</robot>"))
    toml = (package_data() / "robots" / "ur5" / "robot.toml").read_text()
    line = 'urdf = { package = "example-robot-data", file = "robots/ur_description/urdf/ur5_robot.urdf" }'
    assert line in toml
    (dst / "robot.toml").write_text(toml.replace(line, 'urdf = "robot.urdf"'))
    return dst


def test_added_mass_at_the_tool_equals_the_mass_in_the_urdf(ur5, tmp_path):
    """ur5's tool0 is turned (-90 deg about x) and offset from wrist_3's joint frame, so the added
    body must be moved into the joint frame with the frame placement."""
    com, I6 = (0.01, -0.02, 0.05), (0.003, 0.0004, -0.0002, 0.002, 0.0003, 0.001)
    inertia = " ".join(f'{k}="{v}"' for k, v in zip(("ixx", "ixy", "ixz", "iyy", "iyz", "izz"), I6))
    extra = (f'<link name="gripper"><inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/>'
             f'<mass value="1.5"/><inertia {inertia}/></inertial></link>'
             '<joint name="gripper_joint" type="fixed"><parent link="tool0"/><child link="gripper"/>'
             '<origin xyz="0 0 0" rpy="0 0 0"/></joint>\n')
    edited = load_robot(_ur5_folder(tmp_path, extra))
    p = plant_robot(ur5, PlantSpec("gripper", added_mass=AddedMass("tool0", 1.5, com, I6)))
    _same_model(p, edited, tol=1e-13)
    assert p.model.inertias[6].mass == pytest.approx(ur5.model.inertias[6].mass + 1.5)
    for q in _qs(ur5):
        assert np.allclose(p.inverse_dynamics(q, q * 0.5, -q), edited.inverse_dynamics(q, q * 0.5, -q), atol=1e-12)


def test_link_mass_scale_per_link_equals_the_urdf_edit(gsk, tmp_path):
    folder = edited_robot(tmp_path, urdf=lambda t: t.replace(
        '<mass value="2.944"/>\n      <inertia ixx="0.0084" iyy="0.0167" izz="0.0127"',
        '<mass value="4.416"/>\n      <inertia ixx="0.0126" iyy="0.02505" izz="0.01905"'))
    edited = load_robot(folder)
    p = plant_robot(gsk, PlantSpec("link 3 +50 %", link_mass_scale={"link_3": 1.5}))
    _same_model(p, edited, tol=1e-14)


def test_a_massless_link_scales_its_inertia():
    """puma560's link_1 has mass 0 and only an axis inertia (massless_links): scaling it scales
    that inertia (a body of mass 0, which pinocchio's FromDynamicParameters would make NaN)."""
    puma = load_robot("puma560")
    p = plant_robot(puma, PlantSpec("link 1 x 2", link_mass_scale={"link_1": 2.0}))
    assert p.model.inertias[1].mass == 0 and np.all(np.isfinite(p.model.inertias[1].matrix()))
    assert p.model.inertias[1].inertia == pytest.approx(2 * puma.model.inertias[1].inertia, rel=1e-15)


def test_one_link_mass_scale_scales_every_body_and_gravity(gsk):
    p = plant_robot(gsk, PlantSpec("all links +10 %", link_mass_scale=1.1))
    for q in _qs(gsk):
        assert p.gravity(q) == pytest.approx(1.1 * gsk.gravity(q), rel=1e-12, abs=1e-12)
    assert p.model.inertias[6].mass == pytest.approx(1.1 * (0.137 + 3.0))   # link_6 and the payload


def test_friction_scales_reach_inverse_dynamics(gsk):
    fv = [1.1, 1.2, 0.9, 0.8, 1.3, 0.7]
    p = plant_robot(gsk, PlantSpec("friction", viscous_scale=fv, coulomb_scale=1.25))
    q, qd, qdd = np.full(6, 0.3), np.array([0.5, -0.4, 0.3, -0.2, 0.1, 0.6]), np.zeros(6)
    friction = p.inverse_dynamics(q, qd, qdd) - gsk.inverse_dynamics(q, qd, qdd, friction="none")
    want = np.array(fv) * gsk.viscous * qd + 1.25 * gsk.coulomb * np.sign(qd)
    assert friction == pytest.approx(want, rel=1e-12)
    both = plant_robot(gsk, PlantSpec("friction +30 %", friction_scale=1.3))
    assert both.viscous == pytest.approx(1.3 * gsk.viscous) and both.coulomb == pytest.approx(1.3 * gsk.coulomb)


def test_rotor_inertia_scale_sets_the_armature(gsk):
    p = plant_robot(gsk, PlantSpec("rotors", rotor_inertia_scale=[2.0, 1, 1, 1, 1, 0.5]))
    g = np.array([d.gear_ratio for d in gsk.drives])
    jm = np.array([d.rotor_inertia for d in gsk.drives])
    assert p.model.armature == pytest.approx(g ** 2 * jm * [2.0, 1, 1, 1, 1, 0.5], rel=1e-15)
    q = np.full(6, 0.2)
    dm = pin.crba(p.model, p.model.createData(), q) - pin.crba(gsk.model, gsk.model.createData(), q)
    assert np.diag(dm) == pytest.approx(g ** 2 * jm * [1.0, 0, 0, 0, 0, -0.5], abs=1e-14)


def test_the_given_robot_is_never_mutated(gsk):
    before = _snapshot(gsk)
    spec = PlantSpec("everything", payload_link="payload", payload_scale=1.5, link_mass_scale={"link_2": 2.0},
                     added_mass=[AddedMass("tool0", 1.0, (0.1, 0, 0))], friction_scale=2.0, rotor_inertia_scale=3.0)
    p = plant_robot(gsk, spec)
    plant_robot(gsk, PlantSpec("every link", link_mass_scale=0.5))
    after = _snapshot(gsk)
    assert before[0:2] == after[0:2]
    assert all(np.array_equal(a, b) for a, b in zip(before[2], after[2]))
    assert np.array_equal(before[3], after[3]) and before[4] == after[4]
    assert p.model.inertias[6].mass > gsk.model.inertias[6].mass and p.drives[0] is not gsk.drives[0]


def test_another_robot_folder_with_the_same_kinematics_is_its_dynamics(gsk, tmp_path):
    folder = edited_robot(tmp_path, urdf=lambda t: t.replace('<mass value="3.909"/>', '<mass value="5.0"/>'))
    p = plant_robot(gsk, PlantSpec("heavier link 2", robot=str(folder), friction_scale=1.1))
    other = load_robot(folder)
    assert p.name == f"{other.name} [heavier link 2]"
    assert p.model.inertias[2].mass == 5.0 and p.coulomb == pytest.approx(1.1 * other.coulomb)
    f = tmp_path / "sets" / "other.toml"                      # a folder relative to the model-set file
    f.parent.mkdir()
    f.write_text('[[plants]]\nname = "the other arm"\nrobot = "../edited_robot"\n')
    (spec,) = load_model_set(f, gsk)
    assert spec.robot == str(folder.resolve()) and plants(gsk, [spec])[0].model.inertias[2].mass == 5.0


def test_another_robot_folder_with_other_kinematics_is_refused(gsk, tmp_path):
    folder = edited_robot(tmp_path, urdf=lambda t: t.replace('<origin xyz="0 0 0.24" rpy="0 0 0"/>',
                                                             '<origin xyz="0 0 0.25" rpy="0 0 0"/>'))
    with pytest.raises(PlantFileError) as err:
        plant_robot(gsk, PlantSpec("longer arm", robot=str(folder)))
    msg = str(err.value)
    assert "plant 'longer arm': robot" in msg and "the kinematics differ" in msg and "0.01 m" in msg
    with pytest.raises(PlantFileError, match="kinematics differ"):            # puma560: joint_1 .. joint_6 too
        plant_robot(gsk, PlantSpec("puma", robot=str(package_data() / "robots" / "puma560")))
    with pytest.raises(PlantFileError, match="robot 'ur5' has the joints shoulder_pan_joint.*the same joints"):
        plant_robot(gsk, PlantSpec("ur5", robot="ur5"))


# --- model-set files ----------------------------------------------------------------------------
def test_shipped_model_sets(gsk):
    ms = robot_model_set(gsk)
    assert ms.source == package_data() / "robots" / "gsk_rb03a1" / "plants.toml"
    assert ms.names == ["payload -20 %", "payload +20 %", "friction -30 %", "friction +30 %"]
    assert [(s.payload_scale, s.viscous_scale, s.coulomb_scale) for s in ms] == [
        (0.8, 1, 1), (1.2, 1, 1), (1, 0.7, 0.7), (1, 1.3, 1.3)]
    robots = plants(gsk, ms)
    assert [r.name for r in robots] == [f"gsk_rb03a1 [{n}]" for n in ms.names]
    for name, n in (("puma560", 4), ("ur5", 2)):
        r = load_robot(name)
        ms = robot_model_set(r)
        assert len(ms) == n and [a.mass for s in ms for a in s.added_mass] == [0.5, 1.0]
        assert [p.model.inertias[6].mass - r.model.inertias[6].mass for p in plants(r, ms)][:2] == pytest.approx([0.5, 1.0])
    assert robot_model_set(load_robot("xarm7")) is None


def test_a_model_set_is_found_by_path_by_name_in_the_robot_folder_and_on_the_search_path(gsk, tmp_path, monkeypatch):
    text = 'description = "mine"\n[[plants]]\nname = "f"\nfriction_scale = 1.1\n'
    f = tmp_path / "anywhere.toml"
    f.write_text(text)
    assert load_model_set(f, gsk).source == f
    assert load_model_set("plants", gsk).source.name == "plants.toml"            # beside robot.toml
    assert load_model_set(None, gsk).source.name == "plants.toml"                # the robot's own
    (tmp_path / "home" / "model-sets").mkdir(parents=True)
    (tmp_path / "home" / "model-sets" / "cold.toml").write_text(text)
    monkeypatch.setenv("TOTP_BENCH_HOME", str(tmp_path / "home"))
    assert load_model_set("cold", gsk).description == "mine"
    with pytest.raises(PlantFileError, match="declares no model set of its own"):
        load_model_set(None, load_robot("xarm7"))


def test_the_documented_example_is_a_valid_model_set(gsk, tmp_path):
    doc = (Path(__file__).parents[1] / "docs" / "adding-a-robot.md").read_text()
    block = doc.split("## Plants and model sets", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    f = tmp_path / "doc.toml"
    f.write_text(block)
    ms = load_model_set(f, gsk)
    assert ms.names == ["payload +20 %", "friction +30 %"] and ms.payload_link == "payload"


def _load(tmp_path, robot, text):
    f = tmp_path / "set.toml"
    f.write_text(text)
    with pytest.raises(PlantFileError) as err:
        load_model_set(f, robot)
    msg = str(err.value)
    assert "\n" not in msg and isinstance(err.value, TotpError)
    return f, msg


PLANT = '[[plants]]\nname = "a"\n'
BAD = [  # (file text, the field named, the complaint)
    ("unknown key", PLANT + "payload_scal = 1.2\n", "plants[0].payload_scal: unknown field", "known fields: name"),
    ("unknown top key", "plnts = 1\n" + PLANT, ": plnts: unknown field", "known fields: description"),
    ("negative scale", 'payload_link = "payload"\n' + PLANT + PLANT.replace('"a"', '"b"') + "payload_scale = -1\n",
     "plants[1].payload_scale = -1:", "must be a positive number"),
    ("non-number", PLANT + 'friction_scale = "1.3"\n', 'plants[0].friction_scale = "1.3":', "must be a positive number"),
    ("zero scale", PLANT + "rotor_inertia_scale = 0\n", "plants[0].rotor_inertia_scale = 0:", "positive number"),
    ("wrong joint count", PLANT + "viscous_scale = [1, 2]\n", "plants[0].viscous_scale = [1, 2]:", "a list of 6"),
    ("bad joint entry", PLANT + "coulomb_scale = [1, 1, 1, 1, true, 1]\n", "plants[0].coulomb_scale[4] = true:",
     "positive number"),
    ("duplicate name", PLANT + PLANT, 'plants[1].name = "a":', "the name of plants[0] already"),
    ("empty set", 'description = "none"\n', "plants: no [[plants]] table", "at least one plant"),
    ("empty plants array", "plants = []\n", "plants: no [[plants]] table", "at least one plant"),
    ("no name", "[[plants]]\npayload_scale = 1.1\n", "plants[0].name: missing field", "needs a name"),
    ("no payload link", PLANT + "payload_scale = 1.2\n", "plants[0].payload_scale = 1.2:", "no payload_link"),
    ("unknown payload link", 'payload_link = "paylod"\n' + PLANT, ': payload_link = "paylod":', "not a link of"),
    ("unknown link", PLANT + "link_mass_scale = { link_9 = 2 }\n", "plants[0].link_mass_scale.link_9",
     "not a link of"),
    ("unknown frame", PLANT + 'added_mass = { frame = "tool9", mass = 1 }\n', 'plants[0].added_mass.frame = "tool9":',
     "not a frame"),
    ("bad inertia", PLANT + 'added_mass = { frame = "tool0", mass = 1, inertia = [1, 2] }\n',
     "plants[0].added_mass.inertia = [1, 2]:", "three numbers"),
    ("both frictions", PLANT + "friction_scale = 1.1\nviscous_scale = 1.2\n", "plants[0].friction_scale", "not both"),
    ("unknown robot", PLANT + 'robot = "no_such_robot"\n', 'plants[0].robot = "no_such_robot":', "not found"),
    ("bad TOML syntax", PLANT + "payload_scale = = 1\n", "not valid TOML", "line 3"),
]


@pytest.mark.parametrize("text, field, why", [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_each_mistake_in_a_model_set_is_one_line_naming_the_file_and_the_field(gsk, tmp_path, text, field, why):
    f, msg = _load(tmp_path, gsk, text)
    assert msg.startswith(str(f)), msg
    assert field in msg and why in msg, msg


def test_a_missing_model_set_file_names_it(gsk, tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(PlantFileError) as err:
        load_model_set(missing, gsk)
    assert f"model set '{missing}' not found" in str(err.value)
    with pytest.raises(PlantFileError, match="model set 'nope' not found.*of robot 'gsk_rb03a1'.*model-sets"):
        load_model_set("nope", gsk)


def test_a_folder_in_place_of_a_model_set_is_refused(gsk, tmp_path):
    (tmp_path / "set.toml").mkdir()
    with pytest.raises(PlantFileError, match=r"set\.toml: a folder, not a file"):
        load_model_set(tmp_path / "set.toml", gsk)


def test_nan_and_inf_scales_are_refused(gsk, tmp_path):
    for v in ("nan", "inf", "-inf"):
        f, msg = _load(tmp_path, gsk, PLANT + f"friction_scale = {v}\n")
        assert f"plants[0].friction_scale = {v}: must be a positive number" in msg
