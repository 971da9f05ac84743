"""Refresh the quoted generated blocks (<!-- generated:NAME --> ... <!-- /generated -->) of the README
and of the docs pages that quote them (TARGETS) from the committed generated documents (docs/regenerate.sh
writes them); run from the repository root.

``--check``: change nothing; exit 1 and name the blocks that differ from what would be written
(tests/test_hardening.py runs this, so a quoted block can never drift from its document).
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


# where each block is quoted: file (from the repository root) -> block names, each quoted once in it
TARGETS = {
    "README.md": ("paper-vs-repaired",),
    "docs/cli.md": ("run",),
    "docs/results.md": ("study", "envelope", "reach", "pt-study", "paper-vs-earlier"),
}


def refresh(text: str, bodies: dict, names, label: str):
    """``text`` with the blocks ``names`` replaced by ``bodies``, and the names that differed; None if one is missing."""
    differ = []
    for name in names:
        # \n? : an empty block (a new one) is matched where it stands, not up to the next block's end
        pattern = re.compile(rf"(<!-- generated:{re.escape(name)} -->\n)(.*?)(\n?<!-- /generated -->)", re.S)
        m = pattern.search(text)
        if not m:
            print(f"{label} has no generated block {name!r}", file=sys.stderr)
            return None
        if m.group(2) != bodies[name]:
            differ.append(f"{label}: {name}")
        text = pattern.sub(lambda m: m.group(1) + bodies[name] + "\n<!-- /generated -->", text)
    return text, differ


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only report blocks that differ (exit 1)")
    ap.add_argument("--root", default=".", help="repository root (default: the working directory)")
    a = ap.parse_args(argv)
    root = Path(a.root)
    bodies = blocks(root / "docs")
    assert set(bodies) == {n for names in TARGETS.values() for n in names}, "every block is quoted somewhere"
    new, differ = {}, []
    for label, names in TARGETS.items():
        done = refresh((root / label).read_text(), bodies, names, label)
        if done is None:
            return 1
        new[label] = done[0]
        differ += done[1]
    if a.check:
        if differ:
            print("blocks differ from docs/update_readme.py's output: " + ", ".join(differ), file=sys.stderr)
            return 1
        return 0
    for label, text in new.items():
        (root / label).write_text(text)
    print("refreshed " + "; ".join(f"{label}: {', '.join(names)}" for label, names in TARGETS.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
