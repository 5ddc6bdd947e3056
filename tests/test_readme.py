"""The result tables of README.md and docs/*.md are those the committed results generate
(tools/readme.py): a table edited by hand, or results rerun without regenerating, fail here."""

import importlib.util
from pathlib import Path

TOOL = Path(__file__).resolve().parents[1] / "tools" / "readme.py"


def _tool():
    spec = importlib.util.spec_from_file_location("readme_tool", TOOL)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_generated_blocks_are_current():
    tool = _tool()
    blocks = [m.group("name") for f in tool.FILES for m in tool.MARK.finditer(f.read_text())]
    assert {"findings", "headline", "certify", "torque-modes", "suite"} <= set(blocks), blocks
    assert tool.stale() == [], "stale generated tables: run python tools/readme.py"


def test_a_hand_edit_is_caught():
    tool = _tool()
    text = (tool.ROOT / "README.md").read_text()
    m = next(tool.MARK.finditer(text))
    edited = text[:m.start("body")] + "| edited by hand |\n" + text[m.start("body"):]
    assert tool.render(edited) != edited
    assert tool.render(text) == text
