"""The pad contact's geometry and its probe: touch angle, penetration, ``efc_diagA``, frame.

The plant's own geometry gives where the fingertip touches the face and how far to turn for a
given penetration; a probe of the compiled MuJoCo model gives ``efc_diagA`` and the contact frame,
from which :func:`~bionic_reflex.backends.mujoco_model.calibrate` makes the solver references
that give the plant's stiffness (N/m) and damping (N s/m) (the model's module says why
``K = k (1 - d) A``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

import numpy as np
import scipy.optimize

from bionic_reflex._extras import require
from bionic_reflex.model.plant import GraspPlant

if TYPE_CHECKING:
    import mujoco
else:
    mujoco = require("mujoco", "mujoco")

# The pad geometry's name in the generated MJCF (the probe looks for its contact).
PAD_GEOM = "pad"


def independent_joint(plant: GraspPlant) -> int:
    """The index of the plant's independent joint (theta1)."""
    # CouplingConstraints holds its independent joints as a tuple once constructed.
    return int(cast("tuple[int, ...]", plant.constraints.independent)[0])


def _penetration(plant: GraspPlant, theta: float) -> float:
    """Plant penetration ``(tip - point) . normal`` (m) at ``theta1`` (rad)."""
    assert plant.face is not None
    return plant.face.penetration_m(plant.reduced.fingertip_position([theta]))


def touch_angle(plant: GraspPlant, object_angle_rad: float | None = None) -> float:
    """``theta1`` (rad) at which the fingertip touches the plant's face.

    Parameters
    ----------
    plant : GraspPlant
        Must have a face.
    object_angle_rad : float, optional
        The expected touch angle (rad); checked (the fingertip must lie on the face within
        1 um there). Default: the root of the penetration closest to ``face.point_m``.

    Returns
    -------
    float
        The touch angle (rad).
    """
    if plant.face is None:
        raise ValueError("touch_angle needs a plant with a contact face")
    point = np.asarray(plant.face.point_m)
    red = plant.reduced
    if object_angle_rad is not None:
        theta = float(object_angle_rad)
        gap = _penetration(plant, theta)
        if not math.isfinite(theta) or abs(gap) > 1e-6:
            raise ValueError(
                f"object_angle_rad = {object_angle_rad!r}: the fingertip is {gap:.3g} m from the "
                "plant's face there, not on it"
            )
        return theta
    grid = np.linspace(-np.pi, np.pi, 1441)
    pen = np.array([_penetration(plant, th) for th in grid])
    roots = [
        scipy.optimize.brentq(lambda th: _penetration(plant, th), a, b, xtol=1e-15)
        for a, b, pa, pb in zip(grid[:-1], grid[1:], pen[:-1], pen[1:], strict=True)
        if pa == 0.0 or pa * pb < 0.0
    ]
    if not roots:
        raise ValueError("the fingertip never reaches the plant's face for theta1 in [-pi, pi]")
    return float(min(roots, key=lambda th: np.linalg.norm(red.fingertip_position([th]) - point)))


def angle_for_penetration(plant: GraspPlant, touch_rad: float, penetration_m: float) -> float:
    """``theta1`` (rad) beyond ``touch_rad`` at which the plant's penetration is ``penetration_m``.

    Parameters
    ----------
    plant : GraspPlant
    touch_rad : float
        Touch angle (rad), from :func:`touch_angle`.
    penetration_m : float
        Target penetration (m), >= 0.
    """
    if penetration_m <= 0.0:
        return float(touch_rad)
    assert plant.face is not None
    lever = float(plant.reduced.contact_gain([touch_rad], plant.face.normal)[0])
    if abs(lever) < 1e-9:
        raise ValueError(f"the fingertip moves tangentially to the face at theta1 = {touch_rad}")
    step = math.copysign(2.0 * penetration_m / abs(lever) + 1e-9, lever)
    far = touch_rad + step
    for _ in range(60):
        if _penetration(plant, far) >= penetration_m:
            break
        far += step
    else:
        raise ValueError(f"penetration {penetration_m} m is not reached beyond {touch_rad} rad")
    return float(
        scipy.optimize.brentq(
            lambda th: _penetration(plant, th) - penetration_m, touch_rad, far, xtol=1e-15
        )
    )


@dataclass(frozen=True)
class ContactCalibration:
    """The pad contact's solver parameters for a target stiffness and damping.

    Attributes
    ----------
    diag_a : float
        ``A = efc_diagA`` of the contact's normal row (1/kg).
    solref : tuple of float
        ``(-k (1 - d) A, -c (1 - d) A)`` for the normal direction.
    solreffriction : tuple of float
        ``(-1, -b_f (1 - d) A)`` for the friction directions.
    friction : tuple of float
        Friction coefficients along the contact frame's two tangents: ``mu`` along Z (the slip
        direction), ``in_plane_friction`` along the face in the finger plane.
    """

    diag_a: float
    solref: tuple[float, float]
    solreffriction: tuple[float, float]
    friction: tuple[float, float]


def probe_contact(
    model: mujoco.MjModel, plant: GraspPlant, touch_rad: float
) -> tuple[float, np.ndarray]:
    """``efc_diagA`` (1/kg) of the pad contact's normal row and the contact frame (3, 3).

    The approximate diagonal MuJoCo uses depends only on ``body_invweight0``, not on the state or
    on ``solref``; the probe places the fingertip 0.1 mm into the object and reads it, with the
    contact frame (rows: normal, first and second tangent), which is constant for a fixed face.
    """
    data = mujoco.MjData(model)
    theta = angle_for_penetration(plant, touch_rad, 1e-4)
    nq_finger = plant.finger.n_links
    data.qpos[:nq_finger] = plant.constraints.basis[:, 0] * theta + plant.constraints.particular
    mujoco.mj_forward(model, data)
    pad = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, PAD_GEOM)
    for i in range(data.ncon):
        c = data.contact[i]
        if pad in (c.geom1, c.geom2):
            return float(data.efc_diagA[c.efc_address]), c.frame.reshape(3, 3).copy()
    raise RuntimeError("the calibration probe found no pad-object contact")


def slip_tangent_index(frame: np.ndarray) -> int:
    """Index (0 or 1) of the contact-frame tangent along Z, the slip direction.

    Raises
    ------
    RuntimeError
        If neither tangent is along Z (the face normal must lie in the finger plane).
    """
    for j in (0, 1):
        if abs(abs(frame[1 + j, 2]) - 1.0) < 1e-9:
            return j
    raise RuntimeError(f"no contact tangent is along Z: frame {frame.tolist()}")
