"""The network rules of genfuzz: every server on loopback, every wait bounded.

One place for both, used by every server genfuzz starts (the Dask
``LocalCluster``'s scheduler, dashboard, nanny and workers; the meshcat
viewer) and by every connection it opens (``--scheduler tcp://HOST:PORT``):

- :data:`LOOPBACK` is the only interface a server of genfuzz listens on;
  :func:`loopback_address` gives its ``HOST:PORT`` and
  :func:`check_loopback` refuses any other host.
- :func:`network_timeout` [s] bounds every wait on a peer: the connection,
  the peer's first answer (:func:`probe_scheduler` reads a Dask scheduler's
  handshake itself, so a peer that accepts and never answers, or that is not
  Dask and claims a frame of any size, is refused before Dask allocates
  anything) and, during a study, each silence of the scheduler.
- :func:`parse_scheduler` checks a ``--scheduler`` address before any
  connection: the scheme, the host, the port (1–65535).

Layer 0: imports nothing of genfuzz but the exceptions and the limits.
"""

from __future__ import annotations

import ipaddress
import socket
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass

from . import limits
from .exceptions import ClusterError, ConfigError

#: The only interface any server genfuzz starts listens on.
LOOPBACK = "127.0.0.1"

#: Schemes of a ``--scheduler`` address.
SCHEMES = ("tcp", "tls")

#: Smallest ``distributed.comm.timeouts.tcp`` Dask accepts (10 keep-alive probes + 1) [s].
DASK_TCP_MIN_S = 11.0

#: Largest first message (the handshake) a Dask scheduler may claim [bytes].
HANDSHAKE_MAX_BYTES = 1 << 20


def network_timeout() -> float:
    """Seconds any network wait may last (``GENFUZZ_NETWORK_TIMEOUT_S``, 30 by default)."""
    return limits.NETWORK_TIMEOUT_S.value()


def loopback_address(port: int = 0) -> str:
    """``127.0.0.1:PORT`` (port 0: any free one), where a server of genfuzz listens."""
    return f"{LOOPBACK}:{port}"


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an IP address or ``localhost``) is a loopback interface."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_loopback(host: str, what: str) -> str:
    """``host`` if it is a loopback interface.

    Raises:
        ConfigError: ``WHAT listens on loopback only, not on 'HOST'``.

    """
    if not is_loopback(host):
        raise ConfigError(
            "host", host, "", message=f"{what} listens on loopback only, not on {host!r}"
        )
    return host


@dataclass(frozen=True)
class SchedulerAddress:
    """A checked ``--scheduler`` address.

    Attributes:
        scheme: ``"tcp"`` or ``"tls"``.
        host: Host name or IP address (IPv6 without brackets).
        port: 1 … 65535.

    """

    scheme: str
    host: str
    port: int

    def __str__(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"{self.scheme}://{host}:{self.port}"


def parse_scheduler(address: str) -> SchedulerAddress:
    """Check a ``--scheduler`` address (``tcp://HOST:PORT`` or ``tls://HOST:PORT``).

    Nothing is connected: the scheme, the host and the port are checked, and a
    ``tls://`` address needs Dask's TLS configuration (a CA file, a client
    certificate and key).

    Raises:
        ConfigError: ``--scheduler: <what is wrong> in 'ADDRESS'; give tcp://HOST:PORT``.

    """

    def bad(reason: str) -> ConfigError:
        return ConfigError(
            "--scheduler",
            address,
            "",
            message=f"--scheduler: {reason} in {address!r}; give tcp://HOST:PORT",
        )

    if not address.isprintable() or any(c.isspace() for c in address):
        raise bad("a space or control character")
    scheme, sep, rest = address.partition("://")
    if not sep:
        raise bad("no scheme (tcp://)")
    if scheme not in SCHEMES:
        raise bad(
            f"scheme {scheme + '://'!r} is not supported (inproc:// is this process only)"
            if scheme == "inproc"
            else f"scheme {scheme + '://'!r} is not supported"
        )
    if "/" in rest or "?" in rest or "#" in rest or "@" in rest:
        raise bad("a path, query or user part")
    if rest.startswith("["):
        host, bracket, tail = rest[1:].partition("]")
        if not bracket:
            raise bad("an unclosed '['")
        if tail and not tail.startswith(":"):
            raise bad("text after ']'")
        port_text = tail[1:] if tail else ""
        has_port = bool(tail)
    else:
        host, colon, port_text = rest.rpartition(":")
        has_port = bool(colon)
        if not has_port:
            host = rest
        if ":" in host:
            raise bad("an IPv6 host without brackets ([::1])")
    if not host:
        raise bad("no host")
    if not has_port or not port_text:
        raise bad("no port")
    if not port_text.isascii() or not port_text.isdigit():
        raise bad(f"port {port_text!r} is not a number")
    port = int(port_text)
    if not 1 <= port <= 65535:
        raise bad(f"port {port} is out of range (1-65535)")
    if scheme == "tls":
        _check_tls(address)
    return SchedulerAddress(scheme, host, port)


def _check_tls(address: str) -> None:
    try:
        import dask
    except ImportError:  # pragma: no cover - the caller reports the missing extra
        return
    missing = [
        key
        for key in ("ca-file", "client.cert")
        if not dask.config.get(f"distributed.comm.tls.{key}", None)
    ]
    if missing:
        raise ConfigError(
            "--scheduler",
            address,
            "",
            message=f"--scheduler: {address!r} needs TLS certificates; set "
            + " and ".join(f"distributed.comm.tls.{key}" for key in missing)
            + " in Dask's configuration (DASK_DISTRIBUTED__COMM__TLS__CA_FILE, …)",
        )


def probe_scheduler(address: SchedulerAddress, timeout: float | None = None) -> None:
    """Connect to a Dask scheduler and read its handshake, within ``timeout`` [s].

    A Dask server writes its handshake first, as soon as it accepts: 8 bytes
    (the length of the frames that follow, little-endian) and a small
    message. Reading it here, with a deadline and a size bound, refuses a
    peer that accepts and never answers, or that is not Dask (a web server,
    anything claiming a frame of gigabytes) before Dask's client allocates
    what the peer claims. ``tls://`` addresses are only connected (the
    handshake is inside TLS).

    Raises:
        ClusterError: ``cannot reach the Dask scheduler at ADDRESS: <why>``.

    """
    timeout = network_timeout() if timeout is None else timeout
    deadline = time.monotonic() + timeout

    def fail(reason: str) -> ClusterError:
        return ClusterError(f"cannot reach the Dask scheduler at {address}: {reason}")

    try:
        sock = socket.create_connection((address.host, address.port), timeout=timeout)
    except socket.timeout:
        raise fail(f"no connection within {timeout:g} s") from None
    except socket.gaierror as exc:
        raise fail(f"unknown host ({exc.strerror})") from None
    except OSError as exc:
        raise fail(exc.strerror or type(exc).__name__) from None
    try:
        if address.scheme != "tcp":
            return
        header = _read_exactly(sock, 8, deadline, fail, timeout)
        (size,) = struct.unpack("<Q", header)
        if not 0 < size <= HANDSHAKE_MAX_BYTES:
            raise fail(
                f"not a Dask scheduler (its first message claims {size} bytes, "
                f"a handshake is under {HANDSHAKE_MAX_BYTES} bytes)"
            )
        _check_frames(_read_exactly(sock, size, deadline, fail, timeout), fail)
    finally:
        sock.close()


def _check_frames(data: bytes, fail: Callable[[str], ClusterError]) -> None:
    """The handshake holds its frames whole: a frame count, their lengths, the frames."""
    not_dask = fail("not a Dask scheduler (its first message is not a Dask handshake)")
    if len(data) < 8:
        raise not_dask
    (count,) = struct.unpack_from("<Q", data)
    if not 1 <= count <= 64 or len(data) < 8 * (1 + count):
        raise not_dask
    lengths = struct.unpack_from(f"<{count}Q", data, 8)
    if sum(lengths) != len(data) - 8 * (1 + count):  # Dask would read the rest after it
        raise not_dask


def _read_exactly(
    sock: socket.socket,
    n: int,
    deadline: float,
    fail: Callable[[str], ClusterError],
    timeout: float,
) -> bytes:
    data = b""
    while len(data) < n:
        left = deadline - time.monotonic()
        if left <= 0:
            raise fail(f"accepted but sent no Dask handshake within {timeout:g} s")
        sock.settimeout(left)
        try:
            chunk = sock.recv(min(n - len(data), 65536))
        except socket.timeout:
            raise fail(f"accepted but sent no Dask handshake within {timeout:g} s") from None
        except OSError as exc:
            raise fail(exc.strerror or type(exc).__name__) from None
        if not chunk:
            raise fail("closed the connection before its Dask handshake")
        data += chunk
    return data


def dask_timeouts(timeout: float | None = None) -> dict[str, str]:
    """Dask configuration bounding its own waits by :func:`network_timeout`.

    ``distributed.comm.timeouts.connect`` (a connection) and ``.tcp`` (a
    connection silent that long is dead), for ``dask.config.set``. Dask's TCP
    keep-alive needs ``.tcp`` ≥ :data:`DASK_TCP_MIN_S` (its probes), so a
    shorter timeout leaves that one at the minimum.
    """
    seconds = network_timeout() if timeout is None else timeout
    return {
        "distributed.comm.timeouts.connect": f"{seconds:g}s",
        "distributed.comm.timeouts.tcp": f"{max(seconds, DASK_TCP_MIN_S):g}s",
    }
