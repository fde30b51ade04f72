"""The scenario's ``sensors:`` section: which feed the autopilots fly on, and the simulator's
sensor models (pure data; the models run in ``simulator/sensors.py``).

    sensors:
      feed: raw                 # state: the plant state + white noise (the ``noise:`` section);
                                # raw: HIL_SENSOR / HIL_GPS as PX4's simulator API (contracts/LOCKSTEP.md)
      gyro:  {noise_density_rps_rthz: 1.8665e-4, ...}   # any field of the dataclasses below
      accel: {...}
      mag:   {...}
      baro:  {...}
      gps:   {...}

Every sensor triad is modelled as PX4's Gazebo Classic SITL models it (rotors_gazebo_imu_plugin,
https://github.com/PX4/PX4-SITL_gazebo-classic, ``models/iris/iris.sdf``): per axis

    measured = true + bias + white noise,
    white noise of density sigma [unit/sqrt(Hz)] sampled every T s: N(0, sigma^2 / T);
    bias: a first-order Gauss-Markov process with driving density sigma_b [unit/s/sqrt(Hz)] and
          correlation time tau:  b <- phi b + N(0, sigma_b^2 tau / 2 (1 - phi^2)),  phi = exp(-T/tau),
          starting from a turn-on bias N(0, sigma_0^2) drawn once per vehicle and axis.

Defaults and their sources (the numbers of the iris model unless said otherwise):
  gyro   1.8665e-4 rad/s/sqrt(Hz), bias 3.8785e-5 rad/s^2/sqrt(Hz), tau 1000 s, turn-on 0.0087 rad/s
  accel  1.86e-3 m/s^2/sqrt(Hz),   bias 6.0e-3 m/s^3/sqrt(Hz),    tau 300 s,  turn-on 0.196 m/s^2
  mag    100 Hz, 4e-4 G/sqrt(Hz), bias 6.4e-6 G/s/sqrt(Hz), tau 600 s, turn-on 0 (gazebo_magnetometer_plugin);
         the earth field in NED at the default home (Zurich, 47.397742 N 8.545594 E; NOAA World
         Magnetic Model: declination ~ +2.9 deg, inclination ~ 63.4 deg, ~ 0.48 G total)
  baro   50 Hz, white noise 1.0 Pa on the static pressure (about 8 cm at sea level); the ISA
         troposphere (ICAO Doc 7488): p = 101325 (1 - 2.25577e-5 h)^5.25588 Pa, T = 15 - 6.5 h/1000 degC
  gps    5 Hz, delivered 120 ms after it was measured (PX4's EKF2_GPS_DELAY default is 110 ms;
         ArduPilot SITL uses 100 ms); an RTK-fixed receiver (u-blox ZED-F9P datasheet: 0.01 m +
         1 ppm horizontal CEP): white noise 0.01 m horizontal, 0.02 m vertical, 0.02 m/s velocity,
         plus a Gauss-Markov drift of 0.02 m horizontal / 0.03 m vertical with a 60 s correlation time.
Each number can be overridden per scenario; every value is checked (one line naming the key).
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Literal

from contracts.config_error import ConfigError
from contracts.config_values import check_keys, number, vec3

SensorFeed = Literal["state", "raw"]


@dataclass(frozen=True)
class TriadModel:
    """One three-axis sensor (module docstring); units are the sensor's: rad/s for the gyro,
    m/s^2 for the accelerometer, gauss for the magnetometer."""

    noise_density_rthz: float          # [unit/sqrt(Hz)]
    bias_random_walk_rthz: float       # driving density of the bias [unit/s/sqrt(Hz)]
    bias_correlation_time_s: float     # [s]
    turn_on_bias_std: float            # [unit]


@dataclass(frozen=True)
class MagModel:
    rate_hz: float = 100.0
    triad: TriadModel = TriadModel(4e-4, 6.4e-6, 600.0, 0.0)
    field_ned_gauss: tuple[float, float, float] = (0.2146, 0.0109, 0.4292)


@dataclass(frozen=True)
class BaroModel:
    rate_hz: float = 50.0
    noise_std_pa: float = 1.0


@dataclass(frozen=True)
class GpsReceiverModel:
    rate_hz: float = 5.0
    delay_s: float = 0.12
    horizontal_std_m: float = 0.01
    vertical_std_m: float = 0.02
    velocity_std_mps: float = 0.02
    horizontal_drift_std_m: float = 0.02
    vertical_drift_std_m: float = 0.03
    drift_correlation_time_s: float = 60.0
    satellites: int = 16


GYRO_DEFAULT = TriadModel(1.8665e-4, 3.8785e-5, 1000.0, 0.0087)
ACCEL_DEFAULT = TriadModel(1.86e-3, 6.0e-3, 300.0, 0.196)


@dataclass(frozen=True)
class SensorConfig:
    feed: SensorFeed = "state"
    gyro: TriadModel = GYRO_DEFAULT
    accel: TriadModel = ACCEL_DEFAULT
    mag: MagModel = field(default_factory=MagModel)
    baro: BaroModel = field(default_factory=BaroModel)
    gps: GpsReceiverModel = field(default_factory=GpsReceiverModel)

    @property
    def raw(self) -> bool:
        return self.feed == "raw"


_TRIAD_KEYS = {f.name for f in dataclasses.fields(TriadModel)}


def _numbers(where: str, d: dict, keys: set[str]) -> dict[str, float]:
    """The numbers of ``d`` among ``keys``: rates and correlation times > 0, the rest >= 0."""
    return {k: number(f"{where}.{k}", v, nonneg=True, positive=k.endswith(("_hz", "correlation_time_s")))
            for k, v in d.items() if k in keys}


def _triad(where: str, d: Any, default: TriadModel) -> TriadModel:
    return dataclasses.replace(default, **_numbers(where, check_keys(where, d, _TRIAD_KEYS), _TRIAD_KEYS))


def _mag(where: str, d: Any) -> MagModel:
    d = check_keys(where, d, _TRIAD_KEYS | {"rate_hz", "field_ned_gauss"})
    m = MagModel()
    vals: dict[str, Any] = _numbers(where, d, {"rate_hz"})
    vals["triad"] = dataclasses.replace(m.triad, **_numbers(where, d, _TRIAD_KEYS))
    if "field_ned_gauss" in d:
        vals["field_ned_gauss"] = vec3(f"{where}.field_ned_gauss", d["field_ned_gauss"])
    return dataclasses.replace(m, **vals)


def _baro(where: str, d: Any) -> BaroModel:
    keys = {f.name for f in dataclasses.fields(BaroModel)}
    return dataclasses.replace(BaroModel(), **_numbers(where, check_keys(where, d, keys), keys))


def _gps(where: str, d: Any) -> GpsReceiverModel:
    keys = {f.name for f in dataclasses.fields(GpsReceiverModel)}
    d = check_keys(where, d, keys)
    vals: dict[str, Any] = _numbers(where, d, keys - {"satellites"})
    if "satellites" in d:
        v = d["satellites"]
        if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= 255:
            raise ConfigError(f"{where}.satellites: expected a whole number 0..255, got {v!r}")
        vals["satellites"] = v
    gps = dataclasses.replace(GpsReceiverModel(), **vals)
    if gps.delay_s > 1.0:
        raise ConfigError(f"{where}.delay_s: must be within 0..1 s, got {gps.delay_s}")
    return gps


def parse_sensors(where: str, d: Any) -> SensorConfig:
    """The ``sensors:`` mapping of a scenario (absent: the state feed with the default models)."""
    if d is None:
        return SensorConfig()
    d = check_keys(where, d, {"feed", "gyro", "accel", "mag", "baro", "gps"})
    feed = d.get("feed", "state")
    if feed not in ("state", "raw"):
        raise ConfigError(f"{where}.feed: expected 'state' or 'raw', got {feed!r}")
    return SensorConfig(feed=feed,
                        gyro=_triad(f"{where}.gyro", d.get("gyro", {}), GYRO_DEFAULT),
                        accel=_triad(f"{where}.accel", d.get("accel", {}), ACCEL_DEFAULT),
                        mag=_mag(f"{where}.mag", d.get("mag", {})),
                        baro=_baro(f"{where}.baro", d.get("baro", {})),
                        gps=_gps(f"{where}.gps", d.get("gps", {})))


__all__ = ["SensorFeed", "TriadModel", "MagModel", "BaroModel", "GpsReceiverModel", "SensorConfig",
           "GYRO_DEFAULT", "ACCEL_DEFAULT", "parse_sensors"]
