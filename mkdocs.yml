# The documentation site (MkDocs): `make docs` builds it into site/; CI builds it with --strict,
# so a broken link between pages, a missing anchor or a page outside the nav fails the build.
site_name: boostnet
site_description: ANN-based voltage control of a DC/DC boost converter, reproduced and checked
docs_dir: docs
site_dir: site
theme:
  name: mkdocs
  navigation_depth: 3
markdown_extensions:
  - tables
  - fenced_code
  - toc:
      permalink: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
  links:
    not_found: warn
nav:
  - Home: index.md
  - Using it:
      - Try it: try.md
      - Your own controller: your-controller.md
      - Configuration: configuration.md
      - Pipeline: pipeline.md
      - Scaling out: scaling-out.md
  - Results:
      - Physics: physics.md
      - Metrics: metrics.md
      - Beyond the paper: beyond.md
      - The long-horizon expert: long-expert.md
      - DC-microgrid loads and sources: microgrid.md
      - Deploying: deploying.md
      - Benchmarks: benchmarks.md
  - Checking it:
      - Tests: tests.md
      - Robustness: robustness.md
      - Real engines and peers: peers.md
  - Reference:
      - Paper notes: paper-notes.md
      - Contract: contract.md
