"""The book: labels and display thresholds, tables, figures and glue helpers for the
notebooks, and the papermill + Jupyter Book build (:mod:`jawlab.book.build`) and reruns
(:mod:`jawlab.book.notebook_rerun`).

It takes results and shapes them for a page: it never imports MuJoCo, numba or dask
and calls no solver.  Imports :mod:`jawlab.model` (its pure parts) and
:mod:`jawlab.paper`.
"""
