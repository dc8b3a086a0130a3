"""Collection settings for the doctest run over ``src/selfcal`` (``--doctest-modules``)."""

try:  # the compiled loops exist only with the optional numba (selfcal[fast])
    import numba  # noqa: F401
except ImportError:
    collect_ignore = ["src/selfcal/focal/_loops.py"]
