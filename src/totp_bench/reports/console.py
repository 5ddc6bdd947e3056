"""What `totp-bench run`, `totp-bench check` and a finished sweep print: the summary lines, built
here, printed by cli.py. Each run or check gives one violation verdict
(checker.CheckReport.verdict): the worst torque and the worst speed violation at the check rate,
named apart, and whether they are within the tolerance it names."""

LABEL = 20   # the width of the labels of run's summary


def _line(label, text):
    return f"  {label:<{LABEL}}{text}"


def run_lines(result, out, certify=None):
    """The summary of one run (cli.cmd_run): scenario, status, times, learning, certification, the
    verdict of the check at the controller rate (within `certify`, else the default tolerance),
    where the files went."""
    r, sol, cert = result.row, result.solution, result.certification
    lines = [f"{r['solver']} on {r['robot']} / {r['path']}: torque {r['torque']}, friction {r['friction']}, "
             f"{r['initial_points']} points ({r['discretisation']})"
             + (f" x {r['grid_m']} levels" if r["grid_m"] != "" else "") + f", {r['scheme']}",
             _line("status", r["status"] + (f" ({r['reason']})" if r["reason"] else ""))]
    if sol.ok:
        lines += [_line("execution time", f"{r['execution_time']:.6f} s"), _line("return", f"{r['return']:.4f}")]
    lines.append(_line("computation time", f"{r['computation_time']:.4f} s (build {r['build_time']:.4f}, solve "
                                           f"{r['solve_time']:.4f})")
                 + (f"; loading compiled code before it {r['load_time']:.2f} s, not counted" if r["load_time"] else ""))
    if r["first_success_episode"] != "" or r["converged"] != "":
        conv = f"yes, at episode {r['convergence_episode']}" if r["convergence_episode"] != "" else "no"
        lines.append(_line("first success", f"episode {r['first_success_episode']}; converged {conv}"))
    if cert is not None:
        if sol.ok:
            T0 = cert.execution_time_uncertified
            lines.append(_line("certification", f"{'certified' if cert.certified else 'NOT certified'} within "
                               f"{cert.tolerance_pct:g} % at {cert.rate:g} Hz: {cert.n_rounds} round(s), "
                               f"{r['initial_points']} -> {r['final_points']} points, T {T0:.6f} -> "
                               f"{r['execution_time']:.6f} s ({100 * (r['execution_time'] / T0 - 1):+.3f} %)"))
        else:
            lines.append(_line("certification", f"not certified: {cert.reason}"))
    if result.check is not None:
        lines.append("  " + result.check.verdict(certify))
    if not sol.exact:
        lines.append(_line("note", f"solved a conservative approximation: {sol.extras.get('approximation', '')}"))
    lines.append(_line("written to", str(out)))
    return lines


def check_lines(name, rep, info, used):
    """The report of `totp-bench check` on one file: what was checked and with what (`used`:
    robot, path, torque, friction, scheme, tolerance and where each came from, check_file.Setup),
    the per-joint figures, the verdict."""
    head = (f"{name}: {info['points']} controller samples at {info['rate']:g} Hz (checked as given), duration "
            f"{info['execution_time']:.6f} s" if info["kind"] == "samples" else
            f"{name}: {info['points']} points, execution time {info['execution_time']:.6f} s, scheme {used.scheme}, "
            f"{rep.samples} samples")
    lines = [head, used.describe(), info.get("q_note", "")]
    lines = [ln for ln in lines if ln]
    if info["kind"] == "samples":
        lines.append("joint  torque %  speed %   (over the limit, at the samples)")
        for j in range(len(rep.grid_torque_pct)):
            lines.append(f"{j + 1:>5}  {rep.grid_torque_pct[j]:>8.4g}  {rep.grid_speed_pct[j]:>7.4g}")
    else:
        lines.append("joint  torque at grid points %  torque between %  speed %   (over the limit)")
        for j in range(len(rep.grid_torque_pct)):
            lines.append(f"{j + 1:>5}  {rep.grid_torque_pct[j]:>23.4g}  {rep.between_torque_pct[j]:>16.4g}  "
                         f"{max(rep.grid_speed_pct[j], rep.between_speed_pct[j]):>7.4g}")
        lines.append(f"at grid points (where the {used.scheme} scheme imposes the limits): "
                     f"{rep.max_grid_violation_pct:.4g} % over")
    lines.append(rep.verdict(used.tolerance) + used.assumed())
    return lines


def sweep_line(title, store, figures):
    """The one-line summary of a finished sweep (compare, reproduce): runs, ok runs, where they went."""
    ok = store.frame["status"].isin(["optimal", "feasible"]).sum()
    return (f"{title}: {len(store.frame)} runs ({ok} ok) in {store.outdir}/results.csv; "
            f"report.md and {len(figures)} figures written")



def execution_lines(exset, out=None):
    """What `totp-bench execute` and `run --execute` print (execution/on_plants.ExecutionSet): the
    settings, one line per plant (path error max / RMS, saturated share, worst demand over a limit,
    settling and completion time), the worst plant, where the files went."""
    st, ref = exset.settings, exset.reference
    lines = [f"execution: {st.mode}, {st.bandwidth:g} Hz loop, {st.setpoints} setpoints, {ref.rate:g} Hz, "
             f"{st.substeps} sub-steps" + (f", torque rate {st.torque_rate:g} /s" if st.torque_rate else "")
             + f"; T = {ref.T:.6f} s, settle window {st.settle_window:g} s"]
    width = max(LABEL, *(len(r.name) + 2 for r in exset.runs))
    for r in exset.runs:
        label = f"  {r.name:<{width}}"
        if not r.ok:
            lines.append(f"{label}failed: {r.reason}")
            continue
        m = r.metrics
        lines.append(f"{label}path error max {m['path_error_max_mm']:.4g} mm, RMS {m['path_error_rms_mm']:.4g} mm; "
                     f"saturated {100 * m['saturated_share']:.1f} % of ticks; worst demand "
                     f"{m['worst_demand_pct']:+.1f} % (joint {m['worst_demand_joint']}); "
                     + (f"not settled within the {st.settle_window:g} s window" if m["settling_time"] is None else
                        f"settling {m['settling_time']:.3f} s, completion {m['completion_time']:.3f} s"))
    worst = exset.worst
    if worst is not None and len(exset.runs) > 1:
        lines.append(_line("worst plant", f"{worst.name} ({worst.metrics['path_error_max_mm']:.4g} mm)"))
    if out is not None:
        lines.append(_line("written to", str(out)))
    return lines
