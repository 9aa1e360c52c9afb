"""Thread policy (flexgym.threads): no process-wide effect at import, limits local to solver calls.

Reference: threadpoolctl's report of the loaded BLAS pools and numba.get_num_threads(), before,
inside and after the limited code; exact integer equality.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys

import numba
import pytest
import scipy.linalg  # noqa: F401  (load every BLAS before counting pools)
from threadpoolctl import threadpool_info, threadpool_limits

from flexgym import threads


def _blas_threads() -> list[int]:
    return [i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"]


@contextlib.contextmanager
def two_threads():
    """Two BLAS and two numba threads outside: a limit to one is then visible (an earlier test
    or an environment may have left the process at one, where "== 1" inside proves nothing)."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here: a limit to one cannot be told apart")
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        with threadpool_limits(2, user_api="blas"):
            assert set(_blas_threads()) == {2} and numba.get_num_threads() == 2
            yield
    finally:
        numba.set_num_threads(before)


def test_import_leaves_the_process_thread_counts_alone():
    # a fresh interpreter with 2 BLAS threads: importing flexgym and its solvers must keep them
    code = (
        "import json, numpy, scipy.linalg\n"
        "from threadpoolctl import threadpool_info\n"
        "def blas(): return sorted(i['num_threads'] for i in threadpool_info()"
        " if i['user_api'] == 'blas')\n"
        "before = blas()\n"
        "import flexgym, flexgym.structure, flexgym.aero, flexgym.aeroelastic.coupled\n"
        "print(json.dumps([before, blas()]))\n"
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "2"}
    env.pop("FLEXGYM_BLAS_THREADS", None)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, timeout=300).stdout  # fmt: skip
    before, after = json.loads(out.strip().splitlines()[-1])
    assert before and min(before) == 2
    assert after == before


def test_limit_applies_inside_and_restores_after():
    with two_threads():
        outside = _blas_threads()
        with threads.limit(blas=1, numba=1):
            assert set(_blas_threads()) == {1}
            assert numba.get_num_threads() == 1
            with threads.limit(blas=1, numba=1):  # re-entry is a no-op
                assert set(_blas_threads()) == {1}
        assert _blas_threads() == outside and numba.get_num_threads() == 2


def test_none_leaves_a_pool_alone():
    with two_threads():
        outside = _blas_threads()
        with threads.limit(blas=None, numba=None):
            assert _blas_threads() == outside and numba.get_num_threads() == 2


def test_solver_entry_points_use_the_setting(monkeypatch):
    from flexgym.aero.uvlm import UVLM
    from flexgym.aeroelastic.trim import trim_level_flight  # what trim_hale calls
    from flexgym.structure import solve_static

    for fn in (solve_static, trim_level_flight, UVLM.step, UVLM.solve_steady):
        assert hasattr(fn, "__wrapped__"), fn  # decorated with threads.limited

    seen = []

    @threads.limited
    def solver():
        seen.append((_blas_threads(), numba.get_num_threads()))

    monkeypatch.setitem(threads._setting, "blas", 1)
    monkeypatch.setitem(threads._setting, "numba", 1)
    with two_threads():
        outside = _blas_threads()
        solver()
        threads.set_threads(blas=None)  # monkeypatch restores the setting afterwards
        solver()
    assert set(seen[0][0]) == {1} and seen[0][1] == 1
    assert seen[1][0] == outside  # None: the caller's BLAS pools as they were


def test_settings_are_checked(monkeypatch):
    with pytest.raises(ValueError, match="BLAS threads must be an integer >= 1"):
        threads.set_threads(blas=0)
    with pytest.raises(ValueError, match="numba threads must be an integer >= 1"):
        threads.limit(numba=1.5).__enter__()
    monkeypatch.setenv("FLEXGYM_BLAS_THREADS", "zero")
    with pytest.raises(ValueError, match="FLEXGYM_BLAS_THREADS must be an integer"):
        threads._parse("FLEXGYM_BLAS_THREADS", 1)
    monkeypatch.setenv("FLEXGYM_BLAS_THREADS", "none")
    assert threads._parse("FLEXGYM_BLAS_THREADS", 1) is None
    monkeypatch.delenv("FLEXGYM_BLAS_THREADS")
    assert threads._parse("FLEXGYM_BLAS_THREADS", 1) == 1


def test_libraries_loaded_later_are_found(monkeypatch):
    # a BLAS loaded by an import after the first limit() (slycot, torch, ...) must be limited
    # too: the controller is rebuilt once sys.modules has grown (seen failing without it when
    # tests/test_aero_reduced.py ran first)
    with threads.limit(blas=1):
        first = threads._controller
    monkeypatch.setitem(sys.modules, "flexgym_test_new_module", object())
    with two_threads(), threads.limit(blas=1):
        assert threads._controller is not first
        assert set(_blas_threads()) == {1}


def test_a_library_loaded_inside_a_limit_is_limited_by_a_nested_one():
    # slycot brings its own OpenBLAS and is imported inside the limited Eq. 14 build: the nested
    # limit of the balancing call must reach it (it did not: the balancing ran 2 BLAS threads
    # and took 180 s instead of ~30 s on the loaded 2-core machine). Fresh interpreter, so that
    # slycot is not loaded yet.
    pytest.importorskip("slycot")
    code = (
        "import scipy.linalg, json\n"
        "from threadpoolctl import threadpool_info\n"
        "from flexgym import threads\n"
        "with threads.limit(blas=1):\n"
        "    import slycot  # noqa\n"
        "    with threads.limit(blas=1):\n"
        "        print(json.dumps([i['num_threads'] for i in threadpool_info()\n"
        "                          if i['user_api'] == 'blas']))\n"
    )
    env = {k: v for k, v in os.environ.items() if not k.endswith("_NUM_THREADS")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, env=env)  # fmt: skip
    assert out.returncode == 0, out.stderr
    counts = json.loads(out.stdout.strip().splitlines()[-1])
    assert len(counts) >= 2 and set(counts) == {1}, counts
