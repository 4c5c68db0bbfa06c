"""Sphinx configuration: the user's documentation and the API reference from docstrings."""

project = "oma"
author = "oma developers"
extensions = ["myst_parser", "sphinx.ext.autodoc", "numpydoc"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "figures/*.md"]
root_doc = "index"
html_theme = "alabaster"
autodoc_default_options = {"members": True, "imported-members": False}
autodoc_member_order = "bysource"
numpydoc_show_class_members = False
numpydoc_validation_checks = set()
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]
