"""Torque figures drawn during a sweep: a solver's figure as soon as the last of its runs is in
(experiments/sweep.run_sweep's on_row). The sweep's own process only waits on its workers
meanwhile, so the figures of the solvers that finish first are drawn while the long runs (the
learners, scheduled first) still compute, and the sweep ends with the few figures that need every
row (the phase planes, the learning curves, the time figure, the last solver's torque figure).
A figure depends on its solver's rows alone (figures.torque_runs), so an early one is the figure
the end would draw. A figure that fails here is left for the end, which says why."""

from .figures import check_format, job_problem, torque_figures
from .tables import prepare


class EarlyTorqueFigures:
    def __init__(self, jobs, outdir, figure_format="png", torque_solvers=None):
        self.outdir = outdir / "figures"
        self.figure_format = check_format(figure_format)
        self.pending = {}   # solver -> the keys of its runs not yet finished in this sweep
        for job in jobs:
            self.pending.setdefault(job.solver, set()).add(job.key())
        self.wanted = list(self.pending) if torque_solvers is None else [s for s in torque_solvers if s in self.pending]
        self.paths = {}     # solver -> the figure paths drawn early

    def __call__(self, store, job):
        """After a run of this sweep: draw its solver's figure once every run of the solver has
        finished in this sweep (a resumed sweep's solver with rows from before never is: the end
        draws it from all its rows)."""
        solver = job.solver
        self.pending.get(solver, set()).discard(job.key())
        if solver not in self.wanted or solver in self.paths or self.pending.get(solver):
            return
        try:
            self.outdir.mkdir(parents=True, exist_ok=True)
            df = prepare(store.frame)
            self.paths[solver] = torque_figures(df[df.solver == solver], store, self.outdir, job_problem, [solver],
                                                self.figure_format)
        except Exception:  # noqa: BLE001 - drawn again at the end, where a failure is reported
            self.paths.pop(solver, None)

    def remaining(self) -> list:
        """The solvers whose torque figure is still to draw (the end draws these)."""
        return [s for s in self.wanted if s not in self.paths]

    def drawn(self) -> list:
        return [p for paths in self.paths.values() for p in paths]
