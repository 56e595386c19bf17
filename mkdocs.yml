site_name: cnc-gym
site_description: A digital twin of a 5-axis CNC mill as Gymnasium environments, for tool state-of-health estimation
docs_dir: docs
strict: true
exclude_docs: |
  hooks/
hooks:
  - docs/hooks/source_tree.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.details

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [build/docs_src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_submodules: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Environments: envs.md
  - Model:
      - model.md
      - Figures: figures.md
  - Benchmark:
      - benchmark/index.md
      - Results: benchmark/results.md
      - Benchmark your method: benchmark_your_method.md
  - Datasets: datasets.md
  - G-code: gcode.md
  - RL ecosystem:
      - rl.md
      - RLlib: rllib.md
  - API reference:
      - Environments: api/envs.md
      - The machine: api/machine.md
      - Programs and G-code: api/programs.md
      - Datasets: api/datasets.md
      - Agents: api/agents.md
      - Metrics and benchmarks: api/benchmarks.md
