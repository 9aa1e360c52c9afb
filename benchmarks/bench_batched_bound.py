"""How fast a batched Eq. 14 step could be on this machine: the arithmetic of one aircraft-step
against the best matrix-product rate of the CPU.

Why: the batched reduced model's target is 10⁶ aircraft-steps/s on 2 cores (N = 1,024), and it
measures 2.6-3.6·10⁴ (benchmarks/results/batched.json, 84-91 % of the time in the per-aircraft
Newton passes). This script asks whether any implementation of the same step could reach the target:

* the multiply-adds of one aircraft-step, counted from the reference model's own shapes (m
  modes, p gyroscopic rate pairs on n_e elastic columns, the aerodynamic state and input counts)
  and the Newton iterations the two passes of flight_kernels take, measured on a batch flying
  random aileron commands from banks of -20 to 20 deg (the roll task's range);
* the machine's rate for the matrix product that a batch-wide residual would be, (N x K) times
  (K x m) with K the stacked residual width, through numpy's BLAS with 1 and 2 threads: the
  best case, since every term of the residual can be written as part of one such product;
* the bound: threads x BLAS rate / multiply-adds per aircraft-step (aircraft-steps/s).

Writes benchmarks/results/batched_bound.json. Run on a quiet machine (the load average is
recorded): ``python benchmarks/bench_batched_bound.py``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

from flexgym import provenance  # noqa: E402
from flexgym.linear import batched_flight as bf  # noqa: E402
from flexgym.linear import flight_kernels as fk  # noqa: E402
from flexgym.scenarios.hale import build_simulation  # noqa: E402

OUT = Path(__file__).resolve().parent / "results" / "batched_bound.json"


def multiply_adds(b: bf.BatchedFlight) -> dict[str, int]:
    """Multiply-adds of each piece of one aircraft-step, from the kernels' loops
    (structure/modal_kernels.py, linear/flight_kernels.py) and the model's shapes."""
    P = b._P
    m, ne, p = P.mass.shape[0], P.elastic.size, P.gyr_blocks.shape[0]
    nc, ng = P.control_forces.shape[1], P.gust_forces.shape[1]
    mat = fk.stacked_product_matrix(b.model, m)
    return {
        "residual": 3 * m * m + 6 * m * m + p * m * ne + 6 * m,
        "jacobian": 2 * 6 * m * m + 2 * p * m * ne + m * ne + 9 * m * m,
        "lu_factor": m**3 // 3,
        "lu_solve": m * m,
        "loads": m * (2 * nc + ng + 3) + 3 * m * m,
        "aero_product": int(np.count_nonzero(mat)),
        "outputs": 10 * m,
        "stacked_residual_width": 9 * m + p * ne,
        "modes": m,
        "gyroscopic_pairs": p,
        "elastic_modes": ne,
        "aero_states": b._r,
    }


def newton_counts(b: bf.BatchedFlight, steps: int, rng: np.random.Generator) -> dict:
    """Iterations of the two passes (predicted, corrected frame) of the members, per step, from
    the same compiled pass the step runs (flight_kernels.modal_pass)."""
    P = b._P
    first, second = [], []
    no_lu, no_piv = np.empty((0, 0)), np.empty(0, np.int64)
    for _ in range(steps):
        d_ctrl = b.delta - b._trim_ctrl
        for i in range(b.n):
            q1, _ = fk.predict_frame(P, b.u[i], b.quat[i], b.position[i])
            args = (b.cx[i], d_ctrl[i], b._rates[i], b.thrust[i], b._zero_gust[i])
            y1, *_, it1, qa, _, lu, piv = fk.modal_pass(
                P, b.y[i], b.u[i], b.a[i], b.quat[i], b.position[i], q1, *args, np.empty(0),
                no_lu, no_piv,
            )  # fmt: skip
            it2 = fk.modal_pass(P, b.y[i], b.u[i], b.a[i], b.quat[i], b.position[i], qa, *args,
                                y1, lu, piv)[3]  # fmt: skip
            first.append(it1)
            second.append(it2)
        b.step({"aileron": rng.uniform(-0.1, 0.1, b.n)})
    return {"first_pass": float(np.mean(first)), "second_pass": float(np.mean(second)),
            "failed": int(np.sum(np.array(first) < 0) + np.sum(np.array(second) < 0))}  # fmt: skip


def blas_rate(n: int, k: int, m: int, threads: int, repeats: int = 200) -> float:
    """Multiply-adds per second of (n x k) @ (k x m) through numpy's BLAS, best of 5."""
    rng = np.random.default_rng(0)
    z, w, out = rng.random((n, k)), rng.random((k, m)), np.empty((n, m))
    best = np.inf
    with threadpool_limits(threads):
        np.matmul(z, w, out=out)
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(repeats):
                np.matmul(z, w, out=out)
            best = min(best, (time.perf_counter() - t0) / repeats)
    return n * k * m / best


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1024, help="batch size of the product")
    ap.add_argument("--members", type=int, default=64, help="members counted for iterations")
    ap.add_argument("--steps", type=int, default=20, help="steps counted")
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    prov = provenance.start(OUT.parents[2], args.allow_dirty)
    cache = Path(os.environ.get("FLEXGYM_CACHE", Path.home() / ".cache" / "flexgym"))
    sim = build_simulation("modal", aero="reduced", sigma=1.5, cache_dir=cache)
    rng = np.random.default_rng(0)
    b = bf.BatchedFlight.from_simulation(sim, args.members)
    b.reset(None, np.radians(rng.uniform(-20.0, 20.0, args.members)))
    ma = multiply_adds(b)
    its = newton_counts(b, args.steps, rng)
    n_res = its["first_pass"] + its["second_pass"]
    # one fresh iteration matrix per step (the first pass's first iteration; the second pass
    # starts from its factors), a back-substitution per iteration
    per_step = (n_res * (ma["residual"] + ma["lu_solve"]) + ma["jacobian"] + ma["lu_factor"]
                + 2 * ma["loads"] + ma["aero_product"] + ma["outputs"])  # fmt: skip
    newton_share = (per_step - ma["aero_product"] - ma["outputs"]) / per_step
    rates = {t: blas_rate(args.n, ma["stacked_residual_width"], ma["modes"], t) for t in (1, 2)}
    out = {
        "multiply_adds": ma,
        "newton_iterations": its,
        "multiply_adds_per_aircraft_step": per_step,
        "newton_share_of_multiply_adds": newton_share,
        "blas_multiply_adds_per_s": {str(t): r for t, r in rates.items()},
        "bound_aircraft_steps_per_s": {str(t): r / per_step for t, r in rates.items()},
        "target_aircraft_steps_per_s": 1e6,
        "batch_for_blas_rate": args.n,
    }
    for key in ("newton_iterations", "multiply_adds_per_aircraft_step",
                "blas_multiply_adds_per_s", "bound_aircraft_steps_per_s"):  # fmt: skip
        print(f"{key}: {out[key]}", flush=True)
    OUT.parent.mkdir(exist_ok=True)
    prov.write_json(OUT, out)


if __name__ == "__main__":
    main()
