"""The survivable radius of the implicit against the explicit sampled FTNSM.

Runs the certificate's radius search (``fixedtime.studies.certify.sampled``: the
paper's case, zoh with the control period equal to the step, "converges" = status
ok and max_i |e_i| <= tol over the last quarter of a 2 s run, log bisection on the
radius of the stacked initial error (e0, de0) along each direction) once with
``discretization="explicit"`` and once with ``"implicit"``, without a torque limit
and under the certificate's 300 N m, and prints per setting the min / median / max
radius over the directions (the lower median, as CERTIFICATE.md reports it), how many directions converge from the top of the
bracket ("above"), and the largest peak torque of a converging run.

    python benchmarks/implicit_radius.py                 # 8 directions (the certificate's), 1 ms
    python benchmarks/implicit_radius.py --directions 4 --dt 1e-4 --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from fixedtime.studies.certify.sampled import DEFAULT_R_HI, ray_directions, survivable_radius
from fixedtime.studies.certify.verdicts import lower_median


def search(directions, dt, discretization, torque_limit, iters):
    r = survivable_radius(directions, dt=dt, controller_settings={"discretization": discretization},
                          torque_limit=torque_limit, iters=iters)
    # a direction that converges from the top of the bracket survives at least r_hi
    lower = np.where(r["bracket"] == "above", DEFAULT_R_HI, np.where(r["bracket"] == "below", 0.0, r["radius"]))
    return dict(discretization=discretization, torque_limit=torque_limit, radius=lower.tolist(),
                bracket=r["bracket"].tolist(), peak_torque=np.nan_to_num(r["peak_torque"], nan=0.0).tolist(),
                runs=r["runs"], wall=r["wall"])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--directions", type=int, default=8, help="ray directions (default 8, seed 0: the certificate's)")
    p.add_argument("--dt", type=float, default=1e-3, help="step = control period [s] (default 1e-3)")
    p.add_argument("--iters", type=int, default=8, help="bisection levels (default 8)")
    p.add_argument("--json", default=None, help="also write the numbers to this JSON file")
    a = p.parse_args(argv)
    d = ray_directions(a.directions, seed=0)
    rows = [search(d, a.dt, disc, lim, a.iters) for lim in (None, 300.0) for disc in ("explicit", "implicit")]
    print(f"survivable radius ||(e0, de0)|| over {a.directions} directions, step {a.dt:g} s (zoh), 2 s runs; "
          f"'>= {DEFAULT_R_HI:g}' = converges from the top of the bracket")
    print("| discretisation | torque limit | min | median | max | directions >= top | largest converging peak |tau| |"
          " runs | wall |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        x = np.asarray(r["radius"])
        lim = "none" if r["torque_limit"] is None else f"{r['torque_limit']:g} N m"
        print(f"| {r['discretization']} | {lim} | {x.min():.3g} | {lower_median(x):.3g} | {x.max():.3g} | "
              f"{sum(b == 'above' for b in r['bracket'])}/{len(x)} | {max(r['peak_torque']):.3g} N m | "
              f"{r['runs']} | {r['wall']:.0f} s |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(dict(dt=a.dt, directions=d.tolist(), rows=rows), f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
