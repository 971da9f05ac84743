"""mkdocs hooks (mkdocs.yml ``hooks:``): publish the repository files that the docs pages link to.

The pages in docs/ link to the figures in renders/ and to models/remus100/README.md as ``../renders/...``
and ``../models/...``, which is right on GitHub and in a clone; mkdocs serves only docs/.  These hooks add
the files those links name to the site, under the same path below the site's root, and point the links
there, so that the links resolve (``mkdocs build --strict`` checks them) without moving the figures out of
renders/, where the commands that draw them write them.
"""

from __future__ import annotations

import re
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("renders", "models")  # the repository folders whose files the pages link to
LINK = re.compile(r"\]\(\.\./((?:" + "|".join(FOLDERS) + r")/[^)\s]+)\)")


def _linked(docs: Path) -> set[str]:
    found = set()
    for page in docs.glob("*.md"):
        found.update(LINK.findall(page.read_text(encoding="utf-8")))
    return found


def on_files(files, config):
    docs = Path(config["docs_dir"])
    for path in sorted(_linked(docs)):
        if (ROOT / path).is_file():  # a missing one stays a broken link: --strict reports it
            files.append(File(path, str(ROOT), config["site_dir"], config["use_directory_urls"]))
    return files


def on_page_markdown(markdown, page, config, files):
    # a page at the site's root names the published copy as folder/file (there is no page below docs/)
    return LINK.sub(lambda m: f"]({m.group(1)})", markdown)
