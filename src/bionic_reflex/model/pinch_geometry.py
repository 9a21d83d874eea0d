"""Placing the two fingers around the object, where they touch it, and the plant's energy.

The layout is symmetric about the object's vertical axis: at its design angle ``theta_e`` each
finger's pad meets the grasp line ``y = 0`` at the design aperture's edge
(``x = -/+ (aperture/2 + r_p)``), moving horizontally towards the object (+X for the finger,
-X for the thumb, which is mounted mirrored). The object may be narrower or wider than the
aperture; :func:`contact_angle` finds where each pad actually touches it.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.optimize

from bionic_reflex.model import finger_kernels as fk
from bionic_reflex.model.constraints import CouplingConstraints
from bionic_reflex.model.finger import FloatArray
from bionic_reflex.model.params import FingerParams
from bionic_reflex.model.pinch_kernels import (
    N_CONTACT_OUT,
    N_OBJECT,
    contact_force,
    finger_kinematics,
    finger_terms,
)
from bionic_reflex.model.pinch_plant import FingerRecord, PinchPlant
from bionic_reflex.model.pinch_shapes import shape_distance, support_point

# Closing beyond this many radians past the start, a finger has not reached the object.
CLOSING_RANGE_RAD = 2.0


def mount(
    finger: FingerParams,
    coupling: CouplingConstraints,
    design_angle_rad: float,
    target_m: tuple[float, float],
    direction: tuple[float, float],
    mirrored: bool,
) -> tuple[float, float, float]:
    """Base pose ``(x, y, beta)`` (m, m, rad) of a finger mounted to meet a target.

    At the design angle (the other independent coordinates at 0) the tip is at ``target_m``,
    moving along the unit ``direction``.
    """
    theta = np.zeros(coupling.n_independent)
    theta[0] = design_angle_rad
    lengths = np.array(finger.link_lengths_m)
    q = coupling.basis @ theta + coupling.particular
    tip = fk.fingertip_position(lengths, q)
    path = (fk.fingertip_jacobian(lengths, q) @ coupling.basis)[:, 0]
    speed = float(np.hypot(*path))
    if speed < 1e-12:
        raise ValueError("design_angle_rad: the fingertip does not move there")
    mir = -1.0 if mirrored else 1.0
    ux, uy = path[0] / speed, mir * path[1] / speed
    beta = math.atan2(direction[1], direction[0]) - math.atan2(uy, ux)
    c, s = math.cos(beta), math.sin(beta)
    px, py = tip[0], mir * tip[1]
    return target_m[0] - (c * px - s * py), target_m[1] - (s * px + c * py), beta


def pad_clearance_m(plant: PinchPlant, which: int, theta1_rad: float) -> float:
    """Signed gap between the pad and the object at its initial pose (m).

    The finger's other independent coordinates are at 0; negative when they overlap.
    """
    pf = plant.finger if which == 0 else plant.thumb
    fr = pf.record()
    theta = np.zeros(pf.n_independent)
    theta[0] = theta1_rad
    _, tip, _ = finger_kinematics(fr, theta)
    obj = plant.grasped
    c, s = math.cos(obj.angle_rad), math.sin(obj.angle_rad)
    rx, ry = tip[0] - obj.x_m, tip[1] - obj.y_m
    d = shape_distance(plant.object_record(), c * rx + s * ry, -s * rx + c * ry)[0]
    return float(d) - fr.pad


def contact_angle(plant: PinchPlant, which: int, start_rad: float) -> float | None:
    """The first ``theta1`` beyond ``start_rad`` at which the pad touches the object (rad).

    None if it does not within :data:`CLOSING_RANGE_RAD`.
    """
    grid = np.linspace(start_rad, start_rad + CLOSING_RANGE_RAD, 401)
    gaps = [pad_clearance_m(plant, which, float(t)) for t in grid]
    for i in range(1, len(grid)):
        if gaps[i - 1] > 0.0 >= gaps[i]:
            return float(
                scipy.optimize.brentq(
                    lambda t: pad_clearance_m(plant, which, t), grid[i - 1], grid[i], xtol=1e-13
                )
            )
    return None


def _finger_energy(fr: FingerRecord, theta: FloatArray, dtheta: FloatArray, g: float) -> float:
    dp, _, _, _ = finger_terms(fr, theta, dtheta, g)
    q = fr.basis @ theta + fr.offset
    _, centres = fk.chain_points(fr.lengths, fr.coms, q)
    cb, sb, mir = fr.frame[2], fr.frame[3], fr.frame[4]
    heights = fr.frame[1] + sb * centres[:, 0] + cb * mir * centres[:, 1]
    potential = g * float(fr.masses @ heights) + 0.5 * float(fr.passive_k @ (theta * theta))
    return 0.5 * float(dtheta @ dp @ dtheta) + potential


def plant_energy(plant: PinchPlant, y: FloatArray, mass_kg: float, support_on: bool) -> float:
    """Total mechanical energy (J) at state ``y``.

    Kinetic and gravitational energy of the fingers and the object, the contact, stick and
    support springs and the passive joints.
    """
    g = plant.gravity_m_s2
    shape = plant.object_record()
    contact = plant.contact.packed()
    energy = 0.0
    base = 0
    for pf in (plant.finger, plant.thumb):
        fr = pf.record()
        r = pf.n_independent
        theta, dtheta = y[base : base + r], y[base + r : base + 2 * r]
        energy += _finger_energy(fr, theta, dtheta, g)
        _, tip, _ = finger_kinematics(fr, theta)
        out = np.zeros(N_CONTACT_OUT)
        o = 2 * plant.finger.n_independent + 2 * plant.thumb.n_independent
        contact_force(shape, contact, fr.pad, tip, np.zeros(2), y[o : o + N_OBJECT], 0.0, out)
        if out[4] > 0.0:
            energy += 0.5 * contact[0] * out[4] ** 2
        base += 2 * r
    o = base
    _, yy, phi, vx, vy, w = y[o : o + N_OBJECT]
    energy += 0.5 * mass_kg * (vx * vx + vy * vy) + 0.5 * mass_kg * shape[4] * w * w
    energy += mass_kg * g * yy
    stick = y[o + N_OBJECT : o + N_OBJECT + 2]
    energy += 0.5 * contact[2] * float(stick @ stick)
    if support_on:
        sup, _ = plant.support_record()
        c, s = math.cos(phi), math.sin(phi)
        bx, by = support_point(shape, -s, -c)
        pen = sup[0] - (yy + s * bx + c * by)
        if pen > 0.0:
            energy += 0.5 * sup[1] * pen * pen
    return float(energy)
