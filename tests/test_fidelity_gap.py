"""The fidelity-gap map (validation/fidelity_gap.py): complete, consistent, current, replayable.

Verification of the committed results against the code that wrote them: every planned run is in
the JSON, every error follows from the stored metrics by the documented formula, the docs'
tables are generated from the JSON, and one fast-fidelity run of the map replays (tolerance
1e-9 relative: the same code, the same trim from the cache).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "validation"))

import fidelity_gap as gap  # noqa: E402
import plot_fidelity_gap as plot  # noqa: E402

DATA = json.loads(gap.OUT.read_text())
BANK = json.loads(plot.BANK_RESULTS.read_text()) if plot.BANK_RESULTS.exists() else None


def test_every_planned_run_is_in_the_map():
    fids = list(gap.FIDELITIES) + [gap.TRUTH]
    assert DATA["fidelities"] == fids and DATA["sigmas"] == list(gap.SIGMAS)
    maps = [(DATA, gap.TASKS)] + ([(BANK, ("bank",))] if BANK else [])
    for data, tasks in maps:
        assert set(data["map"]) == set(tasks)
        for task in tasks:
            cells = data["map"][task]
            assert len(cells) == len(gap.SIGMAS) * len(gap.loops(task)) * len(gap.points(task))
            for cell in cells:
                assert set(cell["fidelities"]) == set(fids)


def test_errors_follow_from_the_stored_metrics():
    checked = 0
    for task, cells in plot.load()["map"].items():
        for cell in cells:
            truth = cell["fidelities"][gap.TRUTH]
            if truth["error"] is not None:
                continue
            for fid in gap.FIDELITIES:
                f = cell["fidelities"][fid]
                for key in ("peak_root_moment_increment", "rms_root_moment_increment",
                            "peak_tip_deflection_increment"):  # fmt: skip
                    ref = truth["metrics"][key]
                    assert f["errors"][key] == pytest.approx(
                        abs(f["metrics"][key] - ref) / ref, rel=1e-12
                    )
                assert f["material"] == gap.material(task, f["errors"])
                checked += 1
    assert checked > 100


def test_the_docs_tables_are_current():
    assert plot.TABLES.read_text() == plot.tables(plot.load()), (
        "docs/fidelity_gap_tables.md is stale: run python validation/plot_fidelity_gap.py"
    )


def test_one_fast_run_replays():
    """The 50 m, 0.5 m/s gust at modal-linear, sigma 1.5, open loop."""
    task, fid, sigma, loop = "gust", "modal-linear", 1.5, "open"
    index = gap.GUSTS.index((50.0, 0.5))
    point = gap.points(task)[index]
    run = gap.fly(task, fid, sigma, loop, point)
    cells = [c for c in DATA["map"][task] if c["sigma"] == sigma and c["loop"] == loop]
    stored = cells[index]["fidelities"][fid]["metrics"]
    for key, value in gap.metrics(task, run).items():
        if isinstance(value, float):
            assert value == pytest.approx(stored[key], rel=1e-9), key
    assert not math.isnan(stored["peak_root_moment_increment"])
