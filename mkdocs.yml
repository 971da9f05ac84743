# The documentation site: `mkdocs build --strict` (the extra [docs]; .ci/run builds it, warnings as errors).
# The pages are docs/*.md as they are on GitHub; the API reference is generated from the docstrings
# (docs/api.md, mkdocstrings); the figures are the files in renders/ that the pages link to.
site_name: auv-mujoco
site_description: Event-triggered predefined-time H-infinity AUV trajectory tracking, analytic and MuJoCo plants
docs_dir: docs
site_dir: site
strict: true
# the generators and scripts beside the pages are not part of the site
exclude_docs: |
  *.py
  *.sh
  run-summary.txt
# the figures in renders/ and models/remus100/README.md that the pages link to (../renders/...)
hooks:
  - tools/mkdocs_hooks.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - toc:
      permalink: true
  - admonition
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.arithmatex:
      generic: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
nav:
  - Home: index.md
  - Results:
      - results.md
      - study.md
      - acceptance.md
      - diagnosis.md
      - repairs.md
      - versions.md
      - baselines.md
      - montecarlo.md
      - pt-study.md
      - reach.md
      - hinf.md
      - triggers.md
      - robustness.md
  - Plants and vehicles:
      - mujoco.md
      - roll-constrained.md
      - remus100.md
  - Using it:
      - cli.md
      - scenarios.md
      - parameters.md
      - rendering.md
      - plugins.md
      - gymnasium.md
      - testing.md
      - layout.md
  - API reference: api.md
