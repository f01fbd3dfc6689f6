"""``--scheduler ADDRESS`` of ``morphq study`` and ``morphq learn --goals``: a Dask client, or
one line saying why not (exit 2), within 10 s, before the command writes anything.
"""

from __future__ import annotations

from typing import Any

__all__ = ["SCHEDULER_TIMEOUT_S", "connect_scheduler"]

#: Seconds to wait for a Dask scheduler before giving up: for the handshake, then again for
#: the client (the command gives up within 10 s in all).
SCHEDULER_TIMEOUT_S = 4.0


def connect_scheduler(address: str) -> Any:
    """A Dask client of the scheduler at ``address``, or one line saying why not.

    Raises
    ------
    ValueError
        One line: distributed is not installed, ``address`` is not an address, nothing
        answered within :data:`SCHEDULER_TIMEOUT_S`, or the peer is not a Dask scheduler.

    Notes
    -----
    The address is first asked for its identity over one Dask comm (:func:`_probe`), so that a
    closed port, an unroutable host or a peer that is not a Dask scheduler (whose bytes Dask's
    protocol may read as a frame of any length) ends in one line, and no half-made
    ``Client`` is left whose clean-up at exit would wait another 20 s.
    """
    try:
        from distributed import Client
    except ImportError:
        raise ValueError(
            "--scheduler needs Dask's distributed package: pip install 'morphq[dask]'"
        ) from None
    if "://" not in address and ":" not in address:
        raise ValueError(f"--scheduler takes an address such as tcp://host:8786, got {address!r}")
    import asyncio

    prefix = (
        f"--scheduler: no Dask scheduler answered at {address!r} within {SCHEDULER_TIMEOUT_S:g} s"
    )
    try:
        identity = asyncio.run(asyncio.wait_for(_probe(address), SCHEDULER_TIMEOUT_S + 1.0))
    except _NotDask as exc:
        raise ValueError(
            f"--scheduler: {address!r} accepted the connection but is not a Dask scheduler "
            f"(its reply is not Dask's protocol: {str(exc)[:120]})"
        ) from None
    except Exception as exc:  # refused, unroutable, timed out, garbage from a non-Dask peer
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"{prefix} ({reason[:200]})") from None
    if not isinstance(identity, dict) or identity.get("type") != "Scheduler":
        raise ValueError(
            f"--scheduler: {address!r} answered, but not as a Dask scheduler "
            f"(identity {str(identity)[:80]!r})"
        )
    try:
        return Client(address, timeout=SCHEDULER_TIMEOUT_S, set_as_default=False)
    except Exception as exc:
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"{prefix} ({reason[:200]})") from None


async def _probe(address: str) -> Any:
    """The identity a Dask scheduler at ``address`` gives (its ``identity`` handler)."""
    from distributed.comm import connect

    try:
        comm = await connect(address, timeout=SCHEDULER_TIMEOUT_S)  # includes Dask's handshake
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()
    except (OSError, TimeoutError):  # refused, unroutable, no answer in time
        raise
    except Exception as exc:  # something answered, not in Dask's protocol
        raise _NotDask(str(exc).splitlines()[0] if str(exc) else type(exc).__name__) from None


class _NotDask(Exception):
    """The peer accepted the connection but did not answer in Dask's protocol."""
