"""Tick bundles of the raw feed (contracts/LOCKSTEP.md "The raw feed"; frame order and decode:
``contracts/raw_bundle.py``): per vehicle HIL_STATE_QUATERNION (the truth), [HIL_GPS],
[DEBUG_FLOAT_ARRAY "BUS_SEQ"], [BATTERY_STATUS], HIL_SENSOR, framed with each vehicle's frame
sequence numbers, which it advances. The fleet's bundles are laid out in one compiled call
(``simulator/raw_bundle_kernel.py``), byte for byte what the struct packers of
``contracts/hil_state.py`` and ``contracts/sensor_codec.py`` framed by
``contracts.mavlink_frame.encode_frame`` give.

The payloads of the last exchange are kept: a free-wheel resend of tick 0 (``resend``) carries
the same payloads again under new sequence numbers; the sensors are sampled once per exchange.
"""
from __future__ import annotations

import math

import numpy as np

from contracts.battery_state import BATTERY_STATUS_LEN, MSG_BATTERY_STATUS
from contracts.fleet_state import FleetState
from contracts.geodesy import EARTH_RADIUS_M, GeoHome
from contracts.hil_state import _INT_SCALES, MSG_HIL_STATE_QUATERNION
from contracts.lockstep_codec import MSG_DEBUG_FLOAT_ARRAY, SIM_COMPID, bus_relay_payload
from contracts.mavlink_frame import CRC_EXTRA
from contracts.raw_sensors import GpsFix, ImuSample
from contracts.sensor_codec import HIL_GPS_LEN, MSG_HIL_GPS, MSG_HIL_SENSOR, hil_gps_payload
from simulator import raw_bundle_kernel as K
from simulator import sensor_kernel

#: message ids of the bundle's slots, in wire order (raw_bundle_kernel.SLOT_*)
_MSG_IDS = (MSG_HIL_STATE_QUATERNION, MSG_HIL_GPS, MSG_DEBUG_FLOAT_ARRAY, MSG_BATTERY_STATUS, MSG_HIL_SENSOR)
#: the longest bundle: every frame present at its full length
_MAX_BUNDLE = (K.HIL_STATE_LEN + HIL_GPS_LEN + len(bus_relay_payload(0, [])) + BATTERY_STATUS_LEN + K.HIL_SENSOR_LEN
               + K.N_SLOTS * 12)
_NO_RELAY = np.zeros(0, dtype=np.uint8)


class RawBundleEncoder:
    """Every vehicle's raw bundle of one exchange (module docstring); ``seqs`` (N,) are the
    vehicles' next frame sequence numbers (the server sets them after the announcement)."""

    def __init__(self, n_vehicles: int, home: GeoHome, first_sysid: int = 1) -> None:
        self.seqs = np.zeros(n_vehicles, dtype=np.int64)
        self.home = home
        self.first_sysid = first_sysid
        geo = np.zeros(sensor_kernel.N_PARAMS)
        geo[sensor_kernel.P_LAT0_DEG], geo[sensor_kernel.P_LON0_DEG] = home.lat_deg, home.lon_deg
        geo[sensor_kernel.P_ALT0_M] = home.alt_m
        geo[sensor_kernel.P_EARTH_RADIUS_M] = EARTH_RADIUS_M
        geo[sensor_kernel.P_EAST_RADIUS_M] = EARTH_RADIUS_M * math.cos(math.radians(home.lat_deg))
        geo[sensor_kernel.P_RAD_TO_DEG] = math.degrees(1.0)
        self._geo = geo
        self._int_scales = np.ascontiguousarray(_INT_SCALES, dtype=np.float64)
        self._msg_ids = np.array(_MSG_IDS, dtype=np.int64)
        self._crc_extras = np.array([CRC_EXTRA[m] for m in _MSG_IDS], dtype=np.int64)
        self._payloads = np.zeros((n_vehicles, K.N_SLOTS, K.MAX_PAYLOAD), dtype=np.uint8)
        self._plens = np.zeros((n_vehicles, K.N_SLOTS), dtype=np.int64)
        self._out = np.zeros((n_vehicles, _MAX_BUNDLE), dtype=np.uint8)
        self._lens = np.zeros(n_vehicles, dtype=np.int64)
        self._gps = np.zeros((n_vehicles, HIL_GPS_LEN), dtype=np.uint8)
        self._has_gps = np.zeros(n_vehicles, dtype=np.uint8)
        self._any_gps = False
        self._no_battery = np.zeros((0, BATTERY_STATUS_LEN), dtype=np.uint8)

    def encode(self, truth: FleetState, imu: ImuSample, fixes: list[GpsFix], specific_force_frd_mps2: np.ndarray,
               relay: list[int] | None = None, battery: np.ndarray | None = None) -> list[bytes]:
        """Each vehicle's bundle: ``truth`` the plant's true state at t_k, ``imu`` and ``fixes``
        the sensor models' sample of it and the fixes delivered now, ``specific_force_frd_mps2``
        (N, 3) the true specific force (HIL_STATE_QUATERNION's accelerations); ``relay``: the
        fleet's bus sequence numbers (None: no bus in use); ``battery``: (N, 54) BATTERY_STATUS
        payloads (None: no frame at this exchange)."""
        has_gps = self._has_gps
        if fixes or self._any_gps:
            has_gps[:] = 0
            for fix in fixes:
                self._gps[fix.vehicle] = np.frombuffer(hil_gps_payload(fix), dtype=np.uint8)
                has_gps[fix.vehicle] = 1
            self._any_gps = bool(fixes)
        relay_u8 = _NO_RELAY if relay is None else np.frombuffer(bus_relay_payload(truth.time_us, relay), np.uint8)
        battery_u8 = self._no_battery if battery is None else battery
        K.encode_raw_bundles(truth.time_us, truth.quat_wb, truth.omega_b_rps, truth.vel_w_mps, truth.pos_w_m,
                             specific_force_frd_mps2, self._geo, self._int_scales, imu.accel_frd_mps2,
                             imu.gyro_frd_rps, imu.mag_frd_gauss, imu.abs_pressure_hpa, imu.pressure_alt_m,
                             imu.temperature_degc, imu.fields_updated, self._gps, has_gps, relay_u8, battery_u8,
                             self._msg_ids, self._crc_extras, self.seqs, self.first_sysid, SIM_COMPID,
                             self._payloads, self._plens, self._out, self._lens)
        data = self._out.tobytes()
        width = self._out.shape[1]
        return [data[i * width:i * width + n] for i, n in enumerate(self._lens.tolist())]

    def resend(self, i: int) -> bytes:
        """Vehicle i's bundle of the last ``encode`` again, under its next sequence numbers."""
        row = self._out[i]
        n = K.frame_vehicle(self._payloads, self._plens, i, self._msg_ids, self._crc_extras, self.seqs,
                            self.first_sysid + i, SIM_COMPID, row)
        return row[:n].tobytes()
