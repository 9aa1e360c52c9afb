"""The package's layers point one way (docs/architecture.md): no module imports a higher layer.

Reference: the layer table of docs/architecture.md, which this test reads, so that the document
and the rule cannot drift apart. Every ``import`` / ``from ... import`` of every module under
flexgym/ and envs/ (the subpackage flexgym.envs), at any depth (inside functions and
``TYPE_CHECKING`` blocks too: a lazy import is still a dependency), must name a module of its
own unit or of a strictly lower layer; units sharing a layer (structure and aero) are
independent of each other. Checked to fail: adding ``from flexgym.aircraft.hale import CHORD``
to flexgym/aeroelastic/trim.py makes it report that upward import.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "architecture.md"


def layer_table() -> list[tuple[int, str, list[str]]]:
    """(layer, unit name, module prefixes) from the table rows ``| n | unit | `a`, `b` | ... |``."""
    rows = []
    for line in DOC.read_text().splitlines():
        m = re.match(r"^\|\s*(\d+)\s*\|\s*([\w-]+)\s*\|([^|]*)\|", line)
        if m:
            mods = re.findall(r"`(flexgym[\w.]*)`", m.group(3))
            rows.append((int(m.group(1)), m.group(2), mods))
    return rows


def modules() -> dict[str, Path]:
    """Dotted name -> file of every module of the installed package (envs/ is flexgym.envs)."""
    out = {}
    for base, prefix in ((ROOT / "flexgym", "flexgym"), (ROOT / "envs", "flexgym.envs")):
        for path in sorted(base.rglob("*.py")):
            parts = list(path.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([prefix, *parts])] = path
    return out


def imported(name: str, path: Path, known: set[str]) -> list[tuple[int, str]]:
    """(line, module) of every flexgym module that ``name`` imports."""
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against this module's package
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            for a in node.names:  # `from pkg import submodule` imports the submodule
                sub = f"{mod}.{a.name}"
                out.append((node.lineno, sub if sub in known else mod))
    return [(line, m) for line, m in out if m == "flexgym" or m.startswith("flexgym.")]


def unit_of(module: str, table) -> tuple[int, str] | None:
    """(layer, unit) of the longest module prefix in the table that ``module`` falls under
    (``flexgym`` itself, the package's ``__init__``, only by exact name)."""
    best = None
    for layer, unit, prefixes in table:
        for p in prefixes:
            under = module == p or (p != "flexgym" and module.startswith(p + "."))
            if under and (best is None or len(p) > best[0]):
                best = (len(p), layer, unit)
    return None if best is None else best[1:]


def test_layer_table_is_complete():
    """Every module belongs to exactly one unit of the table (a new package must be placed)."""
    table = layer_table()
    assert len(table) >= 6, f"layer table not found in {DOC}"
    unplaced = [m for m in modules() if unit_of(m, table) is None]
    assert not unplaced, f"modules in no layer of docs/architecture.md: {unplaced}"


def test_no_import_goes_up_or_across():
    table = layer_table()
    mods = modules()
    known = set(mods)
    bad = []
    for name, path in mods.items():
        layer, unit = unit_of(name, table)
        for line, target in imported(name, path, known):
            placed = unit_of(target, table)
            assert placed is not None, f"{path}:{line} imports {target}, in no layer"
            t_layer, t_unit = placed
            if t_unit != unit and t_layer >= layer:
                rel = path.relative_to(ROOT)
                bad.append(f"{rel}:{line}: {name} ({unit}, layer {layer}) imports {target} "
                           f"({t_unit}, layer {t_layer})")  # fmt: skip
    assert not bad, "imports against the layer order of docs/architecture.md:\n" + "\n".join(bad)


def test_engine_flies_any_aircraft_record():
    """The engine reads an aircraft only through the Aircraft protocol: the HALE's parts in a
    plain FlexibleAircraft record trim and fly exactly as the HALE itself (reference: the same
    run on the HaleAircraft, bit for bit; a read of a HALE-only attribute raises here)."""
    import numpy as np

    from flexgym.aeroelastic.coupled import CoupledSimulation
    from flexgym.aeroelastic.trim import trim_level_flight
    from flexgym.aircraft.hale import AIR_DENSITY, FLIGHT_SPEED, build_hale
    from flexgym.coupling import Aircraft, FlexibleAircraft

    hale = build_hale(sigma=1.5, pdih=0.25, n_elements_semispan=4)
    plain = FlexibleAircraft(hale.model, hale.aero_map, hale.reference_node, hale.right_wing,
                             hale.left_wing, hale.thrust_nodes)  # fmt: skip
    assert isinstance(hale, Aircraft) and isinstance(plain, Aircraft)
    rows = []
    for ac in (hale, plain):
        trim = trim_level_flight(ac, FLIGHT_SPEED, AIR_DENSITY)
        sim = CoupledSimulation(ac, trim, dt=0.1, wake_panels=6, max_coupling_iterations=2)
        sim.reset(roll=0.05)
        rows.append(np.array([sim.step({"aileron": 0.01}).as_row() for _ in range(2)]))
    np.testing.assert_array_equal(rows[0], rows[1])


def test_not_an_aircraft_is_named():
    import pytest

    from flexgym.coupling import check_aircraft

    with pytest.raises(TypeError, match=r"lacks \['aero_map', 'reference_node'"):
        check_aircraft(type("Wing", (), {"model": None, "right_wing": [], "left_wing": [],
                                         "thrust_nodes": []})())  # fmt: skip


def aliases() -> dict[str, str]:
    """Old module -> new module, from the deprecated-alias table of docs/architecture.md."""
    text = DOC.read_text()
    return dict(re.findall(r"^\|\s*`(flexgym[\w.]*)`\s*\|\s*`(flexgym[\w.]*)`\s*\|", text, re.M))


def test_every_alias_is_its_new_module_and_warns():
    """Reference: the alias table of docs/architecture.md. Each old path, imported in a fresh
    interpreter, warns and gives the very module object of its new path (not a copy)."""
    import subprocess
    import sys

    table = aliases()
    assert len(table) >= 8, "alias table not found"
    code = ("import importlib, sys, warnings\n"
            "warnings.simplefilter('error', DeprecationWarning)\n"
            f"table = {table!r}\n"
            "for old, new in table.items():\n"
            "    target = importlib.import_module(new)\n"
            "    try:\n"
            "        importlib.import_module(old)\n"
            "    except DeprecationWarning as w:\n"
            "        assert new in str(w), (old, str(w))\n"
            "    else:\n"
            "        raise AssertionError(f'{old} did not warn')\n"
            "    warnings.simplefilter('ignore', DeprecationWarning)\n"
            "    sys.modules.pop(old, None)\n"
            "    assert importlib.import_module(old) is target, old\n"
            "    warnings.simplefilter('error', DeprecationWarning)\n"
            "print('ok')\n")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr[-2000:]
    files = {m for m, p in modules().items() if "\nmoved_module(__name__" in p.read_text()}
    assert files == set(table), f"alias files and the table differ: {files ^ set(table)}"


def test_no_module_imports_an_alias():
    """An alias loads its target by name, hidden from the layer check: the package must import
    the new paths only."""
    mods = modules()
    old = set(aliases())
    bad = [f"{name} imports {target}" for name, path in mods.items() if name not in old
           for _, target in imported(name, path, set(mods) | old) if target in old]  # fmt: skip
    assert not bad, bad
