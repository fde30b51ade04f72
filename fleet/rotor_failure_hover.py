"""An in-process hover with a rotor failure injected: one vehicle of a scenario's rigid fleet
holds a point in the air (or flies the mission's helix) under the scenario's wind and sensor noise, the plant fails a rotor at
a given time, and the rotor-loss detector (autopilot/control/rotor_loss_detector.py) watches the
commands and the measured body rates. The controller is the vehicles' own (the compiled
cascade of the scenario's preset), unchanged; it flies on with its mixer unless ``reallocate``
asks this loop to allocate its wrench to the remaining rotors from the detection on
(autopilot/control/failed_rotor_allocation.py).

Used by tests/flight/test_rotor_loss_detection.py and bench/rotor_loss_detection.py
(docs/rotor_failure.md §4). The exchange follows fleet/in_process.py's wire rules: the
measured state (noise model, one draw per exchange) rounded to float32, the actuators rounded
to float32, the answer held over the exchange's physics steps. The battery is not drawn (a full
pack does not change the rotor physics of the rigid plant).
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from autopilot.control.compiled_controller import CompiledController
from autopilot.control.rotor_loss_detector import S_RES, RotorLossDetector
from autopilot.control.vehicle_controller import Measurement
from autopilot.control.failed_rotor_allocation import allocate, build_failed_rotor_allocation
from autopilot.control.saturation import sat
from autopilot.vehicle_setup import airframe_mixer, build_vehicle
from contracts.airframe import load_airframe, with_spin_layout
from contracts.mission import MissionSample
from contracts.mission_file import load_mission
from contracts.scenario import Scenario, Spawn
from simulator.plant_factory import make_fleet_plant
from simulator.rigid_plant import RigidFleetPlant

HOVER_ALTITUDE_M = 10.0
HOVER_MARGIN_M = 2.0        # the envelope about the hover point on every axis (k_a = k_b)


class HoverFailureResult(NamedTuple):
    """failure_s: when the rotor failed (None: healthy); detected_rotor/kind: the detector's
    latch (None: nothing); detected_s: when it latched [s of sim time]; max_residual_radps2:
    the largest filtered residual norm before the failure (or over a healthy run);
    max_tilt_rad: the largest roll/pitch magnitude over the run; lost_s: when the vehicle
    touched the ground or its state or controller output stopped being finite (None: neither); max_error_m: the largest distance from the hover
    point over the run; final_yaw_rate_rps: the body yaw rate at the end [rad/s]."""

    failure_s: float | None
    detected_rotor: int | None
    detected_kind: str | None
    detected_s: float | None
    max_residual_radps2: float
    max_tilt_rad: float
    lost_s: float | None
    max_error_m: float
    final_yaw_rate_rps: float


def fly_hover(scenario: Scenario, duration_s: float, failure: tuple[float, int, str] | None = None,
              seed: int | None = None, stop_at_detection: bool = True, spin_layout: str | None = None,
              reallocate: bool = False, follow_helix: bool = False, **detector_settings: float
              ) -> HoverFailureResult:
    """Hover vehicle 0 of ``scenario`` (a rigid cascade fleet) at ``HOVER_ALTITUDE_M`` for
    ``duration_s`` [s]; ``failure`` = (time [s], rotor (0-based), "off"/"stuck") fails that rotor
    in the plant. ``seed`` replaces the scenario's (wind gusts and noise draws); ``spin_layout``
    (e.g. "PPNNPN") flies the airframe with those spin directions (plant and controller alike).
    ``reallocate``: from the detection on, the controller's wrench (its thrust and its saturated
    channel torques J·sat(u, u_N)) is allocated to the remaining rotors by
    autopilot/control/failed_rotor_allocation.py instead of its mixer, and when that allocation
    gives up yaw the yaw reference follows the measured yaw (the guidance gives yaw up too).
    ``follow_helix``: instead of the hover point, fly the scenario's mission from its helix start
    (mission time t = 0 at the first exchange, the mission's own envelope), as the paper's
    in-process run does; distances are then from the reference."""
    fleet = scenario.fleet
    if fleet.plant.kind != "rigid" or scenario.mode != "cascade":
        raise ValueError("rotor-failure hover: needs a rigid plant flown in cascade mode")
    if fleet.sensors.raw:   # its vehicle starts aloft and is sent its state: no estimator to align at rest
        raise ValueError("rotor-failure hover: flies the state feed (the state plus the scenario's noise), "
                         "not a raw-feed scenario (fleet/state_feed.py spells a scenario's state feed out)")
    mission = load_mission(scenario.mission_path)
    cfg = build_vehicle(scenario, mission, 0)
    off = np.array(cfg.offset_m)
    hover_w = np.array(mission.helix.position(0.0)) if follow_helix else np.array([0.0, 0.0, HOVER_ALTITUDE_M])
    spawn = Spawn(tuple(hover_w + off), (0.0, 0.0, 0.0))
    one = dataclasses.replace(fleet, spawns=(spawn,), batteries=(),
                              seed=fleet.seed if seed is None else seed)
    plant, wind, noise = make_fleet_plant(one, np.random.default_rng(one.seed))   # no battery: not drawn
    af = load_airframe(fleet.plant.airframe)
    if spin_layout is not None:
        af = with_spin_layout(af, spin_layout)
        plant = RigidFleetPlant(af, one.spawns, one.dt_s)
        cfg = dataclasses.replace(cfg, mixer=airframe_mixer(af))
    hover_speed = af.hover_rotor_speed_radps()
    plant.set_state(0, rotor_speeds_radps=np.full(6, hover_speed))
    ctrl = CompiledController(cfg)
    k_steps = one.exchange_steps
    dt_x = one.exchange_dt_s
    ctrl_af = af if spin_layout is not None else load_airframe(scenario.controller.airframe)
    detector = RotorLossDetector(ctrl_af, dt_x, **detector_settings)
    inertia = cfg.params.vehicle.inertia_kgm2
    u_n = [cfg.params.attitude[q].u_n for q in range(3)]
    alloc = None
    detector.reset(hover_speed)
    margins = ((HOVER_MARGIN_M, HOVER_MARGIN_M, 0.0, 0.0),) * 3
    n_ex = int(round(duration_s / dt_x))
    failed_at = None
    detected_at = None
    lost_at = None
    max_res = 0.0
    max_tilt = 0.0
    max_err = 0.0
    yaw_follow = 0.0
    f32 = np.float32
    for x in range(n_ex):
        t = x * dt_x
        if failure is not None and failed_at is None and t >= failure[0]:
            plant.set_rotor_failure(0, failure[1], failure[2])
            failed_at = t
        true = plant.true_state()
        if true.on_ground[0] and t > 0.0:
            lost_at = t
            break
        max_tilt = max(max_tilt, float(np.abs(true.euler_rad[0, :2]).max()))
        sample = mission.sample(t) if follow_helix else None
        point = hover_w if sample is None else np.array(sample.pos_m)
        max_err = max(max_err, float(np.linalg.norm(true.pos_w_m[0] - off - point)))
        noisy = noise.apply(true)
        with np.errstate(over="ignore"):   # a vehicle lost far away overflows float32: caught below
            row32 = np.concatenate([noisy.pos_w_m[0], noisy.vel_w_mps[0], noisy.euler_rad[0],
                                    noisy.omega_b_rps[0]]).astype(f32)
        if not np.isfinite(row32).all():
            lost_at = t
            break
        row = row32.tolist()
        meas = Measurement(tuple(row[0:3]), tuple(row[3:6]), tuple(row[6:9]), tuple(row[9:12]))
        if alloc is not None and not alloc.keeps_yaw:
            # yaw given up: the reference follows the measured yaw, unwrapped (a jump of 2π at
            # ±π would reach the reference's differentiators as a spike)
            yaw_follow += (row[8] - yaw_follow + math.pi) % (2.0 * math.pi) - math.pi
            yaw_ref = yaw_follow
        else:
            yaw_follow = row[8]
            yaw_ref = 0.0
        if sample is None:
            ref = MissionSample(t, tuple(hover_w), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), yaw_ref, margins)
        else:
            ref = sample if alloc is None or alloc.keeps_yaw else sample._replace(yaw_rad=yaw_ref)
        out = ctrl.step(meas, ref, [])
        if alloc is None:
            act = np.array([out.actuators], dtype=f32).astype(np.float64)
        else:
            u = out.held_cmd
            _, cmd, _, _, _, _ = allocate(alloc, out.thrust_n, inertia[0] * sat(u[0], u_n[0]),
                                          inertia[1] * sat(u[1], u_n[1]), inertia[2] * sat(u[2], u_n[2]))
            act = np.array([cmd], dtype=f32).astype(np.float64)
        if not np.isfinite(act).all():
            lost_at = t
            break
        if detector.step(row[9:12], act[0]) is not None and detected_at is None:
            detected_at = t
            if reallocate:
                healthy = np.ones(6, bool)
                healthy[detector.rotor] = False
                alloc = build_failed_rotor_allocation(cfg.mixer, healthy, ctrl_af.weight_n())
            elif stop_at_detection:
                break
        if failed_at is None:
            res = detector.state[S_RES:S_RES + 3]
            max_res = max(max_res, math.sqrt(res[0] * res[0] + res[1] * res[1] + res[2] * res[2]))
        for _ in range(k_steps):
            plant.step(act, wind.sample())
    return HoverFailureResult(failed_at, detector.rotor, detector.kind, detected_at, max_res, max_tilt, lost_at,
                              max_err, float(plant.true_state().omega_b_rps[0, 2]))
