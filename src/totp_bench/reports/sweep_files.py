"""The files a finished sweep (`totp-bench compare`, `reproduce`) writes beside its results.csv:
report.md and the figures (figures.py), and the figures alone again (`totp-bench plot`). A figure
that fails is one TotpError saying what was written, without a traceback. figure_format: png (the
default), pdf or svg (figures.FIGURE_FORMATS); torque_solvers: the solvers with a torque figure
(None: every one)."""

from ..atomic import write_text
from ..errors import TotpError
from .figures import all_figures, check_format, job_problem


def write_sweep_files(store, render, figure_format="png", torque_solvers=None, early=None) -> list:
    """report.md (`render(frame)`) and the figures of a sweep's results; the figures' paths.
    `early` (early_figures.EarlyTorqueFigures): the torque figures it drew during the sweep are
    not drawn again."""
    figure_format = check_format(figure_format)   # a bad format: its own error, before report.md
    write_text(store.outdir / "report.md", render(store.frame))
    if early is not None:
        chosen = list(dict.fromkeys(store.frame.solver)) if torque_solvers is None else torque_solvers
        torque_solvers = [s for s in chosen if s not in set(early.paths)]
    try:
        return [*(early.drawn() if early is not None else []),
                *all_figures(store, torque_problem=job_problem, figure_format=figure_format,
                             torque_solvers=torque_solvers)]
    except Exception as exc:  # noqa: BLE001 - the results and report are complete; say so, no traceback
        raise TotpError(f"{store.outdir}: results.csv and report.md written, but the figures failed "
                        f"({type(exc).__name__}: {exc}); `totp-bench plot {store.outdir}` retries them") from exc


def redraw_figures(store, figure_format="png", torque_solvers=None) -> list:
    """The figures of saved results, nothing re-solved; their paths."""
    figure_format = check_format(figure_format)
    try:
        return all_figures(store, torque_problem=job_problem, figure_format=figure_format,
                           torque_solvers=torque_solvers)
    except Exception as exc:  # noqa: BLE001 - results a figure cannot draw: one line, no traceback
        raise TotpError(f"{store.csv}: the figures failed ({type(exc).__name__}: {exc})") from exc
