"""``crosswind run`` (the daemon) and ``crosswind check-config`` (validate, plan, exit).

A bad configuration or command-line override (--connection, --state-dir) is reported (file or
option, field, value, why) with exit status 2 before any MAVLink traffic; a fatal error at run
time exits 1 after the hand-back.
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import logging
import pathlib
import signal
import sys

from crosswind.atomicfile import output_dir_problem
from crosswind.guidance.geometry import GuidanceError
from crosswind.mavlink.transport import ConnectionStringError, parse_connection
from crosswind.service import param_schema as ps
from crosswind.service.airdata import high_site_warning
from crosswind.service.config import ConfigError, DaemonConfig, load_config
from crosswind.service.landing_mission import landing_for
from crosswind.service.landing_source import LandingFileError, LoadedLanding


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", required=True, help="daemon YAML (config/crosswind.yaml)")
    parser.add_argument("--connection", help="override mavlink.connection")
    parser.add_argument("--state-dir", help="override state_dir")


def _overridden(args: argparse.Namespace) -> DaemonConfig:
    """The file's configuration with the command line's overrides, each checked as the file's
    own field is (ConfigError naming the option and the value)."""
    cfg = load_config(args.config)
    connection = getattr(args, "connection", None)
    if connection is not None:
        try:
            parse_connection(connection)
        except ConnectionStringError as exc:
            why = str(exc).removeprefix(f"connection string {connection!r}: ")
            raise ConfigError([f"--connection: {connection!r}: {why}"]) from None
        cfg = dataclasses.replace(cfg, mavlink=dataclasses.replace(cfg.mavlink,
                                                                   connection=connection))
    state_dir = getattr(args, "state_dir", None)
    if state_dir is not None:
        cfg = dataclasses.replace(cfg, state_dir=pathlib.Path(state_dir))
    # Whether it is or can be a directory; writable is the daemon's user's business (checked
    # by run, which is that user: check-config may be run by another).
    problem = output_dir_problem(cfg.state_dir, writable=False)
    if problem is not None:
        raise ConfigError([f"{_state_dir_field(args, cfg)}: {problem}"])
    return cfg


def _state_dir_field(args: argparse.Namespace, cfg: DaemonConfig) -> str:
    """Where the state directory came from, and its value, as an error names them."""
    if getattr(args, "state_dir", None) is not None:
        return f"--state-dir: {args.state_dir!r}"
    return f"{cfg.source}: state_dir: {str(cfg.state_dir)!r}"


def _make_state_dir(args: argparse.Namespace, cfg: DaemonConfig) -> str | None:
    """Create the state directory as the daemon would, or say why it cannot be used."""
    try:
        cfg.state_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"{_state_dir_field(args, cfg)}: cannot create it: {exc.strerror or exc}"
    problem = output_dir_problem(cfg.state_dir)
    return None if problem is None else f"{_state_dir_field(args, cfg)}: {problem}"


def load_all(args: argparse.Namespace) -> tuple[DaemonConfig, LoadedLanding]:
    """Config + landing + a trial plan with the default parameters; raises with a message."""
    cfg = _overridden(args)
    from crosswind.service.signing import load_key

    load_key(cfg)  # a bad key file is a configuration error, found before any traffic
    landing = landing_for(cfg)[0]  # the YAML, WPL or (checked at engagement) mission source
    specs = ps.build_specs(landing.spec, landing.limits, cfg.policies)
    s = ps.landing_settings(ps.defaults(specs), landing.spec, landing.limits)
    ps.make_landing_controller(s)
    return cfg, landing


def _load_or_report(args: argparse.Namespace) -> tuple[DaemonConfig, LoadedLanding] | None:
    try:
        return load_all(args)
    except ConfigError as exc:
        for problem in exc.problems:
            print(f"crosswind: {problem}", file=sys.stderr)
    except (LandingFileError, GuidanceError) as exc:
        print(f"crosswind: {exc}", file=sys.stderr)
    return None


def run_check(args: argparse.Namespace) -> int:
    loaded = _load_or_report(args)
    if loaded is None:
        return 2
    cfg, landing = loaded
    print(f"{cfg.source}: OK: {landing.spec.name}, connection {cfg.mavlink.connection}, "
          f"component {cfg.mavlink.component_id}, state in {cfg.state_dir}")
    warning = high_site_warning(landing.spec.runway_alt_amsl_m)
    if warning is not None:  # not an error: the file is valid, the site needs a setting
        print(f"{cfg.source}: warning: {warning.removeprefix('crosswind: ')}", file=sys.stderr)
    return 0


def run(args: argparse.Namespace) -> int:
    loaded = _load_or_report(args)
    if loaded is None:
        return 2
    cfg, _ = loaded
    problem = _make_state_dir(args, cfg)  # the daemon's first act, a configuration error
    if problem is not None:
        print(f"crosswind: {problem}", file=sys.stderr)
        return 2
    logging.basicConfig(level=cfg.log_level.upper(), stream=sys.stdout,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    from crosswind.service.daemon import Daemon

    async def main() -> int:
        daemon = Daemon(cfg)
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGTERM, signal.SIGINT):
            loop.add_signal_handler(sig, daemon.stop)
        return await daemon.run()

    return asyncio.run(main())
