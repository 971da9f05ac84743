"""The engine layer: single runs and batches, the one driver of the compiled loop and its recorders, the
compiled loop itself (``kernel``: the loop that ``loops`` copies for a plugin's kernels), the MuJoCo
control callback, Results and their metrics. Imports the schema and the layers below it; ``kernel``
imports neither the schema nor the rest of the engine (its own import-linter contract).
"""
