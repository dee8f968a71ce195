"""Ray, the optional extra that spreads work over a cluster (``pip install 'scarp[ray]'``): imported
only when asked for, and joined or started once per process."""

from __future__ import annotations

from scarp.errors import ScarpError


def import_ray():
    """The ``ray`` package, or a ScarpError that says how to install it."""
    try:
        import ray
        import ray.data  # noqa: F401
    except ImportError:
        raise ScarpError("--ray needs Ray: pip install 'scarp[ray]'") from None
    return ray


def start_ray(address: str):
    """Join the cluster at ``address`` (``auto``, ``ray://host:port``), or start a local Ray for
    ``local``; a Ray already started in this process is used as it is."""
    import logging

    ray = import_ray()
    if not ray.is_initialized():
        try:
            ray.init(address=None if address == "local" else address, include_dashboard=False,
                     log_to_driver=False, logging_level=logging.WARNING)
        except (ConnectionError, RuntimeError, ValueError) as error:
            raise ScarpError(f"--ray {address}: cannot start or join Ray ({str(error).splitlines()[0]})") from None
    # scarp's own progress bar reports on stderr; Ray Data's would interleave with it.
    context = ray.data.DataContext.get_current()
    context.enable_progress_bars = context.print_on_execution_start = context.enable_auto_log_stats = False
    logging.getLogger("ray.data").setLevel(logging.WARNING)
    return ray
