"""The user's door: a README that guides, results pages generated from the kept rows, no history in docstrings."""

from __future__ import annotations

import ast
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"


def _gen_results():
    spec = importlib.util.spec_from_file_location("gen_results", ROOT / "docs" / "gen_results.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_readme_is_short_and_opens_with_the_two_commands() -> None:
    lines = README.read_text().splitlines()
    assert len(lines) <= 300
    first_screen = "\n".join(lines[:10])
    assert "make demo" in first_screen and "make test" in first_screen


def test_every_relative_link_of_the_readme_and_the_docs_points_at_a_file() -> None:
    pages = [README, *(p for p in sorted((ROOT / "docs").rglob("*.md")) if "_src" not in p.parts)]
    for page in pages:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text()):
            if re.match(r"[a-z]+://", target):
                continue
            assert (page.parent / target).is_file(), f"{page.relative_to(ROOT)} links to a missing {target}"


_HISTORY = re.compile(r"\bcommit [0-9a-f]{7}\b|\b(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7}\b|\bstop \d+\b|"
                      r"\bUntil commit\b")


def test_no_docstring_carries_run_history() -> None:
    for folder in ("uri_core", "envs", "flows", "benchmarks"):
        for path in sorted((ROOT / folder).rglob("*.py")):
            tree = ast.parse(path.read_text())
            for node in [tree, *ast.walk(tree)]:
                if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
                    doc = ast.get_docstring(node) or ""
                    found = _HISTORY.search(doc)
                    assert not found, f"{path.relative_to(ROOT)}: {found[0]!r} in a docstring (history goes in docs/)"


@pytest.fixture
def gen(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    module = _gen_results()
    (tmp_path / "benchmarks" / "results").mkdir(parents=True)
    (tmp_path / "docs" / "results" / "_src").mkdir(parents=True)
    monkeypatch.setattr(module, "ROOT", tmp_path)
    monkeypatch.setattr(module, "SOURCES", tmp_path / "docs" / "results" / "_src")
    monkeypatch.setattr(module, "PAGES", tmp_path / "docs" / "results")
    return module, tmp_path


def test_a_results_page_is_made_from_its_rows_and_goes_stale_when_they_change(gen, monkeypatch) -> None:
    module, root = gen
    rows = root / "benchmarks" / "results" / "cells.jsonl"
    rows.write_text('{"player": "uri", "goal_diff": -0.45, "ci": [-0.7, -0.2]}\n{"player": "random", "goal_diff": -1.5}\n')
    (root / "benchmarks" / "results" / "note.md").write_text("# A note\n\nkept as it is\n")
    (root / "docs" / "results" / "_src" / "page.md").write_text(
        "# Page\n\nprose\n\n<!-- table: benchmarks/results/cells.jsonl player goal_diff ci -->\n\n"
        "<!-- include: benchmarks/results/note.md -->\n")
    monkeypatch.setattr("sys.argv", ["gen_results.py"])
    assert module.main() == 0
    page = (root / "docs" / "results" / "page.md").read_text()
    assert "| player | goal_diff | ci |" in page
    assert "| uri | -0.45 | [-0.7, -0.2] |" in page and "| random | -1.5 |  |" in page
    assert "### A note" in page and "kept as it is" in page and "prose" in page
    monkeypatch.setattr("sys.argv", ["gen_results.py", "--check"])
    assert module.main() == 0
    rows.write_text('{"player": "uri", "goal_diff": -0.40}\n')
    assert module.main() == 1


def test_a_directive_outside_the_kept_rows_is_refused_with_its_line(gen, monkeypatch) -> None:
    module, root = gen
    (root / "docs" / "results" / "_src" / "page.md").write_text("# Page\n\n<!-- include: ../etc/passwd -->\n")
    with pytest.raises(module.DirectiveError, match=r"page\.md:3: \.\./etc/passwd is not a file under benchmarks/results/"):
        module.render(root / "docs" / "results" / "_src" / "page.md")
    (root / "docs" / "results" / "_src" / "page.md").write_text("<!-- command: rm -rf / -->\n")
    with pytest.raises(module.DirectiveError, match=r"page\.md:1: a command runs `python benchmarks/SCRIPT.py"):
        module.render(root / "docs" / "results" / "_src" / "page.md")
