"""Markdown rendering shared by the reports and the benchmarks: fixed number formats so two
reports diff cleanly, tables through tabulate (markdown_table)."""

import math

import pandas as pd
from tabulate import DataRow, TableFormat, tabulate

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


def _header_row(cells, widths, aligns) -> str:
    """The header row from tabulate's padded cells (" a "), an empty header cell as "| |" (the
    untitled two-column tables: header, run_files' provenance), not tabulate's "|  |"."""
    return "|" + "|".join(c if c.strip() else " " for c in cells) + "|"


# tabulate's "github" format (| a | b | rows) with its alignment row at three dashes a column,
# "|---|---|", not dashes as wide as the column: with cells unpadded (stralign=None) that row is
# then the same for two tables of the same columns, and every row as the reports always wrote it.
GITHUB = TableFormat(lineabove=None, linebelowheader=lambda widths, aligns: "|" + "---|" * len(widths),
                     linebetweenrows=None, linebelow=None, headerrow=_header_row,
                     datarow=DataRow("|", "|", "|"), padding=1, with_header_hide=None)


def markdown_table(headers, rows, floatfmt: str | None = None) -> str:
    """A GitHub markdown table (tabulate, tablefmt GITHUB): `headers` and every cell of `rows` as
    fmt writes them (floats at fixed formats, or at the format spec `floatfmt` if given; None and
    NaN blank; text as one cell: `cell`); strings pass as they are but for that escaping, so a
    caller's own formats stay. tabulate parses no numbers (disable_numparse) and pads no cells
    (stralign=None): a row reads "| a | b |" whatever the other rows hold, so two tables of
    different values differ in their changed rows only."""
    def one(v):
        if floatfmt is not None and isinstance(v, float) and not math.isnan(v):
            return format(v, floatfmt)
        return fmt(v)
    headers = [fmt(h) for h in headers]
    body = [[one(v) for v in r] for r in rows]
    for r in body:
        if len(r) != len(headers):
            raise ValueError(f"a row of {len(r)} cells in a table of {len(headers)} columns: {r}")
    return tabulate(body, headers=headers, tablefmt=GITHUB, disable_numparse=True, stralign=None)


def table(df: pd.DataFrame, floatfmt: str | None = None) -> str:
    """A frame as a markdown table (markdown_table), its columns as the header, its index left
    out; each column's own values (an integer column stays integer beside float ones)."""
    columns = [df.iloc[:, i].tolist() for i in range(df.shape[1])]
    return markdown_table(list(df.columns), zip(*columns) if columns else [[]] * len(df), floatfmt)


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
        rows.append((f"call {k}", f"`totp-bench {argv}`: {call.get('start_utc', '?')} to "
                                  f"{call.get('end_utc', '?')}, {call.get('ran', '?')} run(s) of "
                                  f"{call.get('jobs', '?')} (commit {call.get('commit', '?')})"))
    return f"# {title}\n\n" + markdown_table(["", ""], rows) + "\n"
