"""``fixedtime certify``: test the fixed-time claim over many decades of initial error."""

from __future__ import annotations

import argparse
import sys
import time

from .._io import check_output
from ._executor import add_executor_arguments, chunk_threads, executor_from_args


def register(sub):
    p = sub.add_parser(
        "certify", help="settling time against initial error over many decades; writes CERTIFICATE.md",
        description="Sample initial tracking errors log-uniformly in magnitude (1e-3 .. 1e2 rad and rad/s, "
                    "random directions), run the closed loop for each sliding variable (ftnsm, huang_jia, ni) "
                    "and CTC/ANFTSMC, and the reduced sliding dynamics of Theorem 1, measure settling times "
                    "and write figures, certificate.npz and CERTIFICATE.md into --out. Chunks are saved as "
                    "they finish; --resume continues an interrupted run.",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--out", type=str, default="certify-out", help="output folder")
    p.add_argument("--samples", type=int, default=10_000, help="sampled initial errors (reduced dynamics: all)")
    p.add_argument("--closed-loop-samples", type=int, default=None,
                   help="how many of the samples each closed-loop configuration runs (default: 2000, or "
                        "--samples when that is smaller)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the sampled initial errors (same seed, same starts)")
    p.add_argument("--t-final", type=float, default=25.0, help="closed-loop horizon [s]")
    p.add_argument("--dt", type=float, default=1e-3, help="RK4 step [s]")
    p.add_argument("--sigma-band", type=float, default=None,
                   help="residual band of ||sigma|| (default: calibrated per configuration)")
    p.add_argument("--configs", default="ftnsm,huang_jia,ni,ctc,anftsmc",
                   help="closed-loop configurations, comma separated")
    p.add_argument("--theta-switch", choices=("norm", "element"), default="norm",
                   help="Theta switching of the ftnsm surface")
    p.add_argument("--chunk-size", type=int, default=250, help="closed-loop runs per chunk")
    add_executor_arguments(p, default="process", workers_default=2)
    p.add_argument("--resume", action="store_true", help="reuse the chunks already in OUT/chunks")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.set_defaults(func=run)
    return p


def _progress(done, total, label, seconds):
    eta = seconds / done * (total - done) if done else float("nan")
    print(f"[{done:3d}/{total}] {label}  ({seconds:6.1f} s elapsed, ~{eta:5.0f} s left)", file=sys.stderr,
          flush=True)


def run(args):
    from ..studies.certify import CertifySettings, certify

    args.out = check_output(args.out, kind="dir", flag="--out")
    configs = tuple(c.strip() for c in args.configs.split(",") if c.strip())
    if not configs:
        raise ValueError(f"--configs names no closed-loop configuration (got {args.configs!r}); give a comma-"
                         "separated list such as ftnsm,ctc")
    if args.samples < 1:
        raise ValueError(f"--samples must be a positive integer, got {args.samples}")
    if args.closed_loop_samples is None:
        args.closed_loop_samples = min(2_000, args.samples)
    settings = CertifySettings(samples=args.samples, closed_loop_samples=args.closed_loop_samples,
                               seed=args.seed, t_final=args.t_final, dt=args.dt, sigma_band=args.sigma_band,
                               configs=configs, theta_switch=args.theta_switch, chunk_size=args.chunk_size)
    t0 = time.perf_counter()
    # workers of a pool or cluster run one Numba thread each: the pool already uses the cores
    with executor_from_args(args) as ex:
        cert = certify(args.out, settings=settings, executor=ex, resume=args.resume, progress=_progress,
                       threads=chunk_threads(args), figures=not args.no_figures)
    S = cert.summary
    print(f"certify: {cert.computed_chunks} chunks computed, {cert.reused_chunks} reused, "
          f"{time.perf_counter() - t0:.1f} s -> {args.out / 'CERTIFICATE.md'}")
    for c, row in S["closed"].items():
        r = row["tolerances"][0]
        print(f"  closed {c:9s} ok {100 * row['ok']:5.1f}%  tol {r['tol']:g}: {r['verdict']['code']}")
    for surf, r in S["reduced"].items():
        print(f"  reduced {surf:9s} max time to 0 {r['max_zero']:.3f} s vs {r['bound_name']} {r['bound']:.3f} s")
    return 0
