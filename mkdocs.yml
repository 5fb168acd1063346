# The documentation site: `make docs` builds it into build/site (mkdocs build --strict).
# The nav lists every page, here and only here: add a new docs/*.md page below (a page left
# out of the nav fails the strict build, naming the file). `GENERATED: api`, `GENERATED:
# commands` and `GENERATED: specs` expand into the pages tools/docs_reference.py writes at
# build time from the docstrings (a page per stage), the Typer app and the JSON Schemas.
site_name: atbmw
site_description: Actuator models to verified controllers (UIE-integrated LQG for active-truss morphing wings)
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
hooks:
  - tools/docs_reference.py
extra_css:
  - reference.css
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [.]
          options:
            # atbmw_tool.simulate & co. resolve to their definitions (the package re-exports
            # them lazily, which griffe cannot read), so pages render the public paths.
            extensions:
              - tools/docs_reference.py:PublicNames
            docstring_style: numpy
            show_root_heading: true
            show_root_full_path: false
            show_source: false
            heading_level: 2
            members_order: source
            merge_init_into_class: true
            separate_signature: true
            show_signature_annotations: false
            show_symbol_type_heading: true
            show_symbol_type_toc: true
markdown_extensions:
  - tables
  - attr_list
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
nav:
  - Home: index.md
  - Tutorials:
      - "Your own actuator: from a log to C code": tutorials/own-actuator.md
      - Reproducing the paper: tutorials/paper.md
      - Sweeps on a laptop and on a cluster: tutorials/sweeps.md
      - "Real data: the EMPS drive": tutorials/emps.md
      - "Your own wing: from a drawing to the coupling study": tutorials/own-wing.md
  - Guides:
      - Design: design.md
      - Design by targets, on the sampled loop: design-targets.md
      - Check: check.md
      - Saturation, anti-windup, bumpless start: saturation.md
      - Simulate: simulate.md
      - "The wing: struts on the coupled truss": wing.md
      - Identify: identify.md
      - Friction: friction.md
      - Tune a PID, read the margins: pid-and-margins.md
      - Your own actuators (init): init.md
      - Report: report.md
      - Export and replay: export.md
      - FMUs (FMI 2.0 and 3.0 co-simulation): fmu.md
      - Sweep: sweep.md
      - The Python API: python.md
  - The paper:
      - Reproducing the paper: paper.md
      - Paper data: paper-data.md
      - The wind-tunnel experiments: wind-tunnel.md
      - The method and its conventions: method.md
  - Reference:
      - Python API: "GENERATED: api"
      - Commands: "GENERATED: commands"
      - JSON output: reference/json.md
      - Specs: reference/specs.md
      - Spec kinds: "GENERATED: specs"
      - Log format: reference/log-format.md
      - Architecture: architecture.md
      - Benchmarks: benchmarks.md
      - Testing and its time budget: testing.md
      - Interrupts and stop requests: interrupts.md
