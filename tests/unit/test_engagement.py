"""Engagement state machine: who may command the aircraft, and what happens on each event."""

from __future__ import annotations

from crosswind.service.engagement import (
    GUIDED,
    Action,
    Engagement,
    EngagementInput,
    EngagementState,
    Policy,
    Trigger,
    transition,
)

AUTO, LOITER = 10, 12


def _run(events, policy=None):
    policy = policy or Policy()
    state = EngagementState()
    out = []
    for ev in events:
        inp = EngagementInput(Trigger.MODE, ev) if isinstance(ev, int) else EngagementInput(ev)
        t = transition(state, inp, policy)
        state = t.state
        out.append((t.state.phase, t.action))
    return state, out


def test_entering_guided_engages_with_a_fresh_plan() -> None:
    _, out = _run([AUTO, GUIDED])
    assert out == [(Engagement.PASSIVE, Action.NONE), (Engagement.ACTIVE, Action.START_LANDING)]


def test_mode_change_by_someone_else_goes_passive_and_never_retakes() -> None:
    _, out = _run([AUTO, GUIDED, AUTO, AUTO])
    assert out[2] == (Engagement.PASSIVE, Action.STOP)
    assert out[3] == (Engagement.PASSIVE, Action.NONE)


def test_operator_reengages_by_selecting_guided_again() -> None:
    _, out = _run([AUTO, GUIDED, LOITER, GUIDED])
    assert out[-1] == (Engagement.ACTIVE, Action.START_LANDING)


def test_telemetry_loss_hands_back_and_link_return_does_not_resume() -> None:
    _, out = _run([AUTO, GUIDED, Trigger.LINK_LOST, Trigger.LINK_BACK, GUIDED])
    assert out[2] == (Engagement.HANDED_BACK, Action.HAND_BACK)
    assert out[3] == (Engagement.HANDED_BACK, Action.NONE)
    assert out[4] == (Engagement.HANDED_BACK, Action.NONE)  # still GUIDED: not a re-engage


def test_already_guided_at_startup_hands_back_by_default() -> None:
    _, out = _run([GUIDED])
    assert out == [(Engagement.HANDED_BACK, Action.HAND_BACK)]


def test_already_guided_at_startup_replans_when_configured() -> None:
    _, out = _run([GUIDED], Policy(replan_on_startup=True))
    assert out == [(Engagement.ACTIVE, Action.START_LANDING)]


def test_request_guided_policy_asks_for_guided_once_found() -> None:
    _, out = _run([AUTO, AUTO], Policy(request_guided=True))
    assert out == [(Engagement.PASSIVE, Action.REQUEST_GUIDED), (Engagement.PASSIVE, Action.NONE)]


def test_disabled_blocks_engagement_and_disabling_while_active_hands_back() -> None:
    _, out = _run([AUTO, Trigger.DISABLED, GUIDED])
    assert out[-1] == (Engagement.PASSIVE, Action.NONE)
    _, out = _run([AUTO, GUIDED, Trigger.DISABLED])
    assert out[-1] == (Engagement.HANDED_BACK, Action.HAND_BACK)


def test_landing_events_end_the_engagement() -> None:
    _, out = _run([AUTO, GUIDED, Trigger.LANDING_DONE])
    assert out[-1] == (Engagement.COMPLETE, Action.STOP)
    _, out = _run([AUTO, GUIDED, Trigger.LANDING_HAND_BACK])
    assert out[-1] == (Engagement.HANDED_BACK, Action.HAND_BACK)
    _, out = _run([AUTO, GUIDED, Trigger.REFUSALS])
    assert out[-1] == (Engagement.HANDED_BACK, Action.HAND_BACK)


def test_shutdown_hands_back_only_when_commanding() -> None:
    _, out = _run([AUTO, GUIDED, Trigger.SHUTDOWN])
    assert out[-1] == (Engagement.HANDED_BACK, Action.HAND_BACK)
    _, out = _run([AUTO, Trigger.SHUTDOWN])
    assert out[-1] == (Engagement.PASSIVE, Action.NONE)


def test_a_reboot_hands_back_only_while_commanding() -> None:
    _, out = _run([AUTO, GUIDED, Trigger.REBOOTED])
    assert out[-1] == (Engagement.HANDED_BACK, Action.HAND_BACK)
    _, out = _run([AUTO, Trigger.REBOOTED])
    assert out[-1] == (Engagement.PASSIVE, Action.NONE)
