site_name: meetingtime
site_description: Meeting times of random walks for robotic surveillance
docs_dir: docs
site_dir: build/site
strict: true
theme:
  name: mkdocs
nav:
  - Architecture: architecture.md
  - Evaluating meeting times: evaluation.md
  - Pursuer design: design.md
  - The global search: search.md
  - Bounds: bounds.md
  - Testing: testing.md
  - API reference: api.md
  - History of the design study: history.md
hooks:
  - docs/hooks.py
exclude_docs: |
  hooks.py
validation:
  links:
    # links into bench/results and the repository's code point outside the site; the
    # test suite checks that every relative link resolves (tests/test_docs.py)
    not_found: info
    unrecognized_links: info
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [build/api_src]  # the installed layout, laid out by docs/hooks.py
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            members_order: source
            filters: ["!^_"]
