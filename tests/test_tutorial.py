"""The Python code blocks of the tutorial and the how-tos run, in order.

Every ```python fenced block of a page is executed in one namespace per
page, in a temporary working directory (files the blocks write land
there). A block whose fence is preceded, on the line right before it, by
``<!-- no-test -->`` is skipped; the page says why. A block that raises
fails the test, and the traceback names the page and its line.
"""

import re
import time
from pathlib import Path

import pytest

import spectralcell as sc

DOCS = Path(__file__).resolve().parent.parent / "docs"
PAGES = ["tutorial.md", "howto-force-term.md", "howto-setup.md"]
NO_TEST = "<!-- no-test -->"
_FENCE = re.compile(r"^```\s*python\s*$")


def code_blocks(text: str):
    """The ```python blocks of a Markdown text: ``(line, code, skipped)``
    with ``line`` the 1-based line of the first code line."""
    lines = text.splitlines()
    blocks, index = [], 0
    while index < len(lines):
        if _FENCE.match(lines[index]):
            skipped = index > 0 and lines[index - 1].strip() == NO_TEST
            start = index + 1
            end = start
            while end < len(lines) and lines[end].strip() != "```":
                end += 1
            if end == len(lines):
                raise ValueError(f"unclosed ```python block at line {index + 1}")
            blocks.append((start + 1, "\n".join(lines[start:end]) + "\n", skipped))
            index = end + 1
        else:
            index += 1
    return blocks


def run_blocks(blocks, name: str) -> dict:
    """Execute the blocks in one namespace; returns the namespace."""
    namespace = {"__name__": f"docs_{Path(name).stem.replace('-', '_')}"}
    for line, code, skipped in blocks:
        if skipped:
            continue
        # pad so that tracebacks give the line numbers of the page
        source = "\n" * (line - 1) + code
        exec(compile(source, str(DOCS / name), "exec"), namespace)  # noqa: S102
    return namespace


@pytest.fixture
def quiet_matplotlib():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    yield
    plt.close("all")


@pytest.mark.parametrize("page", PAGES)
def test_page_code_runs(page, tmp_path, monkeypatch, quiet_matplotlib):
    blocks = code_blocks((DOCS / page).read_text(encoding="utf-8"))
    run = [b for b in blocks if not b[2]]
    assert run, f"docs/{page} has no Python block that runs"
    monkeypatch.chdir(tmp_path)
    # a page may register a set-up of its own (howto-setup.md): undone afterwards
    monkeypatch.setattr(sc.setups, "REGISTRY", dict(sc.setups.REGISTRY))
    monkeypatch.setattr(sc.setups, "SPECS", dict(sc.setups.SPECS))
    start = time.perf_counter()
    run_blocks(blocks, page)
    print(f"docs/{page}: {len(run)} blocks ran in {time.perf_counter() - start:.1f} s "
          f"({len(blocks) - len(run)} marked no-test)")


def test_extraction_and_failure():
    text = "\n".join([
        "# page", "", "```python", "x = 1", "```", "",
        NO_TEST, "```python", "raise RuntimeError('skipped')", "```", "",
        "```bash", "echo no", "```", "",
        "```python", "y = x + 1", "```", "",
        "```python", "", "assert y == 3, 'the bad block'", "```",
    ])
    blocks = code_blocks(text)
    assert [(line, skipped) for line, _, skipped in blocks] == [
        (4, False), (9, True), (17, False), (21, False)]
    with pytest.raises(AssertionError, match="the bad block") as error:
        run_blocks(blocks, "page.md")
    # the traceback points at the line of the page
    assert error.traceback[-1].lineno + 1 == 22
    assert run_blocks(blocks[:3], "page.md")["y"] == 2
