"""The vehicle's failsafes: link loss, geofence, envelope breach, as one state machine (pure).

Parameters (PX4's names and meanings where PX4 has them; autopilot/params/params.yaml):
  COM_DL_LOSS_T   ground-station link loss after this long without a GCS heartbeat [s]
                  (measured by the ground link on its own wall clock: autopilot/ground/link_loss.py)
  NAV_DLL_ACT     its action: 0 disabled, 1 hold, 2 return, 3 land (PX4's values; PX4's
                  5 terminate and 6 lockdown are not offered)
  GF_ACTION       geofence action: 0 none, 1 warning, 2 hold, 3 return, 5 land (PX4's values;
                  4 terminate is not offered)
  GF_MAX_HOR_DIST / GF_MAX_VER_DIST   horizontal distance from / height above home [m] (0 off)
  ENV_BREACH_ACT  constraint-envelope breach: 0 warning, 1 hold, 2 land (hexafleet's own)
  BAT_LOW_THR / BAT_CRIT_THR / BAT_EMERGEN_THR   battery levels (remaining fraction), and
  COM_LOW_BAT_ACT the action at the critical level: 0 warning, 1 return, 2 land, 3 return at
                  critical and land at emergency (PX4's values; 1 is PX4's earlier "return");
                  at the emergency level every action but 0 lands. Levels only rise in a flight.
  EKF2_NOAID_TOUT / COM_POS_FS_EPH   the raw feed's position estimate is invalid when no GPS
                  position was fused for EKF2_NOAID_TOUT [s] (ekf2's dead-reckoning limit) or its
                  1-sigma horizontal accuracy exceeds COM_POS_FS_EPH [m]; flying a plan, the
                  vehicle then lands, as PX4 fails a position-dependent mode over to land
                  (descend) on the loss of its local position. Once per episode: the estimate
                  valid again ends it (the landing stays until the user commands a mode).

Rules
  * A failsafe acts only while the vehicle is armed and flying a plan (``flying``); each source
    acts once per episode: link loss until the link is regained; a fence or envelope breach
    until the vehicle has been back inside for ``EPISODE_GAP_S`` (a vehicle hovering on a
    boundary, its position noise crossing it, is one episode, not a stream of them). Every start, action and end is announced (``Decision.texts``).
  * Actions escalate, never soften: hold < return < land. A failsafe's mode stays until the
    user commands another one (``user_mode``): regaining the link cancels nothing.
  * A vehicle that cannot land (the decoupled paper plant has no ground) holds instead of
    returning or landing, and says so.
  * ``critical``: a failsafe action is in force or a breach is current; the heartbeat then
    reports MAV_STATE_CRITICAL, as PX4 does in failsafe.
Time is sim time [us] (an argument); link-loss events arrive from the ground link.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import Sequence

from autopilot.mission.geofence import BREACH_NONE, NO_FENCE, Breach, Geofence
from contracts.ground.modes import FlightMode

#: a fence or envelope breach episode ends after this long back inside [s]
EPISODE_GAP_S = 1.0

SEVERITY_CRITICAL, SEVERITY_WARNING, SEVERITY_NOTICE = 2, 4, 5   # MAV_SEVERITY


class Action(enum.IntEnum):
    """What a failsafe does, in escalation order."""

    NONE = 0
    WARN = 1
    HOLD = 2
    RETURN = 3
    LAND = 4


#: PX4 parameter value -> Action
NAV_DLL_ACTIONS = {0: Action.NONE, 1: Action.HOLD, 2: Action.RETURN, 3: Action.LAND}
GF_ACTIONS = {0: Action.NONE, 1: Action.WARN, 2: Action.HOLD, 3: Action.RETURN, 5: Action.LAND}
ENV_ACTIONS = {0: Action.WARN, 1: Action.HOLD, 2: Action.LAND}
MODE_OF = {Action.HOLD: FlightMode.HOLD, Action.RETURN: FlightMode.RTL, Action.LAND: FlightMode.LAND}
NAME_OF = {Action.NONE: "no action", Action.WARN: "warning only", Action.HOLD: "hold",
           Action.RETURN: "return", Action.LAND: "land"}


@dataclass(frozen=True)
class FailsafeParams:
    dl_loss_t_s: float = 10.0
    dll_action: Action = Action.NONE
    gf_action: Action = Action.HOLD
    gf_max_hor_m: float = 0.0
    gf_max_ver_m: float = 0.0
    env_action: Action = Action.WARN
    bat_low_frac: float = 0.15
    bat_crit_frac: float = 0.07
    bat_emergency_frac: float = 0.05
    bat_action: int = 0
    noaid_timeout_s: float = 5.0
    pos_fs_eph_m: float = 5.0

    @classmethod
    def from_values(cls, value) -> "FailsafeParams":
        """From a parameter lookup ``value(name) -> float`` (ControllerParams.value); the table
        has already checked every value against its enum."""
        return cls(dl_loss_t_s=value("COM_DL_LOSS_T"), dll_action=NAV_DLL_ACTIONS[int(value("NAV_DLL_ACT"))],
                   gf_action=GF_ACTIONS[int(value("GF_ACTION"))], gf_max_hor_m=value("GF_MAX_HOR_DIST"),
                   gf_max_ver_m=value("GF_MAX_VER_DIST"), env_action=ENV_ACTIONS[int(value("ENV_BREACH_ACT"))],
                   bat_low_frac=value("BAT_LOW_THR"), bat_crit_frac=value("BAT_CRIT_THR"),
                   bat_emergency_frac=value("BAT_EMERGEN_THR"), bat_action=int(value("COM_LOW_BAT_ACT")),
                   noaid_timeout_s=value("EKF2_NOAID_TOUT"), pos_fs_eph_m=value("COM_POS_FS_EPH"))


@dataclass(frozen=True)
class Decision:
    """What one step asks of the shell: a mode to fly (None: none) and texts to announce."""

    mode: FlightMode | None = None
    texts: tuple[tuple[int, str], ...] = ()


NO_DECISION = Decision()


@dataclass
class Failsafes:
    params: FailsafeParams = field(default_factory=FailsafeParams)
    fence: Geofence = NO_FENCE
    can_land: bool = True
    in_force: Action = Action.NONE     # the action a failsafe set and the user has not overridden
    link_lost: bool = False
    link_acted: bool = False
    breach: Breach | None = None
    breach_count: int = 0
    breach_time_us: int = 0
    envelope_outside: bool = False
    envelope_episodes: int = 0
    envelope_samples_outside: int = 0
    battery_level: int = 0              # 0 ok, 1 low, 2 critical, 3 emergency (highest reached)
    position_lost: bool = False         # the position estimate is invalid (an episode)
    _silent_s: float = 0.0
    _was_armed: bool = False
    _inside_since_us: int | None = None
    _fence_inside_since_us: int | None = None
    _texts: list = field(default_factory=list)

    @property
    def fence_enabled(self) -> bool:
        return bool(self.fence.zones) or self.params.gf_max_hor_m > 0.0 or self.params.gf_max_ver_m > 0.0

    @property
    def critical(self) -> bool:
        return (self.in_force >= Action.HOLD or self.breach is not None or self.envelope_outside
                or self.battery_level >= 2 or self.position_lost)

    # ------------------------------------------------------------------ events from the shell

    def on_link_lost(self, silent_s: float) -> None:
        if self.link_lost:
            return
        self.link_lost, self.link_acted = True, False
        self._silent_s = silent_s
        if self.params.dll_action == Action.NONE:
            self._texts.append((SEVERITY_WARNING, f"ground station link lost (no GCS heartbeat for {silent_s:.1f} s): "
                                                  f"NAV_DLL_ACT 0, no action"))

    def on_link_regained(self) -> None:
        if not self.link_lost:
            return
        self.link_lost = False
        kept = f": {NAME_OF[self.in_force]} stays until you command a mode" if self.in_force >= Action.HOLD else ""
        self._texts.append((SEVERITY_NOTICE, f"ground station link regained{kept}"))

    def user_mode(self) -> None:
        """The user commanded a mode (or a mission start, a take-off, a landing): it overrides."""
        self.in_force = Action.NONE

    def disarmed(self) -> None:
        self.in_force = Action.NONE
        self.link_acted = self.link_lost   # a loss that lasts into the next flight acts again only if regained
        self.breach, self._fence_inside_since_us = None, None
        self.envelope_outside, self._inside_since_us = False, None

    def arming_problem(self, pos_w_m: Sequence[float], battery_frac: float | None = None) -> str | None:
        """Why the vehicle may not arm here (a fence zone breached, the battery at or below
        BAT_CRIT_THR), or None."""
        fence = self.fence.arming_problem(pos_w_m)
        if fence is not None:
            return fence
        if battery_frac is not None and battery_frac <= self.params.bat_crit_frac:
            return (f"battery critical: {100 * battery_frac:.0f} % remaining (BAT_CRIT_THR "
                    f"{100 * self.params.bat_crit_frac:.0f} %)")
        return None

    # ------------------------------------------------------------------ per tick

    def step(self, time_us: int, armed: bool, flying: bool, pos_w_m: Sequence[float],
             home_w_m: Sequence[float] | None, margin_frac: Sequence[float] | None,
             battery_frac: float | None = None, position: tuple[float, float] | None = None) -> Decision:
        """One tick: ``flying``: armed with a plan; ``margin_frac``: the controller's normalised
        margins (None while idle); ``home_w_m``: where the flight started; ``battery_frac``: the
        pack's remaining fraction (None: no battery); ``position``: the raw feed's estimate as
        (seconds since a GPS position was last fused, 1-sigma horizontal accuracy [m]), None on
        the state feed."""
        if self._was_armed and not armed:
            self.disarmed()
        self._was_armed = armed
        want = Action.NONE
        why = ""
        p = self.params
        if self.link_lost and flying and not self.link_acted:
            self.link_acted = True
            if p.dll_action > Action.NONE:
                want, why = p.dll_action, f"ground station link lost (no GCS heartbeat for {self._silent_s:.1f} s)"
        if self.fence_enabled:
            b = self.fence.breach(pos_w_m, home_w_m, p.gf_max_hor_m, p.gf_max_ver_m) if flying else None
            if b is not None:
                self._fence_inside_since_us = None
                if self.breach is None:
                    self.breach, self.breach_count, self.breach_time_us = b, self.breach_count + 1, time_us
                    if p.gf_action == Action.WARN:
                        self._texts.append((SEVERITY_WARNING, f"geofence breached: {b.reason}"))
                    elif p.gf_action > want:
                        want, why = p.gf_action, f"geofence breached: {b.reason}"
            elif self.breach is not None:
                if not flying:
                    self.breach, self._fence_inside_since_us = None, None
                elif self._fence_inside_since_us is None:
                    self._fence_inside_since_us = time_us
                elif time_us - self._fence_inside_since_us >= EPISODE_GAP_S * 1e6:
                    self.breach, self._fence_inside_since_us = None, None
                    self._texts.append((SEVERITY_NOTICE, "geofence: back inside"))
        if margin_frac is not None:
            outside = min(margin_frac) <= 0.0
            if outside:
                worst = min(range(3), key=lambda k: margin_frac[k])
                self.envelope_samples_outside += 1
                self._inside_since_us = None
                if not self.envelope_outside:
                    self.envelope_outside = True
                    self.envelope_episodes += 1
                    text = (f"envelope breach {self.envelope_episodes} on {'xyz'[worst]} at t_sim = "
                            f"{time_us / 1e6:.3f} s (margin fraction {margin_frac[worst]:.3f})")
                    if p.env_action == Action.WARN:
                        self._texts.append((SEVERITY_WARNING, text))
                    elif p.env_action > want:
                        want, why = p.env_action, text
            elif self.envelope_outside:
                if self._inside_since_us is None:
                    self._inside_since_us = time_us
                elif time_us - self._inside_since_us >= EPISODE_GAP_S * 1e6:
                    self.envelope_outside, self._inside_since_us = False, None
        if position is not None:
            since_s, eph_m = position
            bad = (f"no GPS position fused for {since_s:.1f} s (EKF2_NOAID_TOUT {p.noaid_timeout_s:g} s)"
                   if since_s > p.noaid_timeout_s else
                   f"horizontal accuracy {eph_m:.2f} m (COM_POS_FS_EPH {p.pos_fs_eph_m:g} m)"
                   if eph_m > p.pos_fs_eph_m else None)
            if bad is not None and not self.position_lost:
                self.position_lost = True
                text = f"position estimate lost: {bad}"
                if flying and Action.LAND > want:
                    want, why = Action.LAND, text
                else:
                    self._texts.append((SEVERITY_CRITICAL, text))
            elif bad is None and self.position_lost:
                self.position_lost = False
                self._texts.append((SEVERITY_NOTICE, "position estimate valid again"))
        if battery_frac is not None and battery_frac == battery_frac and armed:
            level = 3 if battery_frac <= p.bat_emergency_frac else 2 if battery_frac <= p.bat_crit_frac else \
                1 if battery_frac <= p.bat_low_frac else 0
            if level > self.battery_level:
                self.battery_level = level
                name = ("", "low", "critical", "emergency")[level]
                thr = (0.0, p.bat_low_frac, p.bat_crit_frac, p.bat_emergency_frac)[level]
                text = f"battery {name}: {100 * battery_frac:.0f} % remaining (threshold {100 * thr:.0f} %)"
                act = Action.NONE
                if level == 2:
                    act = {0: Action.NONE, 1: Action.RETURN, 2: Action.LAND, 3: Action.RETURN}[p.bat_action]
                elif level == 3 and p.bat_action:
                    act = Action.LAND
                if act >= Action.HOLD and flying and act > want:
                    want, why = act, text
                else:
                    self._texts.append((SEVERITY_CRITICAL if level >= 2 else SEVERITY_WARNING, text))
        mode = None
        if want >= Action.HOLD and want > self.in_force:
            act = want
            if not self.can_land and act in (Action.RETURN, Action.LAND):
                act = Action.HOLD
                why += f"; {NAME_OF[want]} impossible (no ground): holding"
            if act > self.in_force:
                self.in_force = act
                mode = MODE_OF[act]
                self._texts.append((SEVERITY_CRITICAL, f"failsafe: {why}: {NAME_OF[act]}"))
        elif want >= Action.HOLD:
            self._texts.append((SEVERITY_WARNING, f"{why} ({NAME_OF[self.in_force]} already in force)"))
        if not self._texts and mode is None:
            return NO_DECISION
        texts, self._texts = tuple(self._texts), []
        return Decision(mode, texts)

    def fence_status(self) -> tuple[int, int, int, int]:
        """FENCE_STATUS (breach_status, breach_count, breach_type, breach_time [ms])."""
        return (int(self.breach is not None), self.breach_count & 0xFFFF,
                self.breach.breach_type if self.breach is not None else BREACH_NONE,
                (self.breach_time_us // 1000) & 0xFFFFFFFF)
