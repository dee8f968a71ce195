"""``scarp`` commands. Each parses its arguments and calls one library function.

The app lives in :mod:`scarp_cli.app`; importing a command module registers its
commands, and ``scarp --help`` lists them in this order.
"""

from scarp_cli import inference  # noqa: F401, I001
from scarp_cli import metrics  # noqa: F401
from scarp_cli import data  # noqa: F401
from scarp_cli import training  # noqa: F401
from scarp_cli import grasp  # noqa: F401
from scarp_cli.app import app

__all__ = ["app"]

if __name__ == "__main__":
    app()
