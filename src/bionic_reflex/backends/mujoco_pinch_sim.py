"""The pinch's closed loop on MuJoCo: the built-in loop's controllers on the generated MJCF.

Every control period ``T`` the same compiled steps as the built-in pinch loop
(:mod:`bionic_reflex.control.grasp`: each finger's reflex, the grasp layer, each finger's force
loop) read MuJoCo's state: each finger's actuated joint angle and rate, each pad contact's normal
force (``mj_contactForce``), its tangential force and the object's slip along it (positive
downwards), then MuJoCo steps of ``timestep_s`` follow over the period with the torques held.
The load steps set the object's mass (and inertia ``m k^2``); at the lift the support is moved
away. The normal contacts are MuJoCo's own soft constraints (``solref`` below), not the built-in
model's springs. The pads' friction is not MuJoCo's: their contacts are frictionless and the loop
applies the built-in model's friction law on them (a stick spring clipped at the Coulomb cone,
:class:`_Contact`), every :data:`FRICTION_UPDATE_STEPS` MuJoCo steps, from MuJoCo's normal force
and velocities. MuJoCo's own friction sticks without compliance (so the lift never made the pads
slip, and the reflexes started the first load step unprimed) and, sliding, pressed the pad
harder in proportion to the sliding speed (11 N per m/s at its time constant of 2e-4 s), which
opened the fingers and lost the object (the pinch guide). The support's friction is MuJoCo's.
The fingers' joint friction and motor lag are MuJoCo's own, as on the single finger
(:mod:`.mujoco_pinch`: friction loss and damping on the hinges, a first-order actuator).
The two backends agree on what the controllers achieve (held or dropped, slip, squeeze), not
sample by sample.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from bionic_reflex._extras import require
from bionic_reflex.backends.mujoco_pinch import pinch_mjcf
from bionic_reflex.conditions.sensors import SensorModel
from bionic_reflex.control.grasp import (
    PinchController,
    finger_step,
    grasp_demands,
    reflex_demand,
    sideways_offset_m,
)
from bionic_reflex.model.pinch_plant import PinchPlant
from bionic_reflex.model.schedule import schedule_value
from bionic_reflex.sim.pinch_kernel import PINCH_ROWS, _measure
from bionic_reflex.sim.pinch_simulate import (
    PinchOptions,
    PinchResult,
    _sensor_record,
    base_gravity,
)
from bionic_reflex.sim.simulate import MAX_RECORDED_SAMPLES, SimulationError

if TYPE_CHECKING:
    import mujoco
else:
    mujoco = require("mujoco", "mujoco")

# MuJoCo's step (s). With each pad touching the object at its centre (backends/mujoco_pinch.py)
# the pinch-lift's metrics converge with the step, to 0.1 % over 1e-4 to 6.25e-6 s (the pinch
# guide). The controllers run every control period.
TIMESTEP_S = 2.5e-5
# The pad and support contacts' solver reference (time constant s, damping ratio) and impedance.
# Calibrated to the plant's stiffness (``solref = (-k A / d^2, -c A / d^2)`` from each contact's
# ``efc_diagA``) the force loop chatters against MuJoCo's contact: the force reading drops to 0
# for a period every 10 to 20 ms and the loop restarts; with MuJoCo's default soft contact it
# settles on the built-in model's force.
CONTACT_SOLREF = (0.02, 1.0)
CONTACT_SOLIMP = (0.99, 0.99, 0.001, 0.5, 2.0)
# The friction rows' time constant (s) of MuJoCo's own friction (the support's here; the pads'
# in the exported model): two MuJoCo steps at the default 1e-4 s (the least MuJoCo keeps stable;
# at a longer step it raises it to two steps).
FRICTION_TIMECONST_S = 2e-4
# The couplings' time constant (s) and impedance: fixed, not tied to the step (tied to two steps,
# the lift's outcome flipped between held and dropped from one step to the next).
COUPLING_TIMECONST_S = 2e-4
COUPLING_D = 0.99
# MuJoCo steps between two updates of the pads' friction forces (held in between): 1e-4 s at
# the default step, against the stick spring's mode on the pad (about 1200 rad/s).
FRICTION_UPDATE_STEPS = 4


class _Contact:
    """One pad's frictionless MuJoCo contact and the built-in model's friction law on it.

    MuJoCo gives the normal force, the contact's normal and the bodies' velocities; the
    tangential force is the plant's: a stick spring ``F_t = k_t s + c_t v_t`` (``s_d = v_t``
    while sticking) clipped at ``mu f_n``, where the contact slides
    (:func:`bionic_reflex.model.pinch_scalar.contact_terms`), applied at the pad's centre and,
    opposite, at the object's surface point.
    """

    def __init__(
        self, model: mujoco.MjModel, name: str, pad_radius_m: float, law: tuple[float, ...]
    ) -> None:
        self.pad = model.geom(f"{name}_pad_core").id
        self.obj = model.geom(f"object_hull_{name}").id
        self.pad_body = int(model.geom_bodyid[self.pad])
        self.radius = pad_radius_m
        self.k_t, self.c_t, self.mu = law
        self.stick = 0.0
        self.out = (0.0, 0.0, 0.0, False, 0.0)  # f_n, F_t, slip down, sliding, load up
        self._wrench = np.zeros(6)
        self._vel = np.zeros(6)
        self._force = np.zeros(3)
        self._point = np.zeros(3)
        self._zero = np.zeros(3)
        self._pad_point = np.zeros(3)

    def update(
        self, model: mujoco.MjModel, data: mujoco.MjData, obj_xy: np.ndarray, w: float,
        v_obj: np.ndarray, h: float, qfrc: np.ndarray, body: int,
    ) -> None:  # fmt: skip
        """Add the friction on MuJoCo's state to ``qfrc``; advance the stick state by ``h`` s."""
        f_n = dist = 0.0
        n = t = None
        for i in range(data.ncon):
            c = data.contact[i]
            if {c.geom1, c.geom2} != {self.pad, self.obj}:
                continue
            mujoco.mj_contactForce(model, data, i, self._wrench)
            frame = c.frame.reshape(3, 3)
            sign = 1.0 if c.geom1 == self.pad else -1.0  # normal from the pad to the object
            nn = -sign * frame[0, :2]  # outward from the object, towards the pad
            norm = math.hypot(nn[0], nn[1])
            if norm == 0.0:
                continue
            n = nn / norm
            t = np.array([-n[1], n[0]])
            f_n = float(self._wrench[0])
            dist = float(c.dist)
        if n is None or t is None or f_n <= 0.0:
            self.out = (0.0, 0.0, 0.0, False, 0.0)
            self.stick = 0.0  # projected onto a cone of 0
            return
        pad = data.geom_xpos[self.pad]
        surface = pad[:2] - (dist + self.radius) * n  # the object's point under the pad
        mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, self.pad, self._vel, 0)
        r = surface - obj_xy
        v_point = v_obj + w * np.array([-r[1], r[0]])
        v_t = float(t @ (self._vel[3:5] - v_point))
        cap = self.mu * f_n
        f_t = self.k_t * self.stick + self.c_t * v_t
        sliding = abs(f_t) > cap
        if sliding:
            f_t = math.copysign(cap, f_t)
        else:
            self.stick += h * v_t
        limit = cap / self.k_t
        self.stick = min(max(self.stick, -limit), limit)
        # The pad gets -F_t t at its centre, the object +F_t t at the surface point.
        self._force[:2] = -f_t * t
        self._pad_point[:2] = pad[:2]
        self._pad_point[2] = pad[2]
        mujoco.mj_applyFT(model, data, self._force, self._zero, self._pad_point,
                          self.pad_body, qfrc)  # fmt: skip
        self._force[:2] = f_t * t
        self._point[:2] = surface
        self._point[2] = pad[2]
        mujoco.mj_applyFT(model, data, self._force, self._zero, self._point, body, qfrc)
        slip = v_t * float(n[0]) if sliding else 0.0
        self.out = (f_n, f_t, slip, sliding, f_t * float(n[0]))


def simulate_pinch_mujoco(
    plant: PinchPlant,
    controller: PinchController,
    options: PinchOptions,
    sensors: tuple[SensorModel, SensorModel] | None = None,
    timestep_s: float = TIMESTEP_S,
) -> PinchResult:
    """Run the pinch closed loop on MuJoCo; same columns as the built-in run.

    The MuJoCo step is ``timestep_s`` (s), rounded to a whole fraction of the control period
    (``options.integration_substeps`` is the built-in RK4's and is not used); the pads'
    friction forces are updated every :data:`FRICTION_UPDATE_STEPS` steps (or the largest
    divisor of the period's steps below it); raises
    :class:`SimulationError` if the state becomes non-finite or MuJoCo reports instability.
    """
    period = controller.control_period_s
    substeps = max(1, round(period / timestep_s))
    dt = period / substeps
    if dt > 5e-4:
        raise ValueError(f"timestep_s: the MuJoCo step {dt:.3g} s exceeds 5e-4 s")
    n_periods = round(options.duration_s / period)
    record_every = max(1, round(options.record_period_s / period))
    n_records = (n_periods + record_every - 1) // record_every
    if n_records > MAX_RECORDED_SAMPLES:
        raise ValueError("record_period_s: the run would record too many samples")
    model = mujoco.MjModel.from_xml_string(pinch_mjcf(plant, timestep_s=dt, pad_friction=False))
    data = mujoco.MjData(model)
    model.pair_solref[:] = CONTACT_SOLREF
    model.pair_solimp[:] = CONTACT_SOLIMP
    # MuJoCo's friction resists the sliding rate only (no stick spring): the stiffer its
    # reference, the slower a sticking contact creeps under a tangential load.
    model.pair_solreffriction[:] = (FRICTION_TIMECONST_S, 1.0)
    # The couplings as stiff as the step allows (MuJoCo's default 0.02 s lets the distal joints
    # lag the first one under the pad's force).
    model.eq_solref[:] = (COUPLING_TIMECONST_S, 1.0)
    model.eq_solimp[:] = (COUPLING_D, COUPLING_D, 0.001, 0.5, 2.0)
    g = plant.gravity_m_s2
    ctrl = [
        controller.finger_control(0, base_gravity(plant.finger, g), plant.finger.torque_limit_n_m),
        controller.finger_control(1, base_gravity(plant.thumb, g), plant.thumb.torque_limit_n_m),
    ]
    grasp = controller.balance.packed()
    gravity_on = grasp[1] > 0.5
    balance = np.zeros(1)
    models = sensors or (SensorModel(), SensorModel())
    sens = [_sensor_record(m, period, n_periods) for m in models]
    sensing = any(bool(np.any(s.params[:, 5] > 0.5)) for s in sens)
    joints, motors = [], []
    lagging: list[bool] = []
    for name, pf, theta0 in (
        ("finger", plant.finger, options.finger_angle_rad),
        ("thumb", plant.thumb, options.thumb_angle_rad),
    ):
        cc = pf.coupling
        lead = cc.independent[0] if cc.independent else 0
        q = cc.basis[:, 0] * theta0 + cc.particular
        for j, value in enumerate(q):
            data.qpos[model.joint(f"{name}_j{j + 1}").qposadr[0]] = value
        jnt = model.joint(f"{name}_j{lead + 1}")
        joints.append((int(jnt.qposadr[0]), int(jnt.dofadr[0])))
        motors.append(model.actuator(f"{name}_motor").id)
        lagging.append(not math.isinf(pf.motor_bandwidth_hz))
    ox, oy, ophi = (model.joint(f"object_{a}") for a in ("x", "y", "phi"))
    oxq, oyq, ophq = int(ox.qposadr[0]), int(oy.qposadr[0]), int(ophi.qposadr[0])
    oxv, oyv, ophv = int(ox.dofadr[0]), int(oy.dofadr[0]), int(ophi.dofadr[0])
    data.qpos[ophq] = plant.grasped.angle_rad
    body = model.body("object").id
    unit_inertia = plant.grasped.shape.unit_inertia_m2()
    mass_t, mass_v = plant.grasped.mass_kg.arrays()
    mass_now = float(mass_v[0])
    lift = plant.support.lift_time_s if plant.support is not None else 0.0
    support = model.geom("support").id if plant.support is not None else -1
    mu = plant.contact.friction_coefficient
    law = (plant.contact.tangential_stiffness_n_per_m,
           plant.contact.tangential_damping_n_s_per_m, mu)  # fmt: skip
    contacts = [
        _Contact(model, "finger", plant.finger.pad_radius_m, law),
        _Contact(model, "thumb", plant.thumb.pad_radius_m, law),
    ]
    chunk = max(1, min(FRICTION_UPDATE_STEPS, substeps))
    while substeps % chunk:
        chunk -= 1
    h = chunk * dt
    x0, y0 = plant.grasped.x_m, plant.grasped.y_m
    out = np.full((len(PINCH_ROWS), n_records), np.nan)
    slip_dist = [0.0, 0.0]
    col = 0
    lifted = False
    mujoco.mj_forward(model, data)
    for k in range(n_periods):
        t = k * period
        mass = schedule_value(mass_t, mass_v, t)
        if mass != mass_now:
            model.body_mass[body] = mass
            model.body_inertia[body] = mass * unit_inertia
            mass_now = mass
            mujoco.mj_forward(model, data)
        if support >= 0 and not lifted and t >= lift:
            model.geom_pos[support, 1] -= 1.0  # the support drops away
            lifted = True
            mujoco.mj_forward(model, data)
        obj_xy = np.array([x0 + data.qpos[oxq], y0 + data.qpos[oyq]])
        w = float(data.qvel[ophv])
        read = [c.out for c in contacts]
        th = [float(data.qpos[q]) for q, _ in joints]
        dth = [float(data.qvel[v]) for _, v in joints]
        measured = [(th[i], dth[i], read[i][0], read[i][2], read[i][4]) for i in range(2)]
        if sensing:
            measured = [_measure(sens[i], k, *measured[i]) for i in range(2)]
        dem = [reflex_demand(ctrl[i], measured[i][3], measured[i][2], measured[i][4])
               for i in range(2)]  # fmt: skip
        off = sideways_offset_m(ctrl[0], measured[0][0], ctrl[1], measured[1][0])
        fd = grasp_demands(grasp, balance, t, period, dem[0], dem[1], measured[0][2],
                           measured[1][2], off)  # fmt: skip
        tau = [finger_step(ctrl[i], gravity_on, t, *measured[i][:3], fd[i]) for i in range(2)]
        if k % record_every == 0:
            row = (
                t, th[0], th[1], read[0][0], read[1][0], read[0][1], read[1][1], read[0][2],
                read[1][2], slip_dist[0], slip_dist[1], float(read[0][3]), float(read[1][3]),
                obj_xy[0], obj_xy[1], data.qpos[ophq], w, fd[0], fd[1], tau[0], tau[1],
                -1.0 / ctrl[0].rstate[0], -1.0 / ctrl[1].rstate[0], mass,
                0.0 if lifted else 1.0,
            )  # fmt: skip
            out[:, col] = row
            col += 1
        if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
            raise SimulationError(f"the MuJoCo pinch diverged at t = {t:.6g} s (non-finite state)")
        for i in range(2):
            data.ctrl[motors[i]] = tau[i]
            if lagging[i] and k == 0:
                # The motor starts at rest at the first command.
                data.act[model.actuator_actadr[motors[i]]] = tau[i]
            slip_dist[i] += period * read[i][2]
        for _ in range(substeps // chunk):
            xy = np.array([x0 + data.qpos[oxq], y0 + data.qpos[oyq]])
            vo = np.array([data.qvel[oxv], data.qvel[oyv]])
            data.qfrc_applied[:] = 0.0
            for c in contacts:
                c.update(model, data, xy, float(data.qvel[ophv]), vo, h, data.qfrc_applied, body)
            mujoco.mj_step(model, data, nstep=chunk)
        if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise SimulationError(f"MuJoCo reported the pinch unstable at t = {t:.6g} s")
    columns = {name: out[i] for i, name in enumerate(PINCH_ROWS)}
    info: dict[str, float | int | str] = {
        "backend": "mujoco",
        "control_period_s": period,
        "integration_step_s": dt,
        "duration_s": options.duration_s,
        "contact_solref": " ".join(f"{v:g}" for v in CONTACT_SOLREF),
        "pad_friction": "built-in stick spring",
        "friction_update_step_s": h,
    }
    return PinchResult(columns, info)
