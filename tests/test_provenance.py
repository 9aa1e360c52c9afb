"""Clean-tree provenance of results (flexgym.provenance) and the opt-in validation records.

Reference: git itself. A temporary repository is committed, then modified in each way that
changes what code computes (tracked source edit, new untracked module) and in ways that do not
(results, figures, prose); only the former must make a script refuse to write.
"""

import json
import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

from flexgym import provenance

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(
    subprocess.run(["git", "--version"], capture_output=True).returncode != 0,
    reason="git not available",
)


def _git(repo: Path, *cmd: str) -> None:
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", *cmd], cwd=repo,
                   check=True, capture_output=True)  # fmt: skip


@pytest.fixture
def repo(tmp_path: Path) -> Path:
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "model.py").write_text("K = 1\n")
    (tmp_path / "validation" / "results").mkdir(parents=True)
    (tmp_path / "validation" / "results" / "r.json").write_text("{}")
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text("text\n")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-q", "-m", "init")
    return tmp_path


def test_clean_tree_is_accepted_and_stamped(repo):
    prov = provenance.start(repo, package=repo / "pkg")
    (repo / "validation" / "results" / "r.json").write_text('{"x": 1}')  # outputs may change
    (repo / "docs" / "a.md").write_text("new text\n")
    (repo / "docs" / "new_figure.png").write_bytes(b"\x89PNG")
    prov.write_json(repo / "validation" / "results" / "out.json", {"value": 2.0})
    out = json.loads((repo / "validation" / "results" / "out.json").read_text())
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True,
                          text=True).stdout.strip()  # fmt: skip
    assert out["git_commit"] == head and len(head) == 40
    assert out["git_dirty"] is False and out["machine"]["git_dirty_files"] == []
    assert out["value"] == 2.0


@pytest.mark.parametrize("change", ["edit", "untracked_module", "delete"])
def test_dirty_source_is_refused(repo, change):
    if change == "edit":
        (repo / "pkg" / "model.py").write_text("K = 2\n")
    elif change == "untracked_module":
        (repo / "pkg" / "extra.py").write_text("J = 3\n")
    else:
        (repo / "pkg" / "model.py").unlink()
    with pytest.raises(provenance.DirtyTreeError, match="uncommitted source changes"):
        provenance.start(repo, package=repo / "pkg")
    prov = provenance.start(repo, allow_dirty=True, package=repo / "pkg")  # stamped loudly instead
    stamp = prov.stamp()
    assert stamp["git_dirty"] is True
    assert stamp["machine"]["git_dirty_files"][0].startswith("pkg/")  # full path, no lost char


def test_change_during_the_run_is_refused(repo):
    prov = provenance.start(repo, package=repo / "pkg")
    (repo / "pkg" / "model.py").write_text("K = 2\n")
    with pytest.raises(provenance.DirtyTreeError, match="before writing"):
        prov.write_json(repo / "validation" / "results" / "out.json", {})
    assert not (repo / "validation" / "results" / "out.json").exists()


def test_code_from_another_checkout_is_refused(repo, tmp_path_factory):
    # e.g. an editable install of another worktree: the stamped commit would not be the code's
    other = tmp_path_factory.mktemp("other")
    with pytest.raises(provenance.DirtyTreeError, match="outside the repo"):
        provenance.start(repo, package=other)


def test_not_a_checkout_counts_as_dirty(tmp_path):
    with pytest.raises(provenance.DirtyTreeError, match="not a git checkout"):
        provenance.start(tmp_path)


def test_validation_records_are_written_only_on_request(tmp_path, monkeypatch):
    # a plain test run must write nothing into the source tree (tests/conftest.py)
    import conftest

    monkeypatch.setattr(conftest, "_RECORDS", {"case": {"value": 1.0, "kind": "validation"}})

    def session(target):
        cfg = types.SimpleNamespace(getoption=lambda name: target)
        return types.SimpleNamespace(config=cfg)

    before = {p: p.stat().st_mtime_ns for p in (conftest.ROOT / "validation").rglob("*.json")}
    conftest.pytest_sessionfinish(session(None), 0)
    after = {p: p.stat().st_mtime_ns for p in (conftest.ROOT / "validation").rglob("*.json")}
    assert before == after
    target = tmp_path / "records.json"
    conftest.pytest_sessionfinish(session(str(target)), 0)
    rec = json.loads(target.read_text())["case"]
    assert rec["git_commit"] == provenance.git_commit(conftest.ROOT)
    assert isinstance(rec["git_dirty"], bool)


def test_numba_cache_is_keyed_by_the_jitted_code(tmp_path):
    # numba re-uses a cached caller compiled against an edited callee in another file; flexgym
    # keys its cache folder by the contents of every numba module (flexgym.numba_cache_dir)
    import numba

    import flexgym

    pkg = tmp_path / "pkg"
    pkg.mkdir()
    jit = "from numba import njit\n@njit(cache=True)\n"
    (pkg / "callee.py").write_text(jit + "def f(x): return x\n")
    (pkg / "caller.py").write_text("import numba\nfrom callee import f\n")
    (pkg / "plain.py").write_text("X = 1\n")
    first = flexgym.numba_cache_dir(pkg)
    (pkg / "plain.py").write_text("X = 2\n")  # no numba: same kernels, same cache
    assert flexgym.numba_cache_dir(pkg) == first
    (pkg / "callee.py").write_text(jit + "def f(x): return 2 * x\n")
    assert flexgym.numba_cache_dir(pkg) != first
    assert numba.config.CACHE_DIR == flexgym.numba_cache_dir() or "NUMBA_CACHE_DIR" in os.environ


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "benchmarks").glob("*.py")))
def test_every_benchmark_imports_its_own_checkout_first(script):
    """Run from a second clone, a benchmark must measure (and stamp) that clone's code, not the
    editable install's: its checkout goes first on sys.path before the first flexgym import
    (directly, or through validation/hale_common.py, which does it)."""
    lines = (ROOT / "benchmarks" / script).read_text().splitlines()
    first = next((i for i, line in enumerate(lines)
                  if line.startswith(("from flexgym", "import flexgym", "from hale_common"))),
                 None)  # fmt: skip
    if first is None:  # imports flexgym only in subprocesses it starts with its own path
        return
    own = "sys.path.insert(0, str(Path(__file__).resolve().parents[1]))"
    through_common = lines[first].startswith("from hale_common")
    assert through_common or any(own in line for line in lines[:first]), script


@pytest.mark.parametrize("script", ["bench_monolithic.py", "bench_linear_uvlm.py"])
def test_a_benchmark_run_from_a_second_clone_imports_and_stamps_that_clone(script, tmp_path):
    """Issue 22 item 6 as filed: run from a second clone (with whatever editable install the
    environment has, PYTHONPATH unset), the benchmark's module level must import the clone's
    flexgym, so that its provenance check accepts the clone (before, it imported the editable
    install's and refused: "<code imported from ..., outside the repo>"). The benchmark's work
    is not run (``run_path`` under another name than ``__main__``)."""
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "-q", "--shared", str(ROOT), str(clone)], check=True,
                   capture_output=True)  # fmt: skip
    code = ("import runpy, sys; g = runpy.run_path(sys.argv[1], run_name='bench'); import "
            "flexgym; print(flexgym.__file__); g['provenance'].start(sys.argv[2])")  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out = subprocess.run([sys.executable, "-c", code, str(clone / "benchmarks" / script),
                          str(clone)], cwd=tmp_path, env=env, capture_output=True,
                         text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert Path(out.stdout.strip()).resolve() == (clone / "flexgym" / "__init__.py").resolve()
