site_name: switchtwin
site_description: A simulation twin of railway track switches
docs_dir: docs
site_dir: site
strict: true

theme:
  name: material
  font: false               # no web fonts: the site reads offline
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

exclude_docs: |
  *.py
  __pycache__/

hooks:
  - docs/hooks.py

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            extensions:
              - docs/griffe_docstrings.py:PackageDocstrings
            docstring_style: numpy
            docstring_options:
              # the package's docstrings name their parameters without types
              # ("length: Rail length L [m]"): the signature's annotations give them
              warn_missing_types: false
              warn_unknown_params: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_signature_annotations: true
            separate_signature: false
            members_order: source
            heading_level: 2

markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.tabbed:
      alternate_style: true

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The case study: case-study.md
  - Using the twin:
      - Design files: designs.md
      - Scenario files and faults: scenarios.md
      - Results, exports and the energy ledger: results.md
      - Sweeps, sensitivity and optimisation: sweeps.md
      - The web app: web.md
      - The FMU: fmu.md
  - The model:
      - Rails, drives, contacts and control: model.md
      - Sampled control: sampled-control.md
      - Adding a part: adding-a-part.md
      - The conventional switch: conventional.md
  - Verification: verification.md
  - Benchmarks: benchmarks.md
  - Reference:
      - Design file keys: reference/design-keys.md
      - Scenario file keys: reference/scenario-keys.md
      - Sweep file keys: reference/sweep-keys.md
      - Command line: reference/cli.md
      - "API: designs": reference/api-design.md
      - "API: scenarios and runs": reference/api-scenarios.md
      - "API: results": reference/api-results.md
      - "API: the rail": reference/api-rail.md
  - Why MkDocs: about-these-docs.md
