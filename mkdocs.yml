site_name: qexplore
site_description: Depth-based corridor exploration with deep Q-learning on PyBullet and TorchRL
site_url: https://qexplore.github.io/qexplore/
repo_url: https://github.com/qexplore/qexplore
repo_name: qexplore/qexplore
edit_uri: edit/main/docs/
copyright: MIT licence

docs_dir: docs
# Scripts and their inputs beside the pages are not site pages.
exclude_docs: |
  *.py

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
  palette:
    - scheme: default
      toggle:
        icon: material/weather-night
        name: Dark mode
    - scheme: slate
      toggle:
        icon: material/weather-sunny
        name: Light mode

extra_css:
  - stylesheets/extra.css

markdown_extensions:
  - admonition
  - attr_list
  - footnotes
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: [.]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            docstring_style: google
            show_root_heading: true
            show_source: false
            members_order: source
            merge_init_into_class: true
            show_signature_annotations: true
            separate_signature: true
            filters: ["!^_"]

validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - User guide:
      - The simulator: simulator.md
      - Perception: perception.md
      - Training: training.md
      - Policy zoo: zoo.md
      - Reproducing the paper: reproducing.md
      - Beyond the paper: beyond.md
      - Scaling: scaling.md
      - Reliability: reliability.md
  - Benchmarks: benchmarks.md
  - Reference:
      - Command line: cli.md
      - Python API:
          - Environments: api/envs.md
          - Transforms: api/transforms.md
          - Models: api/models.md
          - Training: api/training.md
          - Evaluation: api/evaluation.md
  - Development: development.md
  - Changelog: changelog.md
