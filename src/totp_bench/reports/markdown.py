"""Markdown rendering shared by the reports: fixed number formats so two reports diff cleanly."""

import math

import pandas as pd

from ..provenance import provenance


def fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        a = abs(v)
        if a != 0 and (a < 1e-3 or a >= 1e6):
            return f"{v:.3e}"
        return f"{v:.6g}" if a < 10 else f"{v:.2f}" if a < 1e4 else f"{v:.0f}"
    return cell(str(v))


def cell(text: str) -> str:
    """Text as one markdown table cell: white space (newlines) folded, '|' escaped."""
    return " ".join(text.split()).replace("|", "\\|")


def table(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        out.append("| " + " | ".join(fmt(r[c]) for c in cols) + " |")
    return "\n".join(out)


def header(title: str, prov: dict | None = None, meta: dict | None = None) -> str:
    """The report's header table: toolkit, commit, date, CPU, versions; with a sweep's `meta`
    (sweep.json: experiments/store.py), every call that wrote the results, with its command line,
    start and end."""
    prov = prov or provenance()
    v = prov["versions"]
    rows = [("toolkit", v.get("totp-bench")), ("commit", prov.get("commit", "")),
            ("report written (UTC)", prov["date_utc"]), ("CPU", prov["cpu"]), ("Python", v.get("python"))]
    rows += [(p, v.get(p)) for p in ("pin", "toppra", "cvxpy", "clarabel", "casadi", "numba", "numpy")]
    for k, call in enumerate((meta or {}).get("calls", []), 1):
        argv = " ".join(str(a) for a in call.get("argv", []))
        rows.append((f"call {k}", f"`totp-bench {cell(argv)}`: {call.get('start_utc', '?')} to "
                                  f"{call.get('end_utc', '?')}, {call.get('ran', '?')} run(s) of "
                                  f"{call.get('jobs', '?')} (commit {call.get('commit', '?')})"))
    lines = [f"# {title}", "", "| | |", "|---|---|"] + [f"| {a} | {b} |" for a, b in rows]
    return "\n".join(lines) + "\n"
