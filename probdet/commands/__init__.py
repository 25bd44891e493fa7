"""Sub-commands of the ``probdet`` command line (see :mod:`probdet.cli`)."""
