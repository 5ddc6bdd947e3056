"""The constraint schemes (toppra's names): where a segment's limits are imposed. Defined and
checked here only; everything else asks this module (the CLI's --scheme, the problem, the
checker, certified refinement).

  - collocation (the paper's, eqs. 16-17): at (s_k, sd_k, u_k) only, the near end of each
    segment; the error between points is O(Delta);
  - interpolation: at both ends of each segment with the segment's own acceleration, the near
    end and the far end (s_{k+1}, sd_{k+1}, u_k); the error between points is O(Delta^2).

Which rows each scheme imposes, and how they are laid out for the solvers, is the business of
problem/constraints.py (ConstraintRows)."""

from ..errors import ProblemError

SCHEMES = ("collocation", "interpolation")
FAR_ROWS = {"collocation": False, "interpolation": True}   # whether the far end's rows are imposed too
ERROR_ORDER = {"collocation": 1, "interpolation": 2}       # order of the limits' error between points


def scheme_problem(scheme, what: str = "scheme") -> str:
    """The text of an unknown scheme, naming `what` gave it ("--scheme", a file's field); "" if known."""
    if scheme in SCHEMES:
        return ""
    if what == "scheme":
        return f"unknown scheme {scheme!r}; use one of {', '.join(SCHEMES)}"
    return f"{what} {scheme!r}: use one of {', '.join(SCHEMES)}"


def check_scheme(scheme, what: str = "scheme") -> str:
    """The scheme itself, or ProblemError (a TotpError: the CLI prints it without a traceback)."""
    bad = scheme_problem(scheme, what)
    if bad:
        raise ProblemError(bad)
    return scheme


def far_rows(scheme) -> bool:
    """Whether the scheme imposes each segment's limits at its far end too."""
    return FAR_ROWS[check_scheme(scheme)]
