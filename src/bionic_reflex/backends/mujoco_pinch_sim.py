"""The pinch's closed loop on MuJoCo: the built-in loop's controllers on the generated MJCF.

Every control period ``T`` the same compiled steps as the built-in pinch loop
(:mod:`bionic_reflex.control.grasp`: each finger's reflex, the grasp layer, each finger's force
loop) read MuJoCo's state: each finger's actuated joint angle and rate, each pad contact's normal
force (``mj_contactForce``) and the object's slip along it (the object's velocity at the contact
point relative to the pad's centre, along the in-plane tangent, positive downwards), then
``integration_substeps`` MuJoCo steps of ``T / integration_substeps`` follow with the torques
held. The load steps set the object's mass (and inertia ``m k^2``); at the lift the support is
moved away. MuJoCo's contacts are its own soft constraints (``solref`` below), not the built-in
model's springs: the two backends agree on what the controllers achieve (held or dropped, slip,
squeeze), not sample by sample.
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
# The friction rows' time constant (s): two MuJoCo steps at the default 1e-4 s (the least
# MuJoCo keeps stable; at a longer step it raises it to two steps).
FRICTION_TIMECONST_S = 2e-4
# The couplings' time constant (s) and impedance: fixed, not tied to the step (tied to two steps,
# the lift's outcome flipped between held and dropped from one step to the next).
COUPLING_TIMECONST_S = 2e-4
COUPLING_D = 0.99
# A contact slides (its slip is reported, as the built-in model's sliding state) when the object
# moves along it faster than this (m/s): MuJoCo's sticking contact creeps far slower, and its
# friction force can sit at the cone while sticking, so the force ratio cannot tell.
SLIDING_SPEED_M_S = 1e-4


class _Contact:
    """One pad's contact with the object, read from MuJoCo's contact list."""

    def __init__(self, model: mujoco.MjModel, name: str, pad_radius_m: float) -> None:
        self.pad = model.geom(f"{name}_pad_core").id
        self.obj = model.geom(f"object_hull_{name}").id
        self.radius = pad_radius_m
        self._wrench = np.zeros(6)
        self._vel = np.zeros(6)

    def read(
        self, model: mujoco.MjModel, data: mujoco.MjData, obj_xy: np.ndarray, w: float,
        v_obj: np.ndarray, mu: float,
    ) -> tuple[float, float, float, bool, float]:  # fmt: skip
        """``(f_n, F_t, slip downwards, sliding, load upwards)`` of this pad's contact.

        In N, N, m/s, -, N: the load is the friction force on the object, upwards.
        """
        f_n = f_t = v_down = load = 0.0
        for i in range(data.ncon):
            c = data.contact[i]
            if {c.geom1, c.geom2} != {self.pad, self.obj}:
                continue
            mujoco.mj_contactForce(model, data, i, self._wrench)
            frame = c.frame.reshape(3, 3)
            sign = 1.0 if c.geom1 == self.pad else -1.0  # normal from the pad to the object
            n = -sign * frame[0, :2]  # outward from the object, towards the pad
            norm = math.hypot(n[0], n[1])
            if norm == 0.0:
                continue
            n = n / norm
            t = np.array([-n[1], n[0]])
            force_on_obj = sign * (frame.T @ self._wrench[:3])[:2]
            mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_GEOM, self.pad, self._vel, 0)
            r = c.pos[:2] - self.radius * n - obj_xy  # the object's surface point
            v_point = v_obj + w * np.array([-r[1], r[0]])
            v_t = float(t @ (self._vel[3:5] - v_point))
            f_n += float(self._wrench[0])
            f_t = float(force_on_obj @ t)
            v_down = v_t * float(n[0])
            load = f_t * float(n[0])
        sliding = f_n > 0.0 and abs(v_down) > SLIDING_SPEED_M_S
        return f_n, f_t, (v_down if sliding else 0.0), sliding, load


def simulate_pinch_mujoco(
    plant: PinchPlant,
    controller: PinchController,
    options: PinchOptions,
    sensors: tuple[SensorModel, SensorModel] | None = None,
    timestep_s: float = TIMESTEP_S,
) -> PinchResult:
    """Run the pinch closed loop on MuJoCo; same columns as the built-in run.

    The MuJoCo step is ``timestep_s`` (s), rounded to a whole fraction of the control period
    (``options.integration_substeps`` is the built-in RK4's and is not used); raises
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
    model = mujoco.MjModel.from_xml_string(pinch_mjcf(plant, timestep_s=dt))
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
        controller.finger_control(0, base_gravity(plant.finger, g)),
        controller.finger_control(1, base_gravity(plant.thumb, g)),
    ]
    grasp = controller.balance.packed()
    gravity_on = grasp[1] > 0.5
    balance = np.zeros(1)
    models = sensors or (SensorModel(), SensorModel())
    sens = [_sensor_record(m, period, n_periods) for m in models]
    sensing = any(bool(np.any(s.params[:, 5] > 0.5)) for s in sens)
    joints, motors = [], []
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
    contacts = [
        _Contact(model, "finger", plant.finger.pad_radius_m),
        _Contact(model, "thumb", plant.thumb.pad_radius_m),
    ]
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
        v_obj = np.array([data.qvel[oxv], data.qvel[oyv]])
        w = float(data.qvel[ophv])
        read = [c.read(model, data, obj_xy, w, v_obj, mu) for c in contacts]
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
            slip_dist[i] += period * read[i][2]
        mujoco.mj_step(model, data, nstep=substeps)
        if data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
            raise SimulationError(f"MuJoCo reported the pinch unstable at t = {t:.6g} s")
    columns = {name: out[i] for i, name in enumerate(PINCH_ROWS)}
    info: dict[str, float | int | str] = {
        "backend": "mujoco",
        "control_period_s": period,
        "integration_step_s": dt,
        "duration_s": options.duration_s,
        "contact_solref": " ".join(f"{v:g}" for v in CONTACT_SOLREF),
    }
    return PinchResult(columns, info)
