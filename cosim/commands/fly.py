"""`cosim fly`: trim, fly the reference manoeuvre under the controller, stream, summarise.

Pacing: `--speed 1` is real time, `--speed 0` as fast as possible. Without `--speed`, the flight runs in
real time when a live rerun viewer (spawn/connect) or a MAVLink ground station is attached, and as fast as
possible otherwise. A progress bar runs when not in real time.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import os
import sys
from pathlib import Path

from cosim import config as cfg
from cosim import paper_data
from cosim.environment.gust import DIRECTIONS_NED, GUST_START_S, CosineGust
from cosim.environment.turbulence import TURBULENCE_LEVELS
from cosim.errors import UsageError
from cosim.jsonio import write_json
from cosim.sinks.mavlink_device import DEFAULT_URL as DEFAULT_MAVLINK_URL
from cosim.slots import OUTPUT_SYMBOLS


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--plant", default="jsbsim", help="|".join(cfg.PLANTS) + ": the stand-in (default) or the paper's Eq. 39-42")
    p.add_argument("--aircraft", default="osprey", help="JSBSim config under aircraft/ (default osprey)")
    p.add_argument("--duration", dest="duration_s", type=float, default=30.0, metavar="S",
                   help="simulated seconds (30)")
    p.add_argument("--control-rate-hz", type=float, default=cfg.DEFAULT_CONTROL_RATE_HZ,
                   help="controller rate (%(default)g; the paper's gains need >= 300)")
    p.add_argument("--fdm-rate-hz", type=float, default=cfg.DEFAULT_FDM_RATE_HZ,
                   help="JSBSim / plant rate, a whole multiple of the controller rate (%(default)g)")
    p.add_argument("--controller", default="rise-adaptive", help="|".join(cfg.CONTROLLERS) + " (default rise-adaptive)")
    p.add_argument("--self-tune", action="store_true", help="self-tuning K and beta, Eqs. (37)-(38)")
    p.add_argument("--gust", action="store_true", help="the paper's 1-cos gust (Eq. 42)")
    p.add_argument("--gust-magnitude-mps", type=float, default=paper_data.GUST_U_DS_MPS, help="U_ds (%(default)g)")
    p.add_argument("--gust-length-m", type=float, default=paper_data.GUST_H_M,
                   help="H, the distance to the peak (%(default)g)")
    p.add_argument("--gust-start-s", type=float, default=GUST_START_S, help="sim time it starts (%(default)g)")
    p.add_argument("--gust-direction", default="down", help="|".join(DIRECTIONS_NED) + " (air motion)")
    p.add_argument("--turbulence", default=None, help="|".join(TURBULENCE_LEVELS) + " (JSBSim Milspec/Tustin)")
    p.add_argument("--snr-db", action="append", default=[], metavar="CH=DB",
                   help=f"noise SNR on channel {'|'.join(OUTPUT_SYMBOLS)}, e.g. v=20 (default) or q=30; inf turns it off")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--speed", type=float, default=None, help="1 real time, 0 as fast as possible")
    p.add_argument("--rerun", default=None, help="spawn|connect[=URL]|save=PATH|off")
    p.add_argument("--mavlink", default=DEFAULT_MAVLINK_URL, help="pymavlink device string, or off")
    p.add_argument("--mavlink-key", type=Path, default=None, metavar="FILE",
                   help="MAVLink 2 signing: FILE holds the passphrase (as MAVProxy's 'signing setup')")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the summary as JSON")
    p.add_argument("--plots", type=Path, default=None, metavar="DIR", help="write PNGs of the traces")


def parse_snr(items: list[str]) -> tuple[float, ...]:
    """`['v=20', 'q=inf']` -> SNRs in dB in `[q, v, p, r]` order, the paper's defaults elsewhere."""
    snr = list(cfg.PAPER_SNR_DB)
    for item in items:
        channel, _, value = item.partition("=")
        try:
            slot = OUTPUT_SYMBOLS.index(channel.strip())
            snr[slot] = float(value)
        except ValueError:
            raise UsageError(f"--snr-db takes CH=DB with CH one of {', '.join(OUTPUT_SYMBOLS)} and DB a number "
                             f"or inf; got {item!r}")
        if math.isnan(snr[slot]):
            raise UsageError(f"--snr-db {item}: an SNR must be a number of dB or inf, not NaN")
    return tuple(snr)


def config_from_args(args) -> cfg.FlightConfig:
    gust = CosineGust(args.gust_magnitude_mps, args.gust_length_m, args.gust_start_s,
                      args.gust_direction) if args.gust else None
    base = cfg.FlightConfig()
    return cfg.FlightConfig(
        plant=args.plant, aircraft=args.aircraft, duration_s=args.duration_s,
        control_rate_hz=args.control_rate_hz, fdm_rate_hz=args.fdm_rate_hz, controller=args.controller,
        gains=dataclasses.replace(base.gains, self_tune=args.self_tune), gust=gust,
        turbulence=args.turbulence, snr_db=parse_snr(args.snr_db), seed=args.seed,
        speed=0.0 if args.speed is None else args.speed,
    )


def build_observers(args, config):
    """The rerun and MAVLink observers the options ask for, and the pacing they imply."""
    from cosim.sinks.mavlink_signing import load_key
    from cosim.sinks.mavlink_sink import MavlinkSink, parse_mavlink_url
    from cosim.sinks.rerun_sink import RerunSink, default_rerun_target, parse_rerun_target

    target = parse_rerun_target(args.rerun) if args.rerun else default_rerun_target(os.environ)
    url = parse_mavlink_url(args.mavlink)  # checked here, before anything flies
    if args.mavlink_key is not None and url is None:
        raise UsageError("--mavlink-key needs a --mavlink link")
    key = None if args.mavlink_key is None else load_key(args.mavlink_key)
    observers = [] if target.kind == "off" else [RerunSink(target)]
    if url is not None:
        observers.append(MavlinkSink(url, key=key))
    live = target.kind in ("spawn", "connect") or url is not None
    speed = (1.0 if live else 0.0) if args.speed is None else args.speed
    return observers, dataclasses.replace(config, speed=speed)


def run(args) -> int:
    from cosim.flight import fly
    from cosim.analysis.metrics import format_summary, summarize
    from cosim.sinks.mavlink_sink import MavlinkSink

    config = config_from_args(args)
    if args.plots is not None and args.plots.exists() and not args.plots.is_dir():
        raise UsageError(f"--plots {args.plots} exists and is not a folder")
    observers, config = build_observers(args, config)
    if config.speed > 0:
        print(f"flying {config.duration_s:g} s at x{config.speed:g} real time (a live viewer or ground station is "
              f"attached; --speed 0 runs as fast as possible)", file=sys.stderr)
    if config.speed == 0:
        with _progress_bar(config) as update:
            result = fly(config, observers, progress=update)
    else:
        result = fly(config, observers)
    summary = summarize(result.recording, config, result.wall_s)
    for sink in observers:
        if isinstance(sink, MavlinkSink):
            summary["mavlink"] = sink.link_summary()
    summary["settings"] = settings_of(config)
    print(format_summary(summary))
    if args.json:
        write_json(args.json, summary)
        print(f"summary written to {args.json}")
    if args.plots:
        from cosim.analysis.plots import write_plots

        paths = write_plots(result.recording, args.plots, title=f"cosim fly --plant {config.plant}")
        print(f"plots written to {args.plots}/ ({', '.join(p.name for p in paths)})")
    if result.outcome.status != "completed":
        print(f"cosim fly: {result.outcome.message}; the data up to then were kept", file=sys.stderr)
        return 1
    if summary["envelope"]["degraded"]:  # exit 0 means completed, not fine: README
        print("cosim fly: completed, but degraded: tracking left the envelope after an accepted gain change",
              file=sys.stderr)
    return 0


def settings_of(config: cfg.FlightConfig) -> dict:
    """The config as plain JSON values."""
    out = {}
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value):
            value = {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in vars(value).items()}
        out[f.name] = list(value) if isinstance(value, tuple) else value
    out["control_dt_s"], out["fdm_dt_s"] = config.control_dt_s, config.fdm_dt_s
    return out


@contextlib.contextmanager
def _progress_bar(config: cfg.FlightConfig):
    """A tqdm bar over the ticks; yields the per-tick callback (it redraws every 0.5 % of the run)."""
    from tqdm import tqdm

    step = max(1, config.n_ticks // 200)
    with tqdm(total=config.n_ticks, unit="tick", unit_scale=True, desc=f"fly {config.plant}", leave=False,
              mininterval=0.5, file=sys.stderr) as bar:
        def update(k: int) -> None:
            if (k + 1) % step == 0:
                bar.update(step)

        yield update
