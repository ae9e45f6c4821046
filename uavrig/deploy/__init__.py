"""From a simulated design to a board: the linear controllers as a C99 library (``export_c``)."""
