site_name: groupps
site_description: Sample-efficient policy search in sparse latent spaces (GrouPS and baselines)
repo_url: ""
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
extra_css:
  - stylesheets/extra.css
nav:
  - Tutorial:
      - Getting started: index.md
      - Your own robot: your-own-robot.md
  - How-to guides:
      - See and compare your sweeps: seeing-sweeps.md
      - Write your own optimiser: write-your-own-optimiser.md
      - Write your own task: write-your-own-task.md
      - Gymnasium environments: gymnasium.md
      - Scale out and resume: scaling-out.md
  - Reference:
      - The model and its updates: model.md
      - API reference: api.md
      - Trust: trust.md
      - Speed: speed.md
      - Architecture: architecture.md
  - Studies:
      - Fig. 4 and the defaults: fig4.md
      - Do the groups matter?: groups.md
      - Many joints: many-joints.md
      - When does the latent space pay off?: valley.md
      - The factor model in the search: factor-model-study.md
      - Exploration: exploration.md
      - State features: state-features.md
      - The leg lift: leglift.md
      - Locomotion against ARS: locomotion.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            merge_init_into_class: true
validation:
  links:
    anchors: warn
