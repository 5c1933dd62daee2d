"""Where the browser viewer listens: the loopback interface unless another host is allowed
explicitly, on a port that is free (checked before the server starts, with a free one to
suggest — viser itself would silently move to the next port)."""

from __future__ import annotations

import errno
import ipaddress
import socket
from dataclasses import dataclass

from footplan.errors import AddressError

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
SEARCH_PORTS = 100
"""Ports after the one asked for that are tried for a free one to suggest."""


@dataclass(frozen=True, kw_only=True)
class Address:
    """A host and port to serve on; ``loopback``: reachable from this machine only."""

    host: str
    port: int
    loopback: bool

    @property
    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}"


def is_loopback(host: str) -> bool:
    """Whether ``host`` names this machine's loopback interface (``localhost``, 127.0.0.0/8,
    ::1)."""
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _family(host: str) -> socket.AddressFamily:
    try:
        return socket.AF_INET6 if ipaddress.ip_address(host).version == 6 else socket.AF_INET
    except ValueError:
        return socket.AF_INET


def port_is_free(host: str, port: int) -> bool:
    """Whether a server could listen on (host, port) now (as the viewer's server binds:
    with SO_REUSEADDR). Raises :class:`OSError` for a host that cannot be bound at all."""
    with socket.socket(_family(host), socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((host, port))
        except OSError as err:
            if err.errno == errno.EADDRINUSE:
                return False
            raise
    return True


def free_port(host: str, start: int) -> int:
    """The first free port after ``start`` (within :data:`SEARCH_PORTS`), else one the
    system picks."""
    for port in range(start + 1, min(start + 1 + SEARCH_PORTS, 65536)):
        if port_is_free(host, port):
            return port
    with socket.socket(_family(host), socket.SOCK_STREAM) as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])


def check_address(host: str, port: int, *, allow_remote: bool) -> Address:
    """The address to serve on, or :class:`~footplan.errors.AddressError` (exit 2) with the
    fix: a port outside 1–65535 or in use (and a free one), a host that is not loopback
    without ``allow_remote``, a host that cannot be bound."""
    if not 1 <= port <= 65535:
        raise AddressError(
            f"--port {port} is not a TCP port",
            host=host,
            port=port,
            remedy=f"use a port within 1-65535, e.g. --port {DEFAULT_PORT}",
        )
    loopback = is_loopback(host)
    if not loopback and not allow_remote:
        raise AddressError(
            f"--host {host} is not this machine's loopback: the viewer would be reachable "
            "from other machines, and it has no authentication",
            host=host,
            port=port,
            remedy=f"use --host {DEFAULT_HOST}, or add --allow-remote to serve on {host} "
            "on purpose",
        )
    try:
        free = port_is_free(host, port)
    except OSError as err:
        if err.errno == errno.EACCES:  # a privileged port
            remedy = f"--port {free_port(host, 1023)} is free"
        else:
            remedy = f"use an address of this machine, e.g. --host {DEFAULT_HOST}"
        raise AddressError(
            f"cannot listen on {host}:{port}: {err.strerror or err}",
            host=host,
            port=port,
            remedy=remedy,
        ) from None
    if not free:
        suggestion = free_port(host, port)
        raise AddressError(
            f"port {port} on {host} is in use (another program, or another viewer, listens there)",
            host=host,
            port=port,
            remedy=f"--port {suggestion} is free",
        )
    return Address(host=host, port=port, loopback=loopback)
