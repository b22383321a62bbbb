"""Wall time of 5 s of the default coupled scenario (issue 5: target under 1 s, mass-matrix).

Run:  python benchmarks/bench_simulation.py [--repeat N]
Runs data/scenarios/thesis-chapter7.toml (thesis Chapter 7: ramp 1 s, hold, all cylinders extending,
the bucket valve shut at 3 s) on the bundled design with both mechanical formulations in the same
process: the mass-matrix form M(q) qdd + h = tau (section 8.2) and the thesis's pad elements
(section 5.3, 200 Hz).  Prints the best wall time of each over the repeats, the ratio, the RHS
evaluations (including the finite-difference Jacobian columns), Jacobian evaluations and LU
decompositions, and how far the two formulations' joint angles are apart.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

import excavator_sizing as es
from excavator_sizing import simulation as sim


def run(design, scenario, formulation, repeat):
    best = None
    for _ in range(repeat):
        result = sim.simulate_excavator(design, scenario, formulation=formulation)
        if best is None or result.run_time_s < best.run_time_s:
            best = result
    return best


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="runs per formulation; the best is reported")
    args = parser.parse_args(argv)
    design = es.load_design()
    scenario = sim.load_scenario()
    sim.simulate_excavator(design, scenario, t_end_s=0.05)  # warm-up: imports, caches
    mm = run(design, scenario, "mass-matrix", args.repeat)
    pads = run(design, scenario, "pads", args.repeat)
    print(f"scenario {scenario.name}: {scenario.t_end_s:g} s simulated, output every "
          f"{scenario.output_step_s * 1e3:g} ms, {os.cpu_count()} cores, best of {args.repeat}")
    print(f"{'formulation':<12} {'wall [s]':>9} {'RHS evals':>10} {'Jacobians':>10} {'LU':>6} {'states':>7}  "
          "tolerances")
    for r, n in ((mm, 12), (pads, 30)):
        tol = r.tolerances
        print(f"{r.formulation:<12} {r.run_time_s:9.3f} {r.n_rhs_evaluations:10d} {r.n_jacobian_evaluations:10d} "
              f"{r.n_lu_decompositions:6d} {n:7d}  {tol['method']}, rtol {tol['rtol']:g}")
    print(f"ratio pads / mass-matrix: {pads.run_time_s / mm.run_time_s:.2f} in wall time, "
          f"{pads.n_rhs_evaluations / mm.n_rhs_evaluations:.2f} in RHS evaluations")
    target = 1.0
    verdict = "meets" if mm.run_time_s < target else "MISSES"
    print(f"mass-matrix {verdict} the {target:g} s target ({mm.run_time_s:.3f} s)")
    dq = np.abs(mm.q - pads.q)
    print("max |q_pads - q_mass_matrix| over the run [rad]: "
          + ", ".join(f"{j} {v:.2e}" for j, v in zip(sim.JOINT_NAMES, dq.max(axis=0))))
    ev = mm.events
    print(f"end stops (mass-matrix): arm {ev['arm']['extended']:.3f} s, boom {ev['boom']['extended']:.3f} s; "
          f"(pads): arm {pads.events['arm']['extended']:.3f} s, boom {pads.events['boom']['extended']:.3f} s")


if __name__ == "__main__":
    main()
