# Jupyter Book 1.x configuration.  The workflow (workflow/rules/book.smk)
# executes every notebook itself, with its datasets as declared inputs, and
# builds this book with execution off and warnings as errors.
title: "sbotlab: evolving self-assembly in two s-bots"
author: the sbotlab authors
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, _executed, "**.ipynb_checkpoints", Thumbs.db, .DS_Store]

execute:
  execute_notebooks: "off"

parse:
  myst_enable_extensions: [colon_fence, dollarmath, amsmath]

html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
  use_multitoc_numbering: true
  home_page_in_navbar: true

launch_buttons:
  thebe: false
  binderhub_url: ""
  jupyterhub_url: ""
  colab_url: ""
  deepnote_url: ""

sphinx:
  config:
    # Tables computed by cells are emitted as HTML; markdown outputs are MyST.
    nb_render_markdown_format: myst
    html_show_sourcelink: false
    html_last_updated_fmt: ""
