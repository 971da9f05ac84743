"""Refresh the README's generated blocks (<!-- generated:NAME --> ... <!-- /generated -->)
from the outputs of docs/regenerate.sh; run from the repository root after it."""

import re
import subprocess
import sys
from pathlib import Path


def block(text, start, end=None):
    i = text.index(start)
    j = text.index(end, i) if end else len(text)
    return text[i:j].strip()


def main() -> int:
    readme = Path("README.md").read_text()
    run = subprocess.run(["auv-track", "run", "--no-progress", "--out", "runs/paper"], capture_output=True,
                         text=True).stdout
    run = run[:run.index("results saved to")].rstrip()
    repairs = Path("docs/repairs.md").read_text()
    study = Path("results/study/tables.md").read_text()
    pt = Path("results/pt-study/pt_study.md").read_text()
    acceptance = Path("docs/acceptance.md").read_text()
    blocks = {
        "run": "```\n" + run + "\n```",
        "paper-vs-repaired": block(repairs, "| quantity (paper scenario", "## Repairs"),
        "study": block(study, "### Table 4", "### Beyond the paper").replace("### ", "#### "),
        "pt-study": block(pt, "# Predefined-time claim").replace("# Predefined", "#### Predefined", 1),
        "envelope": block(acceptance, "| criterion ("),
        "paper-vs-earlier": block(acceptance, "| paper scenario (Δ = 0.1) |", "## Monte-Carlo envelope tier"),
    }
    for name, body in blocks.items():
        pattern = re.compile(rf"(<!-- generated:{re.escape(name)} -->\n).*?(\n<!-- /generated -->)", re.S)
        if not pattern.search(readme):
            print(f"README has no generated block {name!r}", file=sys.stderr)
            return 1
        readme = pattern.sub(lambda m: m.group(1) + body + m.group(2), readme)
    Path("README.md").write_text(readme)
    print("README.md: refreshed " + ", ".join(blocks))
    return 0


if __name__ == "__main__":
    sys.exit(main())
