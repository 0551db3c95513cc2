"""`cosim trim`: trim the JSBSim stand-in in steady level flight and print the operating point.

The airspeed, the altitude (above the flat ground at sea level, `GROUND_ALTITUDE_M`) and the `--json`
path are checked before JSBSim is loaded; a JSON that cannot be written at the end is named (exit 1).
"""

import math
import sys
from pathlib import Path

import numpy as np

from cosim.aircraft import KNOWN_AIRCRAFT, TrimPoint
from cosim.commands.outputs import Outputs, check_file
from cosim.errors import UsageError
from cosim.jsonio import write_json

GROUND_ALTITUDE_M = 0.0
"""Height of the stand-in's flat ground above sea level (`aircraft/osprey/reset00.xml`, elevation 0)."""


def add_arguments(parser) -> None:
    parser.add_argument("--aircraft", default="osprey", help=f"one of {', '.join(KNOWN_AIRCRAFT)}")
    parser.add_argument("--airspeed-mps", type=float, default=25.0, help="true airspeed, m/s (default 25)")
    parser.add_argument("--altitude-m", type=float, default=60.0, help="altitude above sea level, m (default 60)")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="also write the trim as JSON")


def format_trim(trim: TrimPoint) -> str:
    e, t, a, r = trim.u_si
    lines = [
        f"trim at {trim.airspeed_mps:.3f} m/s, {trim.altitude_m:.2f} m",
        f"  alpha0   {trim.alpha_rad: .5f} rad ({np.degrees(trim.alpha_rad): .3f} deg)",
        f"  theta0   {trim.theta_rad: .5f} rad ({np.degrees(trim.theta_rad): .3f} deg)",
        f"  elevator {e: .5f} rad ({np.degrees(e): .3f} deg, + = trailing edge down)",
        f"  aileron  {a: .5f} rad ({np.degrees(a): .3f} deg)",
        f"  rudder   {r: .5f} rad ({np.degrees(r): .3f} deg)",
        f"  thrust   {t: .4f} N",
        "  residual accelerations:",
    ]
    lines += [f"    {name:10s} {value: .3e}" for name, value in trim.residuals.items()]
    return "\n".join(lines)


def check_arguments(args) -> None:
    if not (math.isfinite(args.airspeed_mps) and args.airspeed_mps > 0.0):
        raise UsageError(f"--airspeed-mps must be a positive number, got {args.airspeed_mps}")
    if not (math.isfinite(args.altitude_m) and args.altitude_m > GROUND_ALTITUDE_M):
        raise UsageError(f"--altitude-m must be above the ground ({GROUND_ALTITUDE_M:g} m above sea level), "
                         f"got {args.altitude_m}")
    if args.aircraft not in KNOWN_AIRCRAFT:
        raise UsageError(f"--aircraft must be one of {', '.join(KNOWN_AIRCRAFT)}, got {args.aircraft!r}")
    if args.json is not None:
        check_file(args.json, "--json")


def run(args) -> int:
    check_arguments(args)
    from cosim.plants.fdm import JSBSimFDM

    trim = JSBSimFDM(args.aircraft).trim(args.airspeed_mps, args.altitude_m)
    print(format_trim(trim))
    outputs = Outputs()
    if args.json is not None:
        outputs.write("trim (JSON)", "--json", args.json, lambda: write_json(args.json, trim.to_dict(), indent=1))
    print("\n".join(outputs.lines()))
    if outputs.failed:
        print(f"cosim trim: could not write {'; '.join(outputs.failed)}", file=sys.stderr)
        return 1
    return 0
