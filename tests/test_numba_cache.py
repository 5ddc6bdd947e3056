"""numba's disk cache hits in a fresh process (issue 19): a kernel that compiles again in every
process counts its compilation as computation time (it once did: a default array argument of
_kkt.interior_point made numba miss its cache in every process, 6-18 s a `run`).

This process runs every timed code path of the solvers (numba_probe.run_paths: every solver
under both schemes, certified refinement, the interior point and its certificate), which fills
the disk cache with whatever it lacked; then a fresh process runs the same paths and must compile
nothing (numba writes a cache file only when it compiles; the files themselves are not compared:
the suite's other worker may be filling the cache for other kernels meanwhile)."""

import json
import subprocess
import sys
from pathlib import Path

import totp_bench
from totp_bench.solvers import REGISTRY
from numba_probe import run_paths

PROBE = Path(__file__).with_name("numba_probe.py")


def cache_files() -> list:
    """numba's cache files of the package (index and data)."""
    root = Path(totp_bench.__file__).parent
    return [f for pattern in ("*.nbi", "*.nbc") for f in root.rglob(pattern)]


def probe() -> dict:
    out = subprocess.run([sys.executable, str(PROBE)], capture_output=True, text=True, timeout=600,
                         cwd=PROBE.parent)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout)


def test_a_fresh_process_compiles_nothing():
    paths = run_paths()
    # every solver and 4 extra paths (certify, polish, two executions) under each scheme
    assert len(paths) == 2 * (len(REGISTRY) + 4), paths
    assert cache_files(), "numba wrote no cache file for the package"
    # numba saves a cache index without a lock: on a cold cache the suite's other worker, compiling
    # the same kernel at the same moment, can drop this process's entry once. A kernel whose cache
    # does not work compiles in every fresh process: it fails two probes in a row.
    first = probe()
    assert first["paths"] == paths
    if first["compiled"]:
        again = probe()
        both = sorted(set(first["compiled"]) & set(again["compiled"]))
        assert both == [], f"compiled again in two fresh processes in a row: {both}"
