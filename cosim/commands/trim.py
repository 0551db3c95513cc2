"""`cosim trim`: trim the JSBSim stand-in in steady level flight and print the operating point."""

from pathlib import Path

import numpy as np

from cosim.aircraft import KNOWN_AIRCRAFT, TrimPoint
from cosim.errors import UsageError
from cosim.jsonio import write_json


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


def run(args) -> int:
    if not (args.airspeed_mps > 0.0):
        raise UsageError(f"--airspeed-mps must be positive, got {args.airspeed_mps}")
    from cosim.plants.fdm import JSBSimFDM

    trim = JSBSimFDM(args.aircraft).trim(args.airspeed_mps, args.altitude_m)
    print(format_trim(trim))
    if args.json is not None:
        write_json(args.json, trim.to_dict(), indent=1)
    return 0
