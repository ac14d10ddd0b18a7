# The documentation site: `.venv/bin/mkdocs serve` (http://127.0.0.1:8000), `mkdocs build --strict` in CI.
# Generated pages (results, config reference, rule graph, the README's tables): `guardrl docs`, from docs/templates/.
site_name: guardrl
site_description: A reproducible replication of "Guided by Guardrails" (CBFs as safety instructors for robot learning)
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  templates/
  *.moved
  figures/**/*.csv
  figures/calibration/calibration_cells.md
not_in_nav: |
  figures/**/*.md
theme:
  name: material
  features: [navigation.sections, navigation.top, content.code.copy, search.highlight]
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
markdown_extensions:
  - tables
  - admonition
  - toc: {permalink: true}
  - pymdownx.details
  - pymdownx.superfences:
      custom_fences:
        - name: mermaid
          class: mermaid
          format: !!python/name:pymdownx.superfences.fence_code_format
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options: {docstring_style: null, show_source: false, heading_level: 3, members_order: source, show_root_heading: false}
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Scales: scales.md
  - Configuration: config.md
  - The pipeline: pipeline.md
  - Results:
      - Laptop: results/laptop.md
      - Budget sweep: results/budget.md
      - Workstation: results/workstation.md
      - Ablation: results/ablation.md
      - Calibration of the verdicts: results/calibration.md
      - Backends' agreement: results/backends.md
      - Benchmarks: results/benchmarks.md
  - How the verdicts are judged: verdicts.md
  - Reproducibility: reproducibility.md
  - Variants and ablations: variants.md
  - The robot: robot.md
  - The cluster: cluster.md
  - Extending: extending.md
  - How it works: internals.md
  - Architecture: architecture.md
  - Paper to code: paper-to-code.md
  - API reference: reference.md
  - Dependencies: dependencies.md
  - Changelog: changelog.md
  - Publication notes: history.md
