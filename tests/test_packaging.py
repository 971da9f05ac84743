"""The package as a user receives it.

* ``python -m build`` makes an sdist and a wheel built *from that sdist* (so
  a file missing from the sdist breaks the wheel), and ``twine check
  --strict`` passes on both;
* the wheel, installed into a fresh virtual environment, runs ``auv-track``
  from a folder outside the source tree, and its version is the one source
  ``auv_mujoco.__version__``;
* the command line and the Monte-Carlo worker do not import the heavy
  libraries they do not use (matplotlib, imageio, mujoco).

Speed: the fresh environment gets only the wheel (``pip install
--no-deps``); its dependencies are the ones already installed for these
tests, reached through a ``.pth`` file, and the test checks that every
``Requires-Dist`` of the wheel is satisfied by what that environment sees
(what ``pip install`` would have made sure of).  The build runs with
``--no-isolation`` (setuptools, wheel and build are test extras), so it needs
no network.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _version_in_source() -> str:
    text = (ROOT / "auv_mujoco" / "__init__.py").read_text()
    return re.search(r'^__version__ = "([^"]+)"', text, re.MULTILINE).group(1)


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    env.update(extra)
    return env


@pytest.fixture(scope="module")
def dists(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    proc = subprocess.run(
        check=False,
        args=[sys.executable, "-m", "build", "--no-isolation", "--outdir", str(out), str(ROOT)],
        capture_output=True,
        text=True,
        env=_clean_env(),
    )
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    sdists = sorted(out.glob("*.tar.gz"))
    wheels = sorted(out.glob("*.whl"))
    assert len(sdists) == 1 and len(wheels) == 1, list(out.iterdir())
    return sdists[0], wheels[0]


def test_twine_check_is_clean(dists):
    proc = subprocess.run(
        check=False,
        args=[sys.executable, "-m", "twine", "check", "--strict", *map(str, dists)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout.count("PASSED") == 2, proc.stdout


def test_distributions_hold_the_data_files(dists):
    sdist, wheel = dists
    version = _version_in_source()
    assert wheel.name.startswith(f"auv_mujoco-{version}-py3-none-any"), wheel.name
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        meta = zf.read(f"auv_mujoco-{version}.dist-info/METADATA").decode()
        entry_points = zf.read(f"auv_mujoco-{version}.dist-info/entry_points.txt").decode()
    for needed in (
        "auv_mujoco/models/paper.toml",
        "auv_mujoco/models/paper-random.toml",
        "auv_mujoco/models/auv/scene.xml",
        "auv_mujoco/models/auv/auv.xml",
        "auv_mujoco/controllers/paper.py",
        "auv_mujoco/cli/commands/run.py",
    ):
        assert needed in names, needed
    assert not any(n.startswith(("tests/", "benchmarks/")) for n in names)
    assert re.search(rf"^Version: {re.escape(version)}$", meta, re.MULTILINE)
    assert "auv-track = auv_mujoco.cli.main:main" in entry_points
    with tarfile.open(sdist) as tf:
        members = {m.name.split("/", 1)[1] for m in tf.getmembers() if "/" in m.name}
    # no tests: they read the repository's docs/, examples/, benchmarks/ and .ci/ (MANIFEST.in)
    assert not any(m.startswith("tests/") for m in members), sorted(m for m in members if m.startswith("tests"))
    for needed in (
        "pyproject.toml",
        "README.md",
        "README.pypi.md",
        "CHANGELOG.md",
        "models/paper.toml",
        "models/auv/scene.xml",
        "controllers/paper.py",
    ):
        assert needed in members, needed


@pytest.fixture(scope="module")
def fresh_env(dists, tmp_path_factory):
    """A new virtual environment holding only the wheel (dependencies via .pth)."""
    base = tmp_path_factory.mktemp("fresh")
    env_dir = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(env_dir)], check=True)
    python = env_dir / "bin" / "python"
    site = Path(
        subprocess.check_output(
            [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True
        ).strip()
    )
    # where this test run's dependencies live (numpy, mujoco, ...): after the fresh site-packages
    deps = {sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]}
    deps |= {p for p in sys.path if p.endswith("site-packages")}  # and any this environment itself extends to
    (site / "zz_test_dependencies.pth").write_text("\n".join(sorted(deps)) + "\n")
    proc = subprocess.run(
        check=False,
        args=[
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(python),
            "install",
            "-q",
            "--no-deps",
            "--no-index",
            "--disable-pip-version-check",
            str(dists[1]),
        ],
        capture_output=True,
        text=True,
        env=_clean_env(),
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return env_dir, base


def test_fresh_install_resolves_everything_from_the_wheel(fresh_env):
    env_dir, base = fresh_env
    code = r"""
import json, importlib.metadata as md
from packaging.requirements import Requirement
import auv_mujoco, auv_mujoco.controllers, auv_mujoco.models
from auv_mujoco.schema.scenario import embedded_path
missing = []
for text in md.requires("auv-mujoco") or []:
    req = Requirement(text)
    if req.marker is not None and not req.marker.evaluate({"extra": ""}):
        continue  # an extra
    try:
        have = md.version(req.name)
    except md.PackageNotFoundError:
        missing.append(text); continue
    if not req.specifier.contains(have, prereleases=True):
        missing.append(f"{text} (have {have})")
print(json.dumps({"package": auv_mujoco.__file__, "controllers": auv_mujoco.controllers.__file__,
                  "scenario": str(embedded_path("paper")), "version": auv_mujoco.__version__,
                  "dist_version": md.version("auv-mujoco"), "missing": missing}))
"""
    out = json.loads(
        subprocess.check_output([str(env_dir / "bin" / "python"), "-c", code], cwd=base, text=True, env=_clean_env())
    )
    for key in ("package", "controllers", "scenario"):
        assert Path(out[key]).resolve().is_relative_to(env_dir.resolve()), (key, out[key])
    assert out["missing"] == []
    assert out["version"] == out["dist_version"] == _version_in_source()


def test_fresh_install_runs_the_cli_outside_the_source_tree(fresh_env):
    env_dir, base = fresh_env
    work = base / "elsewhere"
    work.mkdir()
    exe = str(env_dir / "bin" / "auv-track")
    version = subprocess.run(
        check=False, args=[exe, "--version"], cwd=work, capture_output=True, text=True, env=_clean_env()
    )
    assert version.returncode == 0 and version.stdout.strip() == f"auv-mujoco {_version_in_source()}"
    # NUMBA_DISABLE_JIT: the new install's loop would be compiled anew (about 60 s of the suite's CPU); what
    # this test checks is the install (entry point, embedded models, nothing written beside --out), and the
    # compiled loop of an installed (non-editable) package is tested by CI's minimum-versions step (pytest -P)
    proc = subprocess.run(
        check=False,
        args=[exe, "run", "--set", "simulation.duration=0.5", "--out", "out", "--json"],
        cwd=work,
        capture_output=True,
        text=True,
        env=_clean_env(NUMBA_DISABLE_JIT="1"),
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["completed"] and summary["samples"] == 501
    assert sorted(p.name for p in (work / "out").iterdir()) == [
        "manifest.json",
        "results.npz",
        "scenario.toml",
        "summary.json",
    ]
    assert sorted(p.name for p in work.iterdir()) == ["out"]  # nothing written beside --out


@pytest.mark.parametrize(
    "code, heavy",
    [
        # what `auv-track run --help` imports: the parser of every command (no compiler either)
        ("from auv_mujoco.cli import main as cli; cli.build_parser()", ("matplotlib", "imageio", "mujoco", "numba")),
        # what a Monte-Carlo worker imports to run a chunk (numba: the chunk is the compiled loop)
        ("from auv_mujoco.studies.montecarlo import run_chunk", ("matplotlib", "imageio", "mujoco")),
    ],
)
def test_light_imports(code, heavy):
    probe = code + f"; import sys, json; print(json.dumps([m for m in {heavy!r} if m in sys.modules]))"
    loaded = json.loads(subprocess.check_output([sys.executable, "-c", probe], text=True, env=_clean_env()))
    assert loaded == [], f"{code!r} imported {loaded}"


def test_the_package_index_readme_is_current_and_has_no_relative_link():
    """README.pypi.md (pyproject's readme) is tools/index_readme.py's copy of today's README.md, and the package
    index, which has no docs/ beside it, finds no relative link or image in it."""
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import index_readme
    finally:
        sys.path.pop(0)
    text = (ROOT / "README.pypi.md").read_text()
    assert text == index_readme.index_readme((ROOT / "README.md").read_text(), index_readme.repository_url())
    outside_code = re.sub(r"```.*?```", "", text, flags=re.S)
    relative = [t for t in re.findall(r"\]\(([^)\s]+)\)", outside_code) if not re.match(r"[a-z]+:", t)]
    assert relative == []
    assert "docs/cli.md" in text  # the pages are still named
