site_name: wbc
site_description: Strict-priority whole-body control on Pinocchio
docs_dir: docs
site_dir: out/site
# Relative links and no server: the built site opens from the file system.
use_directory_urls: false
strict: true
exclude_docs: |
  hooks.py
hooks:
  - docs/hooks.py

theme:
  name: material
  font: false  # no Google Fonts request: the site works offline
  features:
    - navigation.sections
    - content.code.copy

nav:
  - Home: index.md
  - The hierarchy: hierarchy.md
  - Extending wbc: extending.md
  - Examples: examples.md
  - Your robot: your-robot.md
  - Outputs: outputs.md
  - A Dask cluster: cluster.md
  - API reference:
      - wbc: api/wbc.md
      - wbc.tasks: api/tasks.md
      - wbc.limits: api/limits.md
      - wbc.constraints: api/constraints.md
      - wbc.checks: api/checks.md
      - wbc.models: api/models.md
      - wbc.solver: api/solver.md
      - wbc.viz: api/viz.md
      - robots: api/robots.md
  - Panda limits: panda-limits.md
  - Two Pandas, one paddle (MuJoCo): squeeze.md
  - On a real pair of Pandas: real-robot.md
  - The two Franka generations: franka-generations.md
  - The ball's contact in MuJoCo: mujoco-contact.md
  - What the setter sees: sensing.md
  - Where we deviate from the report: report.md

markdown_extensions:
  - admonition
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            merge_init_into_class: true
            show_if_no_docstring: true
            heading_level: 2
