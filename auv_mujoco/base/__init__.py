"""The base layer: plain-Python leaves the layers above use (errors and exit codes, the Params machinery,
the component registry, atomic writes, the study figures, confidence intervals). Imports core only.
"""
