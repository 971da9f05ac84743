"""The schema layer: the scenario and its sections (each component's Params comes with its component).
Imports the components and the layers below them, nothing that simulates.
"""
