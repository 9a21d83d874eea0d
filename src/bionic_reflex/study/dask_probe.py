"""Whether a Dask scheduler answers, before a client is made (which retries for long).

:func:`probe_scheduler` connects to the address and shakes hands as Dask does, so that a wrong
or unreachable ``--scheduler`` fails at once, in one line, rather than after the client's
retries; :func:`unreachable` is that line.
"""

from __future__ import annotations

import socket

from bionic_reflex._extras import require
from bionic_reflex.scenario.config import ConfigError

CONNECT_TIMEOUT_S = 5.0


def unreachable(address: str, exc: BaseException) -> str:
    """The one-line message of a scheduler that cannot be reached, with the reason."""
    reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return (
        f"cannot reach the Dask scheduler at {address!r} within {CONNECT_TIMEOUT_S:g} s ({reason})"
    )


def probe_scheduler(address: str) -> None:
    """Connect to ``address`` and shake hands as Dask does; ConfigError if that fails.

    A refused or unroutable TCP address fails at once or within :data:`CONNECT_TIMEOUT_S`; a
    server that is not a Dask scheduler fails the handshake. No client is left behind.
    """
    import asyncio

    comm = require("sweep", "distributed.comm")
    connect, parse_address = comm.connect, comm.parse_address

    try:
        scheme, location = parse_address(address)
    except (ValueError, TypeError) as exc:
        raise ConfigError(
            f"--scheduler {address!r} is not an address like tcp://HOST:PORT ({exc})"
        ) from None
    if scheme == "tcp":
        host, _, port = location.rpartition(":")
        if not host or not port.isdigit():
            raise ConfigError(f"--scheduler {address!r} is not an address like tcp://HOST:PORT")
        try:
            with socket.create_connection((host.strip("[]"), int(port)), CONNECT_TIMEOUT_S):
                pass
        except (OSError, ValueError) as exc:
            raise ConfigError(unreachable(address, exc)) from None

    async def handshake() -> None:
        comm = await asyncio.wait_for(
            connect(address, timeout=CONNECT_TIMEOUT_S), CONNECT_TIMEOUT_S
        )
        await comm.close()

    try:
        asyncio.run(handshake())
    except (OSError, TimeoutError) as exc:
        raise ConfigError(unreachable(address, exc)) from None
    except Exception:
        raise ConfigError(
            f"the server at {address!r} did not answer as a Dask scheduler (handshake failed)"
        ) from None


__all__ = ["CONNECT_TIMEOUT_S", "probe_scheduler", "unreachable"]
