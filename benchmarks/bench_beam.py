"""Beam speed benchmark: residual + tangent assembly, free-flying Newmark step, static gravity
solution, scaling with element count.  Writes benchmarks/results/beam.json.

Run:  python benchmarks/bench_beam.py

Each run measures the current kernels and the baseline: the kernels of commit
:data:`BASELINE_COMMIT` (``flexgym/structure/kernels.py``, ``flexgym/rotations.py`` and
``flexgym/smallmat.py`` before the kernel work), read from git's object store and loaded in
place of the current ones in the assembler, the rest of the tree unchanged. The working tree stays
clean, so both records carry the one commit stamp of the run.

The HALE structure comes from ``flexgym.aircraft.hale.build_hale_structure`` when that module
exists; otherwise a stand-in wing is used (2 x 16 three-noded elements, semi-span 16 m, EA = GA =
1e9, GJ = 1e4, EI_flap = 2e4, EI_chord = 4e6, m = 0.75 kg/m, a 50 kg payload and a 1.4 kg rigid
fuselage/empennage lumped at the clamped root node).
"""

from __future__ import annotations

import argparse
import importlib
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType

import numpy as np
import scipy.sparse.linalg as spla

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's flexgym

from flexgym import provenance  # noqa: E402
from flexgym.provenance import best_time  # noqa: E402
from flexgym.structure import (
    BeamState,
    NewmarkIntegrator,
    NodalLoads,
    Section,
    StructureBuilder,
    solve_static,
)
from flexgym.structure.assembly import Assembler

GRAVITY = np.array([0.0, 0.0, 9.81])
BASELINE_COMMIT = "c2beed7"
RESULTS = Path(__file__).parent / "results" / "beam.json"


def stand_in_wing(n_elements: int = 32, sigma: float = 1.0):
    """Clamped-root straight wing of ``n_elements`` 3-noded elements (half per side)."""
    sec = Section.from_properties(
        1e9 * sigma, 1e9 * sigma, 1e9 * sigma, 1e4 * sigma, 2e4 * sigma, 4e6 * sigma,
        0.75, inertia=[0.1, 1e-4, 0.1],
    )  # fmt: skip
    b = StructureBuilder()
    root = b.add_node([0.0, 0.0, 0.0])
    half = n_elements // 2
    b.add_straight_beam(root, [0.0, 16.0, 0.0], half, sec, [1.0, 0.0, 0.0])
    b.add_straight_beam(root, [0.0, -16.0, 0.0], n_elements - half, sec, [1.0, 0.0, 0.0])
    b.add_lumped_mass(root, 50.0)
    b.add_lumped_mass(root, 1.4)
    b.clamp(root)
    return b.build()


def hale_structure(sigma: float = 1.0, pdih: float = 0.25):
    """(model, name): the project's HALE structure if available, else the stand-in wing."""
    try:
        from flexgym.aircraft.hale import build_hale_structure
    except ImportError:
        return stand_in_wing(32, sigma), "stand-in wing 2 x 16 el (hale module absent)"
    model = build_hale_structure(sigma=sigma, pdih=pdih).model
    return model, f"flexgym.aircraft.hale.build_hale_structure(sigma, pdih={pdih})"


def deformed_state(model, seed: int = 0) -> BeamState:
    """A generic state (small random deformation, rates, frame motion) so no term vanishes."""
    rng = np.random.default_rng(seed)
    st = BeamState.undeformed(model.nodes0)
    fn = model.free_nodes
    for f, s in (("pos", 0.01), ("rot", 0.05), ("vel", 0.1), ("rotvel", 0.1),
                 ("acc", 0.1), ("rotacc", 0.1)):  # fmt: skip
        getattr(st, f)[fn] += s * rng.normal(size=(len(fn), 3))
    st.beta = 0.1 * rng.normal(size=6)
    st.beta_dot = 0.1 * rng.normal(size=6)
    return st


def assembly_times(model, n: int = 50) -> dict:
    asm = Assembler(model)
    st = deformed_state(model)
    ld = NodalLoads(model.n_nodes)
    c = (1.0, 80.0, 1600.0)
    t_jac = best_time(lambda: asm.evaluate(st, ld, GRAVITY, factors=c, jacobian=True), n)
    t_res = best_time(lambda: asm.evaluate(st, ld, GRAVITY, factors=c, jacobian=False), n)
    asm.evaluate(st, ld, GRAVITY, factors=c, jacobian=True)
    t_mat = best_time(lambda: asm.matrix(True), n)
    mat = asm.matrix(True)
    t_lu = best_time(lambda: spla.splu(mat), n)
    return {
        "n_dof": int(model.n_dof),
        "n_stiffness_points": int(model.sp_nodes.shape[0]),
        "n_mass_points": int(model.mp_nodes.shape[0]),
        "assembly_jacobian_ms": 1e3 * t_jac,
        "assembly_residual_ms": 1e3 * t_res,
        "sparse_matrix_ms": 1e3 * t_mat,
        "splu_ms": 1e3 * t_lu,
    }


def newmark_step(model, n_steps: int = 30) -> dict:
    integ = NewmarkIntegrator(model, 0.05, free_flying=True, gravity=GRAVITY)
    integ.initialize(BeamState.undeformed(model.nodes0))
    for _ in range(3):  # warm-up (compilation, start transient)
        integ.step()
    ts, its = [], []
    for _ in range(n_steps):
        t0 = time.perf_counter()
        integ.step()
        ts.append(time.perf_counter() - t0)
        its.append(integ.last_report.iterations)
    return {
        "newmark_step_ms_mean": 1e3 * float(np.mean(ts)),
        "newmark_step_ms_median": 1e3 * float(np.median(ts)),
        "newmark_step_ms_min": 1e3 * float(np.min(ts)),
        "iterations_per_step_mean": float(np.mean(its)),
    }


def static_gravity(model, n: int = 7) -> dict:
    res = solve_static(model, gravity=GRAVITY)
    t = best_time(lambda: solve_static(model, gravity=GRAVITY), n)
    tip = int(np.argmax(np.abs(model.nodes0[:, 1])))
    return {
        "static_ms": 1e3 * t,
        "newton_iterations": int(res.report.total_iterations),
        "tip_deflection_m": float(res.state.pos[tip, 2] - model.nodes0[tip, 2]),
    }


def run_all() -> dict:
    model, name = hale_structure(1.0)
    out: dict = {"hale_model": name}
    out["hale_assembly"] = assembly_times(model)
    out["hale_newmark"] = newmark_step(model)
    static_model, _ = hale_structure(1.5)
    out["hale_static_sigma1.5"] = static_gravity(static_model)
    rows = []
    for ne in (16, 32, 64, 128):
        wing = stand_in_wing(ne)
        row = {"n_elements": ne}
        row.update(assembly_times(wing, 30))
        row.update(newmark_step(wing, 10))
        rows.append(row)
    out["scaling"] = rows
    return out


def print_table(res: dict, title: str) -> None:
    a, nm, s = res["hale_assembly"], res["hale_newmark"], res["hale_static_sigma1.5"]
    print(f"== {title}: {res['hale_model']}")
    print(f"  assembly r+K: {a['assembly_jacobian_ms']:.3f} ms, r only "
          f"{a['assembly_residual_ms']:.3f} ms, sparse {a['sparse_matrix_ms']:.3f} ms, "
          f"splu {a['splu_ms']:.3f} ms")  # fmt: skip
    print(f"  Newmark step (free flight): {nm['newmark_step_ms_mean']:.2f} ms mean, "
          f"{nm['iterations_per_step_mean']:.2f} iterations")  # fmt: skip
    print(f"  static gravity (sigma 1.5): {s['static_ms']:.2f} ms, "
          f"{s['newton_iterations']} iterations")  # fmt: skip
    print(f"  {'el':>4} {'dof':>5} {'r+K ms':>8} {'r ms':>7} {'sparse':>7} {'splu':>7} "
          f"{'step ms':>8} {'it':>5}")  # fmt: skip
    for r in res["scaling"]:
        print(f"  {r['n_elements']:4d} {r['n_dof']:5d} {r['assembly_jacobian_ms']:8.3f} "
              f"{r['assembly_residual_ms']:7.3f} {r['sparse_matrix_ms']:7.3f} "
              f"{r['splu_ms']:7.3f} {r['newmark_step_ms_mean']:8.2f} "
              f"{r['iterations_per_step_mean']:5.2f}")  # fmt: skip


def baseline_kernels(repo: Path, commit: str = BASELINE_COMMIT) -> ModuleType:
    """The assembly kernels of ``commit``, imported from git objects into a temporary folder."""
    tmp = Path(tempfile.mkdtemp(prefix="bench_beam_baseline_"))

    def show(path: str) -> str:
        return subprocess.run(["git", "show", f"{commit}:{path}"], cwd=repo, check=True,
                              capture_output=True, text=True).stdout  # fmt: skip

    modules = {"smallmat": "flexgym/smallmat.py", "rotations": "flexgym/rotations.py",
               "kernels": "flexgym/structure/kernels.py"}  # fmt: skip
    for name, path in modules.items():
        text = show(path)
        for dep, dep_path in modules.items():  # the old kernels call the old small-matrix code
            dotted = dep_path.removesuffix(".py").replace("/", ".")
            text = text.replace(f"from {dotted} import", f"from old_{dep} import")
        (tmp / f"old_{name}.py").write_text(text)
    sys.path.insert(0, str(tmp))
    try:
        return importlib.import_module("old_kernels")
    finally:
        sys.path.remove(str(tmp))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    provenance.add_dirty_option(ap)
    args = ap.parse_args()
    repo = Path(__file__).resolve().parents[1]
    prov = provenance.start(repo, args.allow_dirty)
    import flexgym.structure.assembly as assembly

    current = assembly.kernels
    assembly.kernels = baseline_kernels(repo)
    try:
        baseline = run_all()
    finally:
        assembly.kernels = current
    res = run_all()
    out = {"baseline_kernels_commit": prov_commit(repo, BASELINE_COMMIT),
           "baseline": baseline, "current": res}  # fmt: skip
    print_table(baseline, f"baseline (kernels of {BASELINE_COMMIT})")
    print_table(res, "current")
    out["speedup"] = {
        f"{r0['n_elements']}_el_assembly_jacobian": r0["assembly_jacobian_ms"]
        / r1["assembly_jacobian_ms"]
        for r0, r1 in zip(baseline["scaling"], res["scaling"])
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    prov.write_json(RESULTS, out, indent=2)
    print(f"wrote {RESULTS}")


def prov_commit(repo: Path, rev: str) -> str:
    """The full hash of ``rev``."""
    return subprocess.run(["git", "rev-parse", rev], cwd=repo, check=True, capture_output=True,
                          text=True).stdout.strip()  # fmt: skip


if __name__ == "__main__":
    main()
