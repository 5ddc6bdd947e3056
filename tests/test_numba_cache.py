"""numba's disk cache hits in a fresh process (issue 19): a kernel that compiles again in every
process counts its compilation as computation time (it once did: a default array argument of
_kkt.interior_point made numba miss its cache in every process, 6-18 s a `run`).

This process runs every timed code path of the solvers (numba_probe.run_paths: every solver
under both schemes, certified refinement, the interior point and its certificate), which fills
the disk cache with whatever it lacked; then a fresh process runs the same paths and must compile
nothing and write no cache file."""

import json
import subprocess
import sys
from pathlib import Path

import totp_bench
from numba_probe import run_paths

PROBE = Path(__file__).with_name("numba_probe.py")


def cache_files() -> dict:
    """numba's cache files of the package (index and data) with their modification times."""
    root = Path(totp_bench.__file__).parent
    return {str(f): f.stat().st_mtime_ns for pattern in ("*.nbi", "*.nbc") for f in root.rglob(pattern)}


def test_a_fresh_process_compiles_nothing():
    paths = run_paths()
    assert len(paths) == 28, paths   # 12 solvers and 2 extra paths, under each scheme
    before = cache_files()
    assert before, "numba wrote no cache file for the package"
    out = subprocess.run([sys.executable, str(PROBE)], capture_output=True, text=True, timeout=600,
                         cwd=PROBE.parent)
    assert out.returncode == 0, out.stderr[-3000:]
    report = json.loads(out.stdout)
    assert report["paths"] == paths
    assert report["compiled"] == [], f"compiled again in a fresh process: {report['compiled']}"
    assert cache_files() == before, "a fresh process wrote numba cache files"
