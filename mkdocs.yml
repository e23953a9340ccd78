# The documentation site: `mkdocs serve` to read it, `mkdocs build --strict` to
# check it (tests/integration/test_docs_site.py does). The pages are docs/*.md;
# the API reference is rendered from the docstrings in src/ by mkdocstrings.
site_name: iadrc
site_description: Improved active disturbance rejection control for a nonlinear 6-DoF quadrotor
docs_dir: docs
strict: true

theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
  palette:
    - scheme: default
      toggle:
        icon: material/weather-night
        name: dark mode
    - scheme: slate
      toggle:
        icon: material/weather-sunny
        name: light mode

extra_css:
  - stylesheets/extra.css

nav:
  - Home: index.md
  - Results: results.md
  - Tutorials:
      - Tutorials: tutorials/index.md
      - A first comparison on your own vehicle: tutorials/first-comparison.md
      - A campaign and its report: tutorials/campaign-report.md
      - Exporting C: tutorials/exporting-c.md
  - Guide:
      - The command line: guide/cli.md
      - Scenarios and paths: guide/scenarios.md
      - Presets, vehicles and conditions: guide/presets-vehicles-conditions.md
      - Designing for a vehicle: design.md
      - Tuning: guide/tuning.md
      - Robustness campaigns: guide/campaigns.md
      - Requirements and falsification: guide/requirements.md
      - From Python: guide/python.md
      - Generated C and MATLAB: guide/export.md
      - python-control and RotorPy: guide/interop.md
  - Readings of the paper: readings.md
  - Performance: performance.md
  - Architecture: architecture.md
  - Developing: developing.md
  - API reference: reference.md

# every link between pages, and every #anchor, must resolve
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn

markdown_extensions:
  - admonition
  - attr_list
  - md_in_html
  - tables
  - toc:
      permalink: true
  - pymdownx.highlight
  - pymdownx.superfences
  - pymdownx.snippets:
      # the claims table lives once, in README.md (a test checks it there)
      base_path: [.]
      check_paths: true

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            docstring_options:
              ignore_init_summary: true
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            show_if_no_docstring: false
            show_signature_annotations: false
            separate_signature: true
            members_order: source
            filters: ["!^_"]
            heading_level: 2
