"""Where the base is: a serial device path (``/dev/ttyUSB0``) or ``tcp://host[:port]`` (a simulator).

Apart from the driver so that the config can check `base.port` when it is loaded.
"""

from __future__ import annotations

from dataclasses import dataclass
from urllib.parse import urlsplit

DEFAULT_TCP_PORT = 8101  # MobileSim / AMRISim


@dataclass(frozen=True, slots=True)
class Endpoint:
    kind: str  # "serial" or "tcp"
    device: str = ""
    host: str = ""
    port: int = 0


def parse_url(url: str) -> Endpoint:
    """A serial device path or ``tcp://host[:port]``; ValueError naming what is wrong."""
    if url.startswith("tcp://"):
        parts = urlsplit(url)
        try:
            port = parts.port
        except ValueError as err:  # a port that is not a number, or out of range
            raise ValueError(f"{url!r}: {err}") from None
        if not parts.hostname:
            raise ValueError(f"{url!r}: expected tcp://host[:port]")
        return Endpoint("tcp", host=parts.hostname, port=port or DEFAULT_TCP_PORT)
    if "://" in url:
        raise ValueError(f"{url!r}: expected a serial device path or tcp://host:port")
    return Endpoint("serial", device=url)
