site_name: stewart
site_description: Forward kinematics of a Stewart platform, exact and learned
repo_url: ""
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Guides:
      - Kinematics: kinematics.md
      - Data: data.md
      - Training: training.md
      - Sweeps and tracking: sweeps.md
      - Evaluation and sensors: evaluation.md
      - Deploy: deploy.md
      - Benchmarks: benchmarks.md
      - Faults: faults.md
  - Architecture: architecture.md
  - The paper, in our words: spec.md
  - API reference:
      - core: reference/core.md
      - data: reference/data.md
      - tracking: reference/tracking.md
      - model: reference/model.md
      - config: reference/config.md
      - solvers: reference/solvers.md
      - deploy: reference/deploy.md
      - training: reference/training.md
      - study: reference/study.md
      - reporting: reference/reporting.md
      - bench: reference/bench.md
      - commands: reference/commands.md
markdown_extensions:
  - tables
  - admonition
  - pymdownx.superfences
  - toc:
      permalink: true
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          options:
            show_submodules: true
            show_source: false
            docstring_style: sphinx
            show_root_heading: false
            heading_level: 2
validation:
  links:
    not_found: warn
    absolute_links: ignore
    unrecognized_links: ignore
