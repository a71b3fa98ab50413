site_name: infoacq
site_description: >-
  Active information acquisition under arbitrary unknown disturbances: unknown-input
  filtering and informative path planning (RVI with exact pruning, certified plans).
docs_dir: docs
strict: true
# The Griffe extension of the API reference is build tooling, not a page.
exclude_docs: |
  _ext/
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight

markdown_extensions:
  - admonition
  - attr_list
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
          paths: [src]
          options:
            extensions:
              - docs/_ext/griffe_infoacq.py
            docstring_style: google
            docstring_options:
              # A few docstrings document parameters in groups ("A, Q: ...").
              warn_unknown_params: false
              warn_missing_types: false
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_if_no_docstring: false
            members_order: source
            filters: ["!^_"]
            heading_level: 2
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false

nav:
  - Home: index.md
  - Guide:
      - Quick start: guide/quickstart.md
      - Scenarios and the command line: guide/scenarios.md
      - Sensors: guide/sensors.md
      - Maps and obstacles: guide/maps.md
      - Teams of robots: guide/teams.md
      - Several targets: guide/several-targets.md
      - Targets: guide/targets.md
      - Episodes you can watch: guide/animations.md
      - Stone Soup: guide/stonesoup.md
      - Gymnasium environments: guide/environments.md
      - Extending infoacq: guide/extending.md
      - How it works inside: guide/how-it-works.md
  - Reference:
      - Scenario keys: reference/scenario-keys.md
      - Source layout: reference/layout.md
      - API:
          - infoacq.models: reference/api/models.md
          - infoacq.estimation: reference/api/estimation.md
          - infoacq.planning: reference/api/planning.md
          - infoacq.theory: reference/api/theory.md
          - infoacq.sim: reference/api/sim.md
          - infoacq.interop.stonesoup: reference/api/stonesoup.md
          - infoacq.envs: reference/api/envs.md
          - infoacq.errors: reference/api/errors.md
          - infoacq.budget: reference/api/budget.md
  - Research:
      - The paper's study, and where its claims do not hold: research/paper-study-findings.md
      - Problems in the paper's theory: research/theory.md
      - The optimality certificate: research/certificate.md
      - Expected information over sampled trajectories: research/expected-information.md
      - Keeping the target: research/keeping-the-target.md
      - The filters' models on recorded tracks: research/filter-models-on-tracks.md
  - Benchmarks: benchmarks.md
