"""What a URDF must hold before pinocchio reads it, checked on the XML itself: urdfdom is lenient
(a NaN or non-numeric mass becomes 0 with a C++ line on stderr, a deleted <inertial> a massless
link), and its stderr is kept from the user (captured and folded into one error line).

Rules (each an error naming the URDF, the link or joint, and the value):
- the child link of every moving joint (revolute, continuous, prismatic) has an <inertial> with
  a finite mass > 0, unless robot.toml lists it in `massless_links` (links attached by fixed
  joints, frames such as tool0, may have none);
- every <inertial> present (on any link) has a finite, non-negative mass and a finite inertia:
  positive definite for a positive mass, zero for mass 0, or any positive semidefinite matrix for
  a link listed in massless_links;
- every moving joint has a non-zero finite <axis>, and a <limit> with lower <= upper
  (revolute and prismatic).

check_urdf also returns the type and the <limit effort> and <limit velocity> of every joint
that is not fixed (the torque and speed limits of a joint that robot.toml gives no drive table);
continuous_as_revolute rewrites continuous joints for pinocchio (its docstring says why)."""

import math
import os
import tempfile
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import RobotFileError

MOVING = ("revolute", "continuous", "prismatic")
INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _number(text, what: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise RobotFileError(f"{what} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise RobotFileError(f"{what} must be a finite number, got {text!r}")
    return v


def _inertial(link, named: str, declared: bool):
    """(mass, inertia matrix) of a link's <inertial>, or None if it has none. `declared`: the link
    is in massless_links (mass 0 on purpose; its inertia may then be any PSD matrix, e.g. the
    axis inertia of a link whose mass a model leaves out)."""
    el = link.find("inertial")
    if el is None:
        return None
    mass_el = el.find("mass")
    if mass_el is None:
        raise RobotFileError(f"{named}: <inertial> has no <mass>")
    mass = _number(mass_el.get("value"), f"{named}: <mass value>")
    if mass < 0:
        raise RobotFileError(f"{named}: <mass value> must not be negative, got {mass:g}")
    iel = el.find("inertia")
    if iel is None:
        raise RobotFileError(f"{named}: <inertial> has no <inertia>")
    v = {k: _number(iel.get(k, "0"), f"{named}: <inertia {k}>") for k in INERTIA_KEYS}
    I = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    eig = np.linalg.eigvalsh(I)
    if mass > 0 and eig[0] <= 0:
        raise RobotFileError(f"{named}: the <inertia> matrix is not positive definite (eigenvalues "
                             f"{', '.join(f'{e:.3g}' for e in eig)} kg m^2)")
    if mass == 0 and declared and eig[0] < -1e-12 * max(1.0, eig[-1]):
        raise RobotFileError(f"{named}: the <inertia> matrix is not positive semidefinite (eigenvalues "
                             f"{', '.join(f'{e:.3g}' for e in eig)} kg m^2)")
    if mass == 0 and not declared and np.any(np.abs(eig) > 0):
        raise RobotFileError(f"{named}: mass 0 with a non-zero <inertia>; list the link in massless_links "
                             "if that is meant")
    return mass, I


@dataclass(frozen=True)
class UrdfJoint:
    """A joint that is not fixed, as the URDF's XML gives it: its type, and the text of its
    <limit effort> [N m or N] and <limit velocity> [rad/s or m/s], None where absent (checked
    where used: robot_file._urdf_limit, for a joint without a drive table)."""
    type: str
    effort: str | None
    velocity: str | None


def _joint_table(root) -> dict:
    """name -> UrdfJoint of the robot's joints that are not fixed (direct children of <robot>: a
    <transmission> also holds <joint> elements, naming a joint without a type)."""
    out = {}
    for joint in root.findall("joint"):
        jtype, jname = joint.get("type"), joint.get("name")
        if jtype == "fixed" or jname is None:
            continue
        limit = joint.find("limit")
        out[jname] = UrdfJoint(jtype, *(None if limit is None else limit.get(key) for key in ("effort", "velocity")))
    return out


def check_urdf(urdf: Path, massless, where: str) -> dict:
    """Raise RobotFileError at the first broken rule of the module docstring. `massless`: the
    link names robot.toml declares massless; `where`: the robot.toml table that names the URDF.
    Returns name -> UrdfJoint of every joint that is not fixed."""
    named = f"{urdf} (field 'urdf' of {where})"
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as exc:
        raise RobotFileError(f"{named}: could not read the URDF (not well-formed XML: {exc})") from None
    links = {ln.get("name"): ln for ln in root.iter("link")}
    unknown = sorted(set(massless) - set(links))
    if unknown:
        raise RobotFileError(f"{where}: field 'massless_links' names {unknown[0]!r}, not a link of {urdf.name}")
    inertials = {name: _inertial(link, f"{urdf}: link '{name}'", name in massless) for name, link in links.items()}
    for joint in root.iter("joint"):
        jtype, jname = joint.get("type"), joint.get("name")
        if jtype not in MOVING:
            continue
        jn = f"{urdf}: joint '{jname}'"
        axis = joint.find("axis")
        if axis is not None:
            parts = (axis.get("xyz") or "").split()
            if len(parts) != 3:
                raise RobotFileError(f"{jn}: <axis xyz> must be three numbers, got {axis.get('xyz')!r}")
            xyz = np.array([_number(p, f"{jn}: <axis xyz>") for p in parts])
            if np.linalg.norm(xyz) < 1e-12:
                raise RobotFileError(f"{jn}: <axis xyz> is the zero vector")
        limit = joint.find("limit")
        if jtype != "continuous" and limit is not None and limit.get("lower") is not None and limit.get("upper") is not None:
            lo = _number(limit.get("lower"), f"{jn}: <limit lower>")
            hi = _number(limit.get("upper"), f"{jn}: <limit upper>")
            if lo > hi:
                raise RobotFileError(f"{jn}: <limit> lower = {lo:g} is above upper = {hi:g}")
        child = joint.find("child")
        cname = child.get("link") if child is not None else None
        if cname not in links:
            raise RobotFileError(f"{jn}: its <child link> {cname!r} is not a link of the URDF")
        if cname in massless:
            continue
        inert = inertials[cname]
        if inert is None or inert[0] <= 0:
            what = "has no <inertial>" if inert is None else "has mass 0"
            raise RobotFileError(f"{urdf}: link '{cname}' (moved by joint '{jname}') {what}; give its mass and "
                                 f"inertia, or list it in massless_links of {where} if it is meant to be massless")
    return _joint_table(root)


def continuous_as_revolute(urdf: Path):
    """(URDF text, names): the URDF with every continuous joint written as a revolute one, and
    the names of those joints; (None, []) when it has none (pinocchio then reads the file itself).

    Why: pinocchio gives a continuous joint two configuration numbers (cos and sin of its angle,
    nq = 2, nv = 1), where the toolkit's q holds one angle per joint. As a revolute joint it has
    one; the loader then makes its position limits infinite (robot_file._unbound), so it stays
    an unbounded revolute joint. The <limit> written here only satisfies urdfdom, which wants
    lower, upper, effort and velocity on a revolute joint: effort and velocity keep the URDF's
    values (0 where absent; check_urdf reads them from the original, None there)."""
    root = ET.parse(urdf).getroot()
    names = []
    for joint in root.findall("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit")
        limit.set("lower", "-3.141592653589793")
        limit.set("upper", "3.141592653589793")
        for key in ("effort", "velocity"):
            limit.set(key, limit.get(key, "0"))
        names.append(joint.get("name"))
    return (ET.tostring(root, encoding="unicode") if names else None), names


@contextmanager
def captured_stderr():
    """Redirect the process's file descriptor 2 (where urdfdom's C++ code writes) into a buffer;
    yields a list that holds the captured text afterwards."""
    out = []
    try:
        fd = os.dup(2)
    except OSError:          # no stderr to redirect (embedded interpreters)
        yield out
        return
    with tempfile.TemporaryFile(mode="w+b") as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(fd, 2)
            os.close(fd)
            tmp.seek(0)
            out.append(tmp.read().decode("utf-8", "replace"))
