# Jupyter Book 1.x configuration of the jawlab book.
#
# Build with `make book` (python -m jawlab.book build): the notebooks are executed
# with papermill into _build/executed/ first, so myst-nb never executes anything
# here; the build is strict (-W -n --keep-going) and fully offline.

title: "jawlab: bite forces of the human jaw"
author: The jawlab contributors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [_build, .venv, out, "**.ipynb_checkpoints", Thumbs.db, .DS_Store]

execute:
  execute_notebooks: "off"        # executed beforehand by papermill (jawlab.book)
  stderr_output: remove-warn      # stderr never reaches a page; with -W it fails the build

parse:
  myst_enable_extensions:
    - amsmath
    - colon_fence
    - deflist
    - dollarmath
    - substitution
  myst_substitutions:
    # How a reader gets the source. The build rewrites it (jawlab.book.build) when
    # repository.url below is set; until the project is published it is this sentence.
    get_the_code: "The project has no public address yet: take the source from the `source/` folder of the supplement archive, which holds it as committed."

html:
  use_edit_page_button: false
  use_repository_button: false
  use_issues_button: false
  use_multitoc_numbering: false
  home_page_in_navbar: true
  comments:
    hypothesis: false
    utterances: false

# No launch buttons: the book is read offline; rerun notebooks with `jawlab notebook`.
launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  jupyterhub_url: ""
  thebe: false
  colab_url: ""
  deepnote_url: ""

repository:
  # The project's public address: the one setting that turns on the repository button and
  # the cite page's link (empty until the project is published).
  url: ""
  path_to_book: ""
  branch: main

bibtex_bibfiles:
  - references.bib
bibtex_reference_style: author_year

latex:
  use_jupyterbook_latex: false    # it would force numfig on (captions number themselves)
  latex_documents:
    targetname: jawlab.tex

sphinx:
  config:
    # The whole extension list (replaces Jupyter Book's default): without sphinx_thebe
    # and intersphinx, nothing on a page refers to a server.
    extensions:
      - sphinx_togglebutton
      - sphinx_copybutton
      - myst_nb
      - jupyter_book
      - sphinx_comments             # inert (comments off); Jupyter Book always configures it
      - sphinx_external_toc
      - sphinx_design
      - sphinx_book_theme
      - sphinxcontrib.bibtex
      - sphinx-mathjax-offline    # MathJax bundled into _static: math renders with no network
    numfig: false                 # captions carry their own "Fig. n" / "Table n" labels
    bibtex_default_style: plain
    bibtex_reference_style: author_year
    html_show_sourcelink: true
    nb_merge_streams: true
    # Each page's computing code sits in one hidden cell under its parameters cell, behind
    # one labelled toggle.
    nb_code_prompt_show: "How this page computes (show the code)"
    nb_code_prompt_hide: "How this page computes (hide the code)"
    html_theme_options:
      search_bar_text: "Search this book..."
      use_download_button: true
      use_fullscreen_button: true
      use_repository_button: false
      use_source_button: false
      use_edit_page_button: false
      use_issues_button: false
      launch_buttons: {}
      show_toc_level: 2
      navigation_with_keys: false
      home_page_in_toc: true
      extra_footer: "The executable edition of Sellers &amp; Crompton (2004). Built offline with Jupyter Book."
