"""report.md of a sweep (`totp-bench compare`, `totp-bench reproduce`): a header table, one table
per scenario and grid (each preceded by a one-line title), then known limitations."""

from ..errors import RobotFileError
from ..model.robot_file import load_robot
from .markdown import header, table
from .tables import has_execution, scenario_tables

GSK_NOTE = ("a GSK-RB03A1-*class* model assembled from public data (reference sheet), not the paper's "
            "identified robot: absolute execution times and returns differ from the paper's; compare "
            "percentages, not absolute values")

LIMITATIONS = """- Every solver of a table solves the same discrete model, its scheme in the title: collocation
  (the paper's: each segment's limits at its start; between grid points the checker at the
  controller rate reports the O(Delta) error) or interpolation (the limits at both ends of every
  segment; O(Delta^2)). "at grid pts %" is the check of what the solvers were asked to satisfy;
  "executable" counts the runs whose worst violation anywhere, at the check rate, is within the
  certification tolerance (0.5 % without one); "certified" the runs certified by refinement.
- Rows marked not exact (toppra, socp under viscous friction or speed-dependent limits) solve a
  conservative convex inner approximation of the scenario.
- "optimal" is a proven claim: reachability's greedy pass where its condition holds, else its
  interior-point profile with a Lagrangian certificate (T_lower_bound); toppra, scp and casadi
  keep "optimal" only within 1e-7 of that bound. The greedy methods (NI-like, NIGM, toppra) are
  above the optimum where the greedy condition fails (reference, 527 points: 2e-7; PUMA 560,
  60 points, tight corners: 4.8 %).
- Computation times are wall-clock on the machine in the header, one process per run; the paper's
  were MATLAB R2018b on an i7 at 3.4 GHz. "time min/median/max" are over a variant's ok runs,
  "time median, failed runs" over its failed ones; episodes are means over every run that has
  one, returns and execution times over the ok runs.
"""
EXECUTION_NOTE = """- With `--execute` (the "exec" columns; docs/execution.md) each run's trajectory at the check
  rate is run in closed loop (by default PD on the nominal model, 15 Hz, zero-order hold) on the
  planning robot and on every plant of `--plants`: "exec path error max" is the largest distance
  of the tool from the path over the plants and the variant's runs, "exec worst plant" the plant
  it came from; the saturated share, worst demand over a limit and settling time are each the
  worst over them (settling inf: a plant did not settle within the window).
"""


def robot_notes(names) -> str:
    """One line per robot of the results: what its model is (robot.toml's description)."""
    lines = []
    for name in names:
        if name == "gsk_rb03a1":
            lines.append(f"- The robot gsk_rb03a1 is {GSK_NOTE}.")
            continue
        try:
            desc = load_robot(name).description or "no description in its robot.toml"
        except RobotFileError as exc:
            desc = f"its robot file no longer loads ({exc})"
        lines.append(f"- The robot {name}: {desc}.")
    return "\n".join(lines)


def sweep_report(frame, title="totp-bench comparison", meta=None) -> str:
    parts = [header(title, meta=meta)]
    for sub, tab in scenario_tables(frame):
        parts.append(f"## {sub}\n\n{table(tab)}\n")
    parts.append(limitations(frame))
    return "\n".join(parts)


def limitations(frame) -> str:
    """The known-limitations section: one line per robot of the results, then the general ones."""
    robots = sorted(frame["robot"].dropna().astype(str).unique()) if "robot" in frame else []
    execution = EXECUTION_NOTE if has_execution(frame) else ""
    return "## Known limitations\n\n" + "\n".join(x for x in (robot_notes(robots), LIMITATIONS + execution) if x)
