"""report.md of a sweep (`totp-bench compare`, `totp-bench reproduce`): a header table, one table
per scenario and grid (each preceded by a one-line title), then known limitations."""

from .markdown import header, table
from .tables import scenario_tables

LIMITATIONS = """## Known limitations

- The robot is a GSK-RB03A1-*class* model assembled from public data (reference sheet), not the
  paper's identified robot: absolute execution times and returns differ from the paper's; compare
  percentages, not absolute values.
- Every solver of a table solves the same discrete model, its scheme in the title: collocation
  (the paper's: each segment's limits at its start; between grid points the checker at the
  controller rate reports the O(Delta) error) or interpolation (the limits at both ends of every
  segment; O(Delta^2)). "at grid pts %" is the check of what the solvers were asked to satisfy;
  "executable" counts the runs whose worst violation anywhere, at the check rate, is within the
  certification tolerance (0.5 % without one); "certified" the runs certified by refinement.
- Rows marked not exact (toppra, socp under viscous friction or speed-dependent limits) solve a
  conservative convex inner approximation of the scenario.
- scp and casadi find local optima of the nonconvex problem. The greedy methods (NI-like,
  reachability, toppra) are optimal only where the greedy condition x + 2 Delta u_hi(x)
  nondecreasing holds; on the reference grids it fails at a few points, costing 1.6e-5 of T at
  N = 527 (4e-3 at N = 60). reachability reports this as status "feasible" with a certified
  lower bound on T (T_lower_bound); every scp/casadi optimum found so far lies above it.
- Computation times are wall-clock on the machine in the header, one process per run; the paper's
  were MATLAB R2018b on an i7 at 3.4 GHz.
"""


def sweep_report(frame, title="totp-bench comparison") -> str:
    parts = [header(title)]
    for sub, tab in scenario_tables(frame):
        parts.append(f"## {sub}\n\n{table(tab)}\n")
    parts.append(LIMITATIONS)
    return "\n".join(parts)
