"""The user guide and the maintainers' docs: size, links, runnable examples, the site."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "bench" / "results" / "README.md",
         *sorted((ROOT / "docs").glob("*.md"))]
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_readme_is_a_user_guide_of_at_most_25_kb():
    text = (ROOT / "README.md").read_text()
    assert len(text.encode()) <= 25_000
    for section in ("## Quick start", "## A five-minute tour", "## Methods", "## Results",
                    "## Conventions", "## Layout", "## How to cite"):
        assert section in text
    assert not re.search(r"commit `[0-9a-f]{7,}`", text), "the README cites a commit"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_resolves(page):
    for target in LINK.findall(page.read_text()):
        if "://" in target or target.startswith("mailto:"):
            continue
        assert (page.parent / target).exists(), f"{page.name} links to missing {target}"


def test_the_quick_start_is_what_ci_runs():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", readme, re.S).group(1)
    commands = [line for line in block.splitlines() if line and not line.startswith("#")]
    assert len(commands) == 2
    for command in commands:
        assert command in ci


def test_the_readme_python_examples_run(tmp_path):
    readme = (ROOT / "README.md").read_text()
    code = "\n".join(re.findall(r"```python\n(.*?)```", readme, re.S))
    script = tmp_path / "tour.py"
    script.write_text(code + "\nassert res.verification.feasible and F > 0 and K > 0\n")
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]


def test_the_docs_site_builds_with_warnings_as_errors(tmp_path):
    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict",
                          "--site-dir", str(tmp_path / "site")], cwd=ROOT,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    api = (tmp_path / "site" / "api" / "index.html").read_text()
    for name in ("meetingtime.meeting.meeting_times", "meetingtime.solvers.api.design_pursuer",
                 "meetingtime.relaxations", "meetingtime.bench.suites.load_suite"):
        assert f'id="{name}' in api, f"{name} missing from the API reference"
