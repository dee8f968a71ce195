"""The ``scarp`` command line: thin typer commands over :mod:`scarp`."""

import os

# numpy's OpenBLAS threads spin between the many small products scarp asks of it and take the cores
# that the network and the other processes need; one thread completes a folder about 1.4x faster.
# Set before numpy loads, and left alone where the user has set it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
