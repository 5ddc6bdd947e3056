"""What enforcing --timeout costs per run (issue 10): the same small sweep (ni-like and reachability,
100 uniform points, 6 seeds each = 12 runs) through the local pool with --timeout (a forkserver
child per run), a local Dask cluster on 127.0.0.1 without --timeout (the job runs in the worker)
and with it (a subprocess per run: Dask workers under a nanny are daemonic, so multiprocessing
children are not allowed). Wall-clock per run, one worker / one job at a time.

Run: python benchmarks/bench_dask_timeout.py [--out DIR]   (writes results/dask-timeout/dask-timeout.md
and .csv, naming the commit)"""

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import pandas as pd
from distributed import LocalCluster

from totp_bench.cli import main
from totp_bench.reports.markdown import markdown_table
from _bench import write_results

BASE = ["compare", "--solvers", "ni-like,reachability", "--points", "100", "--repeat", "6", "--quiet"]
RUNS = 12


def timed(extra):
    out = Path(tempfile.mkdtemp())
    t0 = time.perf_counter()
    code = main(BASE + extra + ["--out", str(out)])
    wall = time.perf_counter() - t0
    shutil.rmtree(out, ignore_errors=True)
    assert code == 0, extra
    return wall / RUNS


def main_():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="write here instead of results/dask-timeout")
    out = ap.parse_args().out
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                           dashboard_address=None)
    addr = cluster.scheduler_address
    rows = [("local pool, --timeout 60 (forkserver child per run)", timed(["--jobs", "1", "--timeout", "60"])),
            ("Dask, no --timeout (in the worker)", timed(["--scheduler", addr])),
            ("Dask, --timeout 60 (subprocess per run)", timed(["--scheduler", addr, "--timeout", "60"]))]
    cluster.close()
    body = (f"`totp-bench {' '.join(BASE)}` ({RUNS} runs), one worker / one job at a time; wall-clock per run.\n\n"
            + markdown_table(["executor", "wall-clock per run [s]"], [(name, f"{t:.2f}") for name, t in rows]) + "\n"
            + f"\nOverhead of the timeout on Dask: {rows[2][1] - rows[1][1]:+.2f} s per run "
            f"(against the local pool: {rows[2][1] - rows[0][1]:+.2f} s)")
    write_results("dask-timeout", "What enforcing --timeout costs per run", body,
                  pd.DataFrame(rows, columns=["executor", "wall-clock per run [s]"]), script=Path(__file__).name,
                  out=out)


if __name__ == "__main__":
    main_()
