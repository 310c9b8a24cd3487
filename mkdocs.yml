# The documentation site: `pip install -e '.[docs]' && mkdocs serve` (or `mkdocs build --strict`,
# as tests/test_docs.py does). A page under docs/ must be listed in `nav` (the strict build
# fails on one that is not). Parts of the pages come from the code: `python docs/generate.py`.
site_name: tfl-harness
site_description: >-
  A validation harness for the TFL path-following controller of a Kobuki: YAML test cases run on a
  kinematic model, on MuJoCo and as an FMU; campaigns, falsification, and a Python API.
site_author: tfl-harness contributors
copyright: tfl-harness contributors, MIT License
docs_dir: docs
exclude_docs: |
  *.py
  __pycache__/

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - navigation.footer
    - navigation.indexes
    - toc.follow
    - search.highlight
    - content.code.copy
  palette:
    - media: "(prefers-color-scheme: light)"
      scheme: default
      toggle: {icon: material/brightness-7, name: Dark mode}
    - media: "(prefers-color-scheme: dark)"
      scheme: slate
      toggle: {icon: material/brightness-4, name: Light mode}

extra_css:
  - stylesheets/extra.css

markdown_extensions:
  - admonition
  - attr_list
  - def_list
  - footnotes
  - tables
  - toc:
      permalink: true
  - pymdownx.details
  - pymdownx.highlight
  - pymdownx.inlinehilite
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      default_handler: python
      handlers:
        python:
          paths: [.]
          options:
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_symbol_type_heading: true
            show_signature_annotations: true
            separate_signature: true
            signature_crossrefs: true
            members_order: source
            merge_init_into_class: true
            docstring_section_style: list
            heading_level: 3

# With --strict every warning fails the build: a page left out of nav, a broken link or anchor.
validation:
  nav:
    omitted_files: warn
    not_found: warn
    absolute_links: warn
  links:
    not_found: warn
    anchors: warn
    absolute_links: warn
    unrecognized_links: warn

nav:
  - Home: index.md
  - Tutorial:
      - Write your first case: tutorial/first-case.md
      - Run it on every level: tutorial/levels.md
      - Write a campaign: tutorial/campaign.md
      - Write a falsification spec: tutorial/falsification.md
      - Use it in your own repo: tutorial/own-repo.md
      - Use it from Python: tutorial/python.md
  - File formats:
      - Case files: formats/case.md
      - Campaign files: formats/campaign.md
      - Falsification files: formats/falsification.md
  - Reference:
      - Command line: reference/cli.md
      - Exit codes and outputs: reference/outputs.md
      - Test cases and hostile input: reference/cases.md
      - Criteria and margins: reference/criteria.md
      - STL signals: reference/stl.md
      - "STL formulas: bad input or a failing run": stl-errors.md
      - "Outputs, folders and settings under hostile use": outputs-and-settings.md
      - Fidelity levels: reference/levels.md
      - Controllers (the contract): reference/controllers.md
      - FMUs and FMI tools: reference/fmus.md
      - The Kobuki plant FMU: reference/kobuki-fmu.md
      - Corner strategies: reference/corner-strategies.md
      - Pure pursuit and RPP: reference/path-followers.md
      - Campaigns and maps: reference/campaigns.md
      - "Campaign folders: what a resume trusts": campaign-folders.md
      - Falsification: reference/falsification.md
      - The HTML report: reference/report.md
      - Python API: reference/api.md
  - Findings:
      - "The paper's question answered": findings.md
      - "The field model: published values and tests": field-model.md
      - "Uncertainty: verdicts over the plausible robots, and their sensitivity": uncertainty.md
      - "Credibility: the evidence per factor": credibility.md
  - Performance: performance.md
  - Architecture: architecture.md
