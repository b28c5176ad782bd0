"""The z-fold as a MuJoCo model (MJCF): :func:`model_xml` (``docs/theory.md §14``).

The model of a scene (:class:`~tubefold.deploy.scene.ZFold`, its ``mujoco`` group
included):

* segment k is the body ``segment<k>`` (the last with the site ``tip`` at its free end
  and the sensor ``tip_velocity``): a capsule of radius R0 along its local x, of
  length L_seg, with the wall model's mass ``m`` and inertia set explicitly (thin
  shell: ``m (L^2/12 + R0^2/2)`` about the two diameters, ``m R0^2`` about the axis;
  ``compiler inertiafromgeom="false"``, MuJoCo would otherwise compute a solid's); the
  tip mass is added to the last segment's inertia;
* ``segment1`` has no joint: welded to the world, it is the base clamp, with the site
  ``base`` at its root and the force and torque sensors ``base_force``, ``base_torque``;
* fold j is the hinge ``fold<j>`` between ``segment<j>`` and ``segment<j+1>``, its axis
  :func:`fold_axis`, its angle psi_j = 2 phi_j, its stop a joint limit at psi = +-pi
  (:func:`stop_time` and the restitution set its stiffness and damping), its viscous
  damper MuJoCo's joint damping c, and its law the plugin instance ``fold<j>`` of
  ``tubefold.fmu_joint`` (the FMU's p, R0, L = L_seg, partition, phi_reg);
* the hinge on the tube's axis, or (:func:`hinge_at_edge`) R0 off it on the side the
  fold closes on, so that the folded stack's layers lie 2 R0 apart;
* gravity (:func:`gravity_vector`), an optional ground plane across it, contact
  (capsules against capsules and the ground, with friction) except between neighbours
  (``<exclude>``; their contact is the fold's stop), acting within MuJoCo's margin
  (``contact_margin``, a skin on every capsule and the ground: its force rises from 0 at
  the skin's edge, and the capsules themselves meet only if a contact goes through it);
  contact sensors per pair
  (``contact_<a>_<b>``, ``ground_<k>``: matches and the least distance; ``ground_force``:
  the net force), the ``e_potential`` sensor and the ``tubefold.power`` sensor (the
  constraints' and the dampers' power, the kinetic energy: MuJoCo 4.1's ``e_kinetic``
  sensor, stepped, holds the last integrator stage's);
* the keyframe ``folded``: the z-fold's start angles.
"""
from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Sequence

from ...scene import ZFold
from .build import PLUGIN_NAME

__all__ = ["model_xml", "write_mjcf", "segment_pairs", "hinge_at_edge", "fold_axis", "gravity_vector",
           "ground_normal", "stop_time", "POWER_PLUGIN", "STOP_IMPEDANCE", "LIMIT_TOLERANCE", "INTERFACES"]

POWER_PLUGIN = "tubefold.power"
#: solimp of the stops: a constant impedance this close to 1, so that the limit acts as
#: the spring-damper its solref gives (MuJoCo's direct format: -stiffness, -damping).
STOP_IMPEDANCE = 0.9999
#: The plugin holds the law at the end of its domain (|phi| = pi/2, the stop) while a
#: fold presses this far [rad of phi] into its stop's compliance; beyond, an error.
LIMIT_TOLERANCE = 0.05
#: solimp of the contacts: the impedance rises from 0 at first touch (a force that sets
#: in smoothly, so that the steps integrate it, and its work, to their order) to 0.95
#: over 1 mm.
CONTACT_SOLIMP = "0 0.95 0.001 0.5 2"
#: How the plugin drives the FMU: model exchange where offered, or the one named.
INTERFACES = ("auto", "model-exchange", "co-simulation")


def _num(x: float) -> str:
    return repr(float(x))


def _vec(v: Sequence[float]) -> str:
    return " ".join(_num(x) for x in v)


def _cross(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def segment_pairs(segments: int) -> list[tuple[int, int]]:
    """The pairs (a, b), 1-based, a < b, of segments that are not neighbours (b > a + 1)."""
    return [(a, b) for a in range(1, segments + 1) for b in range(a + 2, segments + 1)]


def hinge_at_edge(zfold: ZFold) -> bool:
    """Whether the folds' hinges sit on the tube's edge (``hinge``; "auto": with contact)."""
    return zfold.hinge == "edge" or (zfold.hinge == "auto" and zfold.contact != "none")


def fold_axis(zfold: ZFold, j: int) -> tuple[float, float, float]:
    """Fold j's (0-based) unit hinge axis in its parent segment's frame (the segment along
    x): z turned by ``fold_tilts[j]`` about x."""
    a = zfold.fold_tilts[j] if j < len(zfold.fold_tilts) else 0.0
    return (0.0, -math.sin(a), math.cos(a))


def gravity_vector(zfold: ZFold) -> tuple[float, float, float]:
    """(g_x, g_y, g_z) [m/s^2]: the scene's gravity in the chain's plane and normal to it."""
    return (*zfold.gravity, zfold.gravity_normal)


def ground_normal(zfold: ZFold) -> tuple[float, float, float]:
    """The ground's unit normal: against gravity, or z without gravity."""
    g = gravity_vector(zfold)
    n = math.sqrt(sum(x * x for x in g))
    return tuple(-x / n for x in g) if n > 0.0 else (0.0, 0.0, 1.0)  # type: ignore[return-value]


def stop_time(zfold: ZFold, timestep: float) -> float:
    """A joint limit's contact half-period [s]: ``stop_duration``, default 2 pi timestep."""
    return zfold.stop_duration if zfold.stop_duration is not None else 2.0 * math.pi * timestep


def _stop_solref(zfold: ZFold, timestep: float) -> str:
    """The stops' solref in MuJoCo's direct format (-stiffness, -damping): the limit's
    penetration r obeys r'' = -K r - B r' (impedance STOP_IMPEDANCE), a half-period
    pi / omega = stop_time and a damping ratio zeta whose restitution is the scene's,
    e = exp(-zeta pi / sqrt(1 - zeta^2)) (zeta = 1 for e = 0)."""
    omega = math.pi / stop_time(zfold, timestep)
    e = zfold.stop_restitution
    if e <= 0.0:
        zeta = 1.0
    else:
        ln_e = math.log(e)
        zeta = -ln_e / math.sqrt(math.pi ** 2 + ln_e ** 2)
    return f"{_num(-omega * omega)} {_num(-2.0 * zeta * omega)}"


def _plugin_instance(parent: ET.Element, j: int, zfold: ZFold, fmu: str, interface: str, events: str,
                     scaling: bool) -> None:
    from ....fmu_src.models.TubeKink.variables import partition_code

    inst = ET.SubElement(parent, "instance", name=f"fold{j + 1}")
    config = {
        "fmu": fmu, "joint": f"fold{j + 1}", "interface": interface,
        "input": "phi", "output": "M", "angle_scale": "0.5", "moment_scale": "1",
        "p": _num(zfold.pressure), "R0": _num(zfold.radius), "L": _num(zfold.segment_length),
        "partition": str(partition_code(zfold.partition)), "phi_reg": _num(zfold.phi_reg),
        "limit_tolerance": _num(LIMIT_TOLERANCE), "events": events,
    }
    if scaling:  # the FMU's p is a parameter: the gas's pressure scales M (the kink law is linear in p)
        config["pressure_scaling"] = "linear"
    for key, value in config.items():
        ET.SubElement(inst, "config", key=key, value=value)


def model_xml(zfold: ZFold, timestep: float, *, law: str = "plugin", fmu: str | Path | None = None,
              interface: str = "auto", events: str = "stages", pressure_scaling: bool = False) -> str:
    """The MJCF text of the scene ``zfold`` with MuJoCo's step ``timestep`` [s].  ``law``:
    "plugin" (the fold plugin hosting ``fmu``, written as an absolute path, driven
    through ``interface``) or "callback" (no fold plugin; the ``user`` sensor ``power``
    that the callback fills).  ``events``: the plugin's attribute, "stages" for a model
    stepped as it is (the law's jumps seen where MuJoCo evaluates them), "steps" for a
    master that cuts the steps at them.  ``pressure_scaling``: the plugin scales M by the
    pressure its state holds over the FMU's p (an FMU without a p input;
    docs/theory.md §14).  ValueError for a bad argument."""
    if not (isinstance(timestep, (int, float)) and math.isfinite(timestep) and timestep > 0):
        raise ValueError(f"timestep must be a finite number > 0 [s], got {timestep!r}")
    if law not in ("plugin", "callback"):
        raise ValueError(f"law must be plugin or callback, got {law!r}")
    if interface not in INTERFACES:
        raise ValueError(f"interface must be one of {', '.join(INTERFACES)}; got {interface!r}")
    n, nf = zfold.segments, zfold.folds
    L, R = zfold.segment_length, zfold.radius
    m, J = zfold.segment_mass, zfold.segment_inertia
    plugin = law == "plugin"
    if plugin and fmu is None:
        raise ValueError("the plugin's model needs the law's FMU (fmu)")
    edge = hinge_at_edge(zfold)
    contact = zfold.contact != "none"
    ground = zfold.ground == "plane"
    signs = [1.0 if x > 0 else -1.0 for x in zfold.initial_phi().tolist()]

    root = ET.Element("mujoco", model=f"tubefold z-fold ({n} segments)")
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", autolimits="true")
    opt = ET.SubElement(root, "option", timestep=_num(timestep), integrator=zfold.integrator,
                        gravity=_vec(gravity_vector(zfold)))
    ET.SubElement(opt, "flag", energy="enable", **({} if contact else {"contact": "disable"}))
    if plugin:
        ext = ET.SubElement(root, "extension")
        plug = ET.SubElement(ext, "plugin", plugin=PLUGIN_NAME)
        for j in range(nf):
            _plugin_instance(plug, j, zfold, str(Path(fmu).resolve()), interface, events, pressure_scaling)
        ET.SubElement(ext, "plugin", plugin=POWER_PLUGIN)

    margin = zfold.contact_margin if zfold.contact_margin is not None else 0.1 * R
    # each geom carries half: MuJoCo adds a pair's
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "geom", type="capsule", size=_num(R), rgba="0.85 0.75 0.55 1",
                  friction=f"{_num(zfold.friction)} 0.005 0.0001", solref=f"{_num(zfold.contact_time)} 1",
                  margin=_num(0.5 * margin), condim="3", solimp=CONTACT_SOLIMP)
    ET.SubElement(default, "joint", type="hinge", limited="true", range=f"{_num(-math.pi)} {_num(math.pi)}",
                  damping=_num(zfold.damping_coefficient),
                  solreflimit=_stop_solref(zfold, timestep),
                  solimplimit=f"{STOP_IMPEDANCE} {STOP_IMPEDANCE} 0.001 0.5 2")

    world = ET.SubElement(root, "worldbody")
    if ground:
        dist = zfold.ground_distance if zfold.ground_distance is not None else R + margin
        nrm = ground_normal(zfold)
        ET.SubElement(world, "geom", name="ground", type="plane", size="0 0 1",
                      pos=_vec([-dist * c for c in nrm]), zaxis=_vec(nrm), rgba="0.3 0.35 0.4 1")
    parent = world
    offset = (0.0, 0.0, 0.0)  # the segment's axis start in its body frame
    for k in range(1, n + 1):
        attrs = {"name": f"segment{k}"}
        if k > 1:
            j = k - 2  # the fold before this segment, 0-based
            axis = fold_axis(zfold, j)
            side = _cross(axis, (1.0, 0.0, 0.0)) if edge else (0.0, 0.0, 0.0)
            o = tuple(signs[j] * R * c for c in side)
            hinge = (offset[0] + L + o[0], offset[1] + o[1], offset[2] + o[2])
            attrs["pos"] = _vec(hinge)
        body = ET.SubElement(parent, "body", attrs)
        if k > 1:
            ET.SubElement(body, "joint", name=f"fold{k - 1}", axis=_vec(axis))
            offset = (-o[0], -o[1], -o[2])
        mass, com, Jt = m, 0.5 * L, J
        if k == n and zfold.tip_mass:
            mt = zfold.tip_mass
            com = (m * 0.5 * L + mt * L) / (m + mt)
            Jt = J + m * (0.5 * L - com) ** 2 + mt * (L - com) ** 2
            mass = m + mt
        ET.SubElement(body, "inertial", pos=_vec((offset[0] + com, offset[1], offset[2])), mass=_num(mass),
                      diaginertia=_vec((m * R * R, Jt, Jt)))
        ET.SubElement(body, "geom", name=f"segment{k}",
                      fromto=_vec((*offset, offset[0] + L, offset[1], offset[2])))
        if k == 1:
            ET.SubElement(body, "site", name="base", pos="0 0 0", size=_num(0.2 * R))
        if k == n:
            ET.SubElement(body, "site", name="tip", pos=_vec((offset[0] + L, offset[1], offset[2])), size=_num(0.2 * R))
        parent = body
    contact = ET.SubElement(root, "contact")
    for k in range(1, n):
        ET.SubElement(contact, "exclude", body1=f"segment{k}", body2=f"segment{k + 1}")

    sensor = ET.SubElement(root, "sensor")
    ET.SubElement(sensor, "force", name="base_force", site="base")
    ET.SubElement(sensor, "torque", name="base_torque", site="base")
    ET.SubElement(sensor, "framelinvel", name="tip_velocity", objtype="site", objname="tip")
    ET.SubElement(sensor, "e_potential", name="potential")
    if plugin:
        ET.SubElement(sensor, "plugin", name="power", plugin=POWER_PLUGIN)
    else:
        ET.SubElement(sensor, "user", name="power", dim="3", needstage="acc", datatype="real")
    if contact:
        for a, b in segment_pairs(n):
            ET.SubElement(sensor, "contact", name=f"contact_{a}_{b}", geom1=f"segment{a}", geom2=f"segment{b}",
                          num="1", data="found dist", reduce="mindist")
        if ground:
            for k in range(2, n + 1):
                ET.SubElement(sensor, "contact", name=f"ground_{k}", geom1="ground", geom2=f"segment{k}",
                              num="1", data="found dist", reduce="mindist")
            ET.SubElement(sensor, "contact", name="ground_force", geom1="ground", num="1", data="force",
                          reduce="netforce")
    key = ET.SubElement(root, "keyframe")
    ET.SubElement(key, "key", name="folded", qpos=_vec(2.0 * zfold.initial_phi()))
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def write_mjcf(path: str | Path, zfold: ZFold, timestep: float, **kw) -> Path:
    """Write :func:`model_xml` (keywords as there) to ``path``; returns it.  MuJoCo's
    viewer opens it once the plugin library is loaded (``mujoco.mj_loadPluginLibrary``,
    or MuJoCo's plugin directory)."""
    path = Path(path)
    path.write_text(model_xml(zfold, timestep, **kw), encoding="utf-8")
    return path
