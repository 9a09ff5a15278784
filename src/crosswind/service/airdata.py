"""Air data at the MAVLink edge: how far true airspeed is from equivalent airspeed at a site.

ArduPlane's airspeeds (VFR_HUD, GUIDED_CHANGE_SPEED, AIRSPEED_MIN/MAX) are equivalent airspeed
(EAS); crosswind's geometry takes them as true airspeed (TAS), which the bundled plant flies
(docs/operations.md section 3: not converted yet). TAS = EAS sqrt(rho0 / rho): ISA troposphere,
rho / rho0 = (1 - 2.25577e-5 h)^4.2559 with h in metres AMSL.
"""

from __future__ import annotations

import math

WARN_RATIO = 1.05
"""From this TAS/EAS ratio on (about 1,000 m AMSL) the gap is worth a warning: 5 % more
ground speed is ~10 % more turn radius (eq. 12 goes with its square)."""


def tas_per_eas(alt_amsl_m: float) -> float:
    """TAS / EAS in the ISA troposphere at ``alt_amsl_m`` (1 at sea level, 1.21 at 3,840 m)."""
    if not (math.isfinite(alt_amsl_m) and -1_000.0 <= alt_amsl_m <= 11_000.0):
        raise ValueError(f"alt_amsl_m: {alt_amsl_m!r}: must be within [-1000, 11000] m (ISA "
                         "troposphere)")
    return float((1.0 - 2.25577e-5 * alt_amsl_m) ** (-4.2559 / 2.0))


def high_site_warning(runway_alt_amsl_m: float) -> str | None:
    """The operator's warning for a runway where TAS exceeds EAS by WARN_RATIO or more."""
    k = tas_per_eas(runway_alt_amsl_m)
    if k < WARN_RATIO:
        return None
    # Advice, not an instruction: the bundled plant flies TAS (nothing to do in the SITL), a
    # real ArduPlane EAS (docs/operations.md section 3 says what to set).
    return (f"crosswind: runway {runway_alt_amsl_m:.0f} m AMSL: TAS = {k:.2f} x EAS; crosswind "
            f"takes airspeeds as TAS, ArduPlane's are EAS: see operations section 3")


__all__ = ["WARN_RATIO", "high_site_warning", "tas_per_eas"]
