"""``crosswind-sitl``: the SITL plant behind MAVLink endpoints, paced against the wall clock.

Example: ``crosswind-sitl --endpoint tcp:127.0.0.1:5760 --wind 3,270 --speedup 5``. Prints one
line ``crosswind-sitl ready: <bound endpoints>`` on stdout once every endpoint is listening,
and stops cleanly on SIGINT / SIGTERM.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import re
import signal
import sys
from collections.abc import Sequence
from typing import Any

DEFAULT_ENDPOINT = "tcp:127.0.0.1:5760"
_LIST_OPTIONS = ("--home", "--wind", "--airborne")
_NUMBER_LIST = re.compile(r"^-[\d.][\d.,eE+-]*$")


class CliError(ValueError):
    """A command-line value that breaks its rule; the message names the option."""


def _floats(option: str, text: str, counts: tuple[int, ...], names: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise CliError(f"{option} {text!r}: must be {names} (numbers)") from None
    if len(values) not in counts or not all(math.isfinite(v) for v in values):
        raise CliError(f"{option} {text!r}: must be {names}")
    return values


def join_negative_lists(argv: Sequence[str]) -> list[str]:
    """``--home -35.3,149.1,584`` -> ``--home=-35.3,149.1,584``: argparse would take a value
    starting with '-' for an option (southern latitudes, western longitudes, wind 0,-90)."""
    out: list[str] = []
    it = iter(argv)
    for token in it:
        if token in _LIST_OPTIONS:
            value = next(it, None)
            if value is not None and _NUMBER_LIST.match(value):
                out.append(f"{token}={value}")
                continue
            out.append(token)
            if value is not None:
                out.append(value)
            continue
        out.append(token)
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="crosswind-sitl", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config-dir", default="config/sitl", help="plant configuration (YAML)")
    p.add_argument("--home", metavar="LAT,LON,ALT", help="home: degrees, metres AMSL")
    p.add_argument("--wind", metavar="SPD,DIR_FROM_DEG[,TURB]",
                   help="steady wind m/s, direction it blows from, Dryden W20 m/s (0 off)")
    p.add_argument("--speedup", type=float, default=1.0,
                   help="simulated seconds per wall second (telemetry rates are simulated)")
    p.add_argument("--seed", type=int, default=0, help="seed of the wind and sensor noise")
    p.add_argument("--endpoint", action="append", metavar="SCHEME:HOST:PORT",
                   help=f"udpin | udpout | tcp, repeatable (default {DEFAULT_ENDPOINT})")
    p.add_argument("--airborne", metavar="N,E,ALT,COURSE,AIRSPEED",
                   help="start trimmed in flight: NED m, altitude above home m, course deg, m/s")
    p.add_argument("--mission", metavar="FILE.waypoints", help="QGC WPL 110 mission to load")
    return p


def config_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """SimConfig overrides from --home and --airborne (the wind goes to the live SIM_WIND_*)."""
    out: dict[str, Any] = {}
    if args.home:
        lat, lon, alt = _floats("--home", args.home, (3,), "LAT,LON,ALT")
        out["home"] = {"lat_deg": lat, "lon_deg": lon, "alt_amsl_m": alt}
    if args.airborne:
        n, e, alt, course, airspeed = _floats("--airborne", args.airborne, (5,),
                                              "N,E,ALT,COURSE,AIRSPEED")
        if not alt > 0.0:
            raise CliError(f"--airborne {args.airborne!r}: ALT must be > 0 m above home")
        out["initial"] = {"on_ground": False, "position_ned": [n, e, -alt],
                          "course_deg": course, "airspeed_mps": airspeed}
    return out


async def serve(args: argparse.Namespace) -> int:
    # Imported here so that --help and argument errors answer without loading the plant.
    from crosswind_sitl.endpoint import MavlinkEndpoint
    from crosswind_sitl.endpoint_mission import load_wpl
    from crosswind_sitl.endpoint_sim import WindSetting
    from crosswind_sitl.endpoint_transport import EndpointSpec, Listener, open_endpoint
    from crosswind_sitl.simulator import SimConfig, Simulator

    specs = [EndpointSpec.parse(t) for t in (args.endpoint or [DEFAULT_ENDPOINT])]
    if not (args.speedup > 0.0 and math.isfinite(args.speedup)):
        raise CliError(f"--speedup {args.speedup}: must be a finite number > 0")
    if args.seed < 0:
        raise CliError(f"--seed {args.seed}: must be an integer >= 0")
    # An error the options' values cause names the option, one of the files' names the file.
    options = "/".join(o for o, v in (("--home", args.home), ("--airborne", args.airborne)) if v)
    config = SimConfig.load(args.config_dir, config_overrides(args) or None,
                            overrides_source=options or "overrides")
    sim = Simulator(config, seed=args.seed)
    wind = None
    if args.wind:
        v = _floats("--wind", args.wind, (2, 3), "SPD,DIR_FROM_DEG[,TURB]")
        if v[0] < 0.0 or (len(v) == 3 and v[2] < 0.0):
            raise CliError(f"--wind {args.wind!r}: speed and turbulence must be >= 0")
        wind = WindSetting(v[0], v[1], v[2] if len(v) == 3 else 0.0)
    endpoint = MavlinkEndpoint.for_simulator(sim, speedup=args.speedup, wind=wind)
    if args.mission:
        result = endpoint.mission.load(load_wpl(args.mission))
        if result != 0:
            raise CliError(f"--mission {args.mission}: refused (MAV_MISSION_RESULT {result})")

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    listeners: list[Listener] = []
    try:
        for spec in specs:
            listeners.append(await open_endpoint(endpoint, spec))
        print("crosswind-sitl ready: " + " ".join(lst.describe() for lst in listeners),
              flush=True)
        await endpoint.run_paced(stop, args.speedup)
    finally:
        for lst in listeners:
            await lst.close()
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(join_negative_lists(sys.argv[1:] if argv is None else argv))
    try:
        return asyncio.run(serve(args))
    except (CliError, ValueError, OSError) as exc:
        print(f"crosswind-sitl: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # a second Ctrl-C during shutdown
        with contextlib.suppress(Exception):
            sys.stderr.flush()
        return 130


if __name__ == "__main__":
    sys.exit(main())
