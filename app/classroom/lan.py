"""Where students connect: the machine's LAN address, read from its interfaces (no packet is
sent), the URL students open, the lecturer's link, and their QR codes (segno)."""

from __future__ import annotations

import io
import ipaddress
import socket
import struct
from collections.abc import Iterable
from urllib.parse import quote

import segno

__all__ = ["choose_lan_address", "interface_addresses", "join_host", "join_url", "lan_address",
           "lecturer_url", "qr_svg", "qr_terminal"]

_VIRTUAL_IFACES = ("lo", "docker", "veth", "br-", "virbr", "vmnet", "vboxnet", "cni", "flannel",
                   "cali", "weave", "kube", "podman", "lxc", "lxd", "tun", "tap", "wg", "zt",
                   "tailscale", "dummy")
try:  # POSIX only; elsewhere no interface is read
    import fcntl
except ImportError:  # pragma: no cover - not on Linux
    fcntl = None  # type: ignore[assignment]

_SIOCGIFADDR = 0x8915  # Linux ioctl: an interface's IPv4 address


def interface_addresses() -> list[tuple[str, str]]:
    """(interface name, IPv4 address) of this machine's interfaces, read locally.

    Linux only (``SIOCGIFADDR`` on a socket that is never connected: no packet is sent); an empty
    list elsewhere or on any error.
    """
    out: list[tuple[str, str]] = []
    if fcntl is None:
        return out
    try:
        names = [name for _, name in socket.if_nameindex()]
    except (OSError, AttributeError):
        return out
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for name in names:
            try:
                req = struct.pack("256s", name.encode()[:15])
                res = fcntl.ioctl(s.fileno(), _SIOCGIFADDR, req)
            except OSError:  # no IPv4 address on this interface
                continue
            out.append((name, socket.inet_ntoa(res[20:24])))
    return out


def choose_lan_address(candidates: Iterable[tuple[str, str]]) -> str | None:
    """The address students on the local network should use, or None.

    Loopback, link-local and unparsable addresses are skipped. Ranked best first: a private
    (RFC 1918) address on a physical interface, a public one on a physical interface, a private
    one on a virtual interface (docker, veth, VPN ...), a public one on a virtual interface;
    ties go to the first listed.

    >>> choose_lan_address([("lo", "127.0.0.1"), ("docker0", "172.17.0.1"),
    ...                     ("wlp2s0", "192.168.1.23")])
    '192.168.1.23'
    >>> choose_lan_address([("lo", "127.0.0.1")]) is None
    True
    """
    best: tuple[int, int, str] | None = None
    for order, (name, addr) in enumerate(candidates):
        try:
            ip = ipaddress.ip_address(addr)
        except ValueError:
            continue
        if ip.version != 4 or ip.is_loopback or ip.is_link_local or ip.is_unspecified \
                or ip.is_multicast:
            continue
        virtual = name.startswith(_VIRTUAL_IFACES)
        score = (0 if ip.is_private else 1) + (2 if virtual else 0)
        key = (score, order, addr)
        if best is None or key < best:
            best = key
    return None if best is None else best[2]


def _hostname_addresses() -> list[tuple[str, str]]:
    try:
        _, _, addrs = socket.gethostbyname_ex(socket.gethostname())
    except OSError:
        return []
    return [("hostname", a) for a in addrs]


def lan_address() -> str:
    """This machine's LAN IPv4 address (interfaces first, then the host name), else 127.0.0.1."""
    for source in (interface_addresses, _hostname_addresses):
        addr = choose_lan_address(source())
        if addr is not None:
            return addr
    return "127.0.0.1"


def join_host(bind_host: str) -> str:
    """The host name students put in their URL for a server bound to ``bind_host``."""
    if bind_host in ("0.0.0.0", "", "::", "[::]"):
        return lan_address()
    if bind_host == "localhost":
        return "127.0.0.1"
    return bind_host


def join_url(bind_host: str, port: int) -> str:
    """The URL students open, e.g. ``http://192.168.1.23:8080/``.

    >>> join_url("127.0.0.1", 8080)
    'http://127.0.0.1:8080/'
    >>> join_url("::1", 8080)
    'http://[::1]:8080/'
    """
    host = join_host(bind_host)
    if ":" in host and not host.startswith("["):
        host = f"[{host}]"
    return f"http://{host}:{int(port)}/"


def lecturer_url(base_url: str, token: str) -> str:
    """The lecturer's link: ``base_url`` with ``?token=...`` (the token percent-encoded).

    >>> lecturer_url("http://localhost:8080/", "a b")
    'http://localhost:8080/?token=a%20b'
    """
    return f"{base_url}?token={quote(token, safe='')}"


def qr_svg(url: str, *, scale: int = 4) -> str:
    """An inline ``<svg>`` QR code of ``url`` (black on white, with its quiet zone)."""
    qr = segno.make(url, error="m")
    return str(qr.svg_inline(scale=scale, dark="#000000", light="#ffffff", border=4,
                             title=f"QR code: {url}"))


def qr_terminal(url: str) -> str:
    """The QR code of ``url`` as text for a terminal (two modules per character)."""
    buf = io.StringIO()
    segno.make(url, error="m").terminal(out=buf, compact=True, border=2)
    return buf.getvalue()
