"""Mission <-> list of MISSION_ITEM_INT (pure). The encoding is documented in MISSION_ITEMS.md.

A stored plan is the raw item list exactly as uploaded (NaN params and user commands kept
verbatim); ``decode_plan`` derives the hexafleet ``Mission`` and the ordinary nav items from it.
Every rejection is a ``PlanError`` carrying a MAV_MISSION_RESULT code, the offending item's seq
and a one-line reason for STATUSTEXT.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

from contracts.config_error import ConfigError
from contracts.ground.dialect import mavlink2
from contracts.mission import AXES, AxisEnvelope, Bound, Helix, Mission, SineTerm
from contracts.mission_check import SCAN_STEP_S, check_mission

Item = mavlink2.MAVLink_mission_item_int_message

CMD_HELIX = mavlink2.MAV_CMD_WAYPOINT_USER_1          # 31000
CMD_BOUND = mavlink2.MAV_CMD_USER_1                   # 31010
CMD_SINE = mavlink2.MAV_CMD_USER_2                    # 31011
CMD_OFFSET = mavlink2.MAV_CMD_USER_3                  # 31012
CMD_HELIX_TIMING = mavlink2.MAV_CMD_USER_4            # 31013
HEXAFLEET_COMMANDS = frozenset({CMD_HELIX, CMD_BOUND, CMD_SINE, CMD_OFFSET, CMD_HELIX_TIMING})

#: ordinary commands, stored and returned verbatim once ``check_nav_item`` passed them.
NAV_COMMANDS = frozenset({
    mavlink2.MAV_CMD_NAV_WAYPOINT,            # 16
    mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH,    # 20
    mavlink2.MAV_CMD_NAV_LAND,                # 21
    mavlink2.MAV_CMD_NAV_TAKEOFF,             # 22
    mavlink2.MAV_CMD_DO_CHANGE_SPEED,         # 178
})

#: frames a position of an ordinary item may be given in (MAV_FRAME): GLOBAL 0, LOCAL_NED 1,
#: GLOBAL_RELATIVE_ALT 3, LOCAL_ENU 4, GLOBAL_INT 5, GLOBAL_RELATIVE_ALT_INT 6 (nav_plan maps them to W)
POSITION_FRAMES = frozenset({0, 1, 3, 4, 5, 6})
#: of those, the ones whose x/y are latitude/longitude * 1e7
LATLON_FRAMES = frozenset({0, 3, 5, 6})

#: MISSION_ITEM_INT x/y in a local frame are metres * 1e4 (common.xml); 0.1 mm steps.
XY_SCALE = 1e4
_INT32_MAX = 2**31 - 1
SIDES = ("lower", "upper")

_PARAM_CODE = {1: mavlink2.MAV_MISSION_INVALID_PARAM1, 2: mavlink2.MAV_MISSION_INVALID_PARAM2,
               3: mavlink2.MAV_MISSION_INVALID_PARAM3, 4: mavlink2.MAV_MISSION_INVALID_PARAM4,
               5: mavlink2.MAV_MISSION_INVALID_PARAM5_X, 6: mavlink2.MAV_MISSION_INVALID_PARAM6_Y,
               7: mavlink2.MAV_MISSION_INVALID_PARAM7}


def invalid_param(n: int) -> int:
    """MAV_MISSION_INVALID_PARAMn for n in 1..7 (5 = x, 6 = y, 7 = z)."""
    return _PARAM_CODE[n]


class PlanError(ConfigError):
    """An uploaded plan that cannot be accepted; ``result`` is the MAV_MISSION_RESULT code."""

    def __init__(self, result: int, seq: int | None, reason: str) -> None:
        self.result = result
        self.seq = seq
        self.reason = reason
        where = "mission" if seq is None else f"mission item {seq}"
        super().__init__(f"{where}: {reason}")

    @property
    def result_name(self) -> str:
        return mavlink2.enums["MAV_MISSION_RESULT"][self.result].name


# ----------------------------------------------------------------------------- encoding

def _item(seq: int, frame: int, command: int, p: tuple[float, float, float, float],
          x: int = 0, y: int = 0, z: float = 0.0, mission_type: int = 0) -> Item:
    return Item(0, 0, seq, frame, command, 0, 1, p[0], p[1], p[2], p[3], x, y, z, mission_type)


def _scaled_xy(where: str, v_m: float) -> int:
    if not math.isfinite(v_m) or abs(round(v_m * XY_SCALE)) > _INT32_MAX:
        raise ConfigError(f"{where}: {v_m} m does not fit MISSION_ITEM_INT x/y (|v| < 214748 m)")
    return int(round(v_m * XY_SCALE))


def encode_mission(mission: Mission, first_seq: int = 0) -> list[Item]:
    """The hexafleet block of a plan, seq numbered from ``first_seq`` (MISSION_ITEMS.md)."""
    h = mission.helix
    mission_frame = mavlink2.MAV_FRAME_MISSION
    items = [
        # centre in local NED: W is x North, y West, z Up, so NED = (x, -y, -z) (exact sign flips)
        _item(0, mavlink2.MAV_FRAME_LOCAL_NED, CMD_HELIX,
              (h.radius_m, h.angular_rate_rps, h.phase_rad, h.climb_rate_mps),
              _scaled_xy("helix.centre_m[0]", h.centre_m[0]), _scaled_xy("helix.centre_m[1]", -h.centre_m[1]),
              -h.centre_m[2]),
        _item(0, mission_frame, CMD_HELIX_TIMING, (h.yaw_amplitude_rad, h.yaw_angular_rate_rps, h.duration_s, 0.0)),
    ]
    for axis, env in enumerate(mission.envelope):
        for side, b in enumerate((env.lower, env.upper)):
            items.append(_item(0, mission_frame, CMD_BOUND, (float(axis), float(side), b.constant_m, b.rate_mps),
                               x=len(b.sines)))
            for k, s in enumerate(b.sines):
                items.append(_item(0, mission_frame, CMD_SINE,
                                   (float(axis), float(side), s.amplitude_m, s.angular_rate_rps), x=k, z=s.phase_rad))
    for n, off in enumerate(mission.offsets_m):
        items.append(_item(0, mission_frame, CMD_OFFSET, (float(n), off[0], off[1], off[2])))
    return renumber(items, first_seq)


def renumber(items: Sequence[Item], first_seq: int = 0) -> list[Item]:
    """Copies of ``items`` with seq = first_seq, first_seq + 1, ... (other fields verbatim)."""
    return [readdress(it, it.target_system, it.target_component, seq=first_seq + k) for k, it in enumerate(items)]


def readdress(item: Item, target_system: int, target_component: int, seq: int | None = None,
              mission_type: int | None = None) -> Item:
    """A copy of ``item`` addressed to (target_system, target_component); fields verbatim."""
    return Item(target_system, target_component, item.seq if seq is None else seq, item.frame, item.command,
                item.current, item.autocontinue, item.param1, item.param2, item.param3, item.param4,
                item.x, item.y, item.z, item.mission_type if mission_type is None else mission_type)


def encode_plan(mission: Mission | None, before: Sequence[Item] = (), after: Sequence[Item] = ()) -> list[Item]:
    """``before`` nav items, the hexafleet block of ``mission`` (if any), ``after``; renumbered."""
    block = encode_mission(mission) if mission is not None else []
    return renumber([*before, *block, *after])


# ----------------------------------------------------------------------------- decoding

def _finite(it: Item, names: Sequence[int]) -> None:
    """Non-finite param n -> INVALID_PARAMn (n in 1..4 = param1..4, 7 = z)."""
    for n in names:
        v = it.z if n == 7 else getattr(it, f"param{n}")
        if not math.isfinite(v):
            raise PlanError(invalid_param(n), it.seq, f"{_cmd_name(it.command)} param{n} is not finite ({v})")


def _cmd_name(cmd: int) -> str:
    e = mavlink2.enums["MAV_CMD"].get(cmd)
    return e.name if e is not None else f"command {cmd}"


def _small_int(it: Item, n: int, allowed: range, what: str) -> int:
    v = getattr(it, f"param{n}")
    if v != math.floor(v) or int(v) not in allowed:
        raise PlanError(invalid_param(n), it.seq,
                        f"{_cmd_name(it.command)} param{n} ({what}) must be an integer in "
                        f"{allowed.start}..{allowed.stop - 1}, got {v}")
    return int(v)


def _frame(it: Item, frame: int) -> None:
    if it.frame != frame:
        name = mavlink2.enums["MAV_FRAME"][frame].name
        raise PlanError(mavlink2.MAV_MISSION_UNSUPPORTED_FRAME, it.seq,
                        f"{_cmd_name(it.command)} needs frame {name} ({frame}), got {it.frame}")


def check_position(it: Item, what: str | None = None) -> None:
    """A position the vehicle can fly to: frame in POSITION_FRAMES (else UNSUPPORTED_FRAME);
    in the lat/lon frames |lat| <= 90 deg (else INVALID_PARAM5_X) and |lon| <= 180 deg (else
    INVALID_PARAM6_Y); z finite (else INVALID_PARAM7). ``what`` names the item in the reason."""
    name = what or _cmd_name(it.command)
    if it.frame not in POSITION_FRAMES:
        raise PlanError(mavlink2.MAV_MISSION_UNSUPPORTED_FRAME, it.seq,
                        f"{name} frame {_frame_name(it.frame)} is not flown (use GLOBAL, GLOBAL_RELATIVE_ALT "
                        f"(_INT), LOCAL_NED or LOCAL_ENU)")
    if it.frame in LATLON_FRAMES:
        if not abs(it.x) <= 900_000_000:
            raise PlanError(invalid_param(5), it.seq, f"{name} latitude {it.x / 1e7:g} deg out of -90..90")
        if not abs(it.y) <= 1_800_000_000:
            raise PlanError(invalid_param(6), it.seq, f"{name} longitude {it.y / 1e7:g} deg out of -180..180")
    if not math.isfinite(it.z):
        raise PlanError(invalid_param(7), it.seq, f"{name} altitude z is not finite ({it.z})")


def _finite_or_nan(it: Item, n: int, what: str) -> None:
    v = getattr(it, f"param{n}")
    if math.isinf(v):
        raise PlanError(invalid_param(n), it.seq, f"{_cmd_name(it.command)} {what} (param{n}) must be finite or "
                                                  f"NaN, got {v}")


def check_nav_item(it: Item) -> None:
    """The parameter rules of one ordinary item (NAV_COMMANDS), as nav_plan flies it; raises
    PlanError with the MAV_MISSION_RESULT of the field at fault (MISSION_ITEMS.md "Ordinary items").
    An unused field is not checked; NaN stands for "default" where the rule says so."""
    c, name = it.command, _cmd_name(it.command)
    if c == mavlink2.MAV_CMD_NAV_WAYPOINT:
        hold = it.param1
        if not (math.isnan(hold) or (math.isfinite(hold) and hold >= 0.0)):
            raise PlanError(invalid_param(1), it.seq, f"{name} hold time {hold:g} s must be >= 0 (or NaN)")
        acc = it.param2
        if not (math.isnan(acc) or (math.isfinite(acc) and acc >= 0.0)):
            raise PlanError(invalid_param(2), it.seq, f"{name} acceptance radius {acc:g} m must be >= 0 (or NaN)")
        _finite_or_nan(it, 4, "yaw")
        check_position(it)
    elif c == mavlink2.MAV_CMD_NAV_TAKEOFF:
        _finite_or_nan(it, 4, "yaw")
        check_position(it)           # x, y unused: the take-off climbs where the vehicle is
    elif c == mavlink2.MAV_CMD_NAV_LAND:
        _finite_or_nan(it, 4, "yaw")
        if it.x != 0 or it.y != 0:   # x = y = 0: land where the vehicle is (frame and z unused)
            check_position(it)
    elif c == mavlink2.MAV_CMD_DO_CHANGE_SPEED:
        v = it.param2
        if not (math.isnan(v) or v == -1.0 or (math.isfinite(v) and v > 0.0)):
            raise PlanError(invalid_param(2), it.seq, f"{name} speed {v:g} m/s must be > 0 (or -1 / NaN: no change)")
    elif c not in NAV_COMMANDS:
        raise PlanError(mavlink2.MAV_MISSION_UNSUPPORTED, it.seq, f"unsupported command {name}")


def _frame_name(frame: int) -> str:
    e = mavlink2.enums["MAV_FRAME"].get(frame)
    return f"{e.name} ({frame})" if e is not None else str(frame)


class _Block:
    """Accumulates the hexafleet items of a plan while checking structure."""

    def __init__(self) -> None:
        self.helix_item: Item | None = None
        self.timing_item: Item | None = None
        self.bounds: dict[tuple[int, int], tuple[Item, list[SineTerm]]] = {}
        self.offsets: list[tuple[float, float, float]] = []
        self.offset_seqs: list[int] = []
        self.open_bound: tuple[int, int] | None = None   # bound still expecting sine items
        self.last_seq: int | None = None

    def add(self, it: Item) -> None:
        if self.helix_item is None and it.command != CMD_HELIX:
            raise PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, it.seq,
                            f"{_cmd_name(it.command)} before the helix item {CMD_HELIX}")
        if self.last_seq is not None and it.seq != self.last_seq + 1:
            raise PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, it.seq,
                            "hexafleet items must form one contiguous block after the helix item")
        if self.open_bound is not None and it.command != CMD_SINE:
            raise self._missing_sines(it.seq)
        self.last_seq = it.seq
        {CMD_HELIX: self._helix, CMD_HELIX_TIMING: self._timing, CMD_BOUND: self._bound,
         CMD_SINE: self._sine, CMD_OFFSET: self._offset}[it.command](it)

    def _missing_sines(self, seq: int | None) -> PlanError:
        hdr, sines = self.bounds[self.open_bound]
        return PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, seq,
                         f"bound item {hdr.seq} announces {hdr.x} sine items, {len(sines)} follow it")

    def _helix(self, it: Item) -> None:
        if self.helix_item is not None:
            raise PlanError(mavlink2.MAV_MISSION_INVALID, it.seq, f"second helix item (first at {self.helix_item.seq})")
        _frame(it, mavlink2.MAV_FRAME_LOCAL_NED)
        _finite(it, (1, 2, 3, 4, 7))
        self.helix_item = it

    def _timing(self, it: Item) -> None:
        if self.timing_item is not None:
            raise PlanError(mavlink2.MAV_MISSION_INVALID, it.seq, "second helix timing item")
        _frame(it, mavlink2.MAV_FRAME_MISSION)
        _finite(it, (1, 2, 3))
        self.timing_item = it

    def _bound(self, it: Item) -> None:
        _frame(it, mavlink2.MAV_FRAME_MISSION)
        _finite(it, (1, 2, 3, 4))
        key = (_small_int(it, 1, range(3), "axis"), _small_int(it, 2, range(2), "side"))
        if key in self.bounds:
            raise PlanError(mavlink2.MAV_MISSION_INVALID, it.seq,
                            f"second {AXES[key[0]]} {SIDES[key[1]]} bound (first at {self.bounds[key][0].seq})")
        if not 0 <= it.x <= 64:
            raise PlanError(invalid_param(5), it.seq, f"bound x (sine count) must be 0..64, got {it.x}")
        self.bounds[key] = (it, [])
        self.open_bound = key if it.x > 0 else None

    def _sine(self, it: Item) -> None:
        _frame(it, mavlink2.MAV_FRAME_MISSION)
        _finite(it, (1, 2, 3, 4, 7))
        key = (_small_int(it, 1, range(3), "axis"), _small_int(it, 2, range(2), "side"))
        if self.open_bound != key:
            raise PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, it.seq,
                            f"sine item for {AXES[key[0]]} {SIDES[key[1]]} does not follow its bound item")
        hdr, sines = self.bounds[key]
        if it.x != len(sines):
            raise PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, it.seq,
                            f"sine item index x = {it.x}, expected {len(sines)}")
        sines.append(SineTerm(float(it.param3), float(it.param4), float(it.z)))
        if len(sines) == hdr.x:
            self.open_bound = None

    def _offset(self, it: Item) -> None:
        _frame(it, mavlink2.MAV_FRAME_MISSION)
        _finite(it, (1, 2, 3, 4))
        n = _small_int(it, 1, range(256), "vehicle instance")
        if n != len(self.offsets):
            raise PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, it.seq,
                            f"offset for instance {n}, expected instance {len(self.offsets)}")
        self.offsets.append((float(it.param2), float(it.param3), float(it.param4)))
        self.offset_seqs.append(it.seq)

    def mission(self) -> Mission:
        if self.open_bound is not None:
            raise self._missing_sines(None)
        assert self.helix_item is not None
        if self.timing_item is None:
            raise PlanError(mavlink2.MAV_MISSION_INVALID, None, f"helix timing item {CMD_HELIX_TIMING} missing")
        missing = [f"{AXES[a]} {SIDES[s]}" for a in range(3) for s in range(2) if (a, s) not in self.bounds]
        if missing:
            raise PlanError(mavlink2.MAV_MISSION_INVALID, None, f"envelope bound items missing: {', '.join(missing)}")
        h, t = self.helix_item, self.timing_item
        helix = Helix(centre_m=(h.x / XY_SCALE, -(h.y / XY_SCALE), -float(h.z)), radius_m=float(h.param1),
                      angular_rate_rps=float(h.param2), phase_rad=float(h.param3), climb_rate_mps=float(h.param4),
                      yaw_amplitude_rad=float(t.param1), yaw_angular_rate_rps=float(t.param2),
                      duration_s=float(t.param3))

        def bound(a: int, s: int) -> Bound:
            hdr, sines = self.bounds[(a, s)]
            return Bound(float(hdr.param3), float(hdr.param4), tuple(sines))

        env = tuple(AxisEnvelope(bound(a, 0), bound(a, 1)) for a in range(3))
        return Mission(helix=helix, envelope=(env[0], env[1], env[2]), offsets_m=tuple(self.offsets))

    def where(self, field: str, mission: Mission) -> tuple[int | None, int]:
        """(seq, MAV_MISSION_RESULT) of the item field named by a MissionProblem."""
        assert self.helix_item is not None and self.timing_item is not None
        fixed = {"helix": (self.helix_item.seq, 1), "helix.radius_m": (self.helix_item.seq, 1),
                 "helix.duration_s": (self.timing_item.seq, 3),
                 "helix.yaw_amplitude_rad": (self.timing_item.seq, 1)}
        if field in fixed:
            seq, n = fixed[field]
            return seq, invalid_param(n)
        if field.startswith("offsets_m["):
            k = int(field[len("offsets_m["):-1])
            return self.offset_seqs[k], invalid_param(2)
        if field.startswith("envelope."):
            parts = field.split(".")
            a = AXES.index(parts[1])
            if len(parts) == 3:
                s = SIDES.index(parts[2])
            else:
                s = _side_to_blame(mission, a)
            return self.bounds[(a, s)][0].seq, invalid_param(3)
        return None, mavlink2.MAV_MISSION_INVALID


def _side_to_blame(mission: Mission, axis: int) -> int:
    """1 (upper) if at the first failing scan time the reference is at/above the upper bound, else 0.

    The reference is tested first: with lower >= upper it must be outside at least one of them.

    Mirrors check_mission's scan (same SCAN_STEP_S grid) so that the blamed bound is the one the
    reference actually leaves; a crossing lower >= upper blames the lower bound.
    """
    env, h = mission.envelope[axis], mission.helix
    steps = max(1, int(math.ceil(h.duration_s / SCAN_STEP_S)))
    for k in range(steps + 1):
        t = min(k * SCAN_STEP_S, h.duration_s)
        lo, hi, ref = env.lower.value(t), env.upper.value(t), h.position(t)[axis]
        if ref >= hi:
            return 1
        if ref <= lo or lo >= hi:
            return 0
    return 0


def decode_plan(items: Sequence[Item], mission_type: int = mavlink2.MAV_MISSION_TYPE_MISSION
                ) -> tuple[Mission | None, list[Item]]:
    """(hexafleet Mission or None if the plan has no helix, ordinary nav items verbatim).

    Raises PlanError: seq != index -> INVALID_SEQUENCE; wrong mission_type -> INVALID; unknown
    command -> UNSUPPORTED; wrong frame -> UNSUPPORTED_FRAME; non-finite value -> INVALID_PARAMn;
    an ordinary item's parameters out of range (``check_nav_item``) -> INVALID_PARAMn / UNSUPPORTED_FRAME;
    structure -> INVALID / INVALID_SEQUENCE; check_mission problems -> INVALID_PARAMn of the field.
    """
    block: _Block | None = None
    nav: list[Item] = []
    for k, it in enumerate(items):
        if it.seq != k:
            raise PlanError(mavlink2.MAV_MISSION_INVALID_SEQUENCE, it.seq, f"item at position {k} has seq {it.seq}")
        if it.mission_type != mission_type:
            raise PlanError(mavlink2.MAV_MISSION_INVALID, it.seq,
                            f"item mission_type {it.mission_type}, transfer is {mission_type}")
        if it.command in NAV_COMMANDS:
            check_nav_item(it)
            nav.append(it)
        elif it.command in HEXAFLEET_COMMANDS:
            block = block or _Block()
            block.add(it)
        else:
            raise PlanError(mavlink2.MAV_MISSION_UNSUPPORTED, it.seq, f"unsupported command {_cmd_name(it.command)}")
    if block is None:
        return None, nav
    mission = block.mission()
    problems = check_mission(mission)
    if problems:
        seq, code = block.where(problems[0].field, mission)
        raise PlanError(code, seq, str(problems[0]))
    return mission, nav


def helix_seq(items) -> int:
    """The helix item's seq (0 without one): where the flight manager enters the helix."""
    return next((it.seq for it in items if it.command == CMD_HELIX), 0)
