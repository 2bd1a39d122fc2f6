"""The listening socket of ``svfb teach`` and ``svfb lab serve``.

It is bound before any file is made, so a taken port or a bad address is refused in
one line and leaves nothing behind.
"""

from __future__ import annotations

import errno
import socket

from svfb.cli import CommandError


def listen(host: str, port: int, backlog: int = 128) -> socket.socket:
    """A socket listening on ``host:port`` (port 0 picks a free one)."""
    if not 0 <= port <= 65535:
        raise CommandError(f"port must be 0..65535, got {port}")
    listener = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM)
    # A restarted server takes its port back at once (after a kill -9, teachers and
    # participants reconnect to the same address); Linux still never lets two servers
    # listen on one port, so a port in use is refused.
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        listener.bind((host, port))
        listener.listen(backlog)
    except OSError as error:
        listener.close()
        if error.errno == errno.EADDRINUSE:
            raise CommandError(
                f"port {port} on {host} is already in use; pick another with --port (0 picks a free one)"
            ) from None
        raise CommandError(f"cannot listen on {host}:{port}: {error.strerror}") from None
    return listener
