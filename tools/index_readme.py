#!/usr/bin/env python3
"""Write README.pypi.md, the package index's copy of README.md (pyproject.toml's ``readme``).

The package index renders the long description without the repository beside it, so a relative link
(``docs/cli.md``) or image (``renders/still.png``) there is dead.  This copy names each linked page
as a path (``docs/cli.md``, in the repository and on the documentation site) instead of linking to it,
and leaves the images out; with a ``Repository`` URL in ``[project.urls]`` the links and images become
absolute URLs into it instead.  Run after changing README.md (docs/regenerate.sh does;
tests/test_packaging.py checks that the copy is current):

    python3 tools/index_readme.py
"""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NOTE = (
    "> The package index's copy of the README: the pages it names (`docs/*.md`) are in the source "
    "repository, and `mkdocs build` there makes them a documentation site with the API reference."
)
LINK = re.compile(r"(!?)\[([^\]]*)\]\(([^)\s]+)\)")


def _relative(target: str) -> bool:
    return not re.match(r"[a-z]+:|#", target)


def index_readme(text: str, repository: str | None) -> str:
    def replace(m: re.Match) -> str:
        image, label, target = m.groups()
        if not _relative(target):
            return m.group(0)
        if repository:
            kind = "raw" if image else "blob"
            return f"{image}[{label}]({repository.rstrip('/')}/{kind}/HEAD/{target})"
        if image:
            return ""
        path = target.partition("#")[0]
        return f"`{path}`" if label.strip("`") == path else f"{label} (`{path}`)"

    out = []
    for block in re.split(r"(```.*?```)", text, flags=re.S):  # code blocks as they are
        out.append(block if block.startswith("```") else LINK.sub(replace, block))
    lines = "".join(out).split("\n")
    title = next(i for i, line in enumerate(lines) if line.startswith("# "))
    body = lines[: title + 1] + ["", NOTE] + lines[title + 1 :]
    return re.sub(r"\n{3,}", "\n\n", "\n".join(body))


def repository_url() -> str | None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    return project.get("urls", {}).get("Repository")


def main() -> int:
    text = index_readme((ROOT / "README.md").read_text(), repository_url())
    (ROOT / "README.pypi.md").write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
