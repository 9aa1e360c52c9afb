"""Shared test configuration."""

from hypothesis import settings

# numba compiles each kernel on first call; a per-example deadline would count the compile time.
settings.register_profile("flexgym", deadline=None, max_examples=60, derandomize=True)
settings.load_profile("flexgym")


# ---- validation evidence ---------------------------------------------------------------------
# Tests that compare against an outside reference record (case, reference, source, tolerance,
# value, pass) here; at the end of the session the records are merged into
# validation/results/validation.json, which validation/make_table.py renders as docs/validation.md.
import json  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

_RECORDS: dict[str, dict] = {}
_RESULTS = Path(__file__).resolve().parents[1] / "validation" / "results" / "validation.json"


@pytest.fixture
def record():
    """record(case, value, reference, tolerance, source, passed=None, unit="") -> passed."""

    def _record(case, value, reference, tolerance, source, passed=None, unit=""):
        if passed is None:
            passed = bool(abs(value - reference) <= tolerance * max(abs(reference), 1e-300))
        _RECORDS[case] = {
            "value": float(value),
            "reference": float(reference),
            "tolerance": str(tolerance) if isinstance(tolerance, str) else float(tolerance),
            "source": source,
            "unit": unit,
            "passed": bool(passed),
        }
        return passed

    return _record


def pytest_sessionfinish(session, exitstatus):
    if not _RECORDS:
        return
    _RESULTS.parent.mkdir(parents=True, exist_ok=True)
    old = json.loads(_RESULTS.read_text()) if _RESULTS.exists() else {}
    old.update(_RECORDS)
    _RESULTS.write_text(json.dumps(old, indent=1, sort_keys=True))
