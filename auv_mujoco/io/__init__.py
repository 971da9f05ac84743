"""The io layer: a run's video and the viewer's drawing, the executors that run a study's chunks elsewhere.
Imports the studies, the engine and the layers below them.
"""
