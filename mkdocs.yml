# The documentation site: `mkdocs build --strict` (or `mkdocs serve`) from the repository's root,
# after `pip install -e ".[docs]"`. Why MkDocs and this theme: docs/about-docs.md.
site_name: uavai
site_description: Self-supervised UAV path planning in UAV-aided wireless networks based on active inference
docs_dir: docs
site_dir: site
use_directory_urls: false
strict: true

theme:
  name: material
  features:
    - navigation.tabs
    - navigation.sections
    - navigation.indexes
    - navigation.top
    - content.code.copy
    - search.highlight

hooks:
  - tools/mkdocs_hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: sphinx
            show_source: false
            show_root_toc_entry: false
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]
            members_order: source
            show_submodules: false
            merge_init_into_class: true

markdown_extensions:
  - admonition
  - pymdownx.details
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
  - mkdocs-click

validation:
  omitted_files: info   # tools/mkdocs_hooks.py appends a page the nav does not name
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Guide:
      - guide/index.md
      - Install: guide/install.md
      - First mission: guide/first-mission.md
      - Your own map: guide/your-map.md
      - Your own planner: guide/your-planner.md
      - Reinforcement learning: guide/reinforcement-learning.md
      - Fleets: guide/fleets.md
      - Sweeps on a cluster: guide/sweeps.md
      - Reproducing the paper: guide/reproduce.md
  - Gallery: gallery/index.md
  - The model: model.md
  - Reference:
      - Command line: reference/cli.md
      - Python API: reference/python.md
      - Input limits: limits.md
  - Topics:
      - Scenarios and maps: scenario.md
      - Cities: city.md
      - Routes around zones: airspace.md
      - Channel: channel.md
      - Energy and battery: energy.md
      - Optimizer: optimizer.md
      - World model: world_model.md
      - Planners: planner.md
      - Q-learning: qlearning.md
      - Missions: mission.md
      - Fleets: fleet.md
      - Reproduction: reproduce.md
      - Results: results/report.md
      - Plug-in planners: plugins.md
      - Gymnasium environments: environment.md
      - Sweeps: sweep.md
      - Plots and the viewer: plotting.md
  - Lab notes:
      - lab/index.md
  - Changelog: changelog.md
  - About these docs: about-docs.md
