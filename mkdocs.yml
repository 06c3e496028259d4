site_name: bmc
site_description: Feedforward joint torques by basis-motion torque composition
docs_dir: docs
strict: true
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
  - pymdownx.superfences
  - pymdownx.highlight
exclude_docs: |
  /hooks/
hooks:
  - docs/hooks/results.py
plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            members_order: source
            show_submodules: false
            filters: public
            merge_init_into_class: false
            show_signature_annotations: true
            separate_signature: true
            heading_level: 2
            extensions:
              - docs/hooks/griffe_sphinx.py:SphinxConventions
nav:
  - Home: index.md
  - Tutorial: tutorial.md
  - Commands and layout: commands.md
  - File formats: formats.md
  - Robust composition and the band: robust.md
  - Model structures: structures.md
  - Designing a basis: design.md
  - Fastest timing (retime): retime.md
  - Results: results.md
  - Sweeps over seeds and arms: sweep.md
  - Simulated plants and benchmarks: plants.md
  - Real arms (UR5, Panda): robots.md
  - Conventions: conventions.md
  - Equations: equations.md
  - API reference:
      - bmc.motion: reference/motion.md
      - bmc.structure: reference/structure.md
      - bmc.basis: reference/basis.md
      - bmc.compose: reference/compose.md
      - bmc.robust: reference/robust.md
      - bmc.uncertainty: reference/uncertainty.md
      - bmc.retime: reference/retime.md
      - bmc.identify: reference/identify.md
      - bmc.ilc: reference/ilc.md
      - bmc.design: reference/design.md
      - bmc.files: reference/files.md
      - bmc.plants: reference/plants.md
      - bmc.trial: reference/trial.md
      - bmc.experiments: reference/experiments.md
      - bmc.sweep: reference/sweep.md
      - bmc.errors, control, parameters: reference/core.md
