# The documentation site: mkdocs serve (local), mkdocs build --strict (a test runs it).
# tools/docs_site.py adds each lab's page at build time, from the code and results/.
site_name: spinup_lite
site_description: A teaching lab for policy-gradient RL, in the style of OpenAI Spinning Up
docs_dir: docs
theme:
  name: material
  features:
    - navigation.sections
hooks:
  - tools/docs_site.py
exclude_docs: |
  handout_README.md
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
