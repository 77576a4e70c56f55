# The documentation site: `mkdocs serve` to read it while writing, `mkdocs build --strict` to
# check it (tests/test_docs.py does, so the test suite fails on a broken link or reference).
site_name: warp_dvm
site_description: GPU agent-based simulator of diel vertical migration of plankton
docs_dir: docs
site_dir: site
strict: true
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

# Strict mode fails the build on every warning; these turn the link checks that MkDocs only
# reports as information (anchors within pages, links outside the site) into warnings.
validation:
  nav:
    omitted_files: info
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.arithmatex:
      generic: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      # the examples are included from examples/ at the repository's root; a missing one fails
      base_path: [!relative $config_dir]
      check_paths: true

extra_javascript:
  - javascripts/mathjax.js
  - https://cdn.jsdelivr.net/npm/mathjax@3/es5/tex-mml-chtml.js

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: google
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            heading_level: 3
            filters: ["!^_"]

# A page goes into the nav with one line below; a page not named here is still built and
# linked, only left out of the menu.
nav:
  - Home: index.md
  - Getting started: getting_started.md
  - The model:
      - Equations and conventions: model.md
      - Parameters: parameters.md
      - The continuum twin: continuum.md
  - Experiments:
      - Experiments and scales: experiments.md
      - The four regimes: presets.md
      - The phase diagram: phase_diagram.md
  - Calibration and reproduction:
      - The search: calibration.md
      - The scorecard: reproduction.md
  - "Beyond the paper: species and flow": species_and_flow.md
  - Output format: output.md
  - As a library: library.md
  - Running on a cluster:
      - Slurm and resume: cluster.md
      - Reliability: reliability.md
  - Architecture: architecture.md
  - Performance: performance.md
  - Worked examples:
      - examples/index.md
      - A first run: examples/first_run.md
      - A custom sweep: examples/custom_sweep.md
      - The phase diagram from stores: examples/phase_diagram.md
      - The library and a plug-in: examples/library_plugin.md
  - Testing: testing.md
  - API reference: api.md
  - Changelog: changelog.md
