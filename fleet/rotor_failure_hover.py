"""An in-process hover with a rotor failure injected: one vehicle of a scenario's rigid fleet
holds a point in the air under the scenario's wind and sensor noise, the plant fails a rotor at
a given time, and the rotor-loss detector (autopilot/control/rotor_loss_detector.py) watches the
commands and the measured body rates. The controller is the vehicles' own (the compiled
cascade of the scenario's preset) and flies on with the mixer: nothing reallocates yet.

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
from autopilot.vehicle_setup import build_vehicle
from contracts.airframe import load_airframe
from contracts.mission import MissionSample
from contracts.mission_file import load_mission
from contracts.scenario import Scenario, Spawn
from simulator.plant_factory import make_fleet_plant

HOVER_ALTITUDE_M = 10.0
HOVER_MARGIN_M = 2.0        # the envelope about the hover point on every axis (k_a = k_b)


class HoverFailureResult(NamedTuple):
    """failure_s: when the rotor failed (None: healthy); detected_rotor/kind: the detector's
    latch (None: nothing); detected_s: when it latched [s of sim time]; max_residual_radps2:
    the largest filtered residual norm before the failure (or over a healthy run);
    max_tilt_rad: the largest roll/pitch magnitude over the run; crashed_s: when the vehicle
    touched the ground (None: it did not)."""

    failure_s: float | None
    detected_rotor: int | None
    detected_kind: str | None
    detected_s: float | None
    max_residual_radps2: float
    max_tilt_rad: float
    crashed_s: float | None


def fly_hover(scenario: Scenario, duration_s: float, failure: tuple[float, int, str] | None = None,
              seed: int | None = None, stop_at_detection: bool = True, **detector_settings: float
              ) -> HoverFailureResult:
    """Hover vehicle 0 of ``scenario`` (a rigid cascade fleet) at ``HOVER_ALTITUDE_M`` for
    ``duration_s`` [s]; ``failure`` = (time [s], rotor (0-based), "off"/"stuck") fails that rotor
    in the plant. ``seed`` replaces the scenario's (wind gusts and noise draws)."""
    fleet = scenario.fleet
    if fleet.plant.kind != "rigid" or scenario.mode != "cascade":
        raise ValueError("rotor-failure hover: needs a rigid plant flown in cascade mode")
    mission = load_mission(scenario.mission_path)
    cfg = build_vehicle(scenario, mission, 0)
    off = np.array(cfg.offset_m)
    hover_w = np.array([0.0, 0.0, HOVER_ALTITUDE_M])
    spawn = Spawn(tuple(hover_w + off), (0.0, 0.0, 0.0))
    one = dataclasses.replace(fleet, spawns=(spawn,), batteries=(),
                              seed=fleet.seed if seed is None else seed)
    plant, wind, noise = make_fleet_plant(one, np.random.default_rng(one.seed))   # no battery: not drawn
    af = load_airframe(fleet.plant.airframe)
    hover_speed = af.hover_rotor_speed_radps()
    plant.set_state(0, rotor_speeds_radps=np.full(6, hover_speed))
    ctrl = CompiledController(cfg)
    k_steps = one.exchange_steps
    dt_x = one.exchange_dt_s
    detector = RotorLossDetector(load_airframe(scenario.controller.airframe), dt_x, **detector_settings)
    detector.reset(hover_speed)
    margins = ((HOVER_MARGIN_M, HOVER_MARGIN_M, 0.0, 0.0),) * 3
    n_ex = int(round(duration_s / dt_x))
    failed_at = None
    detected_at = None
    crashed_at = None
    max_res = 0.0
    max_tilt = 0.0
    f32 = np.float32
    for x in range(n_ex):
        t = x * dt_x
        if failure is not None and failed_at is None and t >= failure[0]:
            plant.set_rotor_failure(0, failure[1], failure[2])
            failed_at = t
        true = plant.true_state()
        if true.on_ground[0] and t > 0.0:
            crashed_at = t
            break
        max_tilt = max(max_tilt, float(np.abs(true.euler_rad[0, :2]).max()))
        noisy = noise.apply(true)
        row = np.concatenate([noisy.pos_w_m[0], noisy.vel_w_mps[0], noisy.euler_rad[0],
                              noisy.omega_b_rps[0]]).astype(f32).tolist()
        meas = Measurement(tuple(row[0:3]), tuple(row[3:6]), tuple(row[6:9]), tuple(row[9:12]))
        ref = MissionSample(t, tuple(hover_w), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0, margins)
        out = ctrl.step(meas, ref, [])
        act = np.array([out.actuators], dtype=f32).astype(np.float64)
        if detector.step(row[9:12], act[0]) is not None and detected_at is None:
            detected_at = t
            if stop_at_detection:
                break
        if failed_at is None:
            res = detector.state[S_RES:S_RES + 3]
            max_res = max(max_res, math.sqrt(res[0] * res[0] + res[1] * res[1] + res[2] * res[2]))
        for _ in range(k_steps):
            plant.step(act, wind.sample())
    return HoverFailureResult(failed_at, detector.rotor, detector.kind, detected_at, max_res, max_tilt, crashed_at)
