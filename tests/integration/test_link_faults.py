"""Link faults between ``crosswind run`` and the SITL plant, through tests/integration/faultproxy.

First the proxy itself (fast, no processes): each impairment does what its rate says, decided
by the seed alone. Then the real processes through it: a landing at 10 % loss and 100 ms
one-way latency, and a total telemetry blackout (stop commanding within CW_TLM_TIMEOUT, hand
back to LOITER, no resumption when the link returns until the operator re-engages).
"""

from __future__ import annotations

import math
import socket
import time
from typing import TYPE_CHECKING

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from crosswind.mavlink.codec import MavCodec

from .conftest import Rig, assert_not_crashed, assert_stopped_on_runway, wait_until
from .faultproxy import Direction, Emission, FaultProxy, Faults, Impairer, rewrite_frames
from .faults import GUIDED, LOITER, fly, window_record

if TYPE_CHECKING:
    from conftest import Reliability

N = 10_000


def position_frames(count: int) -> list[bytes]:
    """``count`` GLOBAL_POSITION_INT datagrams as the plant sends them (system 1, comp 1)."""
    codec = MavCodec(1, 1)
    return [codec.encode(mavlink2.MAVLink_global_position_int_message(
        i * 50, 400_000_000 + i, 1_000_000_000, 580_000, 30_000, 1300, 0, 0, 0))
        for i in range(count)]


FRAMES = position_frames(64)


def run(impairer: Impairer, n: int = N) -> list[list[Emission]]:
    return [impairer.process(FRAMES[i % len(FRAMES)]) for i in range(n)]


def test_loss_rate_of_ten_percent_drops_within_four_sigma_of_a_thousand() -> None:
    imp = Impairer(Faults(loss=0.1), seed=7)
    out = run(imp)
    lost = sum(1 for e in out if not e)
    sigma = math.sqrt(N * 0.1 * 0.9)  # binomial: 30
    assert abs(lost - 1000) <= 4 * sigma, lost
    assert imp.counters.dropped == lost
    assert imp.counters.forwarded == N - lost


def test_latency_and_jitter_are_added_to_every_datagram() -> None:
    out = run(Impairer(Faults(delay_s=0.1, jitter_s=0.02), seed=3), 2000)
    delays = [e.delay_s for emissions in out for e in emissions]
    assert len(delays) == 2000
    assert min(delays) >= 0.1 and max(delays) <= 0.12
    assert abs(sum(delays) / len(delays) - 0.11) < 0.001  # uniform jitter: mean 10 ms


def test_duplicates_repeat_the_same_bytes_at_the_configured_rate() -> None:
    imp = Impairer(Faults(duplicate=0.2), seed=5)
    out = run(imp)
    doubled = [e for e in out if len(e) == 2]
    assert abs(len(doubled) - 2000) <= 4 * math.sqrt(N * 0.2 * 0.8)
    assert all(a.data == b.data for a, b in doubled)
    assert imp.counters.duplicated == len(doubled)
    assert imp.counters.forwarded == N + len(doubled)


def test_reorder_sends_a_held_datagram_right_after_its_successor() -> None:
    imp = Impairer(Faults(reorder=1.0), seed=1)
    assert imp.process(FRAMES[0]) == []  # held
    assert [e.data for e in imp.process(FRAMES[1])] == [FRAMES[1], FRAMES[0]]
    assert imp.process(FRAMES[2]) == []
    assert [e.data for e in imp.release()] == [FRAMES[2]]  # no successor: released alone
    assert imp.release() == []
    assert imp.counters.reordered == 2 and imp.counters.forwarded == 3


def test_reorder_at_a_rate_keeps_every_datagram_exactly_once() -> None:
    imp = Impairer(Faults(reorder=0.3), seed=11)
    sent = [e.data for emissions in run(imp, 1000) for e in emissions] + [
        e.data for e in imp.release()]
    expected = [FRAMES[i % len(FRAMES)] for i in range(1000)]
    assert sorted(sent) == sorted(expected) and sent != expected


def test_corrupted_datagrams_are_counted_as_bad_crc_by_the_daemon_codec() -> None:
    imp = Impairer(Faults(corrupt=0.25), seed=9)
    codec = MavCodec(255, 191)
    decoded = 0
    for emissions in run(imp, 4000):
        for e in emissions:
            decoded += len(codec.feed(e.data))
    bad = imp.counters.corrupted
    assert abs(bad - 1000) <= 4 * math.sqrt(4000 * 0.25 * 0.75)
    # A flipped payload or CRC byte never passes the CRC: every corrupted datagram is lost
    # and counted (a 0xFD inside a rejected payload may add a false frame of its own).
    assert decoded == 4000 - bad
    assert codec.counters.rx_bad_crc >= bad


def test_blackout_drops_everything_until_switched_off() -> None:
    imp = Impairer(Faults(), seed=0)
    imp.blackout = True
    assert all(e == [] for e in run(imp, 100))
    imp.blackout = False
    assert all(len(e) == 1 for e in run(imp, 100))
    assert imp.counters.blacked_out == 100 and imp.counters.forwarded == 100


def test_the_same_seed_gives_the_same_fates_whatever_the_faults_before() -> None:
    mixed = Faults(loss=0.1, duplicate=0.1, corrupt=0.1, jitter_s=0.01)
    a = run(Impairer(mixed, seed=42), 500)
    b = run(Impairer(mixed, seed=42), 500)
    c = run(Impairer(mixed, seed=43), 500)
    assert a == b and a != c


def test_faults_name_the_field_value_and_rule() -> None:
    with pytest.raises(ValueError, match=r"Faults.loss = 1.5: a rate must be within \[0, 1\]"):
        Faults(loss=1.5)
    with pytest.raises(ValueError, match=r"Faults.delay_s = -0.1: must be >= 0 s"):
        Faults(delay_s=-0.1)
    with pytest.raises(ValueError, match=r"Faults.jitter_s = nan: must be a finite number"):
        Faults(jitter_s=math.nan)


def test_rewrite_moves_the_position_with_a_valid_crc_and_the_original_sequence() -> None:
    def jump(msg: object) -> bool:
        if getattr(msg, "get_type", lambda: "")() != "GLOBAL_POSITION_INT":
            return False
        msg.lat += 45_000  # type: ignore[attr-defined]  # 0.0045 deg: 500 m north
        return True

    new = rewrite_frames(FRAMES[3], jump)
    assert new is not None
    (msg,) = MavCodec(255, 191).feed(new)
    assert msg.lat == 400_000_003 + 45_000 and msg.lon == 1_000_000_000
    assert msg.get_seq() == 3 and msg.get_srcSystem() == 1 and msg.get_srcComponent() == 1
    assert rewrite_frames(FRAMES[3], lambda m: False) is None


def test_proxy_forwards_both_ways_counts_and_blacks_out_on_command() -> None:
    plant = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    plant.bind(("127.0.0.1", 0))
    plant.settimeout(5.0)
    daemon = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    daemon.settimeout(5.0)
    proxy = FaultProxy(plant.getsockname()[1], seed=1).start()
    try:
        daemon.sendto(FRAMES[0], ("127.0.0.1", proxy.port))
        data, upstream = plant.recvfrom(4096)
        assert data == FRAMES[0]
        plant.sendto(FRAMES[1], upstream)
        assert daemon.recvfrom(4096)[0] == FRAMES[1]
        proxy.blackout(True, Direction.DOWN)
        plant.sendto(FRAMES[2], upstream)
        daemon.sendto(FRAMES[3], ("127.0.0.1", proxy.port))
        assert plant.recvfrom(4096)[0] == FRAMES[3]  # the other direction still flows
        wait_until(lambda: proxy.counters(Direction.DOWN).blacked_out == 1, "the blackout", 5)
        proxy.blackout(False)
        plant.sendto(FRAMES[4], upstream)
        assert daemon.recvfrom(4096)[0] == FRAMES[4]
        assert proxy.counters(Direction.UP).forwarded == 2
        assert proxy.counters(Direction.DOWN).as_dict()["forwarded"] == 2
        assert [m.lat for m in proxy.tap.of_type(Direction.DOWN, "GLOBAL_POSITION_INT")] == [
            400_000_001, 400_000_004]
    finally:
        proxy.close()
        plant.close()
        daemon.close()


def test_proxy_holds_a_delayed_datagram_past_an_undelayed_one_sent_after_it() -> None:
    """Latency through the sockets, by order rather than by a clock: UP is delayed 300 ms,
    DOWN is not, so a DOWN datagram sent just after an UP one leaves the proxy first."""
    plant = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    plant.bind(("127.0.0.1", 0))
    plant.settimeout(5.0)
    daemon = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    daemon.settimeout(5.0)
    proxy = FaultProxy(plant.getsockname()[1], seed=2).start()
    try:
        daemon.sendto(FRAMES[0], ("127.0.0.1", proxy.port))
        _, upstream = plant.recvfrom(4096)
        proxy.set_faults(Direction.UP, Faults(delay_s=0.3))
        daemon.sendto(FRAMES[1], ("127.0.0.1", proxy.port))
        plant.sendto(FRAMES[2], upstream)
        assert daemon.recvfrom(4096)[0] == FRAMES[2]
        assert plant.recvfrom(4096)[0] == FRAMES[1]
        ((t_up, up),) = proxy.tap.messages[Direction.UP][1:]
        ((t_down, down),) = proxy.tap.messages[Direction.DOWN]
        assert (up.lat, down.lat) == (400_000_001, 400_000_002)
        assert t_down < t_up  # sent later, left earlier: the 300 ms were added
    finally:
        proxy.close()
        plant.close()
        daemon.close()


# -- the real processes through the proxy --------------------------------------------------------

LANDED = {"taxi", "stopped"}


LOSSY_SPEEDUP = 6.0


@pytest.mark.integration
def test_landing_meets_the_window_at_g_through_ten_percent_loss_and_100_ms_latency(
        sitl_rig: Rig, request: pytest.FixtureRequest, reliability: Reliability) -> None:
    # 100 ms of the aircraft's time: the plant runs LOSSY_SPEEDUP times faster than the wall
    # clock.
    # Slower than FAST: at 12x the wall-clock scheduling noise of a loaded 2-core machine adds
    # up to ~0.9 s of simulated loop delay on top of the 100 ms under test (measured at the
    # proxy), which is not the fault this test is about.
    lossy = Faults(loss=0.1, delay_s=0.1 / LOSSY_SPEEDUP)

    def impair(proxy: FaultProxy) -> None:
        for d in Direction:
            proxy.set_faults(d, lossy)

    flight = fly(sitl_rig, request, seed=10, before_daemon=impair, speedup=LOSSY_SPEEDUP)
    wait_until(lambda: window_record(flight.records()) is not None, "the window check at G",
               150.0)
    at_g = window_record(flight.records())
    assert at_g is not None
    up, down = flight.proxy.counters(Direction.UP), flight.proxy.counters(Direction.DOWN)
    assert up.dropped > 0 and down.dropped > 0  # the faults were there
    loss = f"{down.dropped} of {down.received} down, {up.dropped} of {up.received} up lost"
    (event,) = [e for e in at_g["events"] if "window" in e]
    if "missed" in event:
        reliability.record("link", "10 % loss + 100 ms one-way latency, both ways", "went around")
    assert "window met at G" in event, f"{event} ({loss})"
    wait_until(lambda: "landed and stopped" in flight.daemon_log(), "the stop on the runway",
               90.0)
    # The daemon's "landed and stopped" rests on the autopilot's estimate: the plant's
    # heartbeats must not report a crash, and its truth must be at rest on the runway.
    assert_not_crashed(flight.gcs)
    assert_stopped_on_runway(flight.gcs, 10.0)
    reliability.record("link", "10 % loss + 100 ms one-way latency, both ways", "landed")


@pytest.mark.integration
def test_total_telemetry_loss_hands_back_to_loiter_and_the_return_does_not_resume(
        sitl_rig: Rig, request: pytest.FixtureRequest, reliability: Reliability) -> None:
    flight = fly(sitl_rig, request, seed=11)
    flight.wait_phase({"pattern"})
    t_black = time.time()
    flight.proxy.blackout(True, Direction.DOWN)  # telemetry only: commands still reach it
    wait_until(lambda: flight.gcs.plant_mode() == LOITER, "the hand-back to LOITER", 15.0)
    t_loiter = time.time()
    # The monotonic timeout cannot fire early: the hand-back came after CW_TLM_TIMEOUT (2 s).
    (hand_back, *_) = flight.mode_requests_since(t_black, LOITER)
    sent_at = next(t for t, m in flight.proxy.tap.messages[Direction.UP]
                   if m is hand_back)
    assert sent_at - t_black >= 2.0 - 0.05
    # Nothing steered on anything but the telemetry that got through before the link went
    # dark (a loaded machine may still have had some queued), nothing sent after the hand-back.
    last_fix = max(m.time_boot_ms for m in flight.proxy.tap.of_type(
        Direction.DOWN, "GLOBAL_POSITION_INT"))
    assert all(r["t"] * 1000.0 <= last_fix for r in flight.records())
    assert flight.setpoints_since(sent_at) == []
    assert "telemetry lost" in flight.daemon_log()

    flight.proxy.blackout(False)
    t_back = time.time()
    flight.wait_heartbeats(12)
    assert flight.gcs.plant_mode() == LOITER  # handed back: still the pilot's
    assert flight.setpoints_since(t_back) == []
    assert flight.mode_requests_since(t_back, GUIDED) == []
    assert flight.engaged_count() == 1
    reliability.record("link", "telemetry blackout (plant->daemon) mid-pattern", "handed back")
    reliability.record("link", "telemetry returns after a hand-back", "passive")

    # The operator re-engages: another mode was set (LOITER, by the hand-back), now GUIDED.
    flight.gcs.set_mode(GUIDED)
    wait_until(lambda: flight.engaged_count() == 2, "the re-engagement", 20.0)
    t_again = time.time()
    wait_until(lambda: flight.setpoints_since(t_again) != [], "setpoints again", 20.0)
    assert flight.records()[-1]["phase"] == "entry"  # a fresh plan, not the old pattern
    assert t_loiter < t_again


@pytest.mark.integration
def test_hand_back_lost_in_a_total_blackout_is_applied_when_the_link_returns(
        sitl_rig: Rig, request: pytest.FixtureRequest, reliability: Reliability) -> None:
    """Both directions dark: the LOITER request cannot reach the autopilot, which keeps
    flying its last GUIDED targets (they never time out). When the link returns the daemon
    must still leave the aircraft in the defined state: LOITER, not stale GUIDED."""
    flight = fly(sitl_rig, request, seed=12)
    flight.wait_phase({"pattern"})
    flight.proxy.blackout(True)
    wait_until(lambda: "hand-back to mode 12 not accepted (TIMEOUT)" in flight.daemon_log(),
               "every attempt of the hand-back to time out", 30.0)
    assert flight.gcs.plant_mode() == GUIDED  # it never arrived
    flight.proxy.blackout(False)
    t_back = time.time()
    wait_until(lambda: flight.gcs.plant_mode() == LOITER, "LOITER after the link returned", 20.0)
    assert flight.setpoints_since(t_back) == []
    flight.wait_heartbeats(8)
    assert flight.gcs.plant_mode() == LOITER
    assert flight.engaged_count() == 1
    reliability.record("link", "blackout both ways past the hand-back's retries", "handed back")
