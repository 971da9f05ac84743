"""Print pip requirements pinning every dependency (and the test extra's test tools) to its floor.

The floors are read from pyproject.toml (``name>=X`` becomes ``name==X``), so the minimum-versions CI
step always tests what pyproject.toml promises.  ruff and mypy are left out: they check the source,
not the package's behaviour.
"""

import re
import sys
import tomllib
from pathlib import Path

project = tomllib.loads(Path(sys.argv[1] if len(sys.argv) > 1 else "pyproject.toml").read_text())["project"]
SKIP = {"ruff", "mypy"}
for spec in project["dependencies"] + project["optional-dependencies"]["test"]:
    m = re.match(r"\s*([A-Za-z0-9_.\-\[\]]+)\s*>=\s*([^,;\s]+)", spec)
    if not m:
        raise SystemExit(f"no floor (>=) in dependency {spec!r}: every dependency needs one")
    name, floor = m.groups()
    if name.lower() not in SKIP:
        print(f"{name}=={floor}")
