# The API reference and guides as a static site: `pip install -e ".[docs]"`, then
# `mkdocs build --strict` (into site/, not committed) or `mkdocs serve`.
site_name: pkm-gym
site_description: Uncalibrated, vision-based control of robot arms in MuJoCo and Gymnasium
docs_dir: docs
site_dir: site
strict: true
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/readme.py
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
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
          # pkm_gym as installed: controllers/ and benchmarks/ inside it (copied
          # there by docs/hooks/readme.py at each build).
          paths: [build/api-source]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            filters: ["!^_"]
            show_signature_annotations: true
            separate_signature: true
            merge_init_into_class: true
            show_if_no_docstring: false
nav:
  - Home: index.md
  - Using pkm-gym:
      - Environments: environments.md
      - Controllers: controllers.md
      - Benchmark harness: benchmark.md
      - Reading a bench report: bench-report.md
      - Statistics of a bench report: statistics.md
      - Training and loading models: training.md
      - A real arm and camera: hardware.md
      - Watching and driving an episode: viewer.md
      - Adding a robot: adding-a-robot.md
      - Adding a controller: adding-a-controller.md
      - Layout: layout.md
  - Results:
      - Learning vs PKM: learned.md
      - Held-out benchmark summary: learned/heldout/summary.md
      - "RL sweep: SAC, TQC, CrossQ": learned/rl/sweep.md
      - "RL at 2M env steps": learned/rl/budget.md
      - "Vision: occlusion, noise, calibration": vision.md
      - The report's figures: figures/figures.md
      - Throughput: throughput.md
      - Accuracy: accuracy.md
      - Design checks: design-checks.md
      - Default benchmark summary: benchmark/summary.md
      - Vision benchmark: benchmark/vision/README.md
      - Vision benchmark summary: benchmark/vision/summary.md
      - Vision benchmark tables: benchmark/vision/tables.md
  - API:
      - pkm_gym: api/pkm_gym.md
      - pkm_gym.envs: api/envs.md
      - pkm_gym.sensor: api/sensor.md
      - pkm_gym.tasks: api/tasks.md
      - pkm_gym.registry: api/registry.md
      - pkm_gym.controllers: api/controllers.md
      - pkm_gym.benchmarks: api/benchmarks.md
  - Changelog: changelog.md
