"""When crosswind may command the aircraft: the engagement state machine.

One Enum, one transition function, every transition with its reason; the daemon executes the
returned action (request a mode, start a fresh landing plan) and never decides elsewhere.

Rules (issue 4, "Engagement" and "Always leaves the aircraft in a defined state"):
- crosswind commands only in ACTIVE, which needs GUIDED and CW_ENABLE.
- Entering GUIDED (a mode *change* to GUIDED seen in the heartbeat) engages with a fresh plan
  from the current state. That is also how an operator re-engages after a hand-back.
- Anyone else changing the mode makes crosswind passive at once; it never takes the aircraft
  back on its own.
- Telemetry loss, too many refusals, the landing asking for a hand-back, CW_ENABLE cleared,
  an input or the setpoint uplink stalling, a guidance failure, an autopilot reboot and
  shutdown while ACTIVE all stop commanding and apply the configured hand-back.
- At start-up with the aircraft already in GUIDED: re-plan or hand back, per policy; the
  setpoints of an earlier process are never resumed.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

GUIDED = 15


class Engagement(enum.Enum):
    STARTING = "starting"  # no autopilot heartbeat seen yet
    PASSIVE = "passive"  # link up, not commanding (not GUIDED, disabled, or pilot took over)
    ACTIVE = "active"  # commanding the landing
    HANDED_BACK = "handed_back"  # we gave the aircraft back; waits for the operator
    COMPLETE = "complete"  # landed and stopped; nothing more to command


class Trigger(enum.Enum):
    MODE = "mode"  # heartbeat with a (possibly new) custom_mode
    LINK_LOST = "link_lost"  # telemetry timeout
    LINK_BACK = "link_back"
    DISABLED = "disabled"  # CW_ENABLE set to 0
    ENABLED = "enabled"
    LANDING_HAND_BACK = "landing_hand_back"  # the landing machine gave up (max attempts)
    LANDING_DONE = "landing_done"  # stopped on the runway
    REFUSALS = "refusals"  # too many FAILED / DENIED ACKs
    STALLED = "stalled"  # while commanding: attitude, airspeed, position or the ACKs stopped
    FAULT = "fault"  # the guidance step raised: nothing it sends can be trusted
    REBOOTED = "rebooted"  # the autopilot rebooted: its GUIDED targets and clock are new
    SHUTDOWN = "shutdown"  # SIGTERM or a fatal error


class Action(enum.Enum):
    NONE = "none"
    START_LANDING = "start_landing"  # plan a fresh entry from the current state, command it
    STOP = "stop"  # stop commanding, no mode request (the pilot has it)
    HAND_BACK = "hand_back"  # stop commanding and apply the configured hand-back
    REQUEST_GUIDED = "request_guided"  # ask the autopilot for GUIDED (request_guided policy)


@dataclass(frozen=True, slots=True)
class EngagementState:
    phase: Engagement = Engagement.STARTING
    mode: int | None = None  # last custom_mode seen
    enabled: bool = True
    link_up: bool = False


@dataclass(frozen=True, slots=True)
class EngagementInput:
    trigger: Trigger
    mode: int | None = None  # with Trigger.MODE


@dataclass(frozen=True, slots=True)
class Policy:
    request_guided: bool = False  # EngagePolicy.REQUEST_GUIDED
    replan_on_startup: bool = False  # StartupPolicy.REPLAN


@dataclass(frozen=True, slots=True)
class Transition:
    state: EngagementState
    action: Action
    reason: str


def transition(s: EngagementState, inp: EngagementInput, policy: Policy) -> Transition:
    """The one transition function of the engagement machine."""
    t = inp.trigger
    active = s.phase is Engagement.ACTIVE

    def to(phase: Engagement, action: Action, reason: str, **kw: object) -> Transition:
        fields: dict[str, Any] = {"phase": phase, "mode": s.mode, "enabled": s.enabled,
                                  "link_up": s.link_up}
        fields.update(kw)
        return Transition(EngagementState(**fields), action, reason)

    if t is Trigger.SHUTDOWN:
        if active:
            return to(Engagement.HANDED_BACK, Action.HAND_BACK, "shutdown while commanding")
        return to(s.phase, Action.NONE, "shutdown")
    if t is Trigger.LINK_LOST:
        if active:
            return to(Engagement.HANDED_BACK, Action.HAND_BACK, "telemetry lost", link_up=False)
        return to(s.phase, Action.NONE, "telemetry lost", link_up=False)
    if t is Trigger.LINK_BACK:
        return to(s.phase, Action.NONE, "telemetry back", link_up=True)
    if t is Trigger.DISABLED:
        if active:
            return to(Engagement.HANDED_BACK, Action.HAND_BACK, "CW_ENABLE cleared", enabled=False)
        return to(s.phase, Action.NONE, "CW_ENABLE cleared", enabled=False)
    if t is Trigger.ENABLED:
        return to(s.phase, Action.NONE, "CW_ENABLE set", enabled=True)
    if t is Trigger.LANDING_HAND_BACK and active:
        return to(Engagement.HANDED_BACK, Action.HAND_BACK, "landing asked for a hand-back")
    if t is Trigger.REFUSALS and active:
        return to(Engagement.HANDED_BACK, Action.HAND_BACK, "autopilot refused too many commands")
    if t is Trigger.STALLED and active:
        return to(Engagement.HANDED_BACK, Action.HAND_BACK, "telemetry or the uplink stalled")
    if t is Trigger.FAULT and active:
        return to(Engagement.HANDED_BACK, Action.HAND_BACK, "guidance failed")
    if t is Trigger.REBOOTED and active:
        # The plan's times are on the old time_boot_ms: no setpoint may come from it on the
        # new one (a long reboot ends here too, as telemetry lost).
        return to(Engagement.HANDED_BACK, Action.HAND_BACK, "autopilot rebooted while commanding")
    if t is Trigger.LANDING_DONE and active:
        return to(Engagement.COMPLETE, Action.STOP, "landed and stopped")
    if t is not Trigger.MODE:
        return to(s.phase, Action.NONE, f"{t.value} ignored in {s.phase.value}")

    mode = inp.mode
    entered_guided = mode == GUIDED and s.mode != GUIDED
    if s.phase is Engagement.STARTING:
        # First heartbeat of this process: never resume an earlier process's landing.
        if mode == GUIDED:
            if policy.replan_on_startup and s.enabled:
                return to(Engagement.ACTIVE, Action.START_LANDING, "already in GUIDED at start: "
                          "re-planning from the current state", mode=mode, link_up=True)
            return to(Engagement.HANDED_BACK, Action.HAND_BACK,
                      "already in GUIDED at start: handing back", mode=mode, link_up=True)
        action = Action.REQUEST_GUIDED if policy.request_guided and s.enabled else Action.NONE
        return to(Engagement.PASSIVE, action, "autopilot found", mode=mode, link_up=True)
    if active and mode != GUIDED:
        return to(Engagement.PASSIVE, Action.STOP, f"mode changed to {mode} by someone else: "
                  "passive", mode=mode)
    if entered_guided and not active:
        if not s.enabled:
            return to(s.phase, Action.NONE, "GUIDED entered but CW_ENABLE is 0", mode=mode)
        return to(Engagement.ACTIVE, Action.START_LANDING, "GUIDED entered: engaging", mode=mode)
    return to(s.phase, Action.NONE, "mode unchanged", mode=mode)
