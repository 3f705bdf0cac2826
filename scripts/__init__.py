"""The ``unison`` command line, benchmarks and figure scripts."""
