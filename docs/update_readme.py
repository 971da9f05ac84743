"""Refresh the README's generated blocks (<!-- generated:NAME --> ... <!-- /generated -->)
from the committed generated documents (docs/regenerate.sh writes them); run from the repository root.

``--check``: change nothing; exit 1 and name the blocks that differ from what would be written
(tests/test_hardening.py runs this, so a README block can never drift from its document).
"""

import argparse
import re
import sys
from pathlib import Path


def block(text, start, end=None):
    i = text.index(start)
    j = text.index(end, i) if end else len(text)
    return text[i:j].strip()


def blocks(docs: Path) -> dict:
    run = (docs / "run-summary.txt").read_text().rstrip()
    repairs = (docs / "repairs.md").read_text()
    study = (docs / "study.md").read_text()
    pt = (docs / "pt-study.md").read_text()
    acceptance = (docs / "acceptance.md").read_text()
    reach = (docs / "reach.md").read_text()
    return {
        "run": "```\n" + run + "\n```",
        "paper-vs-repaired": block(repairs, "| quantity (paper scenario", "## Repairs"),
        "study": block(study, "### Table 4", "### Beyond the paper").replace("### ", "#### "),
        "pt-study": block(pt, "# Predefined-time claim").replace("# Predefined", "#### Predefined", 1),
        "envelope": block(acceptance, "| criterion ("),
        "paper-vs-earlier": block(acceptance, "| paper scenario (Δ = 0.1) |", "## Monte-Carlo envelope tier"),
        "reach": block(reach, "| time to be on p_h", "<!-- /generated -->"),  # the envelope's table, the first
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only report blocks that differ (exit 1)")
    ap.add_argument("--root", default=".", help="repository root (default: the working directory)")
    a = ap.parse_args(argv)
    root = Path(a.root)
    readme = (root / "README.md").read_text()
    new = readme
    differ = []
    for name, body in blocks(root / "docs").items():
        # \n? : an empty block (a new one) is matched where it stands, not up to the next block's end
        pattern = re.compile(rf"(<!-- generated:{re.escape(name)} -->\n)(.*?)(\n?<!-- /generated -->)", re.S)
        m = pattern.search(new)
        if not m:
            print(f"README has no generated block {name!r}", file=sys.stderr)
            return 1
        if m.group(2) != body:
            differ.append(name)
        new = pattern.sub(lambda m: m.group(1) + body + "\n<!-- /generated -->", new)
    if a.check:
        if differ:
            print("README blocks differ from docs/update_readme.py's output: " + ", ".join(differ), file=sys.stderr)
            return 1
        return 0
    (root / "README.md").write_text(new)
    print("README.md: refreshed " + ", ".join(blocks(root / "docs")))
    return 0


if __name__ == "__main__":
    sys.exit(main())
