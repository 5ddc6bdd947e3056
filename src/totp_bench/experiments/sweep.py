"""Run a list of jobs through an executor into a ResultStore, with a progress bar."""

from tqdm import tqdm

from ..provenance import provenance
from .store import ResultStore


def run_sweep(jobs, outdir, executor, timeout=None, rerun=False, quiet=False, meta=None,
              keep_failed=False) -> ResultStore:
    """Run the jobs not yet done: a row in results.csv counts as done unless rerun; a failed row
    only with keep_failed (by default a rerun retries it)."""
    store = ResultStore(outdir)
    done = set() if rerun else (store.done if keep_failed else store.done_ok)
    todo, seen = [], set()
    for j in jobs:
        k = j.key()
        if k not in done and k not in seen:
            todo.append(j)
            seen.add(k)
    store.write_meta({"provenance": provenance(), "executor": executor.name, "timeout": timeout,
                      "jobs": len(jobs), "skipped_done": len(jobs) - len(todo), **(meta or {})})
    bar = tqdm(total=len(todo), disable=quiet or not todo, unit="run", dynamic_ncols=True)
    try:
        for job, row, arrays in executor.run(todo, timeout):
            store.add(row, arrays)
            bar.set_postfix_str(f"{job.solver} {row.get('status', '')}")
            bar.update(1)
    finally:
        bar.close()
        executor.close()
    return store
