"""totp-bench: time-optimal path tracking, the paper's RL methods and the field's solvers on one
discrete problem, with an independent torque check.

The public API (docs/api.md), with the CLI's names; the CLI (`totp-bench run`) is a layer over it:

    import totp_bench as tb
    res = tb.solve("gsk_rb03a1", solver="reachability", scheme="interpolation", certify=0.5)
    res.status, res.T, res.executable
    traj = res.trajectory            # q, qd, qdd, torque at any time
    traj(0.1), traj(0.1, order=1), traj.torque(0.1), traj.duration, traj.sample(1000.0)
    df = tb.compare("gsk_rb03a1", solvers=["reachability", "toppra", "socp"], points=200)

Names are loaded on first use (PEP 562), so `import totp_bench` stays light for the CLI. No
export shares a name with a subpackage (model, problem, solvers, ...): importing one sets the
package attribute of that name, which would replace the function.

Layers (imports point down this list only): model -> problem -> solvers -> evaluation ->
experiments -> reports -> api and cli.
"""

__version__ = "0.1.0"

_EXPORTS = {
    "solve": "api", "compare": "api", "discrete_problem": "api", "Result": "api", "benchmark": "api",
    "BenchmarkResult": "api",
    "TimedTrajectory": "evaluation.timed",
    "load_robot": "model.robot_file", "robot_from_urdf": "model.robot_file", "Robot": "model.robot",
    "load_path": "model.path_file",
    "stadium": "model.path_build", "circle": "model.path_build", "cartesian_waypoints": "model.path_build",
    "joint_waypoints": "model.path_build",
    "TotpError": "errors",
}
__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'totp_bench' has no attribute {name!r}")
    import importlib
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
