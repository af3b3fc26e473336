# Jupyter Book 1 configuration. The chapters are jupytext py:percent scripts, read directly: they are
# the only source; no .ipynb is committed.
title: "minimm: intrinsic motivation by predictive surprise"
author: the minimm developers
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, results, "**/.ipynb_checkpoints", "*.ipynb"]

execute:
  # Cached on the sources: a rebuild re-executes only the chapters that changed.
  execute_notebooks: cache
  timeout: 1800            # seconds per cell
  allow_errors: false      # a failing assert fails the build
  stderr_output: remove    # progress bars write to stderr

html:
  use_repository_button: false
  use_issues_button: false
  home_page_in_navbar: false

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence

sphinx:
  config:
    nb_custom_formats:
      .py:
        - jupytext.reads
        - fmt: py:percent
    nb_execution_show_tb: true
    nb_render_markdown_format: myst  # Markdown outputs (display(Markdown(...)) tables) rendered like the text
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_show_copyright: false
