"""Figures (reports/figures.py): one fixed style per solver (distinct colour and line style, the
learners thin, the exact solvers dashed) on every per-solver figure, the legend outside the axes,
and the torque figure drawn from the checker's own samples."""

import json
import os
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_hex
from matplotlib.image import imread

from totp_bench.evaluation.checker import check_profile, check_solution
from totp_bench.evaluation.metrics import segment_times
from totp_bench.reports import figures
from totp_bench.reports.figures import (EXACT, LEARNERS, SOLVER_STYLES, compute_time_figure, learning_curves_figure,
                                        phase_plane_figure, solver_style, torque_figure, torque_samples)
from totp_bench.reports.tables import prepare
from totp_bench.solvers import REGISTRY, make_solver


def _pair(style):
    ls = style["linestyle"]
    return to_hex(style["color"]), ls if isinstance(ls, str) else repr(ls)


# --- the style table -------------------------------------------------------------------------

def test_every_registered_solver_has_its_own_colour_and_line_style():
    assert set(REGISTRY) <= set(SOLVER_STYLES), f"no style for {sorted(set(REGISTRY) - set(SOLVER_STYLES))}"
    pairs = [_pair(solver_style(name)) for name in sorted(REGISTRY)]
    assert len(set(pairs)) == len(pairs)
    colours = [c for c, _ in pairs]
    assert len(set(colours)) == len(colours)            # stronger: no two solvers share a colour
    assert "#000000" not in colours                     # black is the MVC's


def test_learners_thin_exact_solvers_dashed():
    assert set(LEARNERS) <= set(REGISTRY) and set(EXACT) <= set(REGISTRY)
    learner_lw = [solver_style(n)["linewidth"] for n in LEARNERS]
    other_lw = [solver_style(n)["linewidth"] for n in REGISTRY if n not in LEARNERS]
    assert max(learner_lw) < min(other_lw)
    assert all(solver_style(n)["linestyle"] == "--" for n in EXACT)
    assert not any(solver_style(n)["linestyle"] == "--" for n in REGISTRY if n not in EXACT)


UNKNOWN = ("my-new-solver", "x", "reachability-2", "IAVRL", "toppra_")


def test_unknown_solver_gets_a_deterministic_style_outside_the_table():
    table = {_pair(s) for s in SOLVER_STYLES.values()}
    table_colours = {c for c, _ in table}
    for name in UNKNOWN:
        st = solver_style(name)
        assert _pair(st) not in table and to_hex(st["color"]) not in table_colours
    assert solver_style("my-new-solver") == {"color": "#6699CC", "linestyle": (0, (5, 1.5, 1, 1.5, 1, 1.5)),
                                            "linewidth": figures.NORMAL}   # pinned: crc32 is portable
    st = solver_style("iavrl")
    st["color"] = "red"                                 # a copy: the table is not changed
    assert solver_style("iavrl")["color"] == SOLVER_STYLES["iavrl"]["color"]


def test_unknown_solver_styles_are_the_same_in_fresh_processes():
    """A fallback style is a function of the name alone (crc32): fresh interpreters with other
    string-hash seeds (where hash() differs) asking for the names in other orders (where a style
    handed out in order of first use differs) give this process's styles, so a figure of a new
    solver looks the same from run to run."""
    here = json.loads(json.dumps({n: solver_style(n) for n in UNKNOWN}))    # tuples as lists, as there
    code = ("import json, sys; from totp_bench.reports.figures import solver_style; "
            "print(json.dumps({n: solver_style(n) for n in sys.argv[1:]}))")
    for hash_seed, names in (("1", UNKNOWN[::-1]), ("2", UNKNOWN[2:] + UNKNOWN[:2])):
        env = {**os.environ, "PYTHONHASHSEED": hash_seed}
        out = subprocess.run([sys.executable, "-c", code, *names], env=env, capture_output=True, text=True,
                             check=True).stdout
        assert json.loads(out) == here, (hash_seed, names)


# --- synthetic results -----------------------------------------------------------------------

class _Store:
    def __init__(self, arrays):
        self._arrays = arrays

    def arrays(self, key):
        return self._arrays[key]


def _results():
    """One successful run per registered solver (grid solvers on M = 40), a second iavrl variant
    (prior knowledge on) and an unknown solver; profiles and learning curves made up."""
    s = np.linspace(0.0, 1.0, 41)
    mvc = 2.0 + np.sin(3 * s) ** 2
    rows, arrays = [], {}
    names = sorted(REGISTRY) + ["my-new-solver"]
    for i, name in enumerate(names):
        for prior in ((False, True) if name == "iavrl" else (False,)):
            for pts in (40, 80):
                key = f"{name}-{prior}-{pts}"
                grid = name in ("grid-dp", "iavrl", "iavrl-plus", "iql", "q-learning", "nigm")
                job = '{"overrides": "{\\"prior\\": true}"}' if prior else "{}"
                rows.append({"key": key, "solver": name, "status": "feasible", "torque": "constant",
                             "friction": "full", "grid_m": 40.0 if grid else np.nan, "points": pts,
                             "computation_time": 0.01 * (i + 1) * pts / 40, "job": job, "exact": "true"})
                sd = mvc * (1 - s) * s * (0.5 + 0.04 * i)
                arrays[key] = {"s": s, "sd": sd, "mvc": mvc}
                if name in ("iql", "iavrl", "q-learning"):
                    ep = np.arange(0, 200, 10)
                    arrays[key].update(curve_episode=ep, curve_return=np.sqrt(ep) + i + prior)
    return prepare(pd.DataFrame(rows)), _Store(arrays)


@pytest.fixture(scope="module")
def results():
    return _results()


def _check_styles(lines, variants_seen):
    for line in lines:
        label = line.get_label()
        if label == "MVC" or label.startswith("_"):
            continue
        solver = label.split(" (")[0]
        st = solver_style(solver)
        assert to_hex(line.get_color()) == to_hex(st["color"]), label
        assert line.get_linewidth() == pytest.approx(st["linewidth"]), label
        if st["linestyle"] == "--":
            assert line.get_linestyle() == "--", label
        variants_seen.setdefault(solver, []).append((label, line.get_marker()))


def _legend_outside(fig, ax):
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    leg = ax.get_legend()
    assert leg is not None
    lb, ab = leg.get_window_extent(r), ax.get_window_extent(r)
    assert lb.x0 >= ab.x1, f"legend {lb} overlaps the axes {ab}"
    return lb


def test_phase_plane_styles_and_legend_outside(results, tmp_path):
    df, store = results
    fig = phase_plane_figure(df, store, "constant", 40.0)
    ax = fig.axes[0]
    seen = {}
    _check_styles(ax.lines, seen)
    assert set(seen) == set(REGISTRY) | {"my-new-solver"}           # every solver drawn
    # the second iavrl variant: same style, told apart by a marker
    iavrl = dict(seen["iavrl"])
    assert iavrl["iavrl"] in ("None", "", None) and iavrl["iavrl (prior=true)"] not in ("None", "", None)
    lb = _legend_outside(fig, ax)
    assert len(ax.get_legend().get_texts()) == len(REGISTRY) + 2 + 1  # + iavrl variant, new solver, MVC
    # saved with bbox_inches="tight": the PNG is wide enough to hold the legend
    r = fig.canvas.get_renderer()
    tight = fig.get_tightbbox(r)                                     # inches
    assert tight.x1 * fig.dpi >= lb.x1 - 1
    path = figures._save(fig, tmp_path / "pp.png")
    width_in = imread(path).shape[1] / 120                           # _save writes at 120 dpi
    assert width_in == pytest.approx(tight.width + 0.2, abs=0.05)    # + pad_inches on both sides


def test_learning_curves_and_compute_time_use_the_solver_styles(results):
    df, store = results
    fig = learning_curves_figure(df, store, "constant")
    seen = {}
    for ax in fig.axes:
        _check_styles(ax.lines, seen)
    assert set(seen) == {"iql", "iavrl", "q-learning"}
    _legend_outside(fig, fig.axes[-1])
    fig = compute_time_figure(df)
    seen = {}
    _check_styles(fig.axes[0].lines, seen)
    assert set(seen) == set(REGISTRY) | {"my-new-solver"}
    markers = dict(seen["iavrl"])
    assert markers["iavrl"] != markers["iavrl (prior=true)"]
    _legend_outside(fig, fig.axes[0])


# --- the torque figure: the checker's samples -------------------------------------------------

@pytest.fixture(scope="module")
def solved(small_problem):
    sol = make_solver("ni-like").solve(small_problem)
    assert sol.ok
    return small_problem, sol


def _torque_lines(fig, gid):
    return [next(ln for ln in ax.lines if ln.get_gid() == gid) for ax in fig.axes if ax.get_visible()]


def test_torque_figure_draws_the_checkers_controller_samples(solved):
    problem, sol = solved
    ctrl = check_solution(problem, sol, keep_samples=True).controller
    o = np.argsort(ctrl.t, kind="stable")
    fig = torque_figure(problem, sol.s, sol.sd, "ni-like")
    lines = _torque_lines(fig, "torque")
    assert len(lines) == problem.robot.nq
    for j, line in enumerate(lines):
        x, y = line.get_data()
        assert len(x) == len(o)
        np.testing.assert_allclose(x, ctrl.t[o], rtol=0, atol=1e-12)
        np.testing.assert_allclose(y, ctrl.tau[o, j], rtol=0, atol=1e-12)
    for j, line in enumerate(_torque_lines(fig, "limit")):
        np.testing.assert_allclose(line.get_ydata(), ctrl.tau_max[o, j], rtol=0, atol=1e-12)
    # the grid points: one per segment start (collocation), at the grid times
    grid = _torque_lines(fig, "grid")[0]
    t_grid = np.concatenate([[0.0], np.cumsum(segment_times(sol.s, sol.sd))])
    np.testing.assert_allclose(grid.get_xdata(), t_grid[:-1], rtol=1e-9, atol=1e-12)
    figures.plt.close(fig)


def test_torque_samples_of_a_refined_grid_match_the_checker(solved):
    """A profile on other points than the problem's (certified refinement adds points): the
    checker's own IK of the points, as check_profile does without grid states."""
    problem, sol = solved
    s = np.sort(np.concatenate([sol.s, 0.5 * (sol.s[1:] + sol.s[:-1])[::7]]))
    sd = np.interp(s, sol.s, sol.sd)
    ref = check_profile(problem.robot, problem.path, s, sd, problem.torque, problem.friction,
                        scheme=problem.scheme, keep_samples=True).controller
    o = np.argsort(ref.t, kind="stable")
    ctrl, _ = torque_samples(problem, s, sd)
    np.testing.assert_allclose(ctrl.t, ref.t[o], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ctrl.tau, ref.tau[o], rtol=0, atol=1e-12)


def test_figures_draw_the_lowest_seed_of_each_variant():
    """A committed store keeps one profile per variant, the lowest seed's (results/README.md):
    the figures pick that row whatever the order of results.csv."""
    import pandas as pd
    from totp_bench.reports.figures import first_seed
    g = pd.DataFrame({"seed": [3, 0, 1], "key": ["c", "a", "b"]})
    assert first_seed(g)["key"] == "a"
    assert first_seed(pd.DataFrame({"seed": ["", ""], "key": ["x", "y"]}))["key"] == "x"
    assert first_seed(pd.DataFrame({"key": ["p", "q"]}))["key"] == "p"
