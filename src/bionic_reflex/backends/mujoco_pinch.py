"""The pinch as a MuJoCo model (MJCF): both fingers, the planar object and its support.

Generated from a :class:`~bionic_reflex.model.pinch_plant.PinchPlant`, in the built-in model's
frame (X horizontal, Y up, gravity along -Y; the fingers' joints turn about Z). Each finger is a
chain of hinges on a base body at its mount; the coupling is a set of joint equalities
``q_j = L_j theta + q0_j`` on the first independent joint, the actuator a motor on the actuated
joint with gear ``r``. A mirrored thumb's base is turned half a turn about its X axis, which
maps ``y -> -y`` and turns its hinges about -Z: the built-in model's reflection. The object moves
in the plane on two slides and a hinge; the pads and the support touch it through contact pairs
with the plant's friction coefficient. A pad touches the object as the built-in model's does:
at its centre. Its contact pair is a point-like core sphere at the pad's centre against a hull
of the object grown by the pad's radius (invisible, massless: the cylinder's capsule of radius
``R + r_p``, the box's box of half-extents grown by ``r_p``, whose corners are square where the
built-in model's hull is round); the gap, the normal and the friction are the built-in model's
and the friction force acts at the pad's centre. (On the pad's own sphere it would act on its
surface, ``r_p`` off the centre, and turn the finger by ``F_t r_p`` per unit of the pad's
rotation, a torque the force law's model lacks: the pinch guide.) The closed loop on this model
(``--backend mujoco``) is :mod:`bionic_reflex.backends.mujoco_pinch_sim`, which makes the pads'
contacts frictionless and applies the built-in model's friction law itself
(``pad_friction=False``); the exported model keeps MuJoCo's friction on them. Passive joints carry
the built-in spring-damper, and the object starts at its initial angle (its hinge's ``qpos0``).
A finger's joint friction and motor bandwidth are the single finger's MuJoCo model's
(:mod:`bionic_reflex.backends.mjcf`): each hinge's ``damping`` is its viscous ``b_j`` and its
``frictionloss`` its Coulomb ``c_j`` (one level: the breakaway torque is ``c_j``) with stiff
friction solver settings; a lagging motor is a ``<general>`` actuator with
``dyntype="filterexact"`` and time constant ``1 / (2 pi f_c)``.
"""

from __future__ import annotations

import math

from bionic_reflex.backends.mujoco_settings import STIFF_FRICTION, motor_actuator
from bionic_reflex.model.pinch_plant import PinchFinger, PinchPlant
from bionic_reflex.model.pinch_shapes import Cylinder, Ellipse

# The object's and the support's depth along Z (m): irrelevant to the planar motion.
DEPTH_M = 0.02
# The radius of a pad's contact core (m): a point for the contact, a sphere for MuJoCo.
PAD_CORE_M = 1e-5


def _f(value: float) -> str:
    return f"{float(value):.12g}"


def _joint_friction(pf: PinchFinger, joint: int, timestep_s: float) -> str:
    """Joint ``joint``'s friction attributes (none on a frictionless finger: its model unchanged).

    A joint with friction has no passive spring-damper: friction needs one independent joint.
    """
    if pf.joint_friction.is_frictionless:
        return ""
    coulomb, _, viscous = (float(v[joint]) for v in pf.joint_friction.per_joint(pf.finger.n_links))
    stiff = (
        f'solreffriction="{_f(2.0 * timestep_s)} 1" solimpfriction="{STIFF_FRICTION}" '
        if coulomb > 0.0
        else ""
    )
    return f'damping="{_f(viscous)}" frictionloss="{_f(coulomb)}" {stiff}'


def _finger(name: str, pf: PinchFinger, lines: list[str], timestep_s: float) -> None:
    """Append one finger's bodies (a base at its mount, then the chain)."""
    beta = pf.base_angle_rad
    c, s = math.cos(beta / 2.0), math.sin(beta / 2.0)
    quat = f"0 {_f(c)} {_f(s)} 0" if pf.mirrored else f"{_f(c)} 0 0 {_f(s)}"
    lines.append(
        f'    <body name="{name}_base" pos="{_f(pf.base_x_m)} {_f(pf.base_y_m)} 0" quat="{quat}">'
    )
    lengths, masses, coms, inertias = pf.finger.arrays()
    independent = tuple(pf.coupling.independent or (0,))
    indent = "      "
    for i in range(pf.finger.n_links):
        izz = max(float(inertias[i]), 1e-12)
        mass = max(float(masses[i]), 1e-9)
        pos = "0 0 0" if i == 0 else f"{_f(lengths[i - 1])} 0 0"
        lines.append(f'{indent}<body name="{name}_link{i + 1}" pos="{pos}">')
        lines.append(
            f'{indent}  <inertial pos="{_f(coms[i])} 0 0" mass="{_f(mass)}" '
            f'diaginertia="{_f(1e-3 * izz)} {_f(izz)} {_f(izz)}"/>'
        )
        # A passive joint (an independent coordinate after the first, q_i = theta_k exactly:
        # L[independent] = I, q0[independent] = 0) has the built-in model's spring-damper
        # -K_p theta_k - C_p theta_k_d about 0 (MuJoCo's springref 0, ref 0).
        passive = i in independent[1:]
        passive_spring = (
            f'stiffness="{_f(pf.passive_stiffness_n_m_per_rad)}" springref="0" '
            f'damping="{_f(pf.passive_damping_n_m_s_per_rad)}" '
            if passive
            else ""
        )
        lines.append(
            f'{indent}  <joint name="{name}_j{i + 1}" type="hinge" axis="0 0 1" {passive_spring}'
            f'{_joint_friction(pf, i, timestep_s)}limited="false"/>'
        )
        lines.append(
            f'{indent}  <geom type="capsule" fromto="0 0 0 {_f(lengths[i])} 0 0" size="0.003" '
            'contype="0" conaffinity="0"/>'
        )
        indent += "  "
    tip = f"{_f(lengths[-1])} 0 0"
    lines.append(f'{indent}<site name="{name}_tip" pos="{tip}" size="0.001"/>')
    lines.append(
        f'{indent}<geom name="{name}_pad" type="sphere" pos="{tip}" '
        f'size="{_f(max(pf.pad_radius_m, 1e-4))}" contype="0" conaffinity="0"/>'
    )
    lines.append(
        f'{indent}<geom name="{name}_pad_core" type="sphere" pos="{tip}" '
        f'size="{_f(PAD_CORE_M)}" contype="0" conaffinity="0" rgba="0 0 0 0"/>'
    )
    for _ in range(pf.finger.n_links):
        indent = indent[:-2]
        lines.append(f"{indent}</body>")
    lines.append("    </body>")


def _grown(pf: PinchFinger) -> float:
    """How much the object's hull for ``pf``'s pad is grown (m): the pad's radius less its core."""
    return max(pf.pad_radius_m - PAD_CORE_M, 0.0)


def pinch_mjcf(plant: PinchPlant, timestep_s: float = 1e-4, pad_friction: bool = True) -> str:
    """The MJCF text of ``plant``.

    ``pad_friction`` False makes the pads' contacts frictionless (``condim`` 1): the closed loop
    applies the built-in model's friction law on them itself (:mod:`.mujoco_pinch_sim`).
    """
    g = plant.gravity_m_s2
    obj = plant.grasped
    mass = float(obj.mass_kg.values[0])
    lines = ['<mujoco model="bionic_reflex_pinch">']
    add = lines.append
    add("  <!-- Generated by bionic_reflex.backends.mujoco_pinch from a PinchPlant. -->")
    add('  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>')
    # The ellipse's contacts go through MuJoCo's general convex collision: at its default
    # tolerance the point-like pad core's normal is off by 1e-2 rad, at this one by 1e-5 (its
    # gap to 1e-11 m). The analytic collisions of the other shapes do not use it.
    add(
        f'  <option timestep="{_f(timestep_s)}" gravity="0 {_f(-g)} 0" cone="elliptic" '
        'ccd_iterations="200" ccd_tolerance="1e-12"/>'
    )
    add("  <worldbody>")
    _finger("finger", plant.finger, lines, timestep_s)
    _finger("thumb", plant.thumb, lines, timestep_s)
    izz = mass * obj.shape.unit_inertia_m2()
    add(f'    <body name="object" pos="{_f(obj.x_m)} {_f(obj.y_m)} 0">')
    inertia = f"{_f(izz)} {_f(izz)} {_f(izz)}"
    add(f'      <inertial pos="0 0 0" mass="{_f(mass)}" diaginertia="{inertia}"/>')
    add('      <joint name="object_x" type="slide" axis="1 0 0" limited="false"/>')
    add('      <joint name="object_y" type="slide" axis="0 1 0" limited="false"/>')
    # The object's initial angle is its hinge's qpos0 (``ref``) and its geoms are turned by it
    # in the body, whose frame stays the world's (the slides move along the world's X and Y):
    # at ``mj_resetData`` the object stands at its initial pose, and its hinge's qpos is its
    # angle in the world, as the built-in model's phi.
    phi0 = _f(obj.angle_rad)
    add(f'      <joint name="object_phi" type="hinge" axis="0 0 1" ref="{phi0}"/>')
    for name, grow, rgba in (
        ("object", 0.0, ""),
        ("object_hull_finger", _grown(plant.finger), ' rgba="0 0 0 0"'),
        ("object_hull_thumb", _grown(plant.thumb), ' rgba="0 0 0 0"'),
    ):
        end = f'euler="0 0 {phi0}" contype="0" conaffinity="0"{rgba}/>'
        if isinstance(obj.shape, Cylinder):
            # A capsule along Z: its side is the cylinder, and MuJoCo's sphere-capsule and
            # box-capsule collisions are analytic (its sphere-cylinder one is a general convex
            # search whose contact normal jitters from step to step).
            size = f"{_f(obj.shape.radius_m + grow)} {_f(DEPTH_M / 2)}"
            add(f'      <geom name="{name}" type="capsule" size="{size}" {end}')
        elif isinstance(obj.shape, Ellipse):
            # An ellipsoid whose section in the plane z = 0, where the pads and the support meet
            # it, is the ellipse: a smooth convex geom (MuJoCo's general convex collision) whose
            # surface is exact there, where a mesh extrusion would be faceted. The pads' hull
            # has the semi-axes grown by r_p: not the ellipse's offset curve, which it meets on
            # the axes and lies inside of elsewhere (the bound: the pinch guide).
            ax, ay = obj.shape.semi_axis_x_m + grow, obj.shape.semi_axis_y_m + grow
            size = f"{_f(ax)} {_f(ay)} {_f(DEPTH_M / 2)}"
            add(f'      <geom name="{name}" type="ellipsoid" size="{size}" {end}')
        else:
            hw, hh = obj.shape.half_width_m + grow, obj.shape.half_height_m + grow
            size = f"{_f(hw)} {_f(hh)} {_f(DEPTH_M / 2)}"
            add(f'      <geom name="{name}" type="box" size="{size}" {end}')
    add("    </body>")
    if plant.support is not None:
        top = plant.support.height_m
        add(
            f'    <geom name="support" type="box" pos="0 {_f(top - 0.005)} 0" '
            f'size="0.1 0.005 {_f(DEPTH_M)}" contype="0" conaffinity="0"/>'
        )
    add("  </worldbody>")
    # A dependent joint on one independent coordinate is a joint equality on that one's joint
    # (q_i = theta_k: L[independent] = I); one on several, ``q_j = sum_k L_jk theta_k + q0_j``,
    # is a fixed tendon ``q_j - sum_k L_jk q_(independent k)`` held at ``q0_j`` (its length at
    # qpos0 is 0). Entries of L within round-off of 0 are none.
    joint_eqs: list[str] = []
    tendons: list[tuple[str, str, float]] = []
    for name, pf in (("finger", plant.finger), ("thumb", plant.thumb)):
        cc = pf.coupling
        independent = tuple(cc.independent or (0,))
        for j in range(pf.finger.n_links):
            if j in independent:
                continue
            row = cc.basis[j]
            uses = [k for k in range(row.size) if abs(row[k]) > 1e-12 * max(1.0, abs(row).max())]
            if len(uses) == 1:
                k = uses[0]
                joint_eqs.append(
                    f'    <joint joint1="{name}_j{j + 1}" joint2="{name}_j{independent[k] + 1}" '
                    f'polycoef="{_f(cc.particular[j])} {_f(row[k])} 0 0 0"/>'
                )
                continue
            terms = [f'<joint joint="{name}_j{j + 1}" coef="1"/>'] + [
                f'<joint joint="{name}_j{independent[k] + 1}" coef="{_f(-row[k])}"/>' for k in uses
            ]
            tendons.append((f"{name}_coupling{j + 1}", " ".join(terms), float(cc.particular[j])))
    if tendons:
        add("  <tendon>")
        for tname, parts, _ in tendons:
            add(f'    <fixed name="{tname}">{parts}</fixed>')
        add("  </tendon>")
    add("  <equality>")
    for line in joint_eqs:
        add(line)
    for tname, _, offset in tendons:
        add(f'    <tendon tendon1="{tname}" polycoef="{_f(offset)} 0 0 0 0"/>')
    add("  </equality>")
    add("  <actuator>")
    for name, pf in (("finger", plant.finger), ("thumb", plant.thumb)):
        r = pf.actuation_vector
        j = next(i for i, v in enumerate(r) if v != 0.0)
        target = f'name="{name}_motor" joint="{name}_j{j + 1}" gear="{_f(r[j])}"'
        add("    " + motor_actuator(target, pf.motor_bandwidth_hz))
    add("  </actuator>")
    mu = plant.contact.friction_coefficient
    add("  <contact>")
    pad_dim = 3 if pad_friction else 1
    for name in ("finger", "thumb"):
        add(
            f'    <pair geom1="{name}_pad_core" geom2="object_hull_{name}" condim="{pad_dim}" '
            f'friction="{_f(mu)} {_f(mu)}"/>'
        )
    if plant.support is not None:
        mu_s = plant.support.friction_coefficient
        friction = f"{_f(mu_s)} {_f(mu_s)}"
        add(f'    <pair geom1="support" geom2="object" condim="3" friction="{friction}"/>')
    add("  </contact>")
    add("</mujoco>")
    return "\n".join(lines) + "\n"
