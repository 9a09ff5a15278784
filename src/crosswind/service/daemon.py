"""The guidance daemon: telemetry -> state -> LandingController -> setpoints -> MAVLink.

Event-driven: each GLOBAL_POSITION_INT from the autopilot runs one guidance update while the
engagement machine (engagement.py) is ACTIVE. A supervisor task checks the telemetry timeout
and feeds the systemd watchdog, so a stuck event loop is noticed and restarted. Every way out
(SIGTERM, fatal error, telemetry loss, refusals, too many go-arounds) goes through the
engagement machine, which hands the aircraft back in a defined state.
"""

from __future__ import annotations

import asyncio
import dataclasses
import logging
import math
import time
from collections.abc import Callable, Coroutine
from typing import Any

from crosswind.aiotasks import cancel_and_wait
from crosswind.guidance.controller import ControllerOutput, LandingController
from crosswind.guidance.features import plan_summary
from crosswind.guidance.landing.machine import LandingPhase
from crosswind.guidance.wind import WindEstimate, WindTracker
from crosswind.mavlink.params import (
    ApplyDecision,
    ApplyOutcome,
    ParamServer,
    ParamStore,
    ParamStoreError,
)
from crosswind.mavlink.session import LinkState, MavlinkSession
from crosswind.mavlink.transport import LinkOpenError, Transport
from crosswind.service import param_schema as ps
from crosswind.service.airdata import high_site_warning
from crosswind.service.config import (
    ConfigError,
    DaemonConfig,
    EngagePolicy,
    FinalPhasePolicy,
    StartupPolicy,
)
from crosswind.service.daemon_link import open_link
from crosswind.service.decision_log import DecisionLog
from crosswind.service.engagement import (
    Action,
    Engagement,
    EngagementInput,
    EngagementState,
    Policy,
    Trigger,
    transition,
)
from crosswind.service.freshness import Freshness
from crosswind.service.landing_mission import MissionLanding, landing_for
from crosswind.service.landing_source import LoadedLanding
from crosswind.service.requests import GUIDED, AutopilotRequests
from crosswind.service.sdnotify import SdNotifier
from crosswind.service.setpoints import (
    AltitudeFrame,
    SetpointEncoder,
    within_autopilot_airspeeds,
)
from crosswind.service.statustext import (
    SEVERITY_WARNING,
    window_text,
)
from crosswind.service.telemetry import TelemetryAssembler, subscribe_telemetry
from crosswind.service.tlog import TlogWriter

log = logging.getLogger("crosswind.daemon")

#: pause between PARAM_VALUEs of a list: 47 x 37 bytes in 1.4 s is ~20 % of a 57600 baud
#: radio that ArduPilot's own list shares (the devguide asks for 30-50 % of the link at most)
PARAM_LIST_INTERVAL_S = 0.03
#: how long a shutdown waits for a hand-back: DO_SET_MODE's four 1 s attempts and a margin
HAND_BACK_WAIT_S = 5.0


class Daemon:
    """Wires the MAVLink session, parameter server, engagement machine and controller."""

    def __init__(
        self,
        config: DaemonConfig,
        *,
        transport: Transport | None = None,
        notifier: SdNotifier | None = None,
        now: Callable[[], float] = time.monotonic,
    ) -> None:
        self.config = config
        self.landing: LoadedLanding
        #: landing.source mission: the pattern is downloaded at each engagement (else None).
        self.mission: MissionLanding | None
        self.landing, self.mission = landing_for(config)
        self._transport = transport
        self._notifier = notifier or SdNotifier()
        self._now = now
        self.engagement = EngagementState()
        pol = config.policies
        self._policy = Policy(
            request_guided=pol.engage is EngagePolicy.REQUEST_GUIDED,
            replan_on_startup=pol.on_startup_in_guided is StartupPolicy.REPLAN,
        )
        self.specs = ps.build_specs(self.landing.spec, self.landing.limits, pol)
        self.assembler = TelemetryAssembler(self.landing.frame)
        self.wind = WindTracker()  # fed every accepted state; used per CW_WIND_SRC
        self._settings: ps.LandingSettings | None = None
        self.controller: LandingController | None = None
        self.encoder: SetpointEncoder | None = None
        self.home_amsl_m: float | None = None
        self.session: MavlinkSession | None = None
        self.params: ParamServer | None = None
        self.events: list[str] = []  # phase changes and window results, newest last
        self.exit_code = 0
        self._last_tlm: float | None = None
        self._tlm_lost = False
        self._refusals_at_engage = 0
        self._refusals_pending = False  # limit reached, waiting for the next heartbeat
        self._ap = AutopilotRequests(lambda: self.session, self._spawn, self._link_both_ways)
        #: why an owed hand-back is to be retried at the next heartbeat, once that heartbeat's
        #: mode is known (the pilot may have taken over while the link was dark)
        self._retry_on_heartbeat: str | None = None
        self._fresh = Freshness()
        self._ap_airspeeds: tuple[float, float] | None = None  # AIRSPEED_MIN, _MAX, m/s
        self._tasks: set[asyncio.Task[Any]] = set()
        self._decisions: DecisionLog | None = None
        self._tlog: TlogWriter | None = None
        self._stop = asyncio.Event()
        self._closed = False
        self._final_phase = FinalPhasePolicy.COMPANION
        #: parameter-store problems and a stored CW_ENABLE 0, sent as STATUSTEXT on connecting
        self._startup_warnings: list[str] = []

    # -- lifecycle ------------------------------------------------------------------------

    async def run(self) -> int:
        """Serve until ``stop()`` (SIGTERM) or a fatal error; always hands back on the way out."""
        try:
            await self._open()
            self._notifier.ready(f"waiting for the autopilot on {self.config.mavlink.connection}")
            tasks = [asyncio.create_task(self._supervise(), name="supervisor"),
                     asyncio.create_task(self._stop.wait(), name="stop")]
            try:
                await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
            finally:  # cancelled here too: no supervisor may outlive the daemon
                errors = await cancel_and_wait(tasks)
            if errors:
                raise errors[0]  # the supervisor failed: a fatal error
        except asyncio.CancelledError:
            await self._shutdown("cancelled")
            raise
        except ConfigError as exc:  # found by _open before any MAVLink traffic (signing key)
            for problem in exc.problems:
                log.error("%s", problem)
            self.exit_code = 2
            await self._shutdown("configuration error")
            return self.exit_code
        except LinkOpenError as exc:  # port missing or in use: one line; exit 1, systemd retries
            log.error("%s", exc)
            self.exit_code = 1
            await self._shutdown("link not opened")
            return self.exit_code
        except Exception:
            log.exception("fatal error")
            self.exit_code = 1
            await self._shutdown("fatal error")
            return self.exit_code
        await self._shutdown("stop requested")
        return self.exit_code

    def stop(self) -> None:
        self._stop.set()

    async def _open(self) -> None:
        cfg = self.config
        link = await open_link(cfg, self._transport, self._now)
        self.session, self._tlog, self._decisions = link.session, link.tlog, link.decisions
        session = link.session
        if link.signing is not None and link.codec is not None:
            self._spawn(link.signing.run(link.codec), "signing")
        subscribe_telemetry(session, self.assembler, self._on_position, self._on_home)
        session.subscribe("HEARTBEAT", self._on_heartbeat)
        session.on_mode(lambda _old, new: self._fire(Trigger.MODE, new))
        session.on_link_state(self._on_link_state)
        session.on_rebooted(self._on_rebooted)
        if self.mission is not None:
            self.mission.attach(self)
        try:
            self.params = ParamServer(
                session, self.specs, ParamStore(cfg.state_dir / "params.json"),
                on_set=self._on_param_set, list_interval=PARAM_LIST_INTERVAL_S,
            )
        except ParamStoreError as exc:  # nothing sent yet: exit 2 like a bad config file
            raise ConfigError([str(exc)]) from None
        enabled, self._startup_warnings = ps.startup_state(
            self.values, self.params.load_warnings, cfg.state_dir)
        self.engagement = dataclasses.replace(self.engagement, enabled=enabled)
        if not enabled:
            log.warning("%s", self._startup_warnings[-1])
        if (high := high_site_warning(self.landing.spec.runway_alt_amsl_m)) is not None:
            log.warning("%s", high)  # and to the ground station on connecting, as the others
            self._startup_warnings.append(high)
        await session.start()

    async def _shutdown(self, why: str) -> None:
        """Idempotent cleanup: hand back if commanding, then close everything."""
        if self._closed:
            return
        self._closed = True
        self._notifier.stopping()
        if self.session is not None and self.session.link_state is LinkState.CONNECTED:
            t = transition(self.engagement, EngagementInput(Trigger.SHUTDOWN), self._policy)
            self.engagement = t.state
            if t.action is Action.HAND_BACK:
                log.warning("%s: %s", why, t.reason)
                try:
                    await asyncio.wait_for(self._hand_back(t.reason), HAND_BACK_WAIT_S)
                except TimeoutError:
                    log.error("%s: the hand-back was not answered within %g s: the autopilot "
                              "may still hold the last setpoints", why, HAND_BACK_WAIT_S)
                except Exception:
                    log.exception("%s: the hand-back failed", why)
        handing = [t for t in self._tasks if t.get_name().startswith("hand back")]
        if handing:  # one already under way (its DO_SET_MODE retries): let it finish
            log.warning("%s: waiting for the hand-back under way", why)
            await asyncio.wait(handing, timeout=HAND_BACK_WAIT_S)
        for error in await cancel_and_wait(list(self._tasks)):
            log.error("a daemon task had failed", exc_info=error)
        if self.params is not None:
            await self.params.close()
        if self.session is not None:
            await self.session.close()
        if self._decisions is not None:
            self._decisions.close()
        if self._tlog is not None:
            self._tlog.close()

    async def _supervise(self) -> None:
        """Telemetry timeout, refusal count and the systemd watchdog, every 100 ms."""
        while True:
            self._notifier.watchdog()
            timeout = self.values["CW_TLM_TIMEOUT"]
            if (self._last_tlm is not None and not self._tlm_lost
                    and self._now() - self._last_tlm > timeout):
                self._tlm_lost = True
                self._fire(Trigger.LINK_LOST)
            self._watch_inputs(timeout)
            await asyncio.sleep(0.1)

    def _watch_inputs(self, timeout: float) -> None:
        """While commanding: hand back when an input, the autopilot's home or the setpoint
        ACKs stop (freshness.py): a stall would leave it flying the last targets for ever."""
        c = None if self.session is None else self.session.commands
        stale = self._fresh.check(
            self._now(), timeout, self.assembler.accepted,
            (c.nowait_sent, sum(c.async_results.values())) if c is not None else None,
            commanding=self.engagement.phase is Engagement.ACTIVE and self.controller is not None,
            home_missing=self.config.altitude_frame == "relative" and self.home_amsl_m is None)
        if stale is not None:
            text = f"crosswind: no {stale} for {timeout:g} s while commanding"
            log.error("%s", text)
            self._ap.statustext(text, SEVERITY_WARNING)
            self._fire(Trigger.STALLED)

    # -- events -----------------------------------------------------------------------------

    @property
    def values(self) -> dict[str, float]:
        assert self.params is not None
        return self.params.values

    def _spawn(self, coro: Coroutine[Any, Any, Any], name: str) -> None:
        task = asyncio.get_running_loop().create_task(coro, name=name)
        self._tasks.add(task)

        def done(t: asyncio.Task[Any]) -> None:
            self._tasks.discard(t)
            if not t.cancelled() and t.exception() is not None:
                log.error("%s failed: %r", name, t.exception())

        task.add_done_callback(done)

    def _fire(self, trigger: Trigger, mode: int | None = None) -> None:
        """Feed the engagement machine and carry out its action."""
        old = self.engagement
        if trigger is Trigger.MODE and mode != GUIDED:
            self._ap.owed = None  # out of GUIDED: nothing stale is being flown
        t = transition(old, EngagementInput(trigger, mode), self._policy)
        self.engagement = t.state
        if t.state.phase is not old.phase:
            log.info("engagement %s -> %s: %s", old.phase.value, t.state.phase.value, t.reason)
            self._notifier.status(f"{t.state.phase.value}: {t.reason}")
        if t.action is Action.START_LANDING:
            self._fresh.engaged(self._now())
            self._start_landing(t.reason)
        elif t.action is Action.STOP:
            self._stop_commanding(t.reason)
        elif t.action is Action.HAND_BACK:
            self._stop_commanding(t.reason)
            self._spawn(self._hand_back(t.reason), "hand back")
        elif t.action is Action.REQUEST_GUIDED:
            self._spawn(self._ap.set_mode(GUIDED, "requesting GUIDED"), "request GUIDED")

    def _on_link_state(self, old: LinkState, new: LinkState) -> None:
        if new is LinkState.LOST:
            self._fire(Trigger.LINK_LOST)
        elif new is LinkState.CONNECTED and old is LinkState.LOST:
            self._retry_on_heartbeat = "link back"  # this heartbeat's mode is not read yet
        if new is LinkState.CONNECTED and old is LinkState.DISCONNECTED:
            self._spawn(self._read_airspeed_limits(), "airspeed limits")
        if new is LinkState.CONNECTED:
            # the ground station learns what the log already says: defaults flown, passive
            for text in self._startup_warnings:
                self._ap.statustext(text[:150], SEVERITY_WARNING)
            self._startup_warnings = []

    def _retry_hand_back(self, why: str) -> None:
        """Apply again a hand-back the autopilot never answered (TIMEOUT), if it is still in
        GUIDED and nobody re-engaged since."""
        reason = self._ap.owed
        if (reason is None or self.engagement.phase is not Engagement.HANDED_BACK
                or self.session is None or self.session.custom_mode != GUIDED):
            return
        self._ap.owed = None
        log.warning("%s: the hand-back was never answered and the autopilot is still in "
                    "GUIDED: applying it again", why)
        self._spawn(self._hand_back(f"{reason} (again, {why})"), "hand back again")

    def _on_rebooted(self, reason: str) -> None:
        log.warning("autopilot reboot (%s): telemetry track reset", reason)
        self.assembler.reset()
        self.home_amsl_m = None
        self._fire(Trigger.REBOOTED)  # while commanding: the plan's clock is gone

    def _on_home(self, msg: Any) -> None:
        self.home_amsl_m = msg.altitude / 1000.0
        if self.encoder is not None:
            self.encoder.home_amsl_m = self.home_amsl_m

    def _on_param_set(self, name: str, old: float, new: float) -> ApplyDecision:
        spec = next(s for s in self.specs if s.name == name)
        if name == "CW_ENABLE":
            self._fire(Trigger.ENABLED if new >= 0.5 else Trigger.DISABLED)
        if name == "CW_FINAL_POL" and new >= 0.5 and self.mission is not None:
            return ApplyDecision(ApplyOutcome.REFUSED, "not with a mission source")
        apply = ps.ENCODER_PARAMS.get(name)
        if apply is not None and self.encoder is not None:
            # LIVE means now: the running stream must not keep the values of its engagement.
            self.encoder.config = apply(self.encoder.config, new)
        if spec.when_effective == ps.NEXT_PATTERN and self.engagement.phase is Engagement.ACTIVE:
            # ParamServer reports "<NAME> set, effective <reason>" (50-byte STATUSTEXT).
            return ApplyDecision(ApplyOutcome.DEFERRED, "at the next pattern")
        return ApplyDecision(ApplyOutcome.APPLIED)

    # -- guidance ---------------------------------------------------------------------------

    def _start_landing(self, reason: str) -> None:
        if self.mission is not None:  # download the mission first, then _plan_landing
            self.mission.engage(self, reason)
            return
        self._plan_landing(reason)

    def _plan_landing(self, reason: str) -> None:
        settings = ps.landing_settings(self.values, self.landing.spec, self.landing.limits)
        self._settings = settings
        try:
            self.controller = ps.make_landing_controller(settings, self._current_wind())
        except ValueError as exc:
            log.error("cannot plan the landing: %s", exc)
            self._ap.statustext(f"crosswind: cannot plan: {exc}"[:150], SEVERITY_WARNING)
            self._fire(Trigger.LANDING_HAND_BACK)
            return
        self._final_phase = settings.final_phase
        self.encoder = ps.make_encoder(
            self.values, settings, AltitudeFrame(self.config.altitude_frame),
            self.home_amsl_m if self.home_amsl_m is not None else math.nan)
        if self._ap_airspeeds is not None:
            self.encoder.config = within_autopilot_airspeeds(self.encoder.config,
                                                             *self._ap_airspeeds)
        assert self.session is not None
        self._refusals_at_engage = self.session.commands.refusals
        self._refusals_pending = False
        pattern, cfg = self.controller.pattern, self.controller.config
        self._ap.statustext(f"crosswind: landing engaged, CASE {int(pattern.case)}, "
                         f"R {pattern.radius_m:.0f} m")
        log.info("landing engaged (%s): CASE %d radius %.1f m; %s", reason, pattern.case,
                 pattern.radius_m, plan_summary(cfg.features, cfg.planning_crosswind_mps,
                                                cfg.shallow_final))

    def _current_wind(self) -> WindEstimate | None:
        """The wind handed to the guidance per CW_WIND_SRC."""
        return None if self._settings is None else ps.wind_for(self._settings, self.wind)

    def _stop_commanding(self, reason: str) -> None:
        if self.controller is not None:
            log.info("stopped commanding: %s", reason)
            self._ap.statustext(f"crosswind: {reason}"[:150])
        self.controller = None
        self.encoder = None
        self._fresh.released()

    def _on_position(self, msg: Any) -> None:
        state = self.assembler.on_global_position_int(msg)
        if state is None:
            return
        self._last_tlm = self._now()
        self.wind.update(state, self.assembler.wind_ned)
        if self._tlm_lost:
            self._tlm_lost = False
            self._fire(Trigger.LINK_BACK)
            self._retry_on_heartbeat = "telemetry back"  # with the next heartbeat's mode
        if (self.engagement.phase is not Engagement.ACTIVE or self.controller is None
                or self._refusals_pending):
            return
        if self.encoder is None or (self.config.altitude_frame == "relative"
                                    and self.home_amsl_m is None):
            return  # relative altitudes need the autopilot's home: wait for HOME_POSITION
        try:
            self._steer(state)
        except Exception as exc:  # ACTIVE with nothing sent is the danger: hand back
            log.exception("guidance step failed: handing back")
            self._ap.statustext(f"crosswind: guidance failed ({type(exc).__name__}): hand-back",
                             SEVERITY_WARNING)
            self._fire(Trigger.FAULT)

    def _steer(self, state: Any) -> None:
        """One guidance step: the controller, its events, the setpoints on the wire."""
        assert self.controller is not None and self.encoder is not None
        out = self.controller.update(state, self._current_wind())
        pending = self._handle_events(out)
        if self.controller is None:  # an event ended the engagement: nothing more to send,
            # but the decision that ended it (STOPPED) is the log's last record
            self._log_decision(state, out, 0)
            return
        sp = out.setpoints
        # The keep-alive counts the autopilot's time, as the guidance does: on the wall clock a
        # SITL at 10x refreshed its targets every 10 flown seconds, and a final runway target
        # within the dead-band of the last one sent waited that long (the demo floated 57 m).
        requests = self.encoder.encode(state.time_s, sp.course_rad, sp.altitude_m,
                                       sp.airspeed_mps, sp.max_bank_rad)
        assert self.session is not None
        for r in requests:
            self._spawn(self.session.commands.send_command_int_nowait(
                r.command, r.param1, r.param2, r.param3, r.param4, frame=r.frame, z=r.z),
                "setpoint")
        self._log_decision(state, out, len(requests))
        if pending is not None:
            # The landing gave up: its climb-out (hold the course, climb to A) went out first,
            # so a hand-back that is refused, or CW_HANDBACK 0, leaves that, not the approach.
            self._fire(pending)
            return
        refused = self.session.commands.refusals - self._refusals_at_engage
        if refused >= self.values["CW_MAX_REFUSE"]:
            # Confirmed by the next heartbeat (_on_heartbeat), not acted on now: ArduPlane
            # answers FAILED to every GUIDED_CHANGE outside GUIDED, so refusals also pile up
            # when someone else has just changed the mode and the heartbeat saying so is on
            # its way; a hand-back then would override that choice. Setpoints pause meanwhile.
            self._refusals_pending = True
            log.warning("%d setpoints refused: confirming the mode with the next heartbeat",
                        refused)

    def _on_heartbeat(self, msg: Any) -> None:
        """After the session's mode tracking: a mode change has already made us passive."""
        if self.session is None or (msg.get_srcSystem(),
                                    msg.get_srcComponent()) != self.session.target:
            return
        if self._retry_on_heartbeat is not None:
            why, self._retry_on_heartbeat = self._retry_on_heartbeat, None
            self._retry_hand_back(why)
        if not self._refusals_pending:
            return
        self._refusals_pending = False
        if self.engagement.phase is Engagement.ACTIVE:  # still GUIDED: the refusals are real
            self._fire(Trigger.REFUSALS)

    def _handle_events(self, out: ControllerOutput) -> Trigger | None:
        """Announce the landing's events; fire what ends the engagement, except a hand-back,
        returned to be fired once its climb-out setpoints are sent."""
        for ev in out.events:
            text = f"crosswind: {ev.phase_from.value} -> {ev.phase_to.value}: {ev.reason}"
            if ev.window is not None:
                text = window_text(ev.window, ev.phase_to is LandingPhase.HAND_BACK)
            self.events.append(text)
            self._ap.statustext(text)
            log.info("%s", text)
        phase = out.setpoints.phase
        if phase is LandingPhase.HAND_BACK:
            return Trigger.LANDING_HAND_BACK
        if phase is LandingPhase.STOPPED:
            self._fire(Trigger.LANDING_DONE)
        elif (phase is LandingPhase.LAND_NO_RETURN and self._final_phase is
              FinalPhasePolicy.AUTOPILOT and any(e.phase_to is phase for e in out.events)):
            # The autopilot's own NAV_LAND flares from here; its switch to AUTO makes us
            # passive through the ordinary mode-change rule.
            self._spawn(self._land_start(), "DO_LAND_START")
        return None

    def _log_decision(self, state: Any, out: ControllerOutput, sent: int) -> None:
        if self._decisions is not None:
            self._decisions.write(state, out, sent)

    async def _read_airspeed_limits(self) -> None:
        mine = self.landing.limits
        limits = await self._ap.airspeed_limits(mine.airspeed_min_mps, mine.airspeed_max_mps)
        if limits is not None:
            self._ap_airspeeds = limits
            if self.encoder is not None:
                self.encoder.config = within_autopilot_airspeeds(self.encoder.config, *limits)

    async def _land_start(self) -> None:
        # With the pattern from the mission, ArduPlane's nearest DO_LAND_START is the pattern's
        # own, before A (a CW_FINAL_POL 1 stored before the source was changed gets here).
        if self.mission is not None:
            self._ap.statustext("crosswind: no DO_LAND_START with a mission source: flaring "
                                "by setpoints", SEVERITY_WARNING)
        if self.mission is not None or not await self._ap.land_start():
            self._final_phase = FinalPhasePolicy.COMPANION

    async def _hand_back(self, reason: str, again: bool = True) -> None:
        await self._ap.hand_back(ps.hand_back_of(self.values), reason, again)

    @property
    def _hand_back_owed(self) -> str | None:  # for the tests
        return self._ap.owed

    def _link_both_ways(self) -> bool:
        return (self.session is not None and self.session.link_state is LinkState.CONNECTED
                and not self._tlm_lost)


__all__ = ["Daemon"]
