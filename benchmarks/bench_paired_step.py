"""The single reduced Eq. 14 step of two checkouts, timed back to back (a code change's speed-up).

Why: on the shared 2-core machine the speed of one process drifts by up to ±40 % over minutes
(the same code measured 48 and 90 µs per step in one hour), more than most changes gain, so two
benchmark runs at different times cannot compare two versions. Here one worker process per
checkout flies the HALE (σ = 1.5, modal structure, aero = reduced, reference mesh) and the two
take turns: a burst of 400 steps each, 40 rounds, with a new random aileron command every step
(the roll task's range, ±0.1 rad) and with the smooth command of ``bench_batched.py``. Each
round's two bursts ran within a second of each other, so their ratio is free of the drift; the
median ratio over the rounds is the result.

Usage (the baseline checkout first)::

    git worktree add /tmp/base <commit>
    python benchmarks/bench_paired_step.py /tmp/base .

Writes benchmarks/results/paired_step_<new commit>.json (both commits, µs per step, the paired
ratios).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

from flexgym import provenance  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results"

#: the worker: builds the simulation from the checkout given, then times a burst per line read
WORKER = """
import sys, time
import numpy as np
from pathlib import Path
sys.path.insert(0, sys.argv[1])
from flexgym.scenarios.hale import build_simulation
sim = build_simulation("modal", aero="reduced", sigma=1.5, cache_dir=sys.argv[2] or None)
cmds = np.random.default_rng(0).uniform(-0.1, 0.1, int(sys.argv[3]))
smooth = 0.01 * np.sin(0.3 * np.arange(cmds.size))
sim.reset(roll=np.radians(10.0))
for c in cmds:
    sim.step(controls={"aileron": c})
print("ready", flush=True)
for line in sys.stdin:
    sim.reset(roll=np.radians(10.0))
    t0 = time.perf_counter()
    for c in (cmds if line.strip() == "random" else smooth):
        sim.step(controls={"aileron": float(c)})
    print((time.perf_counter() - t0) / cmds.size * 1e6, flush=True)
"""


def commit_of(path: Path) -> str:
    out = subprocess.run(["git", "-C", str(path), "rev-parse", "HEAD"], capture_output=True,
                         text=True, check=True)  # fmt: skip
    return out.stdout.strip()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("base", type=Path, help="the baseline checkout")
    ap.add_argument("new", type=Path, help="the checkout compared with it")
    ap.add_argument("--rounds", type=int, default=40)
    ap.add_argument("--steps", type=int, default=400, help="steps per burst")
    ap.add_argument("--cache", default=str(Path.home() / ".cache" / "flexgym"))
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    prov = provenance.start(RESULTS.parents[1], args.allow_dirty)
    paths = [args.base.resolve(), args.new.resolve()]
    workers = [
        subprocess.Popen([sys.executable, "-c", WORKER, str(p), args.cache, str(args.steps)],
                         stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        for p in paths
    ]  # fmt: skip
    for w in workers:
        if w.stdout.readline().strip() != "ready":
            raise RuntimeError("a worker failed to start (see its error output above)")
    times = {(i, kind): [] for i in range(2) for kind in ("random", "smooth")}
    for _ in range(args.rounds):
        for kind in ("random", "smooth"):
            for i, w in enumerate(workers):
                w.stdin.write(kind + "\n")
                w.stdin.flush()
                times[i, kind].append(float(w.stdout.readline()))
    for w in workers:
        w.stdin.close()
        w.wait()
    out = {"base": {"path": str(paths[0]), "commit": commit_of(paths[0])},
           "new": {"path": str(paths[1]), "commit": commit_of(paths[1])},
           "rounds": args.rounds, "steps_per_burst": args.steps}  # fmt: skip
    for kind in ("random", "smooth"):
        base, new = np.array(times[0, kind]), np.array(times[1, kind])
        ratio = new / base
        out[kind] = {
            "base_us_min": base.min(), "base_us_median": float(np.median(base)),
            "new_us_min": new.min(), "new_us_median": float(np.median(new)),
            "time_ratio_new_over_base_median": float(np.median(ratio)),
            "time_ratio_quartiles": [float(q) for q in np.percentile(ratio, [25, 75])],
        }  # fmt: skip
        print(f"{kind}: base {base.min():.1f} µs (min), new {new.min():.1f} µs (min); "
              f"paired time ratio new/base {np.median(ratio):.3f}", flush=True)  # fmt: skip
    RESULTS.mkdir(exist_ok=True)
    prov.write_json(RESULTS / f"paired_step_{out['new']['commit'][:7]}.json", out)


if __name__ == "__main__":
    main()
