"""The executive: configuration, the mission runner, logs and metrics, and the ``pgs`` command line.

``executive.config`` loads and validates the settings every layer is built from;
``executive.cli`` is the ``pgs`` entry point, with one module per command family in
``executive.commands``.
"""
