"""Figures (reports/figures.py): one fixed style per solver (distinct colour and line style, the
learners thin, the exact solvers dashed) on every per-solver figure, the legend outside the axes,
the torque figure drawn from the checker's own samples (one per solver), the phase plane's panel
of differences to the best, titles naming the scenario, readable episode axes, and the PNG, PDF
and SVG files (reproducible bytes)."""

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
from totp_bench.errors import TotpError
from totp_bench.reports import figures
from totp_bench.reports.figures import (EXACT, LEARNERS, SOLVER_STYLES, compute_time_figure, learning_curves_figure,
                                        phase_plane_figure, solver_style, torque_figure, torque_figures,
                                        torque_samples)
from totp_bench.reports.sweep_files import redraw_figures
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
    (prior knowledge on) and an unknown solver, each at N = 40 and 80; profiles and learning curves
    made up, the execution times in solver-name order (the first, casadi, the best)."""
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
                             "computation_time": 0.01 * (i + 1) * pts / 40, "job": job, "exact": "true",
                             "robot": "gsk_rb03a1", "path": "stadium", "discretisation": "uniform",
                             "execution_time": 1.0 + 0.01 * i})
                sd = mvc * (1 - s) * s * (0.5 + 0.04 * i)
                arrays[key] = {"s": s, "sd": sd, "mvc": mvc}
                if name in ("iql", "iavrl", "q-learning"):
                    ep = np.arange(0, 200, 10) * 2500     # up to 475000: six-digit tick labels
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


def _small_figure():
    fig, ax = figures.plt.subplots(figsize=(2, 1.5))
    ax.plot([0, 1], [0, 1], label="x")
    ax.set_title("t")
    return fig


def test_phase_plane_styles_and_legend_outside(results):
    df, store = results
    fig = phase_plane_figure(df, store, "constant", 40.0)
    ax = fig.axes[0]
    seen = {}
    _check_styles(ax.lines, seen)
    assert set(seen) == set(REGISTRY) | {"my-new-solver"}           # every solver drawn
    # the second iavrl variant: same style, told apart by a marker
    iavrl = dict(seen["iavrl"])
    assert iavrl["iavrl"] in ("None", "", None) and iavrl["iavrl (prior=true)"] not in ("None", "", None)
    _legend_outside(fig, ax)
    assert len(ax.get_legend().get_texts()) == len(REGISTRY) + 2 + 1  # + iavrl variant, new solver, MVC
    figures.plt.close(fig)


def test_the_saved_file_holds_the_legend_outside(tmp_path):
    """legend_outside keeps the legend out of the layout (long labels do not narrow the data);
    the saved file (bbox_inches="tight" over crop_artists) grows to hold it."""
    fig = _small_figure()
    ax = fig.axes[0]
    ax.plot([0, 1], [1, 0], label="a variant label far longer than the axes are wide")
    figures.legend_outside(ax)
    lb = _legend_outside(fig, ax)
    r = fig.canvas.get_renderer()
    tight = fig.get_tightbbox(r, bbox_extra_artists=figures.crop_artists(fig))   # inches, as saved
    assert tight.x1 * fig.dpi >= lb.x1 - 1 and lb.x1 > fig.bbox.x1               # past the figure's edge
    path = figures._save(fig, tmp_path / "legend.png")
    width_in = imread(path).shape[1] / figures.DPI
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


# --- titles, the difference panel, the episode axis ---------------------------------------------

def _title(fig):
    return fig._suptitle.get_text()


def test_every_figure_title_names_the_scenario_of_its_runs(results):
    df, store = results
    scenario = "gsk_rb03a1, path stadium, N = 80, uniform, collocation, torque constant, friction full"
    pp = phase_plane_figure(df, store, "constant", 40.0)       # the largest N only
    assert _title(pp) == f"Phase plane, grid M = 40\n{scenario}"
    assert _title(learning_curves_figure(df, store, "constant")) == f"Learning curves\n{scenario}"
    assert scenario.replace("N = 80", "N = 40/80") in _title(compute_time_figure(df))
    figures.plt.close("all")


def test_phase_plane_has_a_difference_panel_below_with_two_solvers_or_more(results):
    df, store = results
    fig = phase_plane_figure(df, store, "constant", 40.0)
    assert len(fig.axes) == 2
    top, diff = fig.axes
    assert diff.get_position().y1 <= top.get_position().y0                   # below, not over it
    drawn = {ln.get_label() for ln in top.lines} - {"MVC"}
    others = {ln.get_label() for ln in diff.lines if not ln.get_label().startswith("_")}
    assert others == drawn - {"casadi"} and "casadi" in diff.get_title()    # the best: least T
    # each difference on the best's s: sd - sd_best (the made-up profiles: (0.5 + 0.04 i) mvc s (1 - s))
    s = np.linspace(0.0, 1.0, 41)
    mvc = 2.0 + np.sin(3 * s) ** 2
    i = sorted(REGISTRY).index("reachability")
    line = next(ln for ln in diff.lines if ln.get_label() == "reachability")
    np.testing.assert_allclose(line.get_ydata(), mvc * (1 - s) * s * 0.04 * i, atol=1e-12)
    assert diff.get_yscale() == "linear"                 # these differences span less than 2 decades
    single = df[df.solver == "reachability"]
    assert len(phase_plane_figure(single, store, "constant", 40.0).axes) == 1   # nothing to compare
    figures.plt.close("all")


def test_difference_panel_is_symlog_when_the_differences_span_decades():
    """Two exact solvers 1e-9 apart beside a grid solver 1e-2 off: on a linear axis the exact ones
    are one line at zero; the symlog axis (linear within 1e-9, a power of ten) tells them apart."""
    s = np.linspace(0.0, 1.0, 41)
    sd = 2 * s * (1 - s)
    offsets = {"reachability": 0.0, "casadi": 1e-9, "grid-dp": -1e-2}
    rows = [{"key": k, "solver": k, "status": "optimal", "torque": "constant", "grid_m": np.nan, "points": 41,
             "execution_time": 1.0 + abs(d), "job": "{}", "exact": "true"} for k, d in offsets.items()]
    store = _Store({k: {"s": s, "sd": sd + d * np.sin(np.pi * s)} for k, d in offsets.items()})
    fig = phase_plane_figure(prepare(pd.DataFrame(rows)), store, "constant", np.nan)
    diff = fig.axes[1]
    assert diff.get_yscale() == "symlog"
    assert diff.yaxis.get_transform().linthresh == pytest.approx(1e-10)   # at or below the 10th pct
    assert "reachability" in diff.get_title()
    figures.plt.close(fig)
    assert figures.difference_linthresh({"a": np.array([0.0, 1e-3]), "b": np.array([2e-2])}, 1.0) is None
    assert figures.difference_linthresh({"a": np.array([1e-15]), "b": np.array([1e-2])}, 1.0) is None  # rounding


def _boxes_apart(boxes):
    """Whether window extents, left to right, do not overlap."""
    boxes = sorted(boxes, key=lambda b: b.x0)
    return all(a.x1 <= b.x0 for a, b in zip(boxes, boxes[1:]))


def test_learning_curve_panels_and_episode_labels_do_not_overlap(results):
    df, store = results
    rows = [df[df.solver != "iql"], df[df.solver == "iql"].assign(grid_m=80.0)]  # a second panel
    fig = learning_curves_figure(pd.concat(rows), store, "constant")
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    assert len(fig.axes) == 2 and _boxes_apart([ax.get_tightbbox(r) for ax in fig.axes])
    for ax in fig.axes:
        labels = [t for t in ax.get_xticklabels() if t.get_visible() and t.get_text()]
        assert 3 <= len(labels) <= 6 and _boxes_apart([t.get_window_extent(r) for t in labels])
        assert all(t.get_text().endswith("k") or t.get_text() == "0" for t in labels)   # 100k, not 100000
    suptitle = fig._suptitle.get_window_extent(r)
    assert all(ax.get_tightbbox(r).y1 <= suptitle.y0 + 1 for ax in fig.axes)   # the title above the panels
    figures.plt.close(fig)


# --- file formats ------------------------------------------------------------------------------

@pytest.mark.parametrize("fmt, magic", [("png", b"\x89PNG\r\n\x1a\n"), ("pdf", b"%PDF-"), ("svg", b"<?xml")])
def test_figure_files_in_each_format_are_reproducible(tmp_path, fmt, magic):
    a = figures._save(_small_figure(), tmp_path / "a.png", fmt)      # the suffix follows the format
    b = figures._save(_small_figure(), tmp_path / "b", fmt.upper())
    assert (a.name, b.name) == (f"a.{fmt}", f"b.{fmt}")
    assert a.read_bytes().startswith(magic) and a.read_bytes() == b.read_bytes()   # no date, fixed ids
    assert b"<svg" in a.read_bytes() if fmt == "svg" else True
    assert sorted(p.name for p in tmp_path.iterdir()) == [a.name, b.name]         # no temporary left


def test_a_bad_figure_format_is_one_error_naming_it(tmp_path):
    with pytest.raises(TotpError, match="'jpeg'.*png, pdf, svg"):
        figures.check_format("jpeg")
    fig = _small_figure()
    with pytest.raises(TotpError, match="'eps'"):
        figures._save(fig, tmp_path / "x", "eps")
    figures.plt.close(fig)

    class Store:                     # never read: the format is checked before anything is drawn
        outdir, csv = tmp_path, tmp_path / "results.csv"
    with pytest.raises(TotpError, match="'tiff'"):
        redraw_figures(Store(), figure_format="tiff")
    assert not any(tmp_path.iterdir())


# --- one torque figure per solver ---------------------------------------------------------------

def test_one_torque_figure_per_solver(solved, tmp_path, monkeypatch):
    """Two solvers: two figures, each titled by its solver and scenario with the legend right of
    the data; torque_solvers picks some; a name not in the results is a TotpError naming it."""
    problem, sol = solved
    rows = [{"key": name, "solver": name, "status": "feasible", "torque": "speed-dependent", "grid_m": np.nan,
             "points": 60, "job": "{}", "seed": 0, "robot": "gsk_rb03a1"} for name in ("ni-like", "toppra")]
    rows.append({**rows[0], "key": "bad", "status": "failed"})      # a failed run: never drawn
    df = prepare(pd.DataFrame(rows).assign(exact="false"))
    store = _Store({"ni-like": {"s": sol.s, "sd": sol.sd}, "toppra": {"s": sol.s, "sd": 0.9 * sol.sd}})
    assert [row["key"] for row, _ in figures.torque_runs(df, store)] == ["ni-like", "toppra"]  # every solver
    with pytest.raises(TotpError, match="grid-dp"):
        torque_figures(df, store, tmp_path, lambda job: problem, torque_solvers=["toppra", "grid-dp"])
    drawn = []                        # the figures, not written (the file formats: tests above)
    monkeypatch.setattr(figures, "_save", lambda fig, path, fmt: drawn.append(fig) or path.with_suffix(f".{fmt}"))
    made = torque_figures(df, store, tmp_path, lambda job: problem, torque_solvers=["toppra"], figure_format="svg")
    assert [p.name for p in made] == ["torques_toppra-speed-dependent.svg"]
    (fig,) = drawn
    assert _title(fig) == "Joint torques of toppra\ngsk_rb03a1, N = 60, collocation, torque speed-dependent"
    _legend_outside(fig, fig.axes[1])                               # right of the top-right panel
    figures.plt.close(fig)
