# The documentation site: `make docs` builds it into build/site (strict: a broken link or a
# page missing from the navigation fails the build). Material for MkDocs, for the Python
# ecosystem's most used static-site tool with search and code blocks that copy, and no
# build step beyond Markdown (the API and configuration pages are generated into Markdown by
# docs/make_api.py, the results index by docs/make_results.py, so the site needs no plugin
# that imports the code).
site_name: curiobot
site_description: Curiosity-driven acquisition of sensorimotor concepts, as distributed zenoh services
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: material
  font: false  # no fonts fetched from elsewhere: the site reads offline
  features:
    - navigation.sections
    - content.code.copy
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Architecture: architecture.md
  - Security: security.md
  - Library and Gymnasium environment: library.md
  - Configuration: configuration.md
  - API reference: api.md
  - Results:
      - Every result, by question: results/index.md
      - "The paper's table": results/paper/index.md
      - A tutor that teaches gripping: results/rich-tutor/index.md
      - "Fig. 2: progress around grips": results/fig2/index.md
      - Curiosity against chance: results/curiosity/index.md
      - The three-activity test: results/three-activity/index.md
      - What the options cost the tutor: results/options/index.md
      - Ablations: results/ablations/index.md
  - The paper and curiobot: paper.md
  - Research log: research-log.md
  - Benchmarks: benchmarks.md
  - Changing curiobot: contributing.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
exclude_docs: |
  *.py
  *.sh
validation:
  nav:
    omitted_files: info
  links:
    not_found: warn
    absolute_links: warn
    unrecognized_links: warn
