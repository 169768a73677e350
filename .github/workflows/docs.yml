# Publishes the documentation site (mkdocs.yml) to GitHub Pages on each push to main.
# The site's pages are generated at build time (tools/docs_site.py), so the build needs
# the project itself installed, as the test suite does.
name: docs
on:
  push:
    branches: [main]
permissions:
  contents: read
  pages: write
  id-token: write
jobs:
  build:
    runs-on: ubuntu-22.04
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - run: scripts/setup.sh
      - run: .venv/bin/mkdocs build --strict
      - uses: actions/upload-pages-artifact@v3
        with:
          path: site
  deploy:
    needs: build
    runs-on: ubuntu-22.04
    environment:
      name: github-pages
    steps:
      - uses: actions/deploy-pages@v4
