"""The ``scarp`` command line: thin typer commands over :mod:`scarp`."""

import os

# numpy's OpenBLAS threads spin between the many small products scarp asks of it and take the cores
# that the network and the other processes need; with one, a folder completes about 1.6x faster
# (two processes on two cores).
# Set before numpy loads, and left alone where the user has set it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
