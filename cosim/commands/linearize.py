"""`cosim linearize`: linearise the stand-in at trim (jsbsim.FGLinearization) and compare with the paper's Eq. (40).

The `--json` path is checked before JSBSim is loaded; a JSON that cannot be written at the end is named (exit 1).
"""

import sys
from pathlib import Path

import numpy as np

from cosim import paper_data
from cosim.aircraft import KNOWN_AIRCRAFT
from cosim.commands.outputs import Outputs, check_file
from cosim.errors import UsageError
from cosim.jsonio import write_json
from cosim.slots import INPUT_SYMBOLS, STATE_NAMES

NOTES = {
    ("A_lon", 0, 1): "dv/dalpha = g - (qS/m) dCD/dalpha: above g only with dCD/dalpha < 0, which the cambered polar "
                     "gives physically (its minimum-drag CL lies above the trim CL)",
    ("A_lon", 0, 3): "-g cos(gamma0 - ...): JSBSim's exact gravity term vs the paper's -9.81",
}


def add_arguments(parser) -> None:
    parser.add_argument("--aircraft", default="osprey", help=f"one of {', '.join(KNOWN_AIRCRAFT)}")
    parser.add_argument("--json", type=Path, default=None, metavar="PATH", help="also write the comparison as JSON")


def _entry_lines(name: str, entry: dict, rows: tuple[str, ...], cols: tuple[str, ...]) -> list[str]:
    from cosim.analysis.linearization import entry_tolerance

    lines = [f"{name}: paper / stand-in / abs error / rel error"]
    paper = np.array(entry["paper"])
    tol = entry_tolerance(paper)
    for i, row in enumerate(rows):
        for j, col in enumerate(cols):
            p, s = entry["paper"][i][j], entry["standin"][i][j]
            mark = "ok" if entry["ok"][i][j] else "OUT"
            note = NOTES.get((name, i, j))
            rel = f"{abs(s - p) / abs(p): 8.1%}" if p != 0.0 else "       -"
            lines.append(f"  {'d' + row + '/d' + col:22s} {p: 9.4f} {s: 9.4f} {abs(s - p): 8.4f} "
                         f"{rel}  (tol {tol[i, j]:.3f}) {mark}"
                         + (f"  [{note}]" if note else ""))
    return lines


def _mode_lines(modes: dict) -> list[str]:
    lines = ["modes: paper | stand-in"]
    for name in ("short_period", "phugoid", "roll", "dutch_roll", "spiral"):
        p, s = modes["paper"].get(name), modes["standin"].get(name)
        if p is None or s is None:
            lines.append(f"  {name:12s} not identified")
        elif "wn_rps" in p:
            lines.append(f"  {name:12s} wn {p['wn_rps']:.4f} rad/s, zeta {p['damping']:.4f} | "
                         f"wn {s['wn_rps']:.4f} rad/s, zeta {s['damping']:.4f}")
        else:
            lines.append(f"  {name:12s} lambda {p['eigenvalues'][0][0]: .4f} (tau {p['time_constants_s'][0]: .2f} s) | "
                         f"lambda {s['eigenvalues'][0][0]: .4f} (tau {s['time_constants_s'][0]: .2f} s)")
    lines.append("  (a negative tau is a divergence: time to grow by e)")
    return lines


def run(args) -> int:
    if args.aircraft not in KNOWN_AIRCRAFT:
        raise UsageError(f"--aircraft must be one of {', '.join(KNOWN_AIRCRAFT)}, got {args.aircraft!r}")
    if args.json is not None:
        check_file(args.json, "--json")
    from cosim.analysis.linearization import compare, linearize_at_trim
    from cosim.plants.fdm import JSBSimFDM

    fdm = JSBSimFDM(args.aircraft)
    trim = fdm.trim(paper_data.V0_MPS, paper_data.ALTITUDE_M)
    model = linearize_at_trim(fdm, trim)
    result = compare(model)
    lon, lat = STATE_NAMES[0:4], STATE_NAMES[4:8]
    lines = ["linearisation: jsbsim.FGLinearization at the 25 m/s, 60 m trim; full Jacobians compared with the "
             "paper's A + df/dx"]
    lines += _entry_lines("A_lon", result["entries"]["A_lon"], lon, lon)
    lines += _entry_lines("A_lat", result["entries"]["A_lat"], lat, lat)
    lines += _entry_lines("B_lat", result["entries"]["B_lat"], lat, INPUT_SYMBOLS[2:4])
    lines.append("B_lon (stand-in only; the paper's is missing), per [elevator_deg, thrust_n]:")
    lines += [f"  d{row}/dt: {b[0]: .5f} {b[1]: .5f}" for row, b in zip(lon, result["B_lon"])]
    lines.append("eigenvalues of the full Jacobian: paper | stand-in")
    eig = result["eigenvalues"]
    for p, s, ok in zip(eig["paper"], eig["standin"], eig["ok"]):
        lines.append(f"  {p[0]: 9.4f}{p[1]:+9.4f}j | {s[0]: 9.4f}{s[1]:+9.4f}j  {'ok' if ok else 'OUT'}")
    lines += _mode_lines(result["modes"])
    lines.append(f"largest lon/lat coupling entry: {result['lon_lat_coupling_max_abs']:.2e}")
    lines.append(f"match with the paper: {'PASS' if result['pass'] else 'FAIL'}")
    print("\n".join(lines))
    outputs = Outputs()
    if args.json is not None:
        outputs.write("comparison (JSON)", "--json", args.json, lambda: write_json(args.json, result, indent=1))
    print("\n".join(outputs.lines()))
    if outputs.failed:
        print(f"cosim linearize: could not write {'; '.join(outputs.failed)}", file=sys.stderr)
        return 1
    return 0
