"""Freshness: which watched input, or the uplink, has stalled since the engagement."""

from __future__ import annotations

import pytest

from crosswind.service.freshness import UPLINK, Freshness


def test_nothing_is_stale_before_an_engagement_and_old_silence_does_not_count() -> None:
    f = Freshness()
    f.observe("attitude", 5, 0.0)
    assert f.stale(100.0, 2.0, ("attitude", UPLINK)) is None  # passive: never stale
    f.engaged(100.0)
    assert f.stale(101.9, 2.0, ("attitude",)) is None  # 1.9 s since the engagement
    assert f.stale(102.1, 2.0, ("attitude",)) == "attitude"


def test_an_input_that_keeps_counting_is_fresh_and_one_that_stops_is_named() -> None:
    f = Freshness()
    f.engaged(0.0)
    for t in range(1, 30):
        f.observe("position", t, t * 0.1)
        f.observe("attitude", min(t, 10), t * 0.1)  # stops at 1.0 s
    assert f.stale(2.9, 2.0, ("position", "attitude")) is None
    f.observe("position", 31, 3.1)
    assert f.stale(3.1, 2.0, ("position", "attitude")) == "attitude"


def test_the_uplink_stalls_only_with_something_sent_and_unanswered() -> None:
    f = Freshness()
    f.engaged(0.0)
    f.observe_uplink(sent=3, acknowledged=3, now_s=0.5)
    f.observe_uplink(sent=3, acknowledged=3, now_s=5.0)  # nothing new sent: the dead-band
    assert f.stale(5.0, 2.0, (UPLINK,)) is None
    f.observe_uplink(sent=4, acknowledged=3, now_s=5.5)  # one out, no answer
    f.observe_uplink(sent=6, acknowledged=3, now_s=7.0)
    assert f.stale(7.0, 2.0, (UPLINK,)) is None  # 2 s not yet over since the last answer...
    f.observe_uplink(sent=7, acknowledged=3, now_s=7.6)
    assert f.stale(7.6, 2.0, (UPLINK,)) == UPLINK  # ...now it is
    f.observe_uplink(sent=7, acknowledged=4, now_s=7.7)  # an answer: moving again
    assert f.stale(7.7, 2.0, (UPLINK,)) is None


def test_a_new_engagement_restarts_every_clock() -> None:
    f = Freshness()
    f.engaged(0.0)
    f.observe("airspeed", 1, 0.0)
    assert f.stale(3.0, 2.0, ("airspeed",)) == "airspeed"
    f.released()
    assert f.stale(3.0, 2.0, ("airspeed",)) is None
    f.engaged(10.0)
    assert f.stale(11.0, 2.0, ("airspeed",)) is None
    assert f.engaged_for(11.0) == 1.0


def _look(f: Freshness, t: float, positions: int, sent: int, acked: int) -> str | None:
    counts = {"position": positions, "attitude": positions, "airspeed": positions}
    return f.check(t, 2.0, counts, (sent, acked), commanding=True, home_missing=False)


def test_answers_that_stop_with_the_positions_are_a_dead_downlink_not_an_uplink_stall() -> None:
    """The last ACK came 0.3 s before the last position, then both stopped (the downlink
    died): the uplink is not named; the telemetry timeout, and then the inputs, speak."""
    f = Freshness()
    f.engaged(0.0)
    for k in range(1, 51):  # 20 Hz fixes to 5.0 s, answers to 4.7 s, one send after it
        t = 0.1 * k
        assert _look(f, t, positions=k, sent=k, acked=min(k, 47)) is None
    assert _look(f, 6.8, positions=50, sent=50, acked=47) is None  # 2.1 s after the last ACK
    assert _look(f, 7.2, positions=50, sent=50, acked=47) == "position"


def test_answers_that_stop_while_positions_come_are_an_uplink_stall() -> None:
    f = Freshness()
    f.engaged(0.0)
    stale = None
    k = 0
    while stale is None and k < 100:
        k += 1
        stale = _look(f, 0.1 * k, positions=k, sent=k, acked=min(k, 10))  # no ACK after 1 s
    assert stale == UPLINK and 0.1 * k == pytest.approx(3.1)
