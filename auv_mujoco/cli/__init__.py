"""The command line, ``auv-track``: the parser (``main``) and its subcommands (``commands/``, one module
each); ``python -m auv_mujoco.cli`` runs it. The top layer: it imports every layer below.
"""
