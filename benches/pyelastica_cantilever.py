#!/usr/bin/env python3
"""Explicit-dynamics reference for the static cantilever benchmark (validation/line_cantilever_im7.toml).

Builds the same IM7 cantilever in PyElastica (Cosserat rod, PositionVerlet, AnalyticalLinearDamper),
steps it until the tip is static and within a given distance of the elastica, and reports the number
of steps, the simulated time and the wall time.

Problem (SI): L = 1 mm, r = 2.6 um, E = 276 GPa, G = 16 GPa, rho = 1780 kg/m^3, 40 elements, clamped
at s = 0, dead load F = alpha E I / L^2 (default alpha = 5, `--alpha`) in the fixed direction +y at
the tip. Elastica at alpha = 5 (inextensible, unshearable; src/line/elastica.rs): delta_y / L =
0.7137915236, delta_x / L = 0.3876283607 (shortening); at another alpha the accuracy target is the
rod's own static answer (`--reference-self`, from an `--until-static` run) — required.

Stopping rule, checked every `--check-every` steps:
  * accurate: |r_tip - r_elastica| <= tol * L, and
  * static:   |v_tip| / omega_1 <= tol * L, i.e. the amplitude of a remaining oscillation at the
              fundamental frequency omega_1 = 1.8751^2 sqrt(E I / (rho A L^4)) is below the tolerance.
PyElastica's rod is extensible and shearable and discretised with 40 elements, so its own static
answer differs from the elastica; if that difference exceeds tol the first criterion is never met
and the run stops at --max-steps. `--reference-self X Y` measures distance to a given converged
PyElastica tip position instead (obtain it from a long run).

Usage: venv/bin/python benches/pyelastica_cantilever.py [--elements 40] [--tol 2.3e-4] [--damping G]
       [--reference-self 0.7002109736 0.3762869] [--until-static] ...   (see notes/pyelastica.md)
Prints one JSON object.
"""

import argparse
import importlib.metadata
import json
import math
import sys
import time as wallclock

import numpy as np
import elastica as ea

# Problem definition: the same numbers as validation/line_cantilever_im7.toml.
LENGTH = 1.0e-3  # m
RADIUS = 2.6e-6  # m
YOUNGS_MODULUS = 276e9  # Pa
SHEAR_MODULUS = 16e9  # Pa
DENSITY = 1780.0  # kg/m^3
N_ELEMENTS = 40  # default; --elements changes it
ALPHA = 5.0  # F L^2 / (E I)
ELASTICA_DEFLECTION = 0.7137915236119  # delta_y / L
ELASTICA_SHORTENING = 0.3876283607244  # delta_x / L

# PyElastica checks several inputs against an absolute tolerance of 1e4 machine epsilon (2.2e-12):
# in SI the torsional stiffness G J = 1.1e-12 N m^2 of this fiber fails that check, and the mass
# moment of inertia rho I dx = 1.6e-24 kg m draws a warning. The rod is therefore built in
# millimetres, microseconds and micrograms; the equations of motion are unchanged by a change of
# units, so steps, simulated time (converted back to s) and tip position / L are the same.
LENGTH_UNIT = 1e-3  # m per model length unit (mm)
TIME_UNIT = 1e-6  # s per model time unit (us)
MASS_UNIT = 1e-9  # kg per model mass unit (ug)
PRESSURE_UNIT = MASS_UNIT / (LENGTH_UNIT * TIME_UNIT**2)  # Pa per model unit (1e6)
DENSITY_UNIT = MASS_UNIT / LENGTH_UNIT**3  # kg/m^3 per model unit (1)
FORCE_UNIT = MASS_UNIT * LENGTH_UNIT / TIME_UNIT**2  # N per model unit (1)


class CantileverSim(
    ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping, ea.CallBacks
):
    pass


def second_moment():
    return math.pi * RADIUS**4 / 4.0


def tip_force(alpha):
    return alpha * YOUNGS_MODULUS * second_moment() / LENGTH**2


def fundamental_frequency():
    """omega_1 = (1.8751)^2 sqrt(E I / (rho A L^4)) of the small-deflection cantilever (rad/s)."""
    area = math.pi * RADIUS**2
    return 1.875104**2 * math.sqrt(
        YOUNGS_MODULUS * second_moment() / (DENSITY * area * LENGTH**4)
    )


def wave_time_step(n_elements):
    """dx sqrt(rho / E): time for an axial wave to cross one element (s)."""
    return (LENGTH / n_elements) * math.sqrt(DENSITY / YOUNGS_MODULUS)


def build(n_elements, dt, damping, ramp_time, alpha):
    """The cantilever in model units; dt, damping (1/s) and ramp_time are given in SI."""
    sim = CantileverSim()
    rod = ea.CosseratRod.straight_rod(
        n_elements,
        np.zeros(3),
        np.array([1.0, 0.0, 0.0]),  # rod axis: x
        np.array([0.0, 1.0, 0.0]),  # normal d1: y (circular section, isotropic)
        LENGTH / LENGTH_UNIT,
        RADIUS / LENGTH_UNIT,
        DENSITY / DENSITY_UNIT,
        youngs_modulus=YOUNGS_MODULUS / PRESSURE_UNIT,
        shear_modulus=SHEAR_MODULUS / PRESSURE_UNIT,
    )
    sim.append(rod)
    sim.constrain(rod).using(
        ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,)
    )
    sim.add_forcing_to(rod).using(
        ea.EndpointForces,
        np.zeros(3),
        np.array([0.0, tip_force(alpha) / FORCE_UNIT, 0.0]),  # fixed (dead-load) direction +y
        ramp_up_time=ramp_time / TIME_UNIT,
    )
    sim.dampen(rod).using(
        ea.AnalyticalLinearDamper, uniform_damping_constant=damping * TIME_UNIT,
        time_step=dt / TIME_UNIT,
    )
    sim.finalize()
    return sim, rod


def tip_position(rod):
    """Tip node position (m)."""
    return rod.position_collection[:, -1] * LENGTH_UNIT


def tip_velocity(rod):
    """Tip node velocity (m/s)."""
    return rod.velocity_collection[:, -1] * (LENGTH_UNIT / TIME_UNIT)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--elements", type=int, default=N_ELEMENTS)
    ap.add_argument("--alpha", type=float, default=ALPHA,
                    help="tip load F L^2 / (E I); another value than 5 needs --reference-self or --until-static")
    ap.add_argument("--tol", type=float, default=2.3e-4,
                    help="accuracy and stillness tolerance as a fraction of L")
    ap.add_argument("--dt-factor", type=float, default=0.4,
                    help="time step in units of dx sqrt(rho/E); 0.4 is stable at 40 elements, 0.5 is not")
    ap.add_argument("--damping", type=float, default=None,
                    help="uniform damping constant gamma (1/s); default 3 omega_1, the fastest of a scan over 1-4 omega_1")
    ap.add_argument("--ramp-time", type=float, default=None,
                    help="load ramp-up time (s); default one time step (load applied at once)")
    ap.add_argument("--check-every", type=int, default=1000)
    ap.add_argument("--max-steps", type=int, default=5_000_000)
    ap.add_argument("--reference-self", type=float, nargs=2, metavar=("DY_OVER_L", "DX_OVER_L"),
                    help="measure accuracy against this tip (deflection, shortening) instead of the elastica")
    ap.add_argument("--until-static", action="store_true",
                    help="ignore accuracy; stop once the tip stillness is below 1e-3 tol (the rod's own static answer)")
    ap.add_argument("--history", action="store_true", help="include the tip history in the output")
    ap.add_argument("--progress", type=int, default=0, metavar="N",
                    help="print time, error and stillness to stderr every N checks")
    args = ap.parse_args()
    if args.alpha != ALPHA and args.reference_self is None and not args.until_static:
        ap.error("--alpha other than 5 has no elastica reference here: give --reference-self "
                 "(the tip of an --until-static run) or --until-static")

    omega_1 = fundamental_frequency()
    dt = args.dt_factor * wave_time_step(args.elements)
    damping = args.damping if args.damping is not None else 3.0 * omega_1
    ramp_time = args.ramp_time if args.ramp_time is not None else dt
    ref_dy, ref_dx = args.reference_self or (ELASTICA_DEFLECTION, ELASTICA_SHORTENING)
    target = np.array([LENGTH * (1.0 - ref_dx), LENGTH * ref_dy, 0.0])
    elastica_tip = np.array([LENGTH * (1.0 - ELASTICA_SHORTENING), LENGTH * ELASTICA_DEFLECTION, 0.0])

    t_setup = wallclock.perf_counter()
    sim, rod = build(args.elements, dt, damping, ramp_time, args.alpha)
    stepper = ea.PositionVerlet()
    dt_model = np.float64(dt / TIME_UNIT)
    t = np.float64(0.0)  # model time (us)
    # First step triggers numba compilation (or cache load); time it apart.
    t = stepper.step(sim, t, dt_model)
    t_start = wallclock.perf_counter()
    setup_and_jit = t_start - t_setup

    steps = 1
    converged = False
    history = []
    while steps < args.max_steps:
        for _ in range(args.check_every):
            t = stepper.step(sim, t, dt_model)
        steps += args.check_every
        tip = tip_position(rod)
        err = np.linalg.norm(tip - target) / LENGTH
        still = np.linalg.norm(tip_velocity(rod)) / omega_1 / LENGTH
        if not np.all(np.isfinite(tip)):
            break
        if args.history:
            history.append([float(t) * TIME_UNIT, float(err), float(still)])
        if args.progress and (steps // args.check_every) % args.progress == 0:
            print(f"step {steps} t {float(t) * TIME_UNIT:.4e} s err/L {err:.3e} "
                  f"still/L {still:.3e} dy/L {tip[1] / LENGTH:.7f} dx/L {1 - tip[0] / LENGTH:.7f}",
                  file=sys.stderr, flush=True)
        if args.until_static and still <= 1e-3 * args.tol:
            converged = True
            break
        if not args.until_static and err <= args.tol and still <= args.tol:
            converged = True
            break
    wall = wallclock.perf_counter() - t_start

    tip = tip_position(rod)
    simulated_time = float(t) * TIME_UNIT
    out = {
        "pyelastica_version": importlib.metadata.version("pyelastica"),
        "elements": args.elements,
        "alpha": args.alpha,
        "converged": converged,
        "finite": bool(np.all(np.isfinite(tip))),
        "tol_over_L": args.tol,
        "dt_s": dt,
        "dt_over_dx_sqrt_rho_over_E": args.dt_factor,
        "damping_per_s": damping,
        "damping_over_omega_1": damping / omega_1,
        "omega_1_rad_per_s": omega_1,
        "ramp_time_s": ramp_time,
        "steps": steps,
        "simulated_time_s": simulated_time,
        "simulated_time_over_period_1": simulated_time * omega_1 / (2.0 * math.pi),
        "wall_time_s": wall,
        "wall_time_per_step_us": wall / max(steps - 1, 1) * 1e6,
        "setup_and_jit_s": setup_and_jit,
        "tip_deflection_over_L": float(tip[1] / LENGTH),
        "tip_shortening_over_L": float(1.0 - tip[0] / LENGTH),
        "tip_error_vs_reference_over_L": float(np.linalg.norm(tip - target) / LENGTH),
        "tip_error_vs_elastica_over_L": float(np.linalg.norm(tip - elastica_tip) / LENGTH),
        "tip_speed_over_omega_1_L": float(
            np.linalg.norm(tip_velocity(rod)) / omega_1 / LENGTH
        ),
    }
    if args.history:
        out["history_t_err_still"] = history
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
