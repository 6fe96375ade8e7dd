# The docs site: `.venv/bin/pip install -e '.[docs]'`, then `.venv/bin/mkdocs serve` or
# `.venv/bin/mkdocs build --strict` (CI builds with --strict into a temporary directory).
site_name: stlc
site_description: Signal Temporal Logic specs, monitors and temporally-robust rewards
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: null
            show_source: false
            show_root_heading: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]

validation:
  nav:
    not_found: warn      # with --strict, a nav entry without its page fails the build
  links:
    not_found: warn
    anchors: warn

nav:
  - Home: index.md
  - Use:
      - Spec language: language.md
      - Semantics and stlc monitor: semantics.md
      - Online monitoring: monitoring.md
      - Reward compiler and plug-ins: compiler.md
      - Gymnasium: gym.md
      - Limits and files: limits.md
  - Learning:
      - Reproducing Table I: reproduce.md
      - The follow-up's Table II: cfer.md
      - Learning: learning.md
      - At scale: scale.md
      - Sweeps: sweeps.md
      - Deep RL: deep-rl.md
  - Reference:
      - Python API: api.md
      - Architecture: architecture.md
      - Benchmarks: benchmarks.md
      - Development: development.md
      - Paper notes: paper-notes.md
