"""Controller parameters: the table (``autopilot/params/params.yaml``), presets
(``autopilot/params/presets/<name>.yaml``) and the frozen dataclasses the core uses
(docs/controller.md §13): parameters are data with metadata.

Loading happens once, at start-up: ``load_params(preset, instance, overrides)`` merges
table defaults < preset ``common`` < preset ``instances[instance]`` < overrides, validates
every value (unknown names, non-numbers, out-of-bounds, non-integers for ``int`` entries,
cross-parameter rules) and raises ``ConfigError`` naming the file, the key and the reason.
A preset that lists fewer instances than the fleet needs is refused (no cycling: gains for
a vehicle the preset does not describe would be a silent guess).

The flat view (``param_table``) and ``with_param`` serve the MAVLink parameter protocol: names
are param_ids (≤ 16 chars), values are floats (sent as REAL32), and a PARAM_SET is
bounds-checked and rebuilds the dataclasses exactly as the loader does.

Derived values (docs/controller.md §5.4, §6): μ̄ = TRIG_MUBAR_K·μ/(1 − λ), m_fix = TRIG_MFIX_K·μ,
m_sw = TRIG_MSW_K·(λ·D + μ).
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping


from autopilot.control.attitude_consensus import AttitudeChannelParams
from autopilot.control.dsc import DscParams
from autopilot.mission.failsafe import FailsafeParams
from autopilot.control.position_blf import BlfAxisParams
from autopilot.control.rbf import RbfBasis
from autopilot.control.smd import SmdParams
from autopilot.control.thrust_attitude import ThrustAttitudeLimits
from autopilot.control.trigger import STRATEGIES, TriggerParams
from contracts.config_error import ConfigError
from contracts.config_values import number as _num
from contracts.config_values import read_yaml as _read_yaml
from contracts.suggest import did_you_mean

PARAMS_DIR = Path(__file__).resolve().parent.parent / "params"
TABLE_PATH = PARAMS_DIR / "params.yaml"
PRESETS_DIR = PARAMS_DIR / "presets"

_META_KEYS = {"group", "type", "default", "min", "max", "unit", "description", "values"}
CHANNELS = ("R", "P", "Y")   # roll, pitch, yaw (q = 1, 2, 3)
AXES = ("X", "Y", "Z")       # position axes (n = 1, 2, 3)
TILT_MODES = ("box", "cone")


@dataclass(frozen=True, slots=True)
class ParamMeta:
    """One row of the table: bounds are inclusive; ``is_int`` means integer-valued."""

    name: str
    group: str
    is_int: bool
    default: float
    min: float
    max: float
    unit: str
    description: str
    values: tuple[tuple[int, str], ...] = ()


@dataclass(frozen=True, slots=True)
class RateParams:
    """Loop periods as integer multiples of the physics tick [ticks]."""

    inner_divisor: int = 1
    outer_divisor: int = 1


@dataclass(frozen=True, slots=True)
class VehicleModel:
    """Nominal vehicle model known to the controller: m [kg], J diagonal [kg·m²], g [m/s²]."""

    mass_kg: float = 2.0
    inertia_kgm2: tuple[float, float, float] = (1.2416, 1.2416, 2.4832)
    gravity_mps2: float = 9.81


@dataclass(frozen=True, slots=True)
class ControllerParams:
    """Everything the per-vehicle controller needs, grouped (index 0..2 = roll/pitch/yaw or x/y/z).

    values: the flat (name, value) view in table order; source: preset file; instance: vehicle.
    """

    attitude: tuple[AttitudeChannelParams, AttitudeChannelParams, AttitudeChannelParams]
    trigger: TriggerParams       # roll and pitch (and yaw unless TRIG_LAMBDA_Y / TRIG_MU_Y are set)
    trigger_yaw: TriggerParams   # yaw
    position: tuple[BlfAxisParams, BlfAxisParams, BlfAxisParams]
    limits: ThrustAttitudeLimits
    rates: RateParams
    vehicle: VehicleModel
    rbf: RbfBasis
    disturbance_mps2: float  # POS_DIST_ACC: what an envelope must absorb (envelope_feasibility.py)
    failsafe: FailsafeParams  # COM_DL_LOSS_T, NAV_DLL_ACT, GF_*, ENV_BREACH_ACT (failsafe.py)
    nav_acceptance_m: float   # NAV_ACC_RAD: waypoint acceptance radius (flight_manager.py)
    values: tuple[tuple[str, float], ...]
    source: str
    instance: int

    def value(self, name: str) -> float:
        for k, v in self.values:
            if k == name:
                return v
        raise KeyError(name)


def load_table(path: Path = TABLE_PATH) -> dict[str, ParamMeta]:
    """Read and check the parameter table (names ≤ 16 chars, default within bounds)."""
    data = _read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of parameter name to metadata")
    table: dict[str, ParamMeta] = {}
    for name, e in data.items():
        where = f"{path}: {name}"
        if not isinstance(name, str) or not 0 < len(name) <= 16 or not name.replace("_", "").isalnum():
            raise ConfigError(f"{where}: name must be 1..16 characters of A-Z, 0-9, _ (MAVLink param_id)")
        if not isinstance(e, dict) or set(e) - _META_KEYS:
            raise ConfigError(f"{where}: metadata must be a mapping with keys {sorted(_META_KEYS)}")
        typ = e.get("type", "float")
        if typ not in ("float", "int"):
            raise ConfigError(f"{where}: type: expected float or int, got {typ!r}")
        lo, hi, d = (_num(f"{where}: {k}", e.get(k)) for k in ("min", "max", "default"))
        if not lo <= d <= hi:
            raise ConfigError(f"{where}: default {d} outside [{lo}, {hi}]")
        vals = e.get("values") or {}
        table[name] = ParamMeta(name=name, group=str(e.get("group", "")), is_int=typ == "int", default=d,
                                min=lo, max=hi, unit=str(e.get("unit", "")),
                                description=str(e.get("description", "")),
                                values=tuple((int(k), str(v)) for k, v in vals.items()))
    return table


_TABLE: dict[str, ParamMeta] | None = None


def table() -> dict[str, ParamMeta]:
    """The parameter table, read once."""
    global _TABLE
    if _TABLE is None:
        _TABLE = load_table()
    return _TABLE


def _check_value(meta: ParamMeta, value: Any, where: str) -> float:
    v = _num(where, value)
    if not meta.min <= v <= meta.max:
        unit = f" {meta.unit}" if meta.unit not in ("", "-") else ""
        raise ConfigError(f"{where}: {v:g} out of bounds [{meta.min:g}, {meta.max:g}]{unit}")
    if meta.is_int and v != int(v):
        raise ConfigError(f"{where}: {v:g} must be an integer")
    if meta.values and int(v) not in dict(meta.values):
        raise ConfigError(f"{where}: {v:g} is not one of " + ", ".join(f"{k} ({n})" for k, n in meta.values))
    return v


def _merge(tab: dict[str, ParamMeta], values: dict[str, float], updates: Any, where: str) -> None:
    if updates is None:
        return
    if not isinstance(updates, Mapping):
        raise ConfigError(f"{where}: expected a mapping of parameter name to value")
    for name, value in updates.items():
        meta = tab.get(name) if isinstance(name, str) else None
        if meta is None:
            raise ConfigError(f"{where}.{name}: unknown parameter{did_you_mean(str(name), tab)} "
                              f"(see {TABLE_PATH.name})")
        values[name] = _check_value(meta, value, f"{where}.{name}")


def preset_path(preset: str) -> Path:
    """A preset name (``paper`` → presets/paper.yaml) or a path to a YAML file."""
    if preset.endswith((".yaml", ".yml")):
        return Path(preset)
    return PRESETS_DIR / f"{preset}.yaml"


def load_params(preset: str, instance: int, overrides: Mapping[str, float] | None = None) -> ControllerParams:
    """Parameters of vehicle ``instance`` (0-based) from ``preset`` plus ``overrides``."""
    path = preset_path(preset)
    if not path.is_file():
        known = sorted(p.stem for p in PRESETS_DIR.glob("*.yaml"))
        raise ConfigError(f"{path}: no such preset{did_you_mean(preset, known)} "
                          f"(built-in presets: {', '.join(known)})")
    data = _read_yaml(path)
    src = str(path)
    if not isinstance(data, dict) or set(data) - {"description", "common", "instances"}:
        raise ConfigError(f"{src}: expected a mapping with keys description, common, instances")
    tab = table()
    values = {name: m.default for name, m in tab.items()}
    _merge(tab, values, data.get("common"), f"{src}: common")
    inst = data.get("instances") or []
    if not isinstance(inst, list):
        raise ConfigError(f"{src}: instances: expected a list (index = vehicle instance)")
    if isinstance(instance, bool) or not isinstance(instance, int) or instance < 0:
        raise ConfigError(f"{src}: instance must be a non-negative integer, got {instance!r}")
    if inst and instance >= len(inst):
        raise ConfigError(f"{src}: instances: the preset lists {len(inst)} vehicles, instance {instance} "
                          f"has no entry (add instances[{instance}] to the preset)")
    if inst:
        _merge(tab, values, inst[instance], f"{src}: instances[{instance}]")
    _merge(tab, values, overrides or {}, f"{src}: overrides")
    return _build(values, src, instance)


def _build(v: dict[str, float], src: str, instance: int) -> ControllerParams:
    """Frozen dataclasses from a complete, bounds-checked flat mapping (+ cross-checks)."""
    n_nodes = int(v["RBF_NODES"])
    if n_nodes % 2 == 0:
        raise ConfigError(f"{src}: RBF_NODES: {n_nodes} must be odd (0 is a centre, docs/controller.md §2)")
    inner, outer = int(v["RATE_INNER_DIV"]), int(v["RATE_OUTER_DIV"])
    if outer % inner:
        raise ConfigError(f"{src}: RATE_OUTER_DIV: {outer} ticks is not a multiple of RATE_INNER_DIV = {inner}"
                          f" (the outer loop must run on inner-loop ticks)")
    if not v["BAT_LOW_THR"] > v["BAT_CRIT_THR"] > v["BAT_EMERGEN_THR"]:
        raise ConfigError(f"{src}: BAT_LOW_THR {v['BAT_LOW_THR']:g} > BAT_CRIT_THR {v['BAT_CRIT_THR']:g} > "
                          f"BAT_EMERGEN_THR {v['BAT_EMERGEN_THR']:g} must hold (PX4's order)")
    tmin, tmax = v["LIM_THR_MIN_N"], v["LIM_THR_MAX_N"]
    if tmin > 0.0 and tmax > 0.0 and tmin >= tmax:
        raise ConfigError(f"{src}: LIM_THR_MIN_N: {tmin:g} N must be below LIM_THR_MAX_N = {tmax:g} N")
    rbf = RbfBasis(n_nodes=n_nodes, centre_max=v["RBF_CMAX"], width=v["RBF_WIDTH"], divisor_factor=v["RBF_DIV"])
    def channel_trigger(lam: float, mu: float) -> TriggerParams:
        return TriggerParams(strategy=STRATEGIES[int(v["TRIG_STRATEGY"])], lam=lam, mu=mu,
                             m_fix=v["TRIG_MFIX_K"] * mu, switch_level=v["TRIG_D"],
                             m_sw=v["TRIG_MSW_K"] * (lam * v["TRIG_D"] + mu))

    lam, mu = v["TRIG_LAMBDA"], v["TRIG_MU"]
    trigger = channel_trigger(lam, mu)
    # yaw's own threshold (0 = the common one): yaw has a fraction of roll/pitch's authority
    trigger_yaw = channel_trigger(v["TRIG_LAMBDA_Y"] or lam, v["TRIG_MU_Y"] or mu)
    lams = (lam, lam, trigger_yaw.lam)
    mu_bars = tuple(v["TRIG_MUBAR_K"] * tp.mu / (1.0 - tp.lam) for tp in (trigger, trigger, trigger_yaw))
    ff = bool(v["ATT_FF_EN"])
    attitude = tuple(
        AttitudeChannelParams(c1=v[f"ATT_C1_{q}"], c2=v[f"ATT_C2_{q}"], r1=v[f"ATT_R1_{q}"],
                              sigma1=v[f"ATT_S1_{q}"], r2=v[f"ATT_R2_{q}"], sigma2=v[f"ATT_S2_{q}"],
                              r_bar=v[f"ATT_RB_{q}"], sigma_bar=v[f"ATT_SB_{q}"], varpi1=v[f"ATT_W1_{q}"],
                              varpi2=v[f"ATT_W2_{q}"], lam=lams[k], mu_bar=mu_bars[k], eps0=v[f"ATT_E0_{q}"],
                              eps1=v[f"ATT_E1_{q}"], u_n=v[f"ATT_UN_{q}"], rbf=rbf, ref_rate_feedforward=ff,
                              ff_eps0=v["ATT_FF_E0"], ff_eps1=v["ATT_FF_E1"])
        for k, q in enumerate(CHANNELS))
    dsc = DscParams(tau_s=v["POS_DSC_TAU"])
    position = tuple(
        BlfAxisParams(c1=v[f"POS_C1_{n}"], c2=v[f"POS_C2_{n}"], r1=v[f"POS_R1_{n}"], sigma1=v[f"POS_S1_{n}"],
                      r2=v[f"POS_R2_{n}"], sigma2=v[f"POS_S2_{n}"], rbar=v[f"POS_RB_{n}"],
                      sigmabar=v[f"POS_SB_{n}"], varpi1=v[f"POS_W1_{n}"], varpi2=v[f"POS_W2_{n}"],
                      phi=v["POS_PHI"], smd=SmdParams(eps0=v[f"POS_E0_{n}"], eps1=v[f"POS_E1_{n}"]), dsc=dsc,
                      use_dsc=bool(v["POS_DIFF"]), dsc_classic_s2=bool(v["POS_DSC_S2"]),
                      accel_ff=bool(v["POS_FF_EN"]), denom_min_m2=v["POS_DEN_MIN"],
                      xi_bound=bool(v["POS_XI_BOUND"]), rbf=rbf)
        for n in AXES)
    limits = ThrustAttitudeLimits(floor_frac=v["LIM_VFLOOR"], tilt_max_rad=v["LIM_TILT_RAD"],
                                  tilt_mode=TILT_MODES[int(v["LIM_TILT_MODE"])],
                                  thrust_min_n=tmin, thrust_max_n=tmax)
    vehicle = VehicleModel(mass_kg=v["VEH_MASS_KG"], inertia_kgm2=(v["VEH_JX"], v["VEH_JY"], v["VEH_JZ"]),
                           gravity_mps2=v["VEH_GRAV"])
    return ControllerParams(attitude=attitude, trigger=trigger, trigger_yaw=trigger_yaw,  # type: ignore[arg-type]
                            position=position,
                            limits=limits, rates=RateParams(inner, outer), vehicle=vehicle, rbf=rbf,
                            disturbance_mps2=v["POS_DIST_ACC"], failsafe=FailsafeParams.from_values(v.__getitem__),
                            nav_acceptance_m=v["NAV_ACC_RAD"],
                            values=tuple((name, v[name]) for name in table()), source=src, instance=instance)


def param_table(params: ControllerParams) -> list[tuple[str, float, ParamMeta]]:
    """Flat (name, value, metadata) rows in table order (PARAM_VALUE param_index order)."""
    tab = table()
    return [(name, value, tab[name]) for name, value in params.values]


def with_param(params: ControllerParams, name: str, value: float) -> ControllerParams:
    """``params`` with one parameter changed (PARAM_SET); bounds- and cross-checked."""
    meta = table().get(name)
    if meta is None:
        raise ConfigError(f"{name}: unknown parameter{did_you_mean(name, table())}")
    v = dict(params.values)
    v[name] = _check_value(meta, value, name)
    return _build(v, params.source, params.instance)


def parse_overrides(items: list[str]) -> dict[str, float]:
    """``NAME=VALUE`` command-line overrides (``--set``) as a mapping, each name and value checked
    against the table here, so that an error names what was typed (``--set ATT_C1=3: unknown
    parameter ATT_C1 (did you mean ...?)``); ``load_params`` checks them again with the rest."""
    out = {}
    tab = table()
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        try:
            if not sep:
                raise ValueError
            v = float(value)
        except ValueError:
            raise ConfigError(f"--set {item}: expected NAME=NUMBER, e.g. POS_DIFF=1") from None
        meta = tab.get(name)
        if meta is None:
            raise ConfigError(f"--set {item}: unknown parameter {name}{did_you_mean(name, tab)}")
        out[name] = _check_value(meta, v, f"--set {item}")
    return out
