"""The user's documentation: builds with no warning, speaks of the product only."""

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def test_docs_build_without_warnings(tmp_path):
    pytest.importorskip("sphinx")
    pytest.importorskip("numpydoc")
    pytest.importorskip("myst_parser")
    out = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html",
                          "-q", str(DOCS), str(tmp_path / "html")],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-4000:]
    assert (tmp_path / "html" / "api" / "identify.html").stat().st_size > 10_000


@pytest.mark.parametrize("path", sorted(DOCS.glob("*.md")) + [ROOT / "README.md"],
                         ids=lambda p: p.name)
def test_docs_speak_of_the_product(path):
    text = path.read_text(encoding="utf-8")
    for word in (r"\bsessions?\b", r"\bissues? \d", r"\.\./shared", r"SCENARIO\.md",
                 r"DESIGN\.md", r"REFERENCES\.md", r"MONITORING\.md"):
        assert not re.search(word, text), f"{path.name} mentions {word}"


def test_readme_links_every_format_page():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for page in ("docs/scenario.md", "docs/records.md", "docs/diagnosis-json.md",
                 "docs/monitoring.md", "docs/tutorial.md"):
        assert page in readme, f"README does not link {page}"
