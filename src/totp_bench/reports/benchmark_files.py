"""The files a finished benchmark writes beside its results.csv: runs.csv (every scored run),
summary.csv (per settings and solver), the performance profiles and report.md, each written whole."""

from ..atomic import write_frame, write_text
from ..errors import TotpError
from ..experiments.benchmark import score_results


def runs_file(scored):
    """runs.csv: the scored runs without the job key, the reason kept where a run did not succeed
    or gave a verdict (results.csv has every reason): a committed benchmark run stays small."""
    keep = ~scored["success"] | (scored["expect"] == "infeasible")
    return scored.drop(columns=["key"]).assign(reason=scored["reason"].where(keep, ""))


def write_benchmark_files(plan, store, time_limit, figure_format="png"):
    """Returns (the files written, report.md first; the scored runs, the references, the summary)."""
    from .benchmark_report import benchmark_report
    from .profile_figures import profile_figures
    scored, refs, summary = score_results(plan, store.frame, time_limit)
    out = store.outdir
    write_frame(out / "runs.csv", runs_file(scored))
    write_frame(out / "summary.csv", summary)
    try:
        figures = profile_figures(scored, out, list(plan.settings), f"test set {plan.test_set.name}", figure_format)
    except Exception as exc:  # noqa: BLE001 - the rows and scores are written; say so, no traceback
        raise TotpError(f"{out}: results.csv, runs.csv and summary.csv written, but the profiles failed "
                        f"({type(exc).__name__}: {exc}); the same command with --keep-failed (nothing is solved again) retries them") from exc
    meta = {**store.read_meta(), "time_limit": time_limit}
    write_text(out / "report.md", benchmark_report(plan.test_set, plan, scored, refs, summary, meta, figures))
    return [out / "report.md", out / "runs.csv", out / "summary.csv", *figures], scored, refs, summary
