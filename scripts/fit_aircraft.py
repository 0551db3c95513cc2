"""Derive the Osprey stand-in's aerodynamic coefficients from the paper's Eq. (40) and write them into the XML.

Step 1 (textbook): the dimensional derivatives of the paper's A_lon, A_lat, B_lat are turned into nondimensional
coefficients with the usual relations at the trim dynamic pressure (qbar = rho V^2 / 2 at 60 m), e.g.
    Z_alpha/V = -qbar S (CL_alpha + CD) / (m V),   M_alpha = qbar S c Cm_alpha / Iyy,
    M_q = qbar S c^2 Cm_q / (2 V Iyy),             L_p = qbar S b^2 Cl_p / (2 V Ixx),  N_beta = qbar S b Cn_beta / Izz.
Step 2 (refinement): scipy.optimize.least_squares moves the coefficients until JSBSim's own linearisation of the
aircraft (cosim.analysis.linearization) matches the paper's A + df/dx and B_lat, each entry scaled by its tolerance.
Then it writes the values into aircraft/<name>/<name>_aero.xml and regenerates the linear model file.
Deterministic: the same start and the same JSBSim give the same file.

Usage: python scripts/fit_aircraft.py [--no-refine]
"""

import argparse
import math
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from cosim import paper_data
from cosim.aircraft import AIRCRAFT_DIR, write_linear_model
from cosim.analysis.linearization import compare, fit_residuals, linearize_at_trim
from cosim.plants.fdm import JSBSimFDM

AIRCRAFT = "osprey"
MASS_KG = 7.0
WING_AREA_M2 = 0.80
SPAN_M = 2.0
CHORD_M = 0.40
INERTIA_KGM2 = {"ixx": 0.50, "iyy": 0.70, "izz": 1.15}
AIR_DENSITY_60M_KGPM3 = 1.2180  # ISA at 60 m; only the textbook start uses it, the refinement uses JSBSim
ALPHA_SAT_RAD = 0.35            # lift curve: CL_alpha (a - a^3 / (3 a_sat^2)) for |a| <= a_sat, flat beyond
DEG_PER_RAD = 180.0 / math.pi
ALPHA0_RAD = math.asin(paper_data.A_LAT[0, 1])  # the paper's trim clue: A_lat[0][1] = sin(alpha0) = -0.03
ALPHA0_TOLERANCE_RAD = 0.003

# Chosen (not in the paper): drag polar shape, elevator power, trim moment. See aircraft/README.md.
FIXED = {
    "CDk": 0.06,       # induced-drag factor 1/(pi e AR) with e ~ 0.9, AR = 5 -> 0.071; 0.06 a little cleaner
    "CDa4": 10.0,      # separated-flow drag ~ 10 alpha^4: 0.4 at alpha = 0.45 rad, nothing near trim
    "CDb2": 0.3,       # sideslip drag 0.3 beta^2
    "CDde": 0.05,      # elevator drag 0.05 |de| ... as de^2 to keep it smooth
    "CLde": 0.25,      # tail lift per rad of elevator (tail volume ~0.5, tau ~0.5)
    "Cmde": -0.80,     # elevator power -V_H eta CL_alpha_t tau ~ -0.5*0.9*3.5*0.5
    "Cm0": -0.03,      # a slightly nose-down zero-lift moment, so that the trimmed elevator is trailing edge up
    "CYdr": 0.0,       # the paper's B_lat[0][1] = 0
}

FITTED = ("CL0", "CLa", "CLq", "CD0", "CLmd", "CYb", "CYp", "CYr", "Clb", "Clp", "Clr", "Clda", "Cldr",
          "Cma", "Cmq", "Cnb", "Cnp", "Cnr", "Cnda", "Cndr")


def textbook_coefficients() -> dict[str, float]:
    """Step 1: nondimensional coefficients from the paper's dimensional derivatives (SI, per rad)."""
    v0 = paper_data.V0_MPS
    qs = 0.5 * AIR_DENSITY_60M_KGPM3 * v0**2 * WING_AREA_M2
    m, b, c = MASS_KG, SPAN_M, CHORD_M
    ixx, iyy, izz = INERTIA_KGM2["ixx"], INERTIA_KGM2["iyy"], INERTIA_KGM2["izz"]
    a_lon, a_lat, b_lat = paper_data.A_LON, paper_data.A_LAT, paper_data.B_LAT
    g = paper_data.GRAVITY_MPS2
    alpha0 = ALPHA0_RAD
    cl_trim = m * g / qs
    cd = -a_lon[0, 0] * m * v0 / (2.0 * qs)
    cla = -a_lon[1, 1] * m * v0 / qs - cd
    # dV/dalpha = g - qS dCD/dalpha / m in wind axes, and dCD/dalpha = 2 k (CL - CLmd) CL_alpha
    dcd_dalpha = (g - a_lon[0, 1]) * m / qs
    clmd = cl_trim - dcd_dalpha / (2.0 * FIXED["CDk"] * cla)
    de_trim = -(FIXED["Cm0"] + (a_lon[2, 1] * iyy / (qs * c)) * alpha0) / FIXED["Cmde"]
    per_rad = DEG_PER_RAD
    return {
        "CL0": cl_trim - cla * alpha0 - FIXED["CLde"] * de_trim,
        "CLa": cla,
        "CLq": (1.0 - a_lon[1, 2]) * 2.0 * m * v0**2 / (qs * c),
        "CD0": cd - FIXED["CDk"] * (cl_trim - clmd) ** 2,
        "CLmd": clmd,
        "CYb": a_lat[0, 0] * m * v0 / qs,
        "CYp": (a_lat[0, 1] - math.sin(alpha0)) * 2.0 * m * v0**2 / (qs * b),
        "CYr": (a_lat[0, 2] + math.cos(alpha0)) * 2.0 * m * v0**2 / (qs * b),
        "Clb": a_lat[1, 0] * ixx / (qs * b),
        "Clp": a_lat[1, 1] * 2.0 * v0 * ixx / (qs * b**2),
        "Clr": a_lat[1, 2] * 2.0 * v0 * ixx / (qs * b**2),
        "Clda": b_lat[1, 0] * per_rad * ixx / (qs * b),
        "Cldr": b_lat[1, 1] * per_rad * ixx / (qs * b),
        "Cma": a_lon[2, 1] * iyy / (qs * c),
        "Cmq": a_lon[2, 2] * 2.0 * v0 * iyy / (qs * c**2),
        "Cnb": a_lat[2, 0] * izz / (qs * b),
        "Cnp": a_lat[2, 1] * 2.0 * v0 * izz / (qs * b**2),
        "Cnr": a_lat[2, 2] * 2.0 * v0 * izz / (qs * b**2),
        "Cnda": b_lat[2, 0] * per_rad * izz / (qs * b),
        "Cndr": b_lat[2, 1] * per_rad * izz / (qs * b),
    }


def _fn(name: str, body: str, doc: str) -> str:
    return f'  <!-- {doc} -->\n  <function name="{name}">\n{body}\n  </function>\n'


def _coef(name: str) -> str:
    return f"<property>aero/coef/{name}</property>"


def _force(axis: str, name: str, coefficient_property: str, doc: str, length: str | None = None) -> str:
    length_line = f"\n          <property>{length}</property>" if length else ""
    return (
        f'    <axis name="{axis}">\n      <function name="aero/force/{name}">\n'
        f"        <description>{doc}</description>\n        <product>\n"
        f"          <property>aero/qbar-psf</property>\n          <property>metrics/Sw-sqft</property>{length_line}\n"
        f"          <property>{coefficient_property}</property>\n        </product>\n      </function>\n    </axis>\n"
    )


def _linear_sum(terms: list[tuple[str, list[str]]]) -> str:
    """sum of coef * product(properties) for each (coef name, properties)."""
    parts = []
    for coef, props in terms:
        inner = "".join(f"<property>{p}</property>" for p in props)
        parts.append(f"      <product>{_coef(coef)}{inner}</product>")
    return "    <sum>\n" + "\n".join(parts) + "\n    </sum>"


def aero_xml(coefficients: dict[str, float]) -> str:
    """The <aerodynamics> file: coefficient values as properties, then CL, CD, CY, Cl, Cm, Cn, then the axes."""
    values = {**FIXED, **coefficients}
    props = "\n".join(f'  <property value="{values[k]:.8g}">aero/coef/{k}</property>' for k in sorted(values))
    sat = ALPHA_SAT_RAD
    alpha_clamped = (
        f"    <max><value>{-sat}</value><min><value>{sat}</value><property>aero/alpha-rad</property></min></max>"
    )
    cl = (
        "    <sum>\n"
        f"      {_coef('CL0')}\n"
        f"      <product>{_coef('CLa')}<difference><property>aero/function/alpha-clamped-rad</property>"
        f"<product><value>{1.0 / (3.0 * sat * sat):.8g}</value><pow><property>aero/function/alpha-clamped-rad"
        "</property><value>3</value></pow></product></difference></product>\n"
        f"      <product>{_coef('CLq')}<property>aero/ci2vel</property><property>velocities/q-aero-rad_sec</property></product>\n"
        f"      <product>{_coef('CLde')}<property>fcs/elevator-pos-rad</property></product>\n"
        "    </sum>"
    )
    cd = (
        "    <sum>\n"
        f"      {_coef('CD0')}\n"
        f"      <product>{_coef('CDk')}<pow><difference><property>aero/function/cl</property>{_coef('CLmd')}"
        "</difference><value>2</value></pow></product>\n"
        f"      <product>{_coef('CDa4')}<pow><property>aero/alpha-rad</property><value>4</value></pow></product>\n"
        f"      <product>{_coef('CDb2')}<pow><property>aero/beta-rad</property><value>2</value></pow></product>\n"
        f"      <product>{_coef('CDde')}<pow><property>fcs/elevator-pos-rad</property><value>2</value></pow></product>\n"
        "    </sum>"
    )
    p_hat = ["aero/bi2vel", "velocities/p-aero-rad_sec"]
    r_hat = ["aero/bi2vel", "velocities/r-aero-rad_sec"]
    q_hat = ["aero/ci2vel", "velocities/q-aero-rad_sec"]
    beta, da, dr, de = ["aero/beta-rad"], ["fcs/left-aileron-pos-rad"], ["fcs/rudder-pos-rad"], ["fcs/elevator-pos-rad"]
    cy = _linear_sum([("CYb", beta), ("CYp", p_hat), ("CYr", r_hat), ("CYdr", dr)])
    croll = _linear_sum([("Clb", beta), ("Clp", p_hat), ("Clr", r_hat), ("Clda", da), ("Cldr", dr)])
    cm = (
        "    <sum>\n"
        f"      {_coef('Cm0')}\n"
        + _linear_sum([("Cma", ["aero/alpha-rad"]), ("Cmq", q_hat), ("Cmde", de)]).replace("    <sum>\n", "").replace(
            "\n    </sum>", "")
        + "\n    </sum>"
    )
    cn = _linear_sum([("Cnb", beta), ("Cnp", p_hat), ("Cnr", r_hat), ("Cnda", da), ("Cndr", dr)])
    return (
        '<?xml version="1.0"?>\n'
        "<!--\n  Generated by scripts/fit_aircraft.py: do not edit by hand, re-run the script.\n"
        "  Stability-axis coefficients of the Osprey stand-in (per rad; rates made nondimensional with b/2V and c/2V).\n"
        f"  Lift: CL0 + CLa (a - a^3/(3 a_s^2)) with a clamped to +-a_s = {sat} rad, so CL rolls off smoothly to its\n"
        "  maximum at a_s and stays there; drag: a cambered polar CD0 + k (CL - CLmd)^2 whose minimum-drag CL lies\n"
        "  above the trim CL (so dCD/dalpha < 0 at trim), plus 10 a^4 of separated-flow drag at large |alpha|.\n-->\n"
        "<aerodynamics>\n"
        f"{props}\n\n"
        + _fn("aero/function/alpha-clamped-rad", alpha_clamped, "alpha clamped to the lift curve's range, rad")
        + _fn("aero/function/cl", cl, "lift coefficient")
        + _fn("aero/function/cd", cd, "drag coefficient")
        + _fn("aero/function/cy", cy, "side-force coefficient")
        + _fn("aero/function/croll", croll, "rolling-moment coefficient")
        + _fn("aero/function/cm", cm, "pitching-moment coefficient about the CG")
        + _fn("aero/function/cn", cn, "yawing-moment coefficient")
        + _force("LIFT", "lift", "aero/function/cl", "lift, lbf")
        + _force("DRAG", "drag", "aero/function/cd", "drag, lbf")
        + _force("SIDE", "side", "aero/function/cy", "side force, lbf")
        + _force("ROLL", "roll", "aero/function/croll", "rolling moment, lbf ft", "metrics/bw-ft")
        + _force("PITCH", "pitch", "aero/function/cm", "pitching moment, lbf ft", "metrics/cbarw-ft")
        + _force("YAW", "yaw", "aero/function/cn", "yawing moment, lbf ft", "metrics/bw-ft")
        + "</aerodynamics>\n"
    )


def write_aero(coefficients: dict[str, float], aircraft: str = AIRCRAFT) -> Path:
    path = AIRCRAFT_DIR / aircraft / f"{aircraft}_aero.xml"
    path.write_text(aero_xml(coefficients))
    return path


def _linearize(fdm: JSBSimFDM, coefficients: dict[str, float]):
    for name, value in coefficients.items():
        fdm.jsbsim[f"aero/coef/{name}"] = value
    trim = fdm.trim(paper_data.V0_MPS, paper_data.ALTITUDE_M)
    return linearize_at_trim(fdm, trim)


def refine(start: dict[str, float], aircraft: str = AIRCRAFT) -> dict[str, float]:
    """Step 2: least squares on the tolerance-scaled entry and eigenvalue errors of JSBSim's linearisation.

    The trim alpha is pulled to the paper's clue asin(A_lat[0][1]) within 0.003 rad. A weak pull (1 % of a tolerance per 100 % change) towards the textbook start keeps coefficients that the
    matrices barely see (e.g. CY_p) where the textbook put them.
    """
    fdm = JSBSimFDM(aircraft)
    names = list(FITTED)
    x0 = np.array([start[n] for n in names])
    scale = np.maximum(np.abs(x0), 1e-3)

    def residuals(z: np.ndarray) -> np.ndarray:
        coefficients = dict(zip(names, x0 + z * scale))
        model = _linearize(fdm, coefficients)
        alpha_error = (model.trim.alpha_rad - ALPHA0_RAD) / ALPHA0_TOLERANCE_RAD
        return np.concatenate([fit_residuals(model), [alpha_error], 0.01 * z])

    result = least_squares(residuals, np.zeros(len(names)), diff_step=1e-4, xtol=1e-10, ftol=1e-10, max_nfev=200)
    return dict(zip(names, x0 + result.x * scale))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-refine", action="store_true", help="write the textbook coefficients only")
    args = parser.parse_args(argv)
    start = textbook_coefficients()
    write_aero(start)
    coefficients = start if args.no_refine else refine(start)
    write_aero(coefficients)
    fdm = JSBSimFDM(AIRCRAFT)
    model = linearize_at_trim(fdm, fdm.trim(paper_data.V0_MPS, paper_data.ALTITUDE_M))
    path = write_linear_model(model, AIRCRAFT)
    result = compare(model)
    for name in FITTED:
        print(f"{name:5s} textbook {start[name]: .5f}  fitted {coefficients[name]: .5f}")
    print(f"wrote {path.name}; comparison with the paper: {'pass' if result['pass'] else 'FAIL'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
