"""The studies layer: many runs, and what is made of them (Monte-Carlo, sweeps, the pt-study, acceptance,
H-infinity, robustness, ...). Imports the engine and the layers below it.
"""
