"""MkDocs hook: the API reference reads the package as it installs.

``pyproject.toml`` maps the folders ``solvers/``, ``relaxations/``, ``bench/`` and
``paper_figures/`` onto ``meetingtime.*`` (setuptools' ``package-dir``).  mkdocstrings reads
sources statically, so before the build this hook lays out that mapping as a tree of
symbolic links, ``build/api_src/meetingtime/``, which ``mkdocs.yml`` gives it as its path.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TREE = ROOT / "build" / "api_src"


def on_startup(**kwargs) -> None:
    mapping = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"][
        "package-dir"]
    pkg = TREE / "meetingtime"
    pkg.mkdir(parents=True, exist_ok=True)
    links = {p.name: p for p in (ROOT / "meetingtime").iterdir() if p.name != "__pycache__"}
    links.update({name.split(".", 1)[1]: ROOT / folder for name, folder in mapping.items()})
    for name, target in links.items():
        link = pkg / name
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(target)
