"""docs/api.md is a notebook tutorial: its python blocks run, in order, in one namespace."""

import re
from pathlib import Path

DOC = Path(__file__).parents[1] / "docs" / "api.md"


def blocks():
    return re.findall(r"```python\n(.*?)```", DOC.read_text(), flags=re.S)


def test_the_tutorial_runs(capsys):
    code = blocks()
    assert len(code) >= 8
    namespace = {}
    for k, block in enumerate(code):
        exec(compile(block, f"{DOC.name} block {k + 1}", "exec"), namespace)
    assert namespace["res"].status == "optimal" and namespace["cert"].certified
    assert namespace["traj"](0.1).shape == (6,)
    assert namespace["jaco_res"].certified and namespace["jaco_res"].T > 1.0
    assert "points" in capsys.readouterr().out     # the error block printed its one line
