"""The test oracle of ``simulator/raw_bundle_encoder.py``: the raw bundles packed with ``struct``
and framed by ``contracts.mavlink_frame.encode_frame`` frame by frame (what the compiled
``simulator/raw_bundle_kernel.py`` must reproduce byte for byte)."""
from __future__ import annotations

import numpy as np

from contracts.battery_state import MSG_BATTERY_STATUS
from contracts.fleet_state import FleetState
from contracts.geodesy import GeoHome
from contracts.hil_state import MSG_HIL_STATE_QUATERNION, hil_state_payloads
from contracts.lockstep_codec import MSG_DEBUG_FLOAT_ARRAY, SIM_COMPID, bus_relay_payload
from contracts.mavlink_frame import encode_frame
from contracts.raw_sensors import GpsFix, ImuSample
from contracts.sensor_codec import MSG_HIL_GPS, MSG_HIL_SENSOR, hil_gps_payload, hil_sensor_payloads


class ReferenceRawBundleEncoder:
    """Every vehicle's raw bundle of one exchange (module docstring); ``seqs`` (N,) are the
    vehicles' next frame sequence numbers (the server sets them after the announcement)."""

    def __init__(self, n_vehicles: int, home: GeoHome, first_sysid: int = 1) -> None:
        self.seqs = np.zeros(n_vehicles, dtype=np.int64)
        self.home = home
        self.first_sysid = first_sysid
        self._payloads: list[list[tuple[int, bytes]]] = [[] for _ in range(n_vehicles)]

    def encode(self, truth: FleetState, imu: ImuSample, fixes: list[GpsFix], specific_force_frd_mps2: np.ndarray,
               relay: list[int] | None = None, battery: np.ndarray | None = None) -> list[bytes]:
        """Each vehicle's bundle: ``truth`` the plant's true state at t_k, ``imu`` and ``fixes``
        the sensor models' sample of it and the fixes delivered now, ``specific_force_frd_mps2``
        (N, 3) the true specific force (HIL_STATE_QUATERNION's accelerations); ``relay``: the
        fleet's bus sequence numbers (None: no bus in use); ``battery``: (N, 54) BATTERY_STATUS
        payloads (None: no frame at this exchange)."""
        states = hil_state_payloads(truth, specific_force_frd_mps2, self.home)
        gps = {fix.vehicle: hil_gps_payload(fix) for fix in fixes}
        sensors = hil_sensor_payloads(imu)
        relay_payload = None if relay is None else bus_relay_payload(truth.time_us, relay)
        out = []
        for i in range(len(self.seqs)):
            parts = [(MSG_HIL_STATE_QUATERNION, states[i])]
            if i in gps:
                parts.append((MSG_HIL_GPS, gps[i]))
            if relay_payload is not None:
                parts.append((MSG_DEBUG_FLOAT_ARRAY, relay_payload))
            if battery is not None:
                parts.append((MSG_BATTERY_STATUS, battery[i].tobytes()))
            parts.append((MSG_HIL_SENSOR, sensors[i]))
            self._payloads[i] = parts
            out.append(self.resend(i))
        return out

    def resend(self, i: int) -> bytes:
        """Vehicle i's bundle of the last ``encode`` again, under its next sequence numbers."""
        seq = int(self.seqs[i])
        sysid = self.first_sysid + i
        parts = self._payloads[i]
        self.seqs[i] = (seq + len(parts)) & 0xFF
        return b"".join(encode_frame(m, p, seq + k, sysid, SIM_COMPID) for k, (m, p) in enumerate(parts))
