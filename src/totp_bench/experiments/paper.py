"""The paper's experiments (section 6.2) as job lists, and its published numbers.

- Table 1 (and 2, its percentages): conservative (constant) torque limits, no prior knowledge
  (6.2.2: "the workflows do not consider prior knowledge"), NI-like, NIGM, IQL, IAVRL on
  527 x {500, 1000, 1500, 2000}.
- Table 3 (and 4): speed-dependent limits, IQL and IAVRL with and without prior knowledge.
Both use the paper's full model with friction ('full'). Our extra rows per scenario: grid-dp on
each grid (the grid optimum), and the continuous solvers once (reachability, toppra, socp, scp,
casadi), so the learners can be read against the exact optimum, and our own learner iavrl-plus
beside the faithful IAVRL."""

import importlib.resources
import tomllib
from typing import NamedTuple

from ..problem.scenario import PAPER_POINTS
from .jobs import Job

GRIDS = (500, 1000, 1500, 2000)
CONTINUOUS_EXTRAS = ("reachability", "toppra", "socp", "scp", "casadi")
TABLES = ("table1", "table2", "table3", "table4")
LEARNERS = ("iql", "iavrl")


class Experiment(NamedTuple):
    """What differs between the paper's two experiments."""
    tag: str          # the jobs' tag (results.csv)
    torque: str       # torque limits
    priors: tuple     # the learners' prior-knowledge settings, in run order
    tables: tuple     # the paper's tables computed from its runs


EXPERIMENTS = (Experiment("table1", "constant", (False,), ("table1", "table2")),
               Experiment("table3", "speed-dependent", (True, False), ("table3", "table4")))


def published() -> dict:
    """The paper's Tables 1-4 (paper_tables.toml, package data)."""
    text = (importlib.resources.files(__package__) / "paper_tables.toml").read_text(encoding="utf-8")
    return tomllib.loads(text)


def _disc(points):
    """The paper's selective 527 points, or a small uniform grid for quick runs."""
    return ("selective", PAPER_POINTS) if points is None else ("uniform", int(points))


def _extras(tag, torque, grids, disc, points, priors, repeat):
    """Our rows: grid-dp and our own learner iavrl-plus on each grid, the continuous solvers once."""
    jobs = [Job("grid-dp", torque=torque, discretisation=disc, points=points, levels=M, tag=tag) for M in grids]
    jobs += [Job("iavrl-plus", torque=torque, discretisation=disc, points=points, levels=M, seed=r,
                 overrides=(("prior", prior),), tag=tag)
             for M in grids for prior in priors for r in range(repeat)]
    jobs += [Job(name, torque=torque, discretisation=disc, points=points, tag=tag) for name in CONTINUOUS_EXTRAS]
    return jobs


def experiment_jobs(exp: Experiment, repeat=10, grids=GRIDS, points=None):
    """The runs of one experiment: NI-like once, then on each grid NIGM and each learner with each
    prior setting over the seeds 0..repeat-1; then our extra rows."""
    disc, n = _disc(points)
    jobs = [Job("ni-like", torque=exp.torque, discretisation=disc, points=n, tag=exp.tag)]
    for M in grids:
        jobs.append(Job("nigm", torque=exp.torque, discretisation=disc, points=n, levels=M, tag=exp.tag))
        jobs += [Job(learner, torque=exp.torque, discretisation=disc, points=n, levels=M, seed=r,
                     overrides=(("prior", prior),), tag=exp.tag)
                 for learner in LEARNERS for prior in exp.priors for r in range(repeat)]
    return jobs + _extras(exp.tag, exp.torque, grids, disc, n, exp.priors, repeat)


def jobs_for(which, repeat=10, grids=GRIDS, points=None):
    """Jobs of `reproduce WHICH` (tables 2 and 4 are computed from the runs of 1 and 3)."""
    want = set(TABLES) if which == "all" else {which}
    return [job for exp in EXPERIMENTS if want & set(exp.tables)
            for job in experiment_jobs(exp, repeat, grids, points)]

