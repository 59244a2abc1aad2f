site_name: granframe
site_description: Exact event-driven simulation of spheres sliding and rolling on a substrate
docs_dir: docs
theme:
  name: material
nav:
  - User guide:
      - user-guide/index.md
      - Install: user-guide/install.md
      - First run: user-guide/first-run.md
      - Config reference: user-guide/config-reference.md
      - Initial states: user-guide/starts.md
      - Output format: user-guide/output-format.md
      - Restart: user-guide/restart.md
      - Sweeps: user-guide/sweeps.md
      - Python API: user-guide/python-api.md
      - Performance of the workflow: user-guide/performance.md
      - API reference: user-guide/api-reference.md
  - Engine: engine.md
  - Engine performance: performance.md
  - Physics: physics.md
  - Cross-validation (LAMMPS DEM): cross-validation.md
  - Reliability (soak): reliability.md
  - Reproduction of the paper:
      - Report: reproduction/report.md
      - Table I: reproduction/table1.md
      - Table II: reproduction/table2.md
  - Tutorial:
      - Write your own collision rule: tutorial/write-your-own-collision-rule.md
# `mkdocs build --strict` fails on any of these (tests/test_docs.py runs it): every page in the navigation,
# no link to a missing page or anchor
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            docstring_style: numpy
            show_source: false
            members_order: source
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
