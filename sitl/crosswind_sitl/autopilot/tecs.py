"""TECS-like energy control (after ArduPilot AP_TECS) and the pitch -> elevator loop.

Specific energies: potential SPE = g h, kinetic SKE = V^2 / 2. Throttle controls the total
STE = SPE + SKE (feed-forward from the demanded energy rate plus a PI on the energy error);
pitch controls the balance SEB = SPE (2 - w) - SKE w, w = TECS_SPDWEIGHT. Height demand
steps are rate limited to TECS_CLMB_MAX / TECS_SINK_MAX and that limited slope is the only
feed-forward, given only while the remaining step is large: a demand that stays near the
aircraft (ArduPlane 4.6's slewed GUIDED altitude, see guided.py) therefore gives a climb rate
of only (demand - height) / TECS_TIME_CONST.
The base throttle stays within THR_MIN..THR_MAX in flight: THR_MIN is the floor a
differential-thrust airframe needs for yaw authority (config/sitl/autopilot.yaml, docs/plant.md),
so a descent below what the floor's glide allows is flown by pitch (energy balance) and the
airframe's and windmilling propellers' drag, its excess shared between height and speed.
In the flare (``flare=True``) throttle is idle and pitch holds the TECS_LAND_SINK sink rate,
no lower than LAND_PITCH_DEG (ArduPlane AP_Landing flare). Underspeed (AP_TECS
_detect_underspeed: below 0.9 AIRSPEED_MIN with the throttle already at 95 % of THR_MAX, and
held while below the height demand) gives full throttle and hands pitch to speed (w = 2); it
is off while ``landing`` (AUTO's NAV_LAND, or a GUIDED altitude target below LAND_FLARE_ALT),
as ArduPlane turns it off in auto-landing; then pitch uses TECS_LAND_SPDWGT instead of
TECS_SPDWEIGHT, and ``idle`` (the GUIDED final descent) lowers the throttle floor to 0.
LAND_OPTIONS 1 (ArduPlane's bit 0) keeps THR_MIN in the flare and the final descent instead.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from crosswind_sitl.autopilot.lateral import GRAVITY_MSS, clamp
from crosswind_sitl.autopilot.params import AutopilotParams


class TecsOutput(NamedTuple):
    """One TECS step (a NamedTuple: built every physics step, cheaper than a dataclass)."""

    pitch_dem_rad: float
    throttle: float  # base throttle in [0, 1]
    climb_dem_mps: float
    underspeed: bool


class Tecs:
    """Height and airspeed demands -> pitch demand and base throttle."""

    __slots__ = (
        "_flare_pitch",
        "_hgt_dem_lim",
        "_integ_pitch",
        "_integ_thr",
        "_last_tas",
        "_last_throttle",
        "_params",
        "_spd_dem_lim",
        "_underspeed",
        "_vdot",
    )

    def __init__(self, params: AutopilotParams) -> None:
        self._params = params
        self.reset()

    def reset(self) -> None:
        self._hgt_dem_lim: float | None = None
        self._spd_dem_lim: float | None = None
        self._last_tas: float | None = None
        self._vdot = 0.0
        self._integ_thr = 0.0
        self._integ_pitch = 0.0
        self._flare_pitch: float | None = None
        self._last_throttle = 0.0
        self._underspeed = False

    def update(
        self,
        hgt_dem_m: float,
        hgt_m: float,
        climb_rate_mps: float,
        spd_dem_mps: float,
        airspeed_mps: float,
        roll_rad: float,
        pitch_rad: float,
        dt: float,
        flare: bool = False,
        landing: bool = False,
        idle: bool = False,
    ) -> TecsOutput:
        """One step. ``landing``: on a final descent to the runway (no underspeed, pitch
        weight TECS_LAND_SPDWGT); ``idle``: the base-throttle floor is 0 instead of THR_MIN;
        ``flare``: idle throttle, pitch holds TECS_LAND_SINK."""
        p = self._params.values
        g = GRAVITY_MSS
        tc = p["TECS_TIME_CONST"]
        clmb_max, sink_max = p["TECS_CLMB_MAX"], p["TECS_SINK_MAX"]
        tas = max(airspeed_mps, 1.0)

        # Airspeed rate, first-order filtered (the estimator gives no acceleration).
        if self._last_tas is not None and dt > 0.0:
            raw = (airspeed_mps - self._last_tas) / dt
            self._vdot += (raw - self._vdot) * min(1.0, dt / 0.5)
        self._last_tas = airspeed_mps

        # Height demand rate limiter. Its slope is the climb feed-forward only while a large
        # step is being worked off (gap beyond what the proportional term alone would ask at
        # the limit): small steps, like a demand re-anchored near the aircraft, get none.
        prev = hgt_m if self._hgt_dem_lim is None else self._hgt_dem_lim
        step = clamp(hgt_dem_m - prev, -sink_max * dt, clmb_max * dt)
        self._hgt_dem_lim = prev + step
        gap = hgt_dem_m - self._hgt_dem_lim
        large = gap > clmb_max * tc or gap < -sink_max * tc
        hgt_rate_ff = step / dt if (large and dt > 0.0) else 0.0
        climb_dem = clamp(
            hgt_rate_ff + (self._hgt_dem_lim - hgt_m) / tc, -sink_max, clmb_max
        )

        # Airspeed demand, slewed at 1 m/s^2 like TECS's TAS rate limit.
        sprev = airspeed_mps if self._spd_dem_lim is None else self._spd_dem_lim
        self._spd_dem_lim = sprev + clamp(spd_dem_mps - sprev, -1.0 * dt, 1.0 * dt)
        vdot_dem = clamp((self._spd_dem_lim - airspeed_mps) / tc, -1.0, 1.0)

        if flare:
            return self._flare(climb_rate_mps, tas, pitch_rad, dt)
        self._flare_pitch = None

        thr_min = self._flare_throttle() if idle else p["THR_MIN"] / 100.0
        thr_max = p["THR_MAX"] / 100.0
        slow = airspeed_mps < 0.9 * p["AIRSPEED_MIN"] and self._last_throttle >= 0.95 * thr_max
        underspeed = not landing and (
            slow or (self._underspeed and hgt_m < self._hgt_dem_lim)
        )
        self._underspeed = underspeed
        # Underspeed hands pitch to speed; a final descent uses the landing weight.
        weight = p["TECS_LAND_SPDWGT"] if landing else p["TECS_SPDWEIGHT"]
        w = 2.0 if underspeed else weight
        spe_w, ske_w = min(2.0 - w, 1.0), min(w, 1.0)

        spe_err = g * (self._hgt_dem_lim - hgt_m)
        ske_err = 0.5 * (self._spd_dem_lim**2 - airspeed_mps**2)
        spedot_dem, skedot_dem = g * climb_dem, tas * vdot_dem
        spedot, skedot = g * climb_rate_mps, tas * self._vdot

        # Throttle: total energy.
        stedot_max, stedot_min = g * clmb_max, -g * p["TECS_SINK_MIN"]
        stedot_dem = clamp(spedot_dem + skedot_dem, stedot_min, stedot_max)
        cos_phi = math.cos(roll_rad)
        stedot_dem += p["TECS_RLL2THR"] * (1.0 / clamp(cos_phi * cos_phi, 0.1, 1.0) - 1.0)
        k_ste2thr = (thr_max - thr_min) / (tc * (stedot_max - stedot_min))
        ste_err = spe_err + ske_err
        stedot_err = stedot_dem - (spedot + skedot)
        ff = p["TRIM_THROTTLE"] / 100.0 + stedot_dem / (stedot_max - stedot_min) * (
            thr_max - thr_min
        )
        unlimited = ff + k_ste2thr * (ste_err + stedot_err * p["TECS_THR_DAMP"])
        if underspeed:
            throttle = thr_max
        else:
            out = unlimited + self._integ_thr
            if not ((out >= thr_max and ste_err > 0) or (out <= thr_min and ste_err < 0)):
                self._integ_thr += ste_err * p["TECS_INTEG_GAIN"] * k_ste2thr * dt
                self._integ_thr = clamp(self._integ_thr, -0.3, 0.3)
            throttle = clamp(unlimited + self._integ_thr, thr_min, thr_max)

        # Pitch: energy balance.
        seb_err = spe_err * spe_w - ske_err * ske_w
        sebdot_dem = spedot_dem * spe_w - skedot_dem * ske_w
        sebdot_err = sebdot_dem - (spedot * spe_w - skedot * ske_w)
        gain_inv = tas * g
        pmin = math.radians(p["PTCH_LIM_MIN_DEG"])
        pmax = math.radians(p["PTCH_LIM_MAX_DEG"])
        unc = (seb_err / tc + sebdot_dem + sebdot_err * p["TECS_PTCH_DAMP"] / tc) / gain_inv
        out = unc + self._integ_pitch
        if not ((out >= pmax and seb_err > 0) or (out <= pmin and seb_err < 0)):
            self._integ_pitch += seb_err * p["TECS_INTEG_GAIN"] / gain_inv * dt
            self._integ_pitch = clamp(self._integ_pitch, pmin, pmax)
        pitch_dem = clamp(unc + self._integ_pitch, pmin, pmax)
        self._last_throttle = throttle
        return TecsOutput(pitch_dem, throttle, climb_dem, underspeed)

    def _flare(self, climb_rate_mps: float, tas: float, pitch_rad: float, dt: float) -> TecsOutput:
        """Idle (or THR_MIN, LAND_OPTIONS); pitch integrates the sink-rate error (holds
        TECS_LAND_SINK)."""
        p = self._params.values
        if self._flare_pitch is None:
            self._flare_pitch = pitch_rad
        climb_dem = -p["TECS_LAND_SINK"]
        err = climb_dem - climb_rate_mps  # positive: sinking too fast -> raise the nose
        # Pitch rate of roughly g/V per unit error: the flight-path response to pitch.
        self._flare_pitch += err / tas * dt * 2.0
        pmax = math.radians(p["PTCH_LIM_MAX_DEG"])
        pland = math.radians(p["LAND_PITCH_DEG"])
        self._flare_pitch = clamp(self._flare_pitch, pland, pmax)
        pitch_dem = clamp(self._flare_pitch + 0.5 * err / tas, pland, pmax)
        throttle = self._flare_throttle()
        self._last_throttle, self._underspeed = throttle, False
        return TecsOutput(pitch_dem, throttle, climb_dem, False)

    def _flare_throttle(self) -> float:
        """Base throttle of the flare and the final descent: idle, or THR_MIN with ArduPlane's
        LAND_OPTIONS bit 0 (ArduPlane's servos.cpp outputs THR_MIN instead of zero in the flare),
        which keeps both motors running so a roll correction can push as well as pull."""
        p = self._params.values
        return p["THR_MIN"] / 100.0 if p["LAND_OPTIONS"] >= 1.0 else 0.0


class PitchController:
    """Pitch demand -> elevator (positive nose down), PID scaled with cruise / airspeed."""

    __slots__ = ("_integ", "_params")

    def __init__(self, params: AutopilotParams) -> None:
        self._params = params
        self._integ = 0.0

    def reset(self) -> None:
        self._integ = 0.0

    def update(
        self, pitch_dem_rad: float, pitch_rad: float, pitch_rate: float, airspeed_mps: float,
        dt: float,
    ) -> float:
        p = self._params.values
        # Elevator effectiveness grows with dynamic pressure: scale gains like ArduPlane's
        # speed scaler (cruise / airspeed), bounded.
        scaler = clamp(p["AIRSPEED_CRUISE"] / max(airspeed_mps, 1.0), 0.5, 2.0)
        err = pitch_dem_rad - pitch_rad
        emax = math.radians(p["ELEV_MAX_DEG"])
        imax = p["PTCH2ELEV_IMAX"]
        self._integ = clamp(self._integ + p["PTCH2ELEV_I"] * err * scaler * dt, -imax, imax)
        nose_up = scaler * (p["PTCH2ELEV_P"] * err - p["PTCH2ELEV_D"] * pitch_rate) + self._integ
        return clamp(math.radians(p["ELEV_TRIM_DEG"]) - nose_up, -emax, emax)
